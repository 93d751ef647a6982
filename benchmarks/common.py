"""Shared by the benchmark scripts: where the shared data is, and best-of-n timing."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"


def best(fn: Callable[[], object], repeat: int = 3) -> float:
    """Fastest of ``repeat`` runs in seconds (the least disturbed by a noisy machine)."""
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def interleaved(
    fns: dict[str, Callable[[], object]], repeat: int = 5
) -> dict[str, tuple[float, float]]:
    """Name → (fastest wall s, fastest CPU s) over ``repeat`` rounds that run every function once
    in turn: a load that comes and goes hits all of them alike (ratios hold on a busy machine)."""
    out = {k: (float("inf"), float("inf")) for k in fns}
    for _ in range(repeat):
        for k, fn in fns.items():
            t, c = time.perf_counter(), time.process_time()
            fn()
            wall, cpu = time.perf_counter() - t, time.process_time() - c
            out[k] = (min(out[k][0], wall), min(out[k][1], cpu))
    return out
