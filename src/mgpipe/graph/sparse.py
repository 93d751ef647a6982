"""The sparse distances stage: every transition under a radius, found without the N×N matrix.

Every metric is a (pseudo)metric on blend windows, possibly after a transform
(``Metric.triangle``: ``joint_angle`` is a weighted sum of SO(3) geodesic angles, an ℓ1 product
of metrics; the square root of ``pointcloud`` is the distance between orbits under rotations about
Y and ground shifts), so the triangle inequality bounds every entry from below with pivot windows
p_1…p_m (start windows of segments, chosen farthest-first):

    max_k |δ(end_i, p_k) − δ(start_j, p_k)| ≤ δ(end_i, start_j)

(δ = d for joint_angle, √d for pointcloud). Each end window and each start window becomes the
m-vector of its pivot distances; a k-d tree over the start vectors answers, for each end vector,
which start windows lie within the radius in Chebyshev distance: a superset of the transitions
under the radius. Where the metric is a sum of shares that are metrics too
(``Metric.pivot_shares``: joint_angle's bones), candidates must also pass the bound of the shares,
which add up. End windows are grouped by the tree order of their own vectors, and each group is
computed by the dense kernel (``DistancePlan.cross``) on the union of its remaining candidates:
stored entries are the dense matrix's (equal to ~1e-11 relative; BLAS rounds per shape).

The radius (``mgpipe.graph.sparse_radius``) follows the graph, not the pair count: it is the
largest threshold the graph stage's auto rule can choose with the same ``auto_*`` parameters
(with a ceiling: ``max(t_q, natural-successor quantile)``, at most ``auto_degree`` transitions per
segment on average from t_q plus the pairs cheaper than most natural continuations), widened
only by an explicit ``keep_quantile`` or ``keep_radius``. Why the graph is then the dense one:
(1) every stored entry is the dense kernel's value, and no pair ≤ radius is missed (the bounds
above are lower bounds, searched with a slack); (2) the cap is computed from the quantile
sample's rows and the natural-successor distances, both stored, by the very function the graph
stage calls, so it gets the same cap bit for bit; (3) the graph stage probes levels only up to
the cap (or, with no ceiling, up to the level the widening reached, whose pairs cover), and
every pair it reads is ≤ radius. ``--local-minima`` with a ceiling may need pairs above it
(whether more coverage lies above): then the graph stage either sees it in the stored pairs or
stops with its error, never another graph.

Stored (``mgpipe.graph.sparse_layout``; docs/formats.md, "Distances, sparse layout"): CSR of every
entry ``d_ij ≤ radius`` (diagonal included), the natural-successor distances ``d_{i,i+1}``, and the
rows of the auto threshold's quantile sample in full — what ``mgpipe graph`` needs to give the
dense stage's graph for any threshold up to the radius, auto and ``--local-minima`` included.
"""

from __future__ import annotations

import os
import time
from collections.abc import Mapping
from typing import Any

import h5py
import numpy as np
from scipy.spatial import cKDTree

from ..core.errors import InputError
from ..io.atomic import atomic_path
from .blocks import ordered_blocks, progress_bar, shard_label, shard_slice
from .distances_file import check_distances, header, sample_rows, write_attrs
from .metrics import DEFAULT_METRIC
from .plan import DistancePlan
from .segments import Segments
from .sparse_layout import write_arrays, write_vector
from .sparse_radius import KEEP_QUANTILE, sparse_radius
from .threshold_cap import AUTO_CEILING, AUTO_COVERAGE, AUTO_DEGREE, AUTO_QUANTILE

__all__ = ["KEEP_QUANTILE", "write_sparse", "choose_method", "search"]
PIVOTS = 16  # pivot windows of the k-d tree (measured in benchmarks/bench_sparse.py)
SHARE_PIVOTS = 8  # of those, the pivots of the shares' bound (joint_angle: bones)
# --method auto: sparse from this many segments (docs/formats.md; benchmarks/bench_sparse.py
# --crossover: sparse/dense CPU 0.74 joint_angle and 1.12 pointcloud at 2,489 segments, 0.22 and
# 0.80 at 4,977; below 2,000 the quantile sample is every row, so sparse cannot win there)
AUTO_SPARSE_N = 3_000
_EXACT_ROWS = 8  # rows per exact block: a small union of candidates (measured)
_GROUP_ROWS = 64  # end windows per exact block (grouped by the k-d tree's order)
# Slack added to the search radius in feature units: rounding in the three distances of a bound
# (arccos near 1, √ near 0) is far below it, so no entry ≤ radius is ever missed; it only admits
# a few more candidates.
_SLACK = 1e-6


def choose_method(method: str, n: int) -> str:
    """``auto`` → dense below AUTO_SPARSE_N segments, sparse from there."""
    if method == "auto":
        return "sparse" if n >= AUTO_SPARSE_N else "dense"
    if method not in ("dense", "sparse"):
        raise InputError.of_param(
            "method", "expected --method auto, dense or sparse", f"found {method!r}"
        )
    return method


def pivot_features(plan: DistancePlan, m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(pivots (m,), end features (N, m), start features (N, m)): δ of every window to each pivot.

    Pivots are start windows chosen farthest-first (the first one farthest from segment 0's):
    spread-out pivots separate windows that a single pivot sees at the same distance."""
    n = plan.n
    m = max(1, min(m, n))
    start = np.empty((n, m))
    piv = np.empty(m, dtype=np.int64)
    every = slice(0, n)
    nearest = plan.kernel.triangle(plan.cross(every, [0], left="start")[0][:, 0])
    for k in range(m):
        p = int(np.argmax(nearest))
        piv[k] = p
        col = plan.kernel.triangle(plan.cross(every, [p], left="start")[0][:, 0])
        start[:, k] = col
        np.minimum(nearest, col, out=nearest)
    end = plan.kernel.triangle(plan.cross(every, piv)[0])
    for f in (start, end):
        check_distances(f, 0, plan.path)
    return piv, end, start


def natural_distances(plan: DistancePlan, natural_next: np.ndarray) -> np.ndarray:
    """(N,) d_{i,i+1} (NaN where i is a clip's last segment), from small dense blocks along the
    diagonal (the same kernel and a fixed partition, so the same in every shard)."""
    n = plan.n
    out = np.full(n, np.nan)
    step = 16
    for a in range(0, n, step):
        b = min(a + step, n)
        c = min(b + 1, n)
        if a + 1 >= c:
            continue
        d = plan.cross(slice(a, b), slice(a + 1, c))[0]
        i = np.arange(a, b)
        ok = natural_next[i] >= 0
        out[i[ok]] = d[i[ok] - a, natural_next[i[ok]] - (a + 1)]
    return out


def compute_sample(plan: DistancePlan, rows: np.ndarray, threads: int | None = None) -> np.ndarray:
    """(S, N) the full sampled rows (dense kernel, in row blocks on the worker threads)."""
    out = np.empty((rows.size, plan.n))
    step = plan.default_rows()
    spans = [(a, min(a + step, rows.size)) for a in range(0, rows.size, step)]

    def rows_of(a: int, b: int) -> np.ndarray:
        return plan.cross(rows[a:b], slice(0, plan.n))[0]

    for a, b, d in ordered_blocks(rows_of, spans, threads=threads):
        check_distances(d, int(rows[a]), plan.path)
        out[a:b] = d
    return out


def offdiagonal(sample: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """The sample's off-diagonal entries, sorted (the values ``graph``'s auto threshold reads)."""
    mask = np.ones(sample.shape, dtype=bool)
    mask[np.arange(rows.size), rows] = False
    return np.sort(sample[mask])


def sample_quantile(sample: np.ndarray, rows: np.ndarray, q: float) -> float:
    """The ``q`` quantile of the sample's off-diagonal entries (as ``graph`` computes it)."""
    vals = offdiagonal(sample, rows)
    return float(np.quantile(vals, q)) if vals.size else 0.0


def share_bound(shares: tuple[np.ndarray, np.ndarray], i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """(P,) Σ_g max_k |d_g(end_i, p_k) − d_g(start_j, p_k)| for pairs (i, j), over the shares g
    of ``Metric.pivot_shares`` (each a metric, so each term bounds its share from below)."""
    end, start = shares
    out = np.empty(i.size)
    step = 16384
    for a in range(0, i.size, step):
        ii, jj = i[a : a + step], j[a : a + step]
        acc = np.abs(end[0][ii] - start[0][jj])
        for k in range(1, end.shape[0]):
            diff = end[k][ii]
            diff -= start[k][jj]
            np.abs(diff, out=diff)
            np.maximum(acc, diff, out=acc)
        out[a : a + step] = acc.sum(axis=1)
    return out


def _exact(
    plan: DistancePlan, radius: float, rows: np.ndarray, ri: np.ndarray, cols: np.ndarray
) -> tuple[tuple[np.ndarray, np.ndarray, np.ndarray], int]:
    """Entries ≤ radius among candidate pairs (ri, cols) of a group's ``rows``: the dense kernel
    on each run of _EXACT_ROWS rows (tree order: similar rows) and the union of their candidates
    — few wasted cells, and entries computed exactly as in the dense matrix. Returns the
    entries and the number of cells computed."""
    out_i, out_j, out_d, cells = [], [], [], 0
    for a in range(0, rows.size, _EXACT_ROWS):
        sub = rows[a : a + _EXACT_ROWS]
        pick = np.isin(ri, sub)
        if not pick.any():
            continue
        rr = np.unique(ri[pick])
        u = np.unique(cols[pick])
        d = plan.cross(rr, u)[0]
        check_distances(d, 0, plan.path)
        cells += d.size
        ii, jj = np.nonzero(d <= radius)
        out_i.append(rr[ii])
        out_j.append(u[jj].astype(np.int32))
        out_d.append(d[ii, jj])
    if not out_i:
        return (np.zeros(0, np.int64), np.zeros(0, np.int32), np.zeros(0)), cells
    return (np.concatenate(out_i), np.concatenate(out_j), np.concatenate(out_d)), cells


def search(
    plan: DistancePlan,
    radius: float,
    features: tuple[np.ndarray, np.ndarray],
    shard: tuple[int, int] | None = None,
    progress: bool | None = None,
    shares: tuple[np.ndarray, np.ndarray] | None = None,
    threads: int | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, int]]:
    """Every (i, j, d_ij) with d_ij ≤ radius for the rows of ``shard``, sorted by (i, j), and
    counts.

    The k-d tree (scipy ``cKDTree``, Chebyshev norm) holds the start windows' pivot vectors; end
    windows are queried in groups of nearby vectors (the order of a k-d tree over all end
    vectors; a shard takes a run of the groups, so every group is the same in a shard as in a
    single run); candidates must also pass the shares' bound where the metric has one
    (``share_bound``: joint_angle's bones). Each group is then
    computed by the dense kernel on the union of its remaining candidates."""
    end, start = features
    r_feat = float(plan.kernel.triangle(np.array(radius)))
    r_query = r_feat + _SLACK * (1.0 + r_feat)
    tree = cKDTree(start, leafsize=32, balanced_tree=False)
    n = plan.n
    size = min(_GROUP_ROWS, -(-n // 32))  # small N: enough groups to share among shards
    order = cKDTree(end, leafsize=size).indices.astype(np.int64)
    groups = [(a, min(a + size, n)) for a in range(0, n, size)]
    spans = groups[shard_slice(len(groups), shard)]
    empty = (np.zeros(0, np.int64), np.zeros(0, np.int32), np.zeros(0))

    def group(a: int, b: int):
        rows = order[a:b]
        hits = tree.query_ball_point(end[rows], r_query, p=np.inf, return_sorted=False)
        counts = np.array([len(h) for h in hits], dtype=np.int64)
        n_cand = int(counts.sum())
        if n_cand == 0:
            return (empty, 0), 0, 0
        cols = np.concatenate([np.asarray(h, dtype=np.int64) for h in hits])
        ri = np.repeat(rows, counts)
        n_pass = n_cand
        if shares is not None:
            keep = share_bound(shares, ri, cols) <= radius + _SLACK * (1.0 + radius)
            ri, cols = ri[keep], cols[keep]
            n_pass = int(keep.sum())
        return _exact(plan, radius, rows, ri, cols), n_cand, n_pass

    total = sum(b - a for a, b in spans)
    bar = progress_bar(
        total, f"sparse distances ({plan.metric}{shard_label(shard)})", progress, plan.n
    )
    parts, cand, passed, cells = [], 0, 0, 0
    for _a, _b, ((got, n_cells), n_cand, n_pass) in ordered_blocks(group, spans, bar, threads):
        cand += n_cand
        passed += n_pass
        cells += n_cells
        parts.append(got)
    i = np.concatenate([p[0] for p in parts]) if parts else empty[0]
    j = np.concatenate([p[1] for p in parts]) if parts else empty[1]
    d = np.concatenate([p[2] for p in parts]) if parts else empty[2]
    o = np.lexsort((j, i))
    counts = {"candidates": int(cand), "bound_passed": int(passed), "cells_evaluated": int(cells)}
    return i[o], j[o], d[o], counts


def write_sparse(
    path: str | os.PathLike,
    seg: Segments,
    metric: str = DEFAULT_METRIC,
    weights: Mapping[str, float] | None = None,
    *,
    keep_quantile: float | None = None,
    keep_radius: float | None = None,
    pivots: int = PIVOTS,
    shard: tuple[int, int] | None = None,
    progress: bool | None = None,
    threads: int | None = None,
    root_motion: Mapping[str, float] | None = None,
    auto_quantile: float = AUTO_QUANTILE,
    auto_degree: float = AUTO_DEGREE,
    auto_ceiling: float = AUTO_CEILING,
    auto_coverage: float = AUTO_COVERAGE,
) -> dict[str, Any]:
    """The sparse stage: the radius the graph's auto threshold needs (``sparse_radius``, with the
    graph stage's ``auto_*`` parameters), widened by ``keep_quantile`` and ``keep_radius`` when
    given; writes every entry ≤ radius atomically (CSR; a shard ``(k, S)``: the k-th of S runs of
    row groups, as COO rows, joined by ``merge_distances``). Returns figures (counts and seconds
    per phase)."""
    weights = dict(weights or {})
    _check_params(keep_quantile, keep_radius, pivots)
    auto = {"quantile": auto_quantile, "degree": auto_degree, "ceiling": auto_ceiling}
    auto["coverage"] = auto_coverage
    t0 = time.perf_counter()
    plan = DistancePlan(seg, metric, weights, root_motion)
    times: dict[str, float] = {}
    srows = sample_rows(plan.n)
    sample = compute_sample(plan, srows, threads)
    natural = natural_distances(plan, seg.natural_next())
    times["sample"] = time.perf_counter() - t0
    t = time.perf_counter()
    piv, end, start = pivot_features(plan, pivots)
    shares = plan.kernel.pivot_shares(piv[:SHARE_PIVOTS])
    times["pivots"] = time.perf_counter() - t
    t = time.perf_counter()
    part = shard is not None and shard != (1, 1)
    plan_r = sparse_radius(
        offdiagonal(sample, srows), natural, plan.n, keep_quantile, keep_radius, auto, part
    )

    def run(radius: float):
        return search(plan, radius, (end, start), shard, progress, shares, threads)

    if plan_r.widen is None:
        radius, rounds = plan_r.radius, 1
        i, j, d, counts = run(radius)
    else:
        radius, (i, j, d, counts), rounds = plan_r.widen(run, seg.natural_next())
    times["search"] = time.perf_counter() - t
    params = {
        "radius": radius,
        "cap": plan_r.cap,
        "keep_quantile": float(keep_quantile or 0.0),
        "keep_radius": float(keep_radius or 0.0),
        "pivots": piv.size,
        "auto_quantile": float(auto_quantile),
        "auto_degree": float(auto_degree),
        "auto_ceiling": float(auto_ceiling),
        "auto_coverage": float(auto_coverage),
        "rounds": rounds,
        "candidates": counts["candidates"],
        "bound_passed": counts["bound_passed"],
    }
    _write(path, plan, seg, weights, shard, params, (i, j, d, natural, srows, sample))
    times["total"] = time.perf_counter() - t0
    return {
        "segments": plan.n,
        "metric": metric,
        "units": plan.units,
        "layout": "csr",
        "radius": radius,
        "cap": plan_r.cap,
        "rounds": rounds,
        "nnz": int(d.size),
        "pivots": int(piv.size),
        **counts,
        "seconds": times,
    }


def _check_params(keep_quantile: float | None, keep_radius: float | None, pivots: int) -> None:
    if keep_quantile is not None and not (0 < keep_quantile <= 1):
        raise InputError.of_param(
            "keep_quantile", "expected 0 < --keep-quantile ≤ 1", f"found {keep_quantile}"
        )
    if keep_radius is not None and not (np.isfinite(keep_radius) and keep_radius >= 0):
        raise InputError.of_param(
            "keep_radius", "expected --keep-radius ≥ 0", f"found {keep_radius}"
        )
    if pivots < 1:
        raise InputError.of_param("pivots", "expected --pivots ≥ 1", f"found {pivots}")


def _write(
    path: str | os.PathLike,
    plan: DistancePlan,
    seg: Segments,
    weights: Mapping[str, float],
    shard: tuple[int, int] | None,
    params: dict[str, Any],
    arrays: tuple[np.ndarray, ...],
) -> None:
    """The csr file (a shard: its entries' rows instead of ``indptr``), atomically."""
    i, j, d, natural, srows, sample = arrays
    part = shard is not None and shard != (1, 1)
    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w") as h5:
            write_attrs(h5, {**header(plan, seg, weights, "csr", shard), **params})
            if part:
                write_vector(h5, "rows", i.astype(np.int64))
                ptr = None
            else:
                ptr = np.zeros(plan.n + 1, dtype=np.int64)
                np.cumsum(np.bincount(i, minlength=plan.n), out=ptr[1:])
            write_arrays(h5, ptr, j, d, natural, srows, sample)
