"""Segment-to-segment distances: how well the end of segment i blends into the start of segment j.

Entry (i, j) compares the last ``Nb`` frames of segment i with the first ``Nb`` frames of segment j,
frame by frame (docs/design.md §1.2), by one of the metrics of ``mgpipe.graph.metrics``. Every
metric computes a block as matrix products over rows (no loop over pairs), so memory is bounded by
the block size, not N².
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ..core.errors import InputError
from .metrics import Metric, metric_class
from .metrics.base import Index
from .segments import Segments


def window_rows(seg: Segments) -> tuple[np.ndarray, np.ndarray]:
    """(N, Nb) rows of the last Nb frames of each segment and of the first Nb frames."""
    nb = seg.blend
    k = np.arange(nb)
    start = seg.seg_row_start
    stop = seg.seg_row_stop
    if np.any(stop - start < nb):
        bad = int(np.argmax(stop - start < nb))
        raise InputError(
            seg.path,
            None,
            f"expected every segment to have at least Nb={nb} frames",
            f"found segment {bad} with {int(stop[bad] - start[bad])}",
        )
    return (stop - nb)[:, None] + k, start[:, None] + k


class DistancePlan:
    """A metric's features of both windows of every segment, prepared once (``kernel``), and
    the ways to ask for distances: ``cross(rows, cols)`` (any rows against any start windows),
    ``block(a, b)`` for rows [a, b), ``pairs`` for explicit pairs."""

    def __init__(
        self,
        seg: Segments,
        metric: str,
        weights: Mapping[str, float],
        root_motion: Mapping[str, float] | None = None,
    ) -> None:
        cls = metric_class(metric)
        if seg.n == 0:
            raise InputError(seg.path, None, "expected at least one segment", "found none")
        self.metric = metric
        self.path = seg.path
        self.n = seg.n
        self.nb = seg.blend
        last, first = window_rows(seg)
        self.kernel: Metric = cls(seg, weights, last, first, root_motion)
        self.units = cls.units

    @property
    def raw_units(self) -> str | None:
        """Units of the second (raw) matrix the metric keeps, or None."""
        return self.kernel.raw_units

    def default_rows(self) -> int:
        """Rows per block: enough blocks for the threads, few enough that the right-hand
        features (read once per block) are not re-read from memory thousands of times."""
        return max(8, min(self.kernel.block_rows, -(-self.n // 8)))

    def block(self, a: int, b: int) -> tuple[np.ndarray, np.ndarray | None]:
        """Rows [a, b) of the (normalised, raw) matrices, computed in column tiles."""
        return self.cross(slice(a, b), slice(0, self.n))

    def cross(
        self, rows: Index | list[int], cols: Index | list[int], left: str = "end"
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """(normalised, raw) distances of windows ``rows`` against the start windows ``cols``
        (``Metric.cross``): row and column subsets go through the same tiles and products as
        whole blocks, so an entry does not depend on which block computed it."""
        return self.kernel.cross(rows, cols, left)

    def pairs(self, i: np.ndarray, j: np.ndarray) -> np.ndarray:
        """(P,) normalised d_ij for explicit pairs, in runs of 2048 (bounded temporaries)."""
        out = np.empty(i.size)
        step = 2048
        for a in range(0, i.size, step):
            b = min(a + step, i.size)
            out[a:b] = self.kernel.pairs(i[a:b], j[a:b])
        return out
