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


def write_header(
    h5: h5py.File,
    plan: DistancePlan,
    seg: Segments,
    weights: Mapping[str, float],
    layout: str,
    shard: tuple[int, int] | None,
) -> None:
    """Attributes shared by both layouts (docs/formats.md, Distances)."""
    a_ = h5.attrs
    a_["format"] = DISTANCES_FORMAT
    a_["format_version"] = FORMAT_VERSION
    a_["layout"] = layout
    a_["metric"] = plan.metric
    a_["units"] = plan.units
    a_["blend"] = seg.blend
    a_["length"] = seg.length
    a_["segments"] = plan.n
    a_["shard"], a_["shards"] = shard or (1, 1)
    a_["segments_fingerprint"] = seg.fingerprint
    a_["weights"] = ",".join(f"{k}={v:g}" for k, v in sorted(weights.items()))
    a_["root_motion"] = describe_root(plan.kernel.root_weights)
    a_["root_motion_units"] = plan.kernel.root_units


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
        a = h5.attrs
        layout = str(a.get("layout", "dense"))
        if int(a.get("shards", 1)) != 1:
            raise InputError(
                path,
                None,
                "expected a complete distances file (join shards with 'mgpipe merge-distances')",
                f"found shard {int(a['shard'])}/{int(a['shards'])}",
            )
        if layout == "csr":
            dist: Any = read_sparse(h5, path)
        elif layout == "dense":
            dist = h5["distances"]  # missing or corrupt: the typed error with the rebuild hint
            if dist.ndim != 2 or dist.shape[0] != dist.shape[1]:
                raise InputError(
                    path, None, "expected a square distances matrix", f"found shape {dist.shape}"
                )
        else:
            raise InputError(path, None, "expected @layout 'dense' or 'csr'", f"found {layout!r}")
        return DistanceFile(
            h5,
            dist,
            str(a["metric"]),
            str(a["units"]),
            int(a["blend"]),
            str(a["segments_fingerprint"]),
            str(path),
            layout,
        )
    except BaseException:
        h5.close()
        raise
