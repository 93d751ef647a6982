"""The path as the search measures against it (docs/follow.md): where a root is along it, how far
off, and where the reference pace would be by now.

The reference pace is the sources' median speed, lowered where the path turns tighter than the
data turns at that speed (``turning.reference_pace``): a corner the data can only take slowly is
not a place to fall behind. Everything here is vectorised over candidates × sampled frames.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from .ground_path import GroundPath
from .turning import TurningTable, path_curvature, reference_pace

PROJECT_STEP_M = 0.5  # one projection step moves the arc estimate at most this far


@dataclass
class PathReference:
    """A path with its unit tangents, curvature, reference pace and the time the pace takes to
    each point (``clock``: seconds from the start at the reference pace, per point). Points and
    tangents are ground points ``z + i·x`` (``tracks.ground``)."""

    path: GroundPath
    p: np.ndarray  # (P,) complex points
    dp: np.ndarray  # (P,) complex step to the next point (the last repeats)
    t: np.ndarray  # (P,) complex unit tangent
    curvature: np.ndarray  # (P,) 1/m, + left
    pace: np.ndarray  # (P,) m/s
    clock: np.ndarray  # (P,) s
    cap: float  # m/s: the pace on a straight (the sources' median)

    @property
    def step(self) -> float:
        return self.path.step

    @property
    def length(self) -> float:
        return self.path.length

    def index(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Point index and fraction of arc lengths ``s`` (clamped before the start; past the end
        the last step goes on)."""
        u = np.maximum(s * (1.0 / self.step), 0.0)
        i = np.minimum(u.astype(np.int64), self.p.size - 2)
        return i, u - i

    def at(self, s: np.ndarray) -> np.ndarray:
        """The path's point at arc lengths ``s`` (complex)."""
        i, f = self.index(s)
        return self.p.take(i) + f * self.dp.take(i)

    def project(self, w: np.ndarray, s: np.ndarray, steps: int = 1) -> tuple[np.ndarray, ...]:
        """Arc length near the guess ``s`` and squared distance of ground points ``w`` from the
        path there: ``steps`` moves along the local tangent (each ≤ ``PROJECT_STEP_M``), keeping
        the nearest point met (at a corner a step may overshoot)."""
        i, f = self.index(s)
        e = w - (self.p.take(i) + f * self.dp.take(i))
        d = e.real * e.real + e.imag * e.imag
        for _ in range(steps):
            t = self.t.take(i)
            along = e.real * t.real + e.imag * t.imag
            s2 = np.maximum(s + np.maximum(np.minimum(along, PROJECT_STEP_M), -PROJECT_STEP_M), 0)
            i, f = self.index(s2)
            e = w - (self.p.take(i) + f * self.dp.take(i))
            d2 = e.real * e.real + e.imag * e.imag
            better = d2 < d
            s, d = np.where(better, s2, s), np.where(better, d2, d)
        return s, d

    def tangent(self, s: np.ndarray) -> np.ndarray:
        """Unit direction of the path at arc ``s`` (complex)."""
        return self.t.take(self.index(s)[0])

    def time_at(self, s: float) -> float:
        """Seconds the reference pace takes from the start to arc length ``s``."""
        return float(np.interp(s, self._arc, self.clock))

    def arc_after(self, s0: float, seconds: np.ndarray) -> np.ndarray:
        """Arc length the reference pace reaches ``seconds`` after being at ``s0`` (past the end
        it goes on at the last point's pace)."""
        t = self.time_at(s0) + np.asarray(seconds, dtype=float)
        end = self.clock[-1]
        inside = np.interp(np.minimum(t, end), self.clock, self._arc)
        return np.where(t > end, self.length + (t - end) * self.pace[-1], inside)

    @functools.cached_property
    def _arc(self) -> np.ndarray:
        return np.arange(self.p.size) * self.step


def path_reference(
    path: GroundPath, table: TurningTable | None, cap: float | None = None
) -> PathReference:
    """The reference of ``path`` for data with turning ``table`` (None: the pace is ``cap``
    everywhere, the old behaviour). ``cap``: pace on a straight, default the table's median."""
    p = path.points[:, 1] + 1j * path.points[:, 0]
    dp = np.append(np.diff(p), p[-1] - p[-2])
    n = np.abs(dp)
    t = dp / np.where(n > 0, n, 1.0)
    heading = np.unwrap(np.angle(t))
    curv = path_curvature(heading, path.step)
    if cap is None:
        cap = table.median_speed if table is not None else float("nan")
    if not (cap is not None and math.isfinite(cap) and cap > 0):
        cap = 1.0  # no motion in the data to say: walking pace
    pace = np.full(p.size, cap) if table is None else reference_pace(table, curv, path.step, cap)
    mid = 0.5 * (pace[1:] + pace[:-1])
    clock = np.concatenate([[0.0], np.cumsum(path.step / np.maximum(mid, 1e-3))])
    return PathReference(
        path=path,
        p=p,
        dp=dp,
        t=t,
        curvature=curv,
        pace=pace,
        clock=clock,
        cap=float(cap),
    )
