"""The dense distances stage: the whole N×N matrix of a metric (``mgpipe.graph.metrics``), in
memory for small N or streamed block by block into the distances file (docs/formats.md,
Distances), so memory is bounded by the block size, not N².

The plan (features and kernels) is ``mgpipe.graph.plan``, the threads and shards
``mgpipe.graph.blocks``, the file ``mgpipe.graph.distances_file``.
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Mapping
from dataclasses import dataclass

import numpy as np

from ..core.checks import parse_name_weights
from ..io.atomic import atomic_path, check_room, deferred_interrupt
from .blocks import ordered_blocks, progress_bar, shard_label, shard_slice
from .distances_file import DenseWriter, check_distances, header, open_dense, write_attrs
from .metrics import DEFAULT_METRIC
from .plan import DistancePlan
from .segments import Segments


@dataclass
class DistanceResult:
    """In-memory distances (small N; large N goes through ``write_distances``)."""

    distances: np.ndarray  # (N, N) normalised
    raw: np.ndarray | None  # (N, N) the metric's raw matrix (joint_angle: the report's sum)
    metric: str
    units: str
    blend: int
    segments_fingerprint: str


def parse_weights(weights: str | None) -> dict[str, float]:
    """``"lfemur=2,rfemur=2"`` → ``{"lfemur": 2.0, "rfemur": 2.0}`` (empty/None → {})."""
    return parse_name_weights(
        weights, "weights", "expected --weights as bone=w,… with finite w ≥ 0"
    )


def dense_spans(plan: DistancePlan, rows: int | None, shard: tuple[int, int] | None):
    """Row blocks of the whole matrix (one fixed partition, whatever the shard: every block has
    the same shape, so the same entries, in a shard as in a single run) and the shard's run."""
    rows = rows or plan.default_rows()
    spans = [(a, min(a + rows, plan.n)) for a in range(0, plan.n, rows)]
    return spans[shard_slice(len(spans), shard)]


def span_rows(plan: DistancePlan, rows: int | None, shard: tuple[int, int] | None):
    """The rows ``[lo, hi)`` a shard holds: those of its spans, or, for a shard with none (more
    shards than row blocks), the empty range where its rows would start."""
    spans = dense_spans(plan, rows, shard)
    if spans:
        return spans[0][0], spans[-1][1]
    step = rows or plan.default_rows()
    count = -(-plan.n // step)
    at = shard_slice(count, shard).start * step
    return min(at, plan.n), min(at, plan.n)


def iter_blocks(
    plan: DistancePlan,
    rows: int | None,
    progress: bool | None,
    shard: tuple[int, int] | None = None,
    threads: int | None = None,
) -> Iterator[tuple[int, int, np.ndarray, np.ndarray | None]]:
    """Yield ``(a, b, distances[a:b], raw[a:b] or None)`` for the rows of ``shard`` (default
    all) in row order, computed on ``threads`` worker threads with at most 2·workers blocks in
    memory; each block is checked finite."""
    spans = dense_spans(plan, rows, shard)
    lo, hi = (spans[0][0], spans[-1][1]) if spans else (0, 0)
    bar = progress_bar(
        hi - lo, f"distances ({plan.metric}{shard_label(shard, (lo, hi))})", progress, plan.n
    )
    for a, b, (d, r) in ordered_blocks(plan.block, spans, bar, threads):
        check_distances(d, a, plan.path)
        yield a, b, d, r


def compute_distances(
    seg: Segments,
    metric: str = DEFAULT_METRIC,
    weights: Mapping[str, float] | None = None,
    *,
    rows: int | None = None,
    progress: bool | None = False,
    root_motion: Mapping[str, float] | None = None,
) -> DistanceResult:
    """All N×N distances in memory (fine up to a few thousand segments); ``root_motion``
    overrides the metric's root-motion weights (``metrics.root_motion``)."""
    plan = DistancePlan(seg, metric, weights or {}, root_motion)
    dist = np.empty((plan.n, plan.n))
    raw = np.empty((plan.n, plan.n)) if plan.raw_units is not None else None
    for a, b, d, r in iter_blocks(plan, rows, progress):
        dist[a:b] = d
        if raw is not None:
            raw[a:b] = r
    return DistanceResult(dist, raw, metric, plan.units, seg.blend, seg.fingerprint)


def write_distances(
    path: str | os.PathLike,
    seg: Segments,
    metric: str = DEFAULT_METRIC,
    weights: Mapping[str, float] | None = None,
    *,
    rows: int | None = None,
    progress: bool | None = None,
    shard: tuple[int, int] | None = None,
    threads: int | None = None,
    root_motion: Mapping[str, float] | None = None,
) -> dict:
    """Stream the matrices into ``path`` block by block (memory independent of N²), computing
    blocks on ``threads`` threads (default: ``mgpipe.graph.blocks.default_threads``).

    ``shard=(k, S)`` writes only the k-th of S runs of row blocks (rows ``@row_start`` …
    ``@row_stop``−1); ``mgpipe merge-distances`` joins the S shards into the single run's file."""
    weights = dict(weights or {})
    plan = DistancePlan(seg, metric, weights, root_motion)
    n = plan.n
    lo, hi = span_rows(plan, rows, shard)
    dmin, dmax = np.inf, -np.inf
    matrices = 2 if plan.raw_units is not None else 1
    check_room(
        path, matrices * 8 * (hi - lo) * n + (1 << 20), f"{matrices} {hi - lo}×{n} float64 matrices"
    )
    # on disk, not in memory (N² is large): the room is checked above; Ctrl-C waits for a block
    with atomic_path(path) as tmp, deferred_interrupt() as interrupt:
        with open_dense(tmp) as h5:
            attrs = header(plan, seg, weights, "dense", shard)
            attrs.update(row_start=lo, row_stop=hi)
            if matrices == 2:
                attrs.update(raw_units=plan.raw_units, raw_scale=plan.kernel.raw_scale)
            write_attrs(h5, attrs)
            out = DenseWriter(h5, n, lo, hi, raw=matrices == 2)
            for a, b, d, r in iter_blocks(plan, rows, progress, shard, threads):
                out.add(a, b, d, *([r] if matrices == 2 else []))
                dmin, dmax = min(dmin, float(d.min())), max(dmax, float(d.max()))
                interrupt.check()
            out.close()
    return {
        "segments": n,
        "rows": (lo, hi),
        "metric": metric,
        "units": plan.units,
        "min": dmin,
        "max": dmax,
        "layout": "dense",
    }
