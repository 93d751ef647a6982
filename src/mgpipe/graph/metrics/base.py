"""What a distance metric on blend windows provides, so that the dense matrix, the sparse search
and the distances file ask the metric instead of branching on its name."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, ClassVar

import numpy as np

if TYPE_CHECKING:
    from ..segments import Segments

Index = slice | np.ndarray


class Metric:
    """One metric's features of every end window and start window, prepared once per segments
    file, and its kernels.

    A subclass sets the class attributes and implements ``__init__`` (the features), ``cross``
    and ``pairs``; ``triangle`` and ``pivot_shares`` serve the sparse search
    (docs/formats.md, "Distances, sparse layout")."""

    name: ClassVar[str]  # the registry key, ``--metric`` and ``@metric``
    units: ClassVar[str]  # of the stored (normalised) distances, ``@units``
    summary: ClassVar[str]  # one phrase for ``--help`` and the docs
    block_rows: ClassVar[int]  # at most this many rows per dense block
    # A second matrix stored beside the normalised one in the dense layout (``raw`` =
    # distances · raw_scale), or None.
    raw_units: ClassVar[str | None] = None
    # The root-motion groups' default weights (``root_motion.GROUPS``) and their units: what a
    # group's feature difference costs in this metric (docs/design.md §1.2, "Root motion").
    root_defaults: ClassVar[dict[str, float]] = {}
    root_units: ClassVar[str] = ""

    n: int  # segments
    raw_scale: float = 1.0
    root_weights: dict[str, float]  # every group's weight, as used (the file's @root_motion)

    def __init__(
        self,
        seg: Segments,
        weights: Mapping[str, float],
        last: np.ndarray,
        first: np.ndarray,
        root_motion: Mapping[str, float] | None = None,
    ) -> None:
        """Features of the windows ``last`` (N, Nb) and ``first`` (N, Nb) (frame rows);
        ``root_motion``: group weights overriding ``root_defaults``."""
        raise NotImplementedError

    def cross(
        self, rows: Index, cols: Index, left: str = "end"
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """(normalised, raw or None) distances of windows ``rows`` against the start windows
        ``cols``. ``left="end"``: the rows' end windows (the transition distances);
        ``left="start"``: their start windows (pivots compare start windows with each other). An
        entry must not depend on which rows and columns it is computed with (the sparse search
        reuses this kernel on subsets and must store the dense matrix's entries)."""
        raise NotImplementedError

    def pairs(self, i: np.ndarray, j: np.ndarray) -> np.ndarray:
        """(P,) normalised d_ij for explicit pairs (a few thousand at a time)."""
        raise NotImplementedError

    def triangle(self, d: np.ndarray) -> np.ndarray:
        """Distances → the metric the triangle inequality holds for (identity unless the stored
        value is, e.g., a squared distance)."""
        return d

    def pivot_shares(self, pivots: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """(m, N, G) each share's distance of every end and start window to the pivots, where
        the distance is a sum of G shares that are metrics themselves (a tighter bound, summed
        over the shares); None where it is not."""
        return None
