"""The motion graph: segments as nodes, the report's transition rules as edges
(docs/design.md §1.3–1.4).

With threshold ``t`` and distances ``d``:

1. ``d_ij < t`` → edge ``i→j`` with ``w = 1/d_ij²`` (no self edge unless asked). ``d`` is floored
   at ``ZERO_FLOOR · t`` first, so an exact match (``d = 0``, e.g. duplicated frames) gets a large
   but finite weight instead of a division by zero.
2. The natural successor ``i→i+1`` (same clip), if rule 1 did not add it, gets
   ``successor_factor · max{w_ij out of i}``; when i has no other edge it gets 1 (probability 1).
3. Out-weights are normalised to transition probabilities.

Then (default) the graph is pruned to its largest strongly connected component, so a walk never
hits a dead end, and renormalised. Everything runs on row blocks of the distance matrix, which may
be an in-memory array or an h5py dataset (large N never needs N² memory at once).
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import networkx as nx
import numpy as np

from ..core.errors import InputError
from ..io.atomic import atomic_path, write_text
from .distance import check_distances, sample_rows
from .segments import Segments
from .sparse import SparseDistances

SUCCESSOR_FACTOR = 7.0
ZERO_FLOOR = 1e-3  # d is floored at ZERO_FLOOR·t before w = 1/d²
# auto threshold: at least this quantile of the off-diagonal distances … (0.3 %: on walker_fwd3 the
# 1 % level gave foot skating 1.31–1.63× the worst source over seeds 0–3, 0.3 % gives 1.01–1.24×
# over seeds 0–7 with every 1-minute walk still visiting all three clips; coverage below keeps it
# connected)
AUTO_QUANTILE = 0.003
AUTO_COVERAGE = 0.90  # … and at least enough for the largest SCC to hold this node fraction
# … but never a quantile giving more than this many transitions per segment: a fixed quantile's
# out-degree grows with the database (0.3 % of 33,175 segments: 99 per node, and walks that take a
# transition at nearly every segment skated 0.70–0.97× the median source in 2 of 5 seeds even
# after the footskate cleanup; 10 per node: docs/design.md §2). Below 3,334 segments it is inert.
AUTO_DEGREE = 10.0
_BLOCK_CELLS = 1 << 22  # matrix cells per row block


@dataclass
class Edges:
    """Edge arrays, sorted by (src, dst). ``weight`` are probabilities per source node."""

    src: np.ndarray
    dst: np.ndarray
    distance: np.ndarray
    weight: np.ndarray
    natural: np.ndarray

    def __len__(self) -> int:
        return int(self.src.size)

    def subset(self, keep: np.ndarray) -> Edges:
        return Edges(
            self.src[keep],
            self.dst[keep],
            self.distance[keep],
            self.weight[keep],
            self.natural[keep],
        )


@dataclass
class GraphResult:
    """The pruned graph's edges and nodes, and the numbers worth reporting."""

    edges: Edges
    nodes: np.ndarray  # kept segment indices, sorted
    threshold: float
    summary: dict[str, Any] = field(default_factory=dict)
    removed: dict[str, list[int]] = field(default_factory=dict)


def natural_prev(natural_next: np.ndarray) -> np.ndarray:
    """(N,) the previous segment of the same clip, -1 for a clip's first segment."""
    prev = np.full(natural_next.shape, -1, dtype=np.int64)
    ok = natural_next >= 0
    prev[natural_next[ok]] = np.flatnonzero(ok)
    return prev


def _row_spans(n: int) -> list[tuple[int, int]]:
    rows = max(1, _BLOCK_CELLS // max(n, 1))
    return [(a, min(a + rows, n)) for a in range(0, n, rows)]


def _local_minima(dist: Any, a: int, b: int, nxt: np.ndarray, prev: np.ndarray) -> np.ndarray:
    """Rows [a, b): True where d_ij ≤ its 8 neighbours (i±1, j±1) of the same clips (Kovar)."""
    n = nxt.size
    a0, b0 = max(a - 1, 0), min(b + 1, n)
    blk = np.asarray(dist[a0:b0], dtype=float)
    c = blk[a - a0 : a - a0 + (b - a)]
    rows = np.arange(a, b)
    inf = np.inf
    up = np.full_like(c, inf)
    ok = prev[rows] >= 0
    up[ok] = blk[prev[rows[ok]] - a0]
    down = np.full_like(c, inf)
    ok = nxt[rows] >= 0
    down[ok] = blk[nxt[rows[ok]] - a0]
    left_ok = prev >= 0  # column j has a neighbour j-1 of the same clip
    right_ok = nxt >= 0

    def left(x: np.ndarray) -> np.ndarray:
        out = np.full_like(x, inf)
        out[:, 1:] = x[:, :-1]
        out[:, ~left_ok] = inf
        return out

    def right(x: np.ndarray) -> np.ndarray:
        out = np.full_like(x, inf)
        out[:, :-1] = x[:, 1:]
        out[:, ~right_ok] = inf
        return out

    m = np.minimum(up, down)
    for x in (c, up, down):
        np.minimum(m, left(x), out=m)
        np.minimum(m, right(x), out=m)
    return c <= m


def candidate_edges(
    dist: Any,
    threshold: float,
    *,
    self_edges: bool = False,
    local_minima: bool = False,
    natural_next: np.ndarray | None = None,
    pool: MinimaPool | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rule 1's pairs (i, j, d_ij) with d_ij < t, in row-major order. ``dist``: array or dataset.

    With ``local_minima`` only the cells that are local minima of the map count (``pool`` holds
    them when already computed: they do not depend on t)."""
    if local_minima:
        if pool is None:
            if natural_next is None:
                raise ValueError("local_minima needs natural_next")
            pool = MinimaPool.of(dist, natural_next, self_edges)
        keep = pool.d < threshold
        return pool.i[keep].astype(np.int64), pool.j[keep].astype(np.int64), pool.d[keep]
    return _below(dist, threshold, self_edges, with_distance=True)


def _below(
    dist: Any,
    threshold: float,
    self_edges: bool,
    with_distance: bool,
    minima: tuple[np.ndarray, np.ndarray] | None = None,
):
    n = int(dist.shape[0])
    idx = np.int64 if with_distance else np.int32  # probes only need the pairs: keep them small
    if isinstance(dist, SparseDistances):
        return _below_sparse(dist, threshold, self_edges, with_distance, minima, idx)
    src, dst, dd = [], [], []
    for a, b in _row_spans(n):
        blk = np.asarray(dist[a:b], dtype=float)
        mask = blk < threshold
        if not self_edges:
            mask[np.arange(b - a), np.arange(a, b)] = False
        if minima is not None:
            mask &= _local_minima(dist, a, b, *minima)
        i, j = np.nonzero(mask)
        src.append((i + a).astype(idx))
        dst.append(j.astype(idx))
        if with_distance:
            dd.append(blk[i, j])
    cat = lambda x, t: np.concatenate(x).astype(t, copy=False) if x else np.zeros(0, t)  # noqa: E731
    if with_distance:
        return cat(src, idx), cat(dst, idx), cat(dd, float)
    return cat(src, idx), cat(dst, idx)


def check_radius(dist: SparseDistances, t: float) -> None:
    """Sparse distances hold every pair ≤ their radius: a threshold above it would miss pairs."""
    if t > dist.radius:
        raise InputError(
            dist.path or None,
            None,
            f"expected a threshold ≤ the sparse distances' radius {dist.radius:.6g} (pairs "
            "above it are not stored; rerun 'mgpipe distances' with a larger --keep-quantile or "
            "--keep-radius, or --method dense)",
            f"found t={t:.6g}",
        )


def sparse_local_minima(dist: SparseDistances, nxt: np.ndarray, prev: np.ndarray) -> np.ndarray:
    """(nnz,) True where a stored d_ij ≤ its 8 neighbours (i±1, j±1) of the same clips. A
    neighbour not stored is > radius ≥ d_ij, so only stored neighbours can decide."""
    n = dist.n
    i = dist.rows()
    j = dist.indices.astype(np.int64)
    keys = i * n + j  # ascending: CSR rows ascending, columns ascending within a row
    best = np.full(i.size, np.inf)
    for di in (-1, 0, 1):
        ni = i if di == 0 else (prev if di < 0 else nxt)[i]
        for dj in (-1, 0, 1):
            if di == 0 and dj == 0:
                continue
            nj = j if dj == 0 else (prev if dj < 0 else nxt)[j]
            ok = (ni >= 0) & (nj >= 0)
            k = np.where(ok, ni * n + nj, -1)
            pos = np.minimum(np.searchsorted(keys, k), max(keys.size - 1, 0))
            hit = ok & (keys[pos] == k) if keys.size else ok & False
            np.minimum(best, np.where(hit, dist.data[pos], np.inf), out=best)
    return dist.data <= best


def _below_sparse(dist, threshold, self_edges, with_distance, minima, idx):
    """``_below`` on stored pairs (row-major like the dense scan)."""
    i = dist.rows()
    j = dist.indices
    if minima is None:
        if np.isfinite(threshold):  # inf: every stored pair (the coverage with all of them)
            check_radius(dist, threshold)
        mask = dist.data < threshold
    else:  # the pool of every stored local minimum (t filters it later)
        mask = sparse_local_minima(dist, *minima)
    if not self_edges:
        mask &= i != j
    if with_distance:
        return i[mask].astype(idx), j[mask].astype(idx), dist.data[mask]
    return i[mask].astype(idx), j[mask].astype(idx)


@dataclass
class MinimaPool:
    """Every local minimum of the distance map (Kovar), with its distance: t only filters it."""

    i: np.ndarray
    j: np.ndarray
    d: np.ndarray

    @classmethod
    def of(cls, dist: Any, natural_next: np.ndarray, self_edges: bool = False) -> MinimaPool:
        i, j, d = _below(dist, np.inf, self_edges, True, (natural_next, natural_prev(natural_next)))
        return cls(i.astype(np.int32), j.astype(np.int32), d)


def _natural_distances(dist: Any, natural_next: np.ndarray) -> np.ndarray:
    """d_{i,i+1} for every i with a natural successor (NaN elsewhere)."""
    if isinstance(dist, SparseDistances):
        return np.where(natural_next >= 0, dist.natural, np.nan)
    out = np.full(natural_next.size, np.nan)
    for a, b in _row_spans(natural_next.size):
        rows = np.arange(a, b)
        ok = natural_next[rows] >= 0
        if ok.any():
            blk = np.asarray(dist[a:b], dtype=float)
            out[rows[ok]] = blk[np.flatnonzero(ok), natural_next[rows[ok]]]
    return out


def report_weights(
    src: np.ndarray,
    dst: np.ndarray,
    d: np.ndarray,
    natural_next: np.ndarray,
    threshold: float,
    successor_factor: float = SUCCESSOR_FACTOR,
    natural_distance: np.ndarray | None = None,
) -> Edges:
    """Rules 1–3 on candidate pairs: weights, natural successors, per-node normalisation."""
    n = natural_next.size
    floor = max(ZERO_FLOOR * threshold, 1e-12)
    w = 1.0 / np.maximum(d, floor) ** 2
    wmax = np.zeros(n)
    np.maximum.at(wmax, src, w)
    has_nat = natural_next >= 0
    key = src * n + dst
    nat_key = np.flatnonzero(has_nat) * n + natural_next[has_nat]
    missing = ~np.isin(nat_key, key)
    add_src = np.flatnonzero(has_nat)[missing]
    add_dst = natural_next[add_src]
    add_w = np.where(wmax[add_src] > 0, successor_factor * wmax[add_src], 1.0)
    nd = natural_distance if natural_distance is not None else np.full(n, np.nan)
    all_src = np.concatenate([src, add_src])
    all_dst = np.concatenate([dst, add_dst])
    all_d = np.concatenate([d, nd[add_src]])
    all_w = np.concatenate([w, add_w])
    order = np.lexsort((all_dst, all_src))
    edges = Edges(
        all_src[order],
        all_dst[order],
        all_d[order],
        all_w[order],
        natural_next[all_src[order]] == all_dst[order],
    )
    edges.weight = _normalise(edges.src, edges.weight, n)
    return edges


def _normalise(src: np.ndarray, w: np.ndarray, n: int) -> np.ndarray:
    total = np.bincount(src, weights=w, minlength=n)
    return w / total[src]


def _scc_labels(n: int, src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Strongly connected component label of every node (scipy: linear time, arrays only, so a
    20 000-node graph with millions of edges stays small; tests cross-check with networkx)."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import connected_components

    adjacency = csr_matrix((np.ones(src.size, dtype=np.int8), (src, dst)), shape=(n, n))
    return connected_components(adjacency, directed=True, connection="strong")[1]


def largest_scc(n: int, src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Sorted node indices of the largest strongly connected component (ties: lowest node)."""
    lab = _scc_labels(n, src, dst)
    size = np.bincount(lab)
    first = np.full(size.size, n)
    np.minimum.at(first, lab, np.arange(n))
    best = np.lexsort((first, -size))[0]
    return np.flatnonzero(lab == best)


def _coverage(n: int, src: np.ndarray, dst: np.ndarray) -> float:
    """Largest SCC fraction, for the threshold search."""
    return float(np.bincount(_scc_labels(n, src, dst)).max() / n)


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
    for a, b in _row_spans(n):
        first = a + (-a) % step  # read only the sampled rows (h5py slices with a step)
        rows = np.arange(first, b, step)
        if rows.size == 0:
            continue
        blk = np.asarray(dist[first:b:step], dtype=float)
        mask = np.ones(blk.shape, dtype=bool)
        mask[np.arange(rows.size), rows] = False
        vals.append(blk[mask])
    return np.sort(np.concatenate(vals))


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
) -> tuple[float, dict[str, Any]]:
    """Scale-free threshold: ``max(t_q, t_cover)``.

    ``t_q`` is the ``quantile`` of the off-diagonal distances (enough transitions for variety),
    lowered to ``degree / (N − 1)`` where that is smaller (at most ``degree`` transitions per
    segment on average, whatever the database's size; 0: no cap);
    ``t_cover`` is the smallest quantile level (0.1 % steps) whose graph, built by the same rules,
    has a largest SCC holding ``coverage`` of the nodes — found by doubling the level, then
    bisection (the largest SCC only grows with t). If no t reaches ``coverage`` (possible with
    ``local_minima``), the smallest t reaching the best coverage is used. Neither part depends on
    units, ``Nb`` or skeleton. Probes hold only int32 pairs; t above every distance is known
    to give a complete graph without building it.
    """
    n = natural_next.size
    vals = offdiagonal_sample(dist)
    if vals.size == 0:
        return float("inf"), {"rule": "single node", "quantile": 1.0, "coverage_reached": True}
    if local_minima and pool is None:
        pool = MinimaPool.of(dist, natural_next, self_edges)
    if degree > 0 and n > 1:
        quantile = min(quantile, degree / (n - 1))
    levels = np.round(np.arange(1, 1001) / 1000, 3)
    if not np.isclose(levels, quantile, rtol=0, atol=1e-12).any():  # off the 0.1 % steps
        levels = np.sort(np.append(levels, quantile))
    top = len(levels) - 1

    def t_at(k: int) -> float:
        if k >= top:
            return float(np.nextafter(vals[-1], np.inf))
        return float(np.quantile(vals, levels[k]))

    nat_ok = natural_next >= 0
    nat_src = np.flatnonzero(nat_ok).astype(np.int32)
    nat_dst = natural_next[nat_ok].astype(np.int32)
    seen: dict[int, float] = {}
    sparse = isinstance(dist, SparseDistances)
    stored: list[float] = []  # sparse: coverage with every stored pair (t just above the radius)

    def cover_stored() -> float:
        if not stored:
            if pool is not None:
                s, d = pool.i, pool.j
            else:
                s, d = _below_sparse(dist, np.inf, self_edges, False, None, np.int32)[:2]
            stored.append(_coverage(n, np.concatenate([s, nat_src]), np.concatenate([d, nat_dst])))
        return stored[0]

    def cover(k: int) -> float:
        if k not in seen:
            t = t_at(k)
            if sparse and t > dist.radius:
                # Unknown above the radius, but at least the stored pairs' coverage (the largest
                # SCC only grows with t): enough for every decision once that reaches the goal.
                c = cover_stored()
                if c < coverage:
                    raise InputError(
                        dist.path or None,
                        None,
                        f"expected the sparse distances' radius {dist.radius:.6g} to reach "
                        f"--auto-coverage {coverage:g} (rerun 'mgpipe distances' with a larger "
                        "--keep-quantile, or use --method dense, or lower --auto-coverage)",
                        f"found a largest SCC of {c:.3f} of the nodes with every stored pair",
                    )
                seen[k] = c
                return c
            if pool is not None:
                m = pool.d < t
                s, d = pool.i[m], pool.j[m]
            elif k >= top:
                seen[k] = 1.0  # every pair is an edge: one complete graph
                return 1.0
            else:
                s, d = _below(dist, t, self_edges, with_distance=False)
            seen[k] = _coverage(n, np.concatenate([s, nat_src]), np.concatenate([d, nat_dst]))
        return seen[k]

    lo = min(int(np.searchsorted(levels, quantile - 1e-12)), top)
    if cover(lo) >= coverage:
        k = lo
    else:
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
        k = hi
    if sparse:
        check_radius(dist, t_at(k))
    return t_at(k), {
        "rule": f"max(q{quantile:.3g}, smallest quantile with largest SCC >= {coverage:g})",
        "quantile": float(levels[k]),
        "probes": len(seen),
        "coverage_reached": bool(cover(k) >= coverage),
    }


def build_graph(
    dist: Any,
    seg: Segments | None = None,
    *,
    natural_next: np.ndarray | None = None,
    seg_clip: np.ndarray | None = None,
    threshold: float | str = "auto",
    successor_factor: float = SUCCESSOR_FACTOR,
    self_edges: bool = False,
    local_minima: bool = False,
    prune: bool = True,
    auto_quantile: float = AUTO_QUANTILE,
    auto_coverage: float = AUTO_COVERAGE,
    auto_degree: float = AUTO_DEGREE,
) -> GraphResult:
    """The report's graph over ``dist`` (N×N array or dataset), pruned to its largest SCC."""
    if seg is not None:
        natural_next = seg.natural_next()
        seg_clip = seg.seg_clip
    assert natural_next is not None
    n = natural_next.size
    if seg_clip is None:
        seg_clip = np.zeros(n, dtype=np.int64)
    if n == 0:
        raise InputError(
            (seg.path if seg is not None else None) or "segments",
            None,
            "expected at least one segment",
            "found none",
        )
    if tuple(dist.shape) != (n, n):
        raise InputError(
            None,
            None,
            f"expected a {n}×{n} distance matrix (one row per segment)",
            f"found {tuple(dist.shape)}",
        )
    if successor_factor <= 0 or not np.isfinite(successor_factor):
        raise InputError.of_option(
            "--successor-factor", "expected --successor-factor > 0", f"found {successor_factor}"
        )
    if isinstance(dist, SparseDistances):
        check_distances(dist.data[None], 0, dist.path)
        check_distances(dist.sample, 0, dist.path)
        check_distances(dist.natural[natural_next >= 0][None], 0, dist.path)
    else:
        for a, b in _row_spans(n):
            check_distances(np.asarray(dist[a:b], dtype=float), a)
    info: dict[str, Any] = {}
    pool = MinimaPool.of(dist, natural_next, self_edges) if local_minima else None
    if isinstance(threshold, str):
        if threshold != "auto":
            raise InputError.of_option(
                "--threshold", "expected --threshold a number or 'auto'", f"found {threshold!r}"
            )
        if not (0 < auto_quantile <= 1 and 0 <= auto_coverage <= 1 and auto_degree >= 0):
            raise InputError.of_option(
                "--auto-quantile",
                "expected 0 < --auto-quantile ≤ 1, 0 ≤ --auto-coverage ≤ 1, --auto-degree ≥ 0",
                f"found {auto_quantile}, {auto_coverage}, {auto_degree}",
            )
        t, info = auto_threshold(
            dist,
            natural_next,
            self_edges=self_edges,
            local_minima=local_minima,
            quantile=auto_quantile,
            coverage=auto_coverage,
            pool=pool,
            degree=auto_degree,
        )
    else:
        t = float(threshold)
        if not np.isfinite(t) or t < 0:
            raise InputError.of_option(
                "--threshold", "expected --threshold ≥ 0 (or 'auto')", f"found {t}"
            )
        vals = offdiagonal_sample(dist)
        info["quantile"] = float(np.searchsorted(vals, t) / vals.size) if vals.size else 1.0
    s, d_, dd = candidate_edges(
        dist,
        t,
        self_edges=self_edges,
        local_minima=local_minima,
        natural_next=natural_next,
        pool=pool,
    )
    edges = report_weights(
        s, d_, dd, natural_next, t, successor_factor, _natural_distances(dist, natural_next)
    )
    out_deg = np.bincount(edges.src, minlength=n)
    dead = np.flatnonzero(out_deg == 0)
    if prune:
        nodes = largest_scc(n, edges.src, edges.dst)
        if nodes.size == 1 and not np.any((edges.src == nodes[0]) & (edges.dst == nodes[0])):
            raise InputError.of_option(
                "--threshold",
                "expected a graph with a cycle (raise --threshold)",
                f"found no strongly connected component larger than one node at t={t:g}",
            )
        inside = np.zeros(n, dtype=bool)
        inside[nodes] = True
        edges = edges.subset(inside[edges.src] & inside[edges.dst])
        edges.weight = _normalise(edges.src, edges.weight, n)
    else:
        nodes = np.arange(n, dtype=np.int64)
    kept = np.zeros(n, dtype=bool)
    kept[nodes] = True
    removed_all = np.flatnonzero(~kept)
    is_dead = np.zeros(n, dtype=bool)
    is_dead[dead] = True
    removed = {
        "dead_end": removed_all[is_dead[removed_all]].tolist(),
        "not_in_largest_scc": removed_all[~is_dead[removed_all]].tolist(),
    }
    trans = ~edges.natural
    cross = trans & (seg_clip[edges.src] != seg_clip[edges.dst])
    # How often a walk stays on its clip: mean over kept nodes of P(natural successor).
    p_nat = np.bincount(edges.src[edges.natural], weights=edges.weight[edges.natural], minlength=n)
    summary: dict[str, Any] = {
        "segments": n,
        "nodes": int(nodes.size),
        "edges": len(edges),
        "natural_edges": int(edges.natural.sum()),
        "transitions": int(trans.sum()),
        "cross_clip_transitions": int(cross.sum()),
        "scc_fraction": float(nodes.size / n),
        "dead_ends_before_pruning": int(dead.size),
        "removed_nodes": ",".join(str(i) for i in removed_all),
        "threshold": float(t),
        "threshold_rule": info.get("rule", "given"),
        "threshold_quantile": float(info.get("quantile", np.nan)),
        "threshold_probes": int(info.get("probes", 0)),
        **(
            {
                "auto_coverage": float(auto_coverage),
                "auto_coverage_reached": bool(info["coverage_reached"]),
            }
            if "coverage_reached" in info
            else {}
        ),
        "successor_factor": float(successor_factor),
        "self_edges": bool(self_edges),
        "local_minima": bool(local_minima),
        "pruned": bool(prune),
        "clips": int(np.unique(seg_clip[nodes]).size),
        "mean_out_degree": float(len(edges) / max(nodes.size, 1)),
        "mean_natural_probability": float(p_nat[nodes].mean()) if nodes.size else 0.0,
    }
    return GraphResult(edges=edges, nodes=nodes, threshold=t, summary=summary, removed=removed)


def to_networkx(
    result: GraphResult,
    seg: Segments,
    *,
    segments_fingerprint: str,
    extra: dict[str, Any] | None = None,
) -> nx.DiGraph:
    """Sorted nodes and edges with the attributes of docs/formats.md (deterministic GraphML)."""
    graph = nx.DiGraph()
    graph.graph["segments_fingerprint"] = segments_fingerprint
    for key, value in {**result.summary, **(extra or {})}.items():
        graph.graph[key] = _attr(value)
    for node in result.nodes.tolist():
        clip = int(seg.seg_clip[node])
        graph.add_node(
            node,
            clip=seg.clip_names[clip],
            clip_index=clip,
            start=int(seg.seg_start[node]),
            stop=int(seg.seg_stop[node]),
        )
    edges = result.edges
    for src, dst, weight, distance, nat in zip(
        edges.src.tolist(),
        edges.dst.tolist(),
        edges.weight.tolist(),
        edges.distance.tolist(),
        edges.natural.tolist(),
    ):
        graph.add_edge(src, dst, weight=weight, distance=distance, natural=bool(nat))
    return graph


def _attr(v: Any) -> Any:
    if isinstance(v, (bool, int, float, str)):
        return v
    if isinstance(v, np.generic):
        return v.item()
    return json.dumps(v, sort_keys=True)


def json_path(graphml: str | os.PathLike) -> Path:
    """``graph.graphml`` → ``graph.json`` beside it."""
    return Path(graphml).with_suffix(".json")


_GRAPHML_HEAD = (
    "<?xml version='1.0' encoding='utf-8'?>\n"
    '<graphml xmlns="http://graphml.graphdrawing.org/xmlns" '
    'xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" '
    'xsi:schemaLocation="http://graphml.graphdrawing.org/xmlns '
    'http://graphml.graphdrawing.org/xmlns/1.0/graphml.xsd">\n'
)


def _gml_type(v: Any) -> str:
    if isinstance(v, bool):
        return "boolean"
    if isinstance(v, int):
        return "long"
    if isinstance(v, float):
        return "double"
    return "string"


def _gml_value(v: Any) -> str:
    from xml.sax.saxutils import escape

    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return escape(str(v))


def graphml_chunks(
    result: GraphResult,
    seg: Segments,
    *,
    segments_fingerprint: str,
    extra: dict[str, Any] | None = None,
) -> Iterator[str]:
    """GraphML as networkx writes it (same keys, types and layout), but built directly from the
    sorted edge arrays: deterministic and ~20× faster than ``nx.write_graphml`` on big graphs.
    ``mgpipe.io.graphml`` reads this exact layout fast (its ``_EDGE_TEXT``): change both
    together."""
    gattrs = {"segments_fingerprint": segments_fingerprint}
    gattrs.update({k: _attr(v) for k, v in {**result.summary, **(extra or {})}.items()})
    keys = [
        (f"g{k}", "graph", name, _gml_type(v)) for k, (name, v) in enumerate(gattrs.items())
    ] + [
        ("n0", "node", "clip", "string"),
        ("n1", "node", "clip_index", "long"),
        ("n2", "node", "start", "long"),
        ("n3", "node", "stop", "long"),
        ("e0", "edge", "weight", "double"),
        ("e1", "edge", "distance", "double"),
        ("e2", "edge", "natural", "boolean"),
    ]
    out = [_GRAPHML_HEAD]
    out += [
        f'  <key id="{i}" for="{f}" attr.name="{n}" attr.type="{t}" />\n' for i, f, n, t in keys
    ]
    out.append('  <graph edgedefault="directed">\n')
    for k, v in enumerate(gattrs.values()):
        out.append(f'    <data key="g{k}">{_gml_value(v)}</data>\n')
    names = [_gml_value(c) for c in seg.clip_names]
    clip = seg.seg_clip.tolist()
    start = seg.seg_start.tolist()
    stop = seg.seg_stop.tolist()
    yield "".join(out)
    out = []
    for i in result.nodes.tolist():
        out.append(
            f'    <node id="{i}">\n      <data key="n0">{names[clip[i]]}</data>\n'
            f'      <data key="n1">{clip[i]}</data>\n      <data key="n2">{start[i]}</data>\n'
            f'      <data key="n3">{stop[i]}</data>\n    </node>\n'
        )
    yield "".join(out)
    edges = result.edges
    step = 100_000  # edges per chunk: bounded memory for huge graphs
    for a in range(0, len(edges), step):
        b = min(a + step, len(edges))
        yield "".join(
            f'    <edge source="{s_}" target="{t_}">\n      <data key="e0">{w!r}</data>\n'
            f'      <data key="e1">{d!r}</data>\n'
            f'      <data key="e2">{"true" if nat else "false"}</data>\n    </edge>\n'
            for s_, t_, w, d, nat in zip(
                edges.src[a:b].tolist(),
                edges.dst[a:b].tolist(),
                edges.weight[a:b].tolist(),
                edges.distance[a:b].tolist(),
                edges.natural[a:b].tolist(),
            )
        )
    yield "  </graph>\n</graphml>\n"


def write_graph(
    path: str | os.PathLike,
    result: GraphResult,
    seg: Segments,
    *,
    segments_fingerprint: str,
    extra: dict[str, Any] | None = None,
) -> Path:
    """Write GraphML and the JSON summary beside it (both atomically); returns the JSON path."""
    with atomic_path(path) as tmp:
        with open(tmp, "w", encoding="utf-8", newline="\n") as fh:
            for chunk in graphml_chunks(
                result, seg, segments_fingerprint=segments_fingerprint, extra=extra
            ):
                fh.write(chunk)
    doc = {
        "graph": str(Path(path).name),
        "segments_fingerprint": segments_fingerprint,
        **result.summary,
        **(extra or {}),
        "removed": result.removed,
    }
    jp = json_path(path)
    write_text(jp, json.dumps(doc, indent=2, sort_keys=True) + "\n")
    return jp


def format_summary(summary: dict[str, Any], removed: dict[str, Sequence[int]]) -> str:
    lines = [
        f"graph: {summary['nodes']}/{summary['segments']} nodes kept "
        f"({100 * summary['scc_fraction']:.1f}% in the largest SCC), {summary['edges']} edges = "
        f"{summary['natural_edges']} natural + {summary['transitions']} transitions "
        f"({summary['cross_clip_transitions']} across clips), "
        f"threshold {summary['threshold']:.4g} ({summary['threshold_rule']})",
        f"dead ends before pruning: {summary['dead_ends_before_pruning']}; removed: "
        f"{len(removed.get('dead_end', []))} dead ends, "
        f"{len(removed.get('not_in_largest_scc', []))} outside the largest SCC",
    ]
    for reason, nodes in removed.items():
        if nodes:
            shown = ", ".join(str(i) for i in nodes[:20]) + (", …" if len(nodes) > 20 else "")
            lines.append(f"  removed ({reason.replace('_', ' ')}): {shown}")
    return "\n".join(lines)
