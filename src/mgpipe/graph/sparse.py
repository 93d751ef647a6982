"""Sparse distances: every transition under a radius, found without the N×N matrix.

Both metrics are (pseudo)metrics on blend windows — ``joint_angle`` is a weighted sum of SO(3)
geodesic angles (an ℓ1 product of metrics), the square root of ``pointcloud`` is the distance
between orbits under rotations about Y and ground shifts — so the triangle inequality bounds every
entry from below with pivot windows p_1…p_m (start windows of segments, chosen farthest-first):

    max_k |δ(end_i, p_k) − δ(start_j, p_k)| ≤ δ(end_i, start_j)

(δ = d for joint_angle, √d for pointcloud). Each end window and each start window becomes the
m-vector of its pivot distances;
a k-d tree over the start vectors answers, for each end vector, which start windows lie within
the radius in Chebyshev distance: a superset of the transitions under the radius. joint_angle
candidates must also pass a per-bone bound (each bone's share of the sum is a metric too, so the
bounds of the shares add up). End windows are grouped by the tree order of their own vectors, and
each group is computed by the dense kernel (``DistancePlan.cross``) on the union of its remaining
candidates: stored entries are the dense matrix's (equal to ~1e-12; BLAS rounds per shape).

Stored (docs/formats.md, "Distances, sparse layout"): CSR of every entry ``d_ij ≤ radius``
(diagonal included), the natural-successor distances ``d_{i,i+1}``, and the rows of the auto
threshold's quantile sample in full — what ``mgpipe graph`` needs to give the dense stage's graph
for any threshold up to the radius, auto and ``--local-minima`` included.
"""

from __future__ import annotations

import os
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import h5py
import numpy as np
from scipy.spatial import cKDTree

from ..core.errors import InputError
from ..io.atomic import atomic_path
from ..io.h5 import H5Input, open_h5, write_dataset
from .distance import (
    DISTANCES_FORMAT,
    DistancePlan,
    check_distances,
    chunk_rows,
    ordered_blocks,
    progress_bar,
    sample_rows,
    shard_label,
    shard_slice,
    write_header,
)
from .segments import Segments

KEEP_QUANTILE = 0.01  # default radius: this quantile of the sampled distances (see docs)
PIVOTS = 16  # pivot windows of the k-d tree (measured in benchmarks/bench_sparse.py)
BONE_PIVOTS = 8  # of those, the pivots of the per-bone bound (joint_angle)
AUTO_SPARSE_N = 10_000  # --method auto: sparse from this many segments (docs/formats.md)
_EXACT_ROWS = 8  # rows per exact block: a small union of candidates (measured)
_GROUP_ROWS = 64  # end windows per exact block (grouped by the k-d tree's order)
# Slack added to the search radius in feature units: rounding in the three distances of a bound
# (arccos near 1, √ near 0) is far below it, so no entry ≤ radius is ever missed; it only admits
# a few more candidates.
_SLACK = 1e-6


@dataclass
class SparseDistances:
    """Every entry ``d_ij ≤ radius`` of the N×N matrix (CSR), plus what the graph needs beyond
    them: ``natural[i] = d_{i,i+1}`` and the full rows ``sample_rows`` of the quantile sample."""

    n: int
    indptr: np.ndarray  # (N+1,) int64
    indices: np.ndarray  # (nnz,) int32, ascending within each row
    data: np.ndarray  # (nnz,) float64
    radius: float
    natural: np.ndarray  # (N,) float64, NaN for a clip's last segment
    sample_rows: np.ndarray  # (S,) int64
    sample: np.ndarray  # (S, N) float64
    path: str = ""
    attrs: dict[str, Any] = field(default_factory=dict)

    @property
    def shape(self) -> tuple[int, int]:
        return (self.n, self.n)

    @property
    def nnz(self) -> int:
        return int(self.data.size)

    def rows(self) -> np.ndarray:
        """(nnz,) row index of every stored entry."""
        return np.repeat(np.arange(self.n, dtype=np.int64), np.diff(self.indptr))

    def to_dense(self, fill: float = np.inf) -> np.ndarray:
        """(N, N) with ``fill`` where nothing is stored (tests and small figures only)."""
        out = np.full((self.n, self.n), fill)
        out[self.rows(), self.indices] = self.data
        return out


def choose_method(method: str, n: int) -> str:
    """``auto`` → dense below AUTO_SPARSE_N segments, sparse from there."""
    if method == "auto":
        return "sparse" if n >= AUTO_SPARSE_N else "dense"
    if method not in ("dense", "sparse"):
        raise InputError(None, None, "expected --method auto, dense or sparse", f"found {method!r}")
    return method


# ---- the stage ---------------------------------------------------------------------------------


def _transform(metric: str, d: np.ndarray) -> np.ndarray:
    """Distances → the metric the triangle inequality holds for (√ for the point cloud)."""
    return np.sqrt(d) if metric == "pointcloud" else d


def pivot_features(plan: DistancePlan, m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(pivots (m,), end features (N, m), start features (N, m)): δ of every window to each pivot.

    Pivots are start windows chosen farthest-first (the first one farthest from segment 0's):
    spread-out pivots separate windows that a single pivot sees at the same distance."""
    n = plan.n
    m = max(1, min(m, n))
    start = np.empty((n, m))
    piv = np.empty(m, dtype=np.int64)
    every = slice(0, n)
    nearest = _transform(plan.metric, plan.cross(every, [0], left="start")[0][:, 0])
    for k in range(m):
        p = int(np.argmax(nearest))
        piv[k] = p
        col = _transform(plan.metric, plan.cross(every, [p], left="start")[0][:, 0])
        start[:, k] = col
        np.minimum(nearest, col, out=nearest)
    end = _transform(plan.metric, plan.cross(every, piv)[0])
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


def sample_quantile(sample: np.ndarray, rows: np.ndarray, q: float) -> float:
    """The ``q`` quantile of the sample's off-diagonal entries (as ``graph`` computes it)."""
    mask = np.ones(sample.shape, dtype=bool)
    mask[np.arange(rows.size), rows] = False
    vals = sample[mask]
    return float(np.quantile(vals, q)) if vals.size else 0.0


def bone_features(plan: DistancePlan, pivots: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """joint_angle: (m, N, B) per-bone distances of end and of start windows to the pivots.

    d = Σ_b d_b and every d_b is a metric, so Σ_b max_k |d_b(end_i, p_k) − d_b(start_j, p_k)|
    is a lower bound much tighter than the whole-window one (measured in
    benchmarks/bench_sparse.py); it is checked on the tree's candidates before the exact sum."""
    if plan.metric != "joint_angle":
        return None
    end = np.stack([plan.group_distances(int(p)) for p in pivots])
    start = np.stack([plan.group_distances(int(p), left="start") for p in pivots])
    return end, start


def bone_bound(bones: tuple[np.ndarray, np.ndarray], i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """(P,) Σ_b max_k |d_b(end_i, p_k) − d_b(start_j, p_k)| for pairs (i, j)."""
    end, start = bones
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
    bones: tuple[np.ndarray, np.ndarray] | None = None,
    threads: int | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, int]]:
    """Every (i, j, d_ij) with d_ij ≤ radius for the rows of ``shard``, sorted by (i, j), and
    counts.

    The k-d tree (scipy ``cKDTree``, Chebyshev norm) holds the start windows' pivot vectors; end
    windows are queried in groups of nearby vectors (the order of a k-d tree over all end
    vectors; a shard takes a run of the groups, so every group is the same in a shard as in a
    single run); joint_angle candidates must also pass the per-bone bound. Each group is then
    computed by the dense kernel on the union of its remaining candidates."""
    end, start = features
    r_feat = float(_transform(plan.metric, np.array(radius)))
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
        if bones is not None:
            keep = bone_bound(bones, ri, cols) <= radius + _SLACK * (1.0 + radius)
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
    metric: str = "joint_angle",
    weights: Mapping[str, float] | None = None,
    *,
    keep_quantile: float = KEEP_QUANTILE,
    keep_radius: float | None = None,
    pivots: int = PIVOTS,
    shard: tuple[int, int] | None = None,
    progress: bool | None = None,
    threads: int | None = None,
) -> dict[str, Any]:
    """The sparse stage: radius ``max(keep_quantile of the sample, keep_radius)``; writes every
    entry ≤ radius atomically (CSR; a shard ``(k, S)``: the k-th of S runs of row groups, as
    COO rows, joined by ``merge_distances``). Returns figures (counts and seconds per phase)."""
    weights = dict(weights or {})
    if not (0 < keep_quantile <= 1):
        raise InputError(None, None, "expected 0 < --keep-quantile ≤ 1", f"found {keep_quantile}")
    if keep_radius is not None and not (np.isfinite(keep_radius) and keep_radius >= 0):
        raise InputError(None, None, "expected --keep-radius ≥ 0", f"found {keep_radius}")
    if pivots < 1:
        raise InputError(None, None, "expected --pivots ≥ 1", f"found {pivots}")
    t0 = time.perf_counter()
    plan = DistancePlan(seg, metric, weights)
    n = plan.n
    times: dict[str, float] = {}
    srows = sample_rows(n)
    sample = compute_sample(plan, srows, threads)
    radius = sample_quantile(sample, srows, keep_quantile) if srows.size else 0.0
    radius = max(radius, float(keep_radius or 0.0))
    times["sample"] = time.perf_counter() - t0
    t = time.perf_counter()
    piv, end, start = pivot_features(plan, pivots)
    bones = bone_features(plan, piv[:BONE_PIVOTS])
    times["pivots"] = time.perf_counter() - t
    t = time.perf_counter()
    i, j, d, counts = search(plan, radius, (end, start), shard, progress, bones, threads)
    times["search"] = time.perf_counter() - t
    t = time.perf_counter()
    natural = natural_distances(plan, seg.natural_next())
    times["natural"] = time.perf_counter() - t
    part = shard is not None and shard != (1, 1)
    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w") as h5:
            write_header(h5, plan, seg, weights, "csr", shard)
            a_ = h5.attrs
            a_["radius"] = radius
            a_["keep_quantile"] = keep_quantile
            a_["keep_radius"] = float(keep_radius or 0.0)
            a_["pivots"] = piv.size
            a_["candidates"] = counts["candidates"]
            a_["bound_passed"] = counts["bound_passed"]
            if part:
                write_vector(h5, "rows", i.astype(np.int64))
                ptr = None
            else:
                ptr = np.zeros(n + 1, dtype=np.int64)
                np.cumsum(np.bincount(i, minlength=n), out=ptr[1:])
            _write_arrays(h5, ptr, j, d, natural, srows, sample)
    times["total"] = time.perf_counter() - t0
    return {
        "segments": n,
        "metric": metric,
        "units": plan.units,
        "layout": "csr",
        "radius": radius,
        "nnz": int(d.size),
        "pivots": int(piv.size),
        **counts,
        "seconds": times,
    }


_CHUNK = 1 << 18  # entries per stored chunk of the CSR arrays (1–2 MB)


def write_vector(h5: h5py.Group, name: str, data: np.ndarray) -> None:
    """A 1-D array as mgpipe stores it (fletcher32), in chunks of at most ``_CHUNK`` entries."""
    write_dataset(h5, name, data, chunks=(max(1, min(data.size, _CHUNK)),))


def _write_arrays(h5, indptr, indices, data, natural, srows, sample) -> None:
    if indptr is not None:
        write_vector(h5, "indptr", indptr.astype(np.int64))
    write_vector(h5, "indices", indices.astype(np.int32))
    write_vector(h5, "data", data.astype(np.float64))
    write_vector(h5, "natural", natural.astype(np.float64))
    write_vector(h5, "sample_rows", srows.astype(np.int64))
    rows = max(1, min(sample.shape[0], max(1, _CHUNK // max(sample.shape[1], 1))))
    write_dataset(h5, "sample", sample.astype(np.float64), chunks=(rows, max(sample.shape[1], 1)))


# ---- reading and merging -----------------------------------------------------------------------


def read_sparse(h5: H5Input, path: str | os.PathLike) -> SparseDistances:
    """A complete csr-layout file (checked) in memory."""
    a = h5.attrs
    need = ("indptr", "indices", "data", "natural", "sample_rows", "sample")
    missing = [k for k in need if k not in h5]
    if missing:
        raise h5.missing(f"datasets {', '.join(missing)}")
    n = int(a["segments"])
    indptr, indices, data = h5["indptr"][()], h5["indices"][()], h5["data"][()]
    natural, srows, sample = h5["natural"][()], h5["sample_rows"][()], h5["sample"][()]
    ok = (
        indptr.shape == (n + 1,)
        and indptr[0] == 0
        and indptr[-1] == indices.size == data.size
        and np.all(np.diff(indptr) >= 0)
        and (indices.size == 0 or (indices.min() >= 0 and indices.max() < n))
        and natural.shape == (n,)
        and sample.shape == (srows.size, n)
    )
    if not ok:
        raise InputError(
            path,
            None,
            f"expected CSR arrays for {n} segments (indptr N+1, indices/data of equal length)",
            f"found indptr {indptr.shape}, indices {indices.shape}, data {data.shape}",
        )
    return SparseDistances(
        n=n,
        indptr=indptr,
        indices=indices,
        data=data,
        radius=float(a["radius"]),
        natural=natural,
        sample_rows=srows,
        sample=sample,
        path=str(path),
        attrs={k: a[k] for k in a},
    )


_SAME = ("format", "layout", "metric", "units", "blend", "length", "segments")
_SAME += ("segments_fingerprint", "weights")


def merge_distances(parts: list[str | os.PathLike], out: str | os.PathLike) -> dict[str, Any]:
    """Join the S shards of one run (``--shard K/S``, any order) into the file a single run
    writes (same attributes and arrays)."""
    if not parts:
        raise InputError(None, None, "expected at least one shard", "found none")
    files: list[h5py.File] = []
    try:
        for p in parts:
            files.append(open_h5(p, DISTANCES_FORMAT, "distances", "mgpipe distances"))
        first = files[0].attrs
        same = _SAME + (
            ("radius", "keep_quantile", "keep_radius", "pivots") if "radius" in first else ()
        )
        for p, f in zip(parts, files):
            for k in same + ("shards",):
                if k not in f.attrs or str(f.attrs[k]) != str(first[k]):
                    raise InputError(
                        p,
                        None,
                        f"expected @{k} = {first.get(k)!r} like {parts[0]} (shards of one run)",
                        f"found {f.attrs.get(k)!r}",
                    )
        s = int(first["shards"])
        got = sorted(int(f.attrs["shard"]) for f in files)
        if got != list(range(1, s + 1)):
            raise InputError(
                None,
                None,
                f"expected shards 1…{s} of {s}, each once",
                f"found shards {', '.join(map(str, got))}",
            )
        order = sorted(range(len(files)), key=lambda k: int(files[k].attrs["shard"]))
        files = [files[k] for k in order]
        names = [parts[k] for k in order]
        n = int(first["segments"])
        layout = str(first["layout"])
        with atomic_path(out) as tmp:
            with h5py.File(tmp, "w") as h5:
                for k, v in first.items():
                    if k not in ("candidates", "bound_passed", "row_start", "row_stop"):
                        h5.attrs[k] = v
                h5.attrs["shard"], h5.attrs["shards"] = 1, 1
                if layout == "csr":
                    _merge_csr(h5, files, names, n)
                else:
                    _merge_dense(h5, files, names, n)
        return {"segments": n, "layout": layout, "shards": len(parts)}
    finally:
        for f in files:
            f.close()


def _merge_csr(h5: h5py.File, files: list[h5py.File], names: list, n: int) -> None:
    sample, natural = files[0]["sample"][()], files[0]["natural"][()]
    rows, ind, dat = [], [], []
    cand = passed = 0
    for p, f in zip(names, files):
        if not (
            np.array_equal(f["sample"][()], sample)
            and np.array_equal(f["natural"][()], natural, equal_nan=True)
        ):
            raise InputError(
                p,
                None,
                "expected the same sample and natural distances in every shard",
                "found others",
            )
        rows.append(f["rows"][()])
        ind.append(f["indices"][()])
        dat.append(f["data"][()])
        cand += int(f.attrs["candidates"])
        passed += int(f.attrs["bound_passed"])
    i, j, d = np.concatenate(rows), np.concatenate(ind), np.concatenate(dat)
    o = np.lexsort((j, i))
    ptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(i, minlength=n), out=ptr[1:])
    h5.attrs["candidates"], h5.attrs["bound_passed"] = cand, passed
    _write_arrays(h5, ptr, j[o], d[o], natural, files[0]["sample_rows"][()], sample)


def _merge_dense(h5: h5py.File, files: list[h5py.File], names: list, n: int) -> None:
    at = 0
    for p, f in zip(names, files):
        if int(f.attrs["row_start"]) != at:
            raise InputError(
                p, None, f"expected rows from {at}", f"found {int(f.attrs['row_start'])}"
            )
        at = int(f.attrs["row_stop"])
    h5.attrs["row_start"], h5.attrs["row_stop"] = 0, n
    for name in ("distances", "raw"):
        if name not in files[0]:
            continue
        ds = h5.create_dataset(
            name,
            shape=(n, n),
            dtype="f8",
            track_times=False,
            fletcher32=True,
            chunks=(chunk_rows(n), max(n, 1)),
        )
        for f in files:
            a = int(f.attrs["row_start"])
            src = f[name]
            for r0 in range(0, src.shape[0], 1024):
                blk = src[r0 : r0 + 1024]
                ds[a + r0 : a + r0 + blk.shape[0]] = blk
