"""The distances file (docs/formats.md, Distances): what every stage that writes or reads it
agrees on — its header, what a stored value may be, which rows are the quantile sample, the
dense layout's chunks — and opening a complete file of either layout."""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import h5py
import numpy as np

from ..core.errors import InputError
from ..io.h5 import FORMAT_VERSION, H5Input, open_h5
from ..io.h5layout import FLOAT, attr_choice, attr_int, attr_text, bad, declared
from .blocks import MAX_SHARDS
from .metrics.root_motion import describe as describe_root
from .sparse_layout import read_sparse

if TYPE_CHECKING:
    from .plan import DistancePlan
    from .segments import Segments

DISTANCES_FORMAT = "mgpipe-distances"
# Off-diagonal values in the quantile sample of the auto threshold (docs/formats.md, Graph).
SAMPLE_VALUES = 4_000_000


def sample_rows(n: int) -> np.ndarray:
    """Rows whose off-diagonal entries make the quantile sample: all rows while N(N−1) ≤
    SAMPLE_VALUES, else every ``ceil(N(N−1)/SAMPLE_VALUES)``-th row from row 0 (the dense and
    the sparse stage read the same rows, so the auto threshold is the same)."""
    if n < 2:
        return np.zeros(0, dtype=np.int64)
    step = max(1, int(np.ceil(n * (n - 1) / SAMPLE_VALUES)))
    return np.arange(0, n, step, dtype=np.int64)


def check_distances(d: np.ndarray, a: int, path: str | None = None) -> None:
    """Raise naming the first entry of the row block starting at row ``a`` that is not a
    distance: not finite, or negative (every metric is ≥ 0 by construction)."""
    bad = ~(np.isfinite(d) & (d >= 0))
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise InputError(
            path or None,
            None,
            "expected finite distances ≥ 0 (finite rotations and positions in segments)",
            f"found {d[i, j]} at ({a + i}, {j})",
        )


def chunk_rows(n: int) -> int:
    """Rows per stored chunk of an N×N matrix: a power of two (so the 64-row blocks fill whole
    chunks), ~1 MB per chunk, at least 1."""
    rows = 1
    while rows < 64 and 2 * rows * n * 8 <= 1 << 20:
        rows *= 2
    return min(rows, max(n, 1))


def header(
    plan: DistancePlan,
    seg: Segments,
    weights: Mapping[str, float],
    layout: str,
    shard: tuple[int, int] | None,
) -> dict[str, Any]:
    """Attributes shared by both layouts (docs/formats.md, Distances)."""
    k, s = shard or (1, 1)
    return {
        "format": DISTANCES_FORMAT,
        "format_version": FORMAT_VERSION,
        "layout": layout,
        "metric": plan.metric,
        "units": plan.units,
        "blend": seg.blend,
        "length": seg.length,
        "segments": plan.n,
        "shard": k,
        "shards": s,
        "segments_fingerprint": seg.fingerprint,
        "weights": ",".join(f"{k}={v:g}" for k, v in sorted(weights.items())),
        "root_motion": describe_root(plan.kernel.root_weights),
        "root_motion_units": plan.kernel.root_units,
    }


def write_attrs(h5: h5py.File, attrs: Mapping[str, Any]) -> None:
    """All of a file's attributes at once, by name, before any dataset: the order is part of the
    bytes, so a merge of shards writes the very file one run writes."""
    for k in sorted(attrs):
        h5.attrs[k] = attrs[k]


class DenseWriter:
    """The dense matrices' rows ``[lo, hi)`` streamed into ``h5`` in whole chunks, in row order,
    each chunk of ``distances`` then its ``raw`` one, with no chunk cache: the file's bytes depend
    only on the rows, not on how they arrive (row blocks of any size, a shard, a merge), so a
    merge of shards writes the very file one run writes."""

    def __init__(self, h5: h5py.File, n: int, lo: int, hi: int, raw: bool) -> None:
        self.rows = min(chunk_rows(n), max(hi - lo, 1))
        kw = {"dtype": "f8", "track_times": False, "fletcher32": True}
        kw.update(chunks=(self.rows, max(n, 1)), maxshape=(None if hi == lo else hi - lo, n))
        names = ("distances", "raw") if raw else ("distances",)
        self.sets = [h5.create_dataset(k, shape=(hi - lo, n), **kw) for k in names]
        self.lo, self.next, self.done = lo, lo, lo
        self.pending: list[list[np.ndarray]] = [[] for _ in self.sets]

    def add(self, a: int, b: int, *blocks: np.ndarray) -> None:
        """Rows ``[a, b)`` (the next ones) of each matrix, in the order the datasets were made."""
        if a != self.next or len(blocks) != len(self.sets):
            raise ValueError(f"rows {a}:{b} out of order (next {self.next})")
        for buf, blk in zip(self.pending, blocks):
            buf.append(blk)
        self.next = b
        while self.next - self.done >= self.rows:
            self._flush(self.rows)

    def close(self) -> None:
        """Write what is left (the last, short chunk)."""
        if self.next > self.done:
            self._flush(self.next - self.done)

    def _flush(self, count: int) -> None:
        at = self.done - self.lo
        for k, ds in enumerate(self.sets):
            rows = (
                np.concatenate(self.pending[k]) if len(self.pending[k]) > 1 else self.pending[k][0]
            )
            ds[at : at + count] = rows[:count]
            self.pending[k] = [rows[count:]] if rows.shape[0] > count else []
        self.done += count


def open_dense(path: str | os.PathLike) -> h5py.File:
    """A dense file open for ``DenseWriter`` (no chunk cache: chunks land in write order)."""
    return h5py.File(path, "w", rdcc_nbytes=0)


def read_header(h5: H5Input) -> dict[str, Any]:
    """The typed attributes of a distances file or shard, checked (docs/formats.md)."""
    layout = attr_choice(h5, "layout", ("dense", "csr"), default="dense")
    n = attr_int(h5, "segments", 0, default=None)
    if n is None:  # files before @segments: the matrix says
        n = int(h5["distances"].shape[0]) if "distances" in h5 else 0
    shards = attr_int(h5, "shards", 1, MAX_SHARDS, default=1)
    return {
        "layout": layout,
        "segments": n,
        "shards": shards,
        "shard": attr_int(h5, "shard", 1, shards, default=1),
        "metric": attr_text(h5, "metric"),
        "units": attr_text(h5, "units"),
        "blend": attr_int(h5, "blend", 1),
        "segments_fingerprint": attr_text(h5, "segments_fingerprint"),
    }


def dense_rows(h5: H5Input, n: int, complete: bool) -> tuple[int, int]:
    """The rows a dense file holds (``@row_start``, ``@row_stop``; all N for a complete file),
    with ``distances`` (and ``raw``) declared as those rows of N floats."""
    start = attr_int(h5, "row_start", 0, n, default=0)
    stop = attr_int(h5, "row_stop", start, n, default=n)
    if complete and (start, stop) != (0, n):
        raise bad(h5, f"rows 0…{n} in a complete file", f"rows {start}…{stop}")
    for name in ("distances", "raw"):
        if name == "distances" or name in h5:
            declared(h5, name, FLOAT, (stop - start, n))
    return start, stop


@dataclass
class DistanceFile:
    """An open distances file. ``distances``: a checked dataset (dense layout: slice rows to
    read; a corrupt chunk is an InputError) or a ``mgpipe.graph.sparse_layout.SparseDistances``
    (csr layout, in memory)."""

    h5: H5Input
    distances: Any
    metric: str
    units: str
    blend: int
    segments_fingerprint: str
    path: str
    layout: str = "dense"

    def close(self) -> None:
        self.h5.close()

    def __enter__(self) -> DistanceFile:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def open_distances(path: str | os.PathLike) -> DistanceFile:
    """Open a complete distances file of either layout and check it (clear error otherwise)."""
    h5 = open_h5(path, DISTANCES_FORMAT, "distances", "mgpipe distances")
    try:
        head = read_header(h5)
        layout, n = head["layout"], head["segments"]
        if head["shards"] != 1:
            raise InputError(
                path,
                None,
                "expected a complete distances file (join shards with 'mgpipe merge-distances')",
                f"found shard {head['shard']}/{head['shards']}",
            )
        if layout == "csr":
            dist: Any = read_sparse(h5, path, n)
        else:
            dense_rows(h5, n, complete=True)
            dist = h5["distances"]  # rows are read (and checked ≥ 0) by the stage
        return DistanceFile(
            h5,
            dist,
            head["metric"],
            head["units"],
            head["blend"],
            head["segments_fingerprint"],
            str(path),
            layout,
        )
    except BaseException:
        h5.close()
        raise
