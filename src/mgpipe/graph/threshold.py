"""The auto threshold (docs/formats.md, Graph): the larger of a quantile of the distances and the
smallest quantile level whose graph's largest strongly connected component holds enough nodes.
Scale-free: neither part depends on units, ``Nb`` or skeleton."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..core.errors import InputError
from .distances_file import sample_rows
from .edges import (
    MinimaPool,
    check_radius,
    natural_distances,
    pairs_below,
    row_spans,
    stored_pairs_below,
)
from .sparse_layout import SparseDistances
from .threshold_cap import (
    AUTO_CEILING,
    AUTO_COVERAGE,
    AUTO_DEGREE,
    AUTO_QUANTILE,
    ceiling_cap,
    first_level,
    level_threshold,
    lowered_quantile,
    quantile_levels,
)
from .weights import scc_coverage

__all__ = ["AUTO_CEILING", "AUTO_COVERAGE", "AUTO_DEGREE", "AUTO_QUANTILE", "auto_threshold"]


def offdiagonal_sample(dist: Any) -> np.ndarray:
    """Sorted off-diagonal distances (all of them, or an evenly spaced row sample when huge)."""
    n = int(dist.shape[0])
    rows = sample_rows(n)
    if rows.size == 0:
        return np.zeros(0)
    if isinstance(dist, SparseDistances):  # the same rows, stored in full by the sparse stage
        mask = np.ones(dist.sample.shape, dtype=bool)
        mask[np.arange(rows.size), rows] = False
        return np.sort(dist.sample[mask])
    step = int(rows[1] - rows[0]) if rows.size > 1 else n
    vals = []
    for a, b in row_spans(n):
        first = a + (-a) % step  # read only the sampled rows (h5py slices with a step)
        rows = np.arange(first, b, step)
        if rows.size == 0:
            continue
        blk = np.asarray(dist[first:b:step], dtype=float)
        mask = np.ones(blk.shape, dtype=bool)
        mask[np.arange(rows.size), rows] = False
        vals.append(blk[mask])
    return np.sort(np.concatenate(vals))


class _CoverageProbe:
    """The largest SCC's node fraction of the graph at quantile level k, each level built once.

    Probes hold only int32 pairs; t above every distance is known to give a complete graph
    without building it; sparse distances know the graph only up to their radius."""

    def __init__(
        self,
        dist: Any,
        natural_next: np.ndarray,
        vals: np.ndarray,
        levels: np.ndarray,
        self_edges: bool,
        pool: MinimaPool | None,
        coverage: float,
    ) -> None:
        self.dist, self.vals, self.levels = dist, vals, levels
        self.self_edges, self.pool, self.coverage = self_edges, pool, coverage
        self.n = natural_next.size
        self.top = len(levels) - 1
        nat_ok = natural_next >= 0
        self.nat_src = np.flatnonzero(nat_ok).astype(np.int32)
        self.nat_dst = natural_next[nat_ok].astype(np.int32)
        self.seen: dict[int, float] = {}
        self.sparse = isinstance(dist, SparseDistances)
        self._stored: list[float] = []  # sparse: coverage with every stored pair

    def t_at(self, k: int) -> float:
        return level_threshold(self.vals, self.levels, k)

    def _coverage(self, s: np.ndarray, d: np.ndarray) -> float:
        src = np.concatenate([s, self.nat_src])
        return scc_coverage(self.n, src, np.concatenate([d, self.nat_dst]))

    def _cover_stored(self) -> float:
        """Sparse: the coverage with every stored pair (t just above the radius)."""
        if not self._stored:
            if self.pool is not None:
                s, d = self.pool.i, self.pool.j
            else:
                s, d = stored_pairs_below(
                    self.dist, np.inf, self.self_edges, False, None, np.int32
                )[:2]
            self._stored.append(self._coverage(s, d))
        return self._stored[0]

    def _above_radius(self) -> float:
        """Unknown above the radius, but at least the stored pairs' coverage (the largest SCC
        only grows with t): enough for every decision once that reaches the goal."""
        c = self._cover_stored()
        if c < self.coverage:
            raise InputError(
                self.dist.path or None,
                None,
                f"expected the sparse distances' radius {self.dist.radius:.6g} to reach "
                f"--auto-coverage {self.coverage:g} (rerun 'mgpipe distances' with this graph's "
                "--auto-* options or a larger --keep-quantile, or use --method dense, or lower "
                "--auto-coverage)",
                f"found a largest SCC of {c:.3f} of the nodes with every stored pair",
            )
        return c

    def __call__(self, k: int) -> float:
        if k not in self.seen:
            t = self.t_at(k)
            if self.sparse and t > self.dist.radius:
                self.seen[k] = self._above_radius()
            elif self.pool is not None:
                m = self.pool.d < t
                self.seen[k] = self._coverage(self.pool.i[m], self.pool.j[m])
            elif k >= self.top:
                self.seen[k] = 1.0  # every pair is an edge: one complete graph
            else:
                s, d = pairs_below(self.dist, t, self.self_edges, with_distance=False)
                self.seen[k] = self._coverage(s, d)
        return self.seen[k]


def _first_covering(cover: _CoverageProbe, lo: int, coverage: float, top: int | None = None) -> int:
    """The smallest level from ``lo`` (to ``top``) whose coverage reaches ``coverage`` (or the
    best coverage any level reaches): doubling the level, then bisection (coverage only grows
    with t)."""
    top = cover.top if top is None else top
    if cover(lo) >= coverage:
        return lo
    hi = lo
    while cover(hi) < coverage and hi < top:
        lo = hi
        hi = min(2 * hi + 1, top)
    goal = min(coverage, cover(hi))
    while lo + 1 < hi:  # cover(lo) < goal <= cover(hi)
        mid = (lo + hi) // 2
        if cover(mid) >= goal:
            hi = mid
        else:
            lo = mid
    return hi


def _last_level_under(cover: _CoverageProbe, lo: int, cap: float) -> int:
    """The largest level from ``lo`` whose threshold is at most ``cap`` (``t_at(lo) <= cap``):
    bisection, thresholds only grow with the level."""
    hi = cover.top + 1  # t_at(hi) > cap, or past the end
    while lo + 1 < hi:
        mid = (lo + hi) // 2
        if cover.t_at(mid) <= cap:
            lo = mid
        else:
            hi = mid
    return lo


def auto_threshold(
    dist: Any,
    natural_next: np.ndarray,
    *,
    self_edges: bool = False,
    local_minima: bool = False,
    quantile: float = AUTO_QUANTILE,
    coverage: float = AUTO_COVERAGE,
    pool: MinimaPool | None = None,
    degree: float = AUTO_DEGREE,
    ceiling: float = AUTO_CEILING,
) -> tuple[float, dict[str, Any]]:
    """Scale-free threshold: ``min(max(t_q, t_cover), max(t_q, c))``.

    ``t_q`` is the ``quantile`` of the off-diagonal distances (enough transitions for variety),
    lowered to ``degree / (N − 1)`` where that is smaller (at most ``degree`` transitions per
    segment on average, whatever the database's size; 0: no cap);
    ``t_cover`` is the smallest quantile level (0.1 % steps) whose graph, built by the same rules,
    has a largest SCC holding ``coverage`` of the nodes. If no t reaches ``coverage`` (possible
    with ``local_minima``), the smallest t reaching the best coverage is used. ``c`` is the
    ``ceiling`` quantile of the natural-successor distances (0: none): coverage is never bought
    with transitions dearer than that (``info["ceiling_bound"]`` says it bound).
    """
    n = natural_next.size
    vals = offdiagonal_sample(dist)
    if vals.size == 0:
        return float("inf"), {"rule": "single node", "quantile": 1.0, "coverage_reached": True}
    if local_minima and pool is None:
        pool = MinimaPool.of(dist, natural_next, self_edges)
    quantile = lowered_quantile(quantile, degree, n)
    levels = quantile_levels(quantile)
    cover = _CoverageProbe(dist, natural_next, vals, levels, self_edges, pool, coverage)
    lo = first_level(levels, quantile)
    nat = natural_distances(dist, natural_next) if ceiling > 0 else np.zeros(0)
    cap = ceiling_cap(vals, nat, quantile, ceiling)
    k = None
    if cap is not None:
        # Search only up to the ceiling: the answer never lies above it, and sparse distances
        # know the graph only up to their radius (which need then reach the ceiling alone).
        below = _last_level_under(cover, lo, cap)
        if cover(below) >= coverage:
            k = _first_covering(cover, lo, coverage, top=below)
        elif not local_minima:  # a complete graph covers: the first covering level is above
            k = below + 1
        else:  # local minima may never cover: is more coverage to be had above the ceiling?
            more = cover._cover_stored()  # every pooled pair (sparse: every stored one)
            if more > cover(below):
                k = below + 1  # the best coverage lies above: the ceiling binds
            elif not cover.sparse:  # the best coverage is reached under the ceiling
                k = _first_covering(cover, lo, coverage, top=below)
            # sparse, nothing more under the radius: what lies above it decides (below)
    if k is None:  # no ceiling, or local minima whose best coverage may lie under it
        k = _first_covering(cover, lo, coverage)
    t, level = cover.t_at(k), float(levels[k])
    reached = bool(cover(k) >= coverage) if cap is None or t <= cap else False
    rule = f"max(q{quantile:.3g}, smallest quantile with largest SCC >= {coverage:g})"
    info: dict[str, Any] = {}
    if cap is not None:  # a ceiling needs natural successors
        rule = f"min({rule}, max(q{quantile:.3g}, natural-successor q{ceiling:g}))"
        info = {"ceiling": float(cap), "ceiling_bound": bool(t > cap)}
        if t > cap:
            t, reached = cap, False
            level = float(np.searchsorted(vals, t) / vals.size)
    if cover.sparse:
        check_radius(dist, t)
    return t, {
        "rule": rule,
        "quantile": level,
        "probes": len(cover.seen),
        "coverage_reached": reached,
        **info,
    }
