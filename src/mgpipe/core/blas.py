"""BLAS threads off where they only cost: our own row threads (distances) and the per-frame 3×3
products of the leg IK, whose (3K,3)·(3,3) calls BLAS would split over threads (measured 1.5–1.7×
slower for the footskate cleanup of 100 000 frames on a loaded 2-core machine)."""

from __future__ import annotations

import contextlib


def blas_one_thread():
    """A context keeping BLAS to one thread. Needs threadpoolctl; without it BLAS keeps its
    default threads and results are the same, only slower."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return contextlib.nullcontext()
    return threadpool_limits(1, user_api="blas")
