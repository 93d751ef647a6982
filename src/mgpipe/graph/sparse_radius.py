"""How far the sparse stage searches: the largest threshold the graph stage's auto rule can
choose (docs/formats.md, "Distances, sparse layout"), so the sparse graph is the dense one.

With a ceiling (``graph.auto_ceiling`` > 0, the default) that is the cap
``max(t_q, natural-successor quantile)`` of ``threshold_cap``, computed from the quantile
sample and the natural-successor distances that every shard computes identically: one search,
sharded or not. With no ceiling the auto threshold is ``max(t_q, t_cover)``, and ``t_cover``
depends on the graph's strongly connected components, known only once every pair under it is:
an unsharded run widens the radius along the graph's own quantile levels (doubling the level)
until the pairs under a level reach the coverage (the graph's ``_CoverageProbe`` on the same
pairs), so the level the graph stage chooses lies under the radius; a sharded run cannot see the
whole graph and keeps the ``keep_quantile`` radius (default KEEP_QUANTILE)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .threshold_cap import (
    ceiling_cap,
    first_level,
    level_threshold,
    lowered_quantile,
    quantile_levels,
)
from .weights import scc_coverage

# A sharded run with no ceiling: this quantile of the sampled distances (it cannot widen).
KEEP_QUANTILE = 0.01


@dataclass
class RadiusPlan:
    """The radius (with a ceiling, or a sharded run), or how to widen it (``widen``)."""

    radius: float
    cap: float  # the ceiling's cap (NaN: none)
    widen: Callable[..., tuple[float, Any, int]] | None = None


def sparse_radius(
    vals: np.ndarray,
    natural: np.ndarray,
    n: int,
    keep_quantile: float | None,
    keep_radius: float | None,
    auto: Mapping[str, float],
    sharded: bool,
) -> RadiusPlan:
    """The search radius from the sorted sample ``vals`` and the natural distances: the cap,
    or widening levels (unsharded, no ceiling), never under ``keep_quantile``'s quantile or
    ``keep_radius``."""
    if vals.size == 0:
        return RadiusPlan(float(keep_radius or 0.0), float("nan"))
    floor = float(keep_radius or 0.0)
    if keep_quantile is not None:
        floor = max(floor, float(np.quantile(vals, keep_quantile)))
    q = lowered_quantile(auto["quantile"], auto["degree"], n)
    levels = quantile_levels(q)
    lo = first_level(levels, q)
    cap = ceiling_cap(vals, natural, q, auto["ceiling"])
    if cap is not None:
        return RadiusPlan(max(cap, floor), cap)
    t_q = level_threshold(vals, levels, lo)
    if sharded:
        keep = float(np.quantile(vals, KEEP_QUANTILE)) if keep_quantile is None else floor
        return RadiusPlan(max(t_q, keep, floor), float("nan"))

    def widen(run: Callable[[float], Any], natural_next: np.ndarray) -> tuple[float, Any, int]:
        """Search at growing radii until the pairs under a level of the graph's reach the
        coverage: (radius, the last search's result, rounds)."""
        ok = natural_next >= 0
        nat_src, nat_dst = np.flatnonzero(ok), natural_next[ok]
        k, rounds, top = lo, 0, len(levels) - 1
        while True:
            radius = max(level_threshold(vals, levels, k), floor)
            got = run(radius)
            rounds += 1
            k = _last_level_under(vals, levels, k, radius)  # a floor may pass several
            i, j, d = got[0], got[1], got[2]
            m = (d < level_threshold(vals, levels, k)) & (i != j)
            src = np.concatenate([i[m], nat_src])
            cov = scc_coverage(n, src, np.concatenate([j[m].astype(np.int64), nat_dst]))
            if cov >= auto["coverage"] or k >= top:
                return radius, got, rounds
            k = min(2 * k + 1, top)

    return RadiusPlan(t_q, float("nan"), widen)


def _last_level_under(vals: np.ndarray, levels: np.ndarray, lo: int, radius: float) -> int:
    """The highest level from ``lo`` whose threshold is ≤ ``radius`` (bisection; thresholds
    grow with the level)."""
    hi = len(levels)
    while lo + 1 < hi:
        mid = (lo + hi) // 2
        if level_threshold(vals, levels, mid) <= radius:
            lo = mid
        else:
            hi = mid
    return lo
