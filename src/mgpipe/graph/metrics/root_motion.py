"""The root's motion over a blend window, which both metrics add to their pose term
(docs/design.md §1.2, "Root motion").

The pose terms leave the root's motion out (joint_angle removes the root's facing and position,
pointcloud compares positions only after the best ground alignment), so a near-standing window
could blend into a walking one and the blend overshoot. Per window, with ``θ_0`` the root's facing
at its first frame (where the alignment of §1.5 matches facings: these are the vectors the blend
mixes) and ``Δt = (Nb − 1) / fps``, the features are means over the window:

- ``horizontal``: ``R_y(−θ_0) · (p_last − p_first)`` on the ground, m/s (root);
- ``vertical``: ``(y_last − y_first) / Δt``, m/s (root);
- ``turn``: the facing's change (unwrapped frame by frame) over ``Δt``, rad/s;
- ``feet``: ``horizontal`` for each toe base (ends of ``lfoot``, ``rfoot``), m/s.

A group compares two windows by the Euclidean norm of their feature difference (``feet``: summed
over the two feet). Each is a metric on windows, so the sparse search can bound it with pivots
like the pose term (``shares``). ``Nb = 1`` (a cut) has no window: every feature is 0.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial.transform import Rotation

from ...core.checks import parse_name_weights
from ...core.errors import InputError
from ...motion.rotations import root_facing

if TYPE_CHECKING:
    from ..segments import Segments

GROUPS = ("horizontal", "vertical", "turn", "feet")
UNITS = {"horizontal": "m/s", "vertical": "m/s", "turn": "rad/s", "feet": "m/s"}
FEET = ("lfoot", "rfoot")  # toe bases: the bone ends of the feet (docs/design.md §6)


def parse_root_motion(text: str | None) -> dict[str, float]:
    """``"horizontal=4,turn=0"`` → ``{"horizontal": 4.0, "turn": 0.0}`` (empty/None → {})."""
    return parse_name_weights(
        text,
        "root_motion",
        f"expected --root-motion as group=w,… with groups {', '.join(GROUPS)} and finite w ≥ 0",
        names=tuple(GROUPS),
    )


def resolve(given: Mapping[str, float] | None, defaults: Mapping[str, float]) -> dict[str, float]:
    """Every group's weight: the given ones, the metric's defaults for the rest."""
    out = {g: float(defaults.get(g, 0.0)) for g in GROUPS}
    for name, value in (given or {}).items():
        w = float(value)
        if name not in GROUPS or not (np.isfinite(w) and w >= 0):
            raise InputError.of_param(
                "root_motion",
                f"expected --root-motion groups {', '.join(GROUPS)} with finite weights ≥ 0",
                f"found {name}={value!r}",
            )
        out[name] = w
    return out


def describe(weights: Mapping[str, float]) -> str:
    """``feet=0,horizontal=4,…`` (sorted): the ``@root_motion`` attribute."""
    return ",".join(f"{g}={weights[g]:g}" for g in sorted(weights))


def window_features(seg: Segments, rows: np.ndarray) -> dict[str, np.ndarray]:
    """Per group, (N, dim) mean features of the windows ``rows`` (N, Nb) in the facing frame of
    each window's first frame."""
    n, nb = rows.shape
    mpu = seg.meters_per_unit
    dt = (nb - 1) / seg.fps
    g = Rotation.from_quat(seg.local_rotations[rows[:, 0], 0]).as_matrix()
    c_root = seg.rig.axes[0]
    facing = root_facing(c_root @ g @ c_root.T)  # (N,)
    cos, sin = np.cos(facing), np.sin(facing)

    def ground(p0: np.ndarray, p1: np.ndarray) -> np.ndarray:
        """(N, 2) mean ground velocity from p0 to p1 (N, 3) units, in the facing frame, m/s."""
        if nb < 2:
            return np.zeros((n, 2))
        v = (p1 - p0)[:, [0, 2]] * (mpu / dt)
        return np.stack([cos * v[:, 0] - sin * v[:, 1], sin * v[:, 0] + cos * v[:, 1]], axis=1)

    root = seg.positions[:, 0]
    first, last = rows[:, 0], rows[:, -1]
    out = {"horizontal": ground(root[first], root[last])}
    out["vertical"] = (
        ((root[last, 1] - root[first, 1]) * (mpu / dt))[:, None] if nb > 1 else np.zeros((n, 1))
    )
    if nb > 1:
        q = seg.local_rotations[rows.ravel(), 0]
        mats = c_root @ Rotation.from_quat(q).as_matrix() @ c_root.T
        th = root_facing(mats).reshape(n, nb)
        step = np.angle(np.exp(1j * np.diff(th, axis=1)))  # each frame's turn, unwrapped
        out["turn"] = (step.sum(axis=1) / dt)[:, None]
    else:
        out["turn"] = np.zeros((n, 1))
    index = {name: j for j, name in enumerate(seg.joint_names)}
    if all(f in index for f in FEET):
        p = seg.positions
        out["feet"] = np.concatenate(
            [ground(p[first, index[f]], p[last, index[f]]) for f in FEET], axis=1
        )
    return out


class RootMotion:
    """The weighted root-motion features of every end and start window and their distances.

    ``cross``/``pairs`` give ``Σ_g w_g · |Δf_g|`` (an ℓ1 sum, for joint_angle); ``stacked``
    gives features whose squared Euclidean distance is ``Σ_g (w_g · |Δf_g|)²`` (an ℓ2 sum, for
    pointcloud's squared distance)."""

    def __init__(
        self, seg: Segments, last: np.ndarray, first: np.ndarray, weights: Mapping[str, float]
    ) -> None:
        self.weights = dict(weights)
        self.n = seg.n
        if self.weights.get("feet", 0.0) > 0 and not all(f in seg.joint_names for f in FEET):
            raise InputError.of_param(
                "root_motion",
                f"expected bones {' and '.join(FEET)} for the feet group of --root-motion",
                "found a skeleton without them",
            )
        self.groups = [g for g in GROUPS if self.weights.get(g, 0.0) > 0]
        end = window_features(seg, last) if self.groups else {}
        start = window_features(seg, first) if self.groups else {}
        # per group: (N, feet, 2|1) so a foot's or the root's vector is one norm
        self.end = {g: self._split(g, end[g]) for g in self.groups}
        self.start = {g: self._split(g, start[g]) for g in self.groups}

    @staticmethod
    def _split(group: str, f: np.ndarray) -> np.ndarray:
        return f.reshape(f.shape[0], 2, 2) if group == "feet" else f[:, None, :]

    @property
    def active(self) -> bool:
        return bool(self.groups)

    def _group(self, g: str, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """(…) Σ over vectors of |a − b| for broadcast feature arrays (…, vectors, dim)."""
        diff = a - b
        if diff.shape[-1] == 1:
            return np.abs(diff[..., 0]).sum(axis=-1)
        return np.hypot(diff[..., 0], diff[..., 1]).sum(axis=-1)

    def cross(self, rows, cols, left: str = "end") -> np.ndarray:
        """(r, c) ``Σ_g w_g |Δf_g|`` of windows ``rows`` (end or start) against start windows
        ``cols``: elementwise, so an entry does not depend on the block it is computed in."""
        lf = self.end if left == "end" else self.start
        out = None
        for g in self.groups:
            a, b = lf[g][rows], self.start[g][cols]
            term = self._group(g, a[:, None], b[None, :]) * self.weights[g]
            out = term if out is None else out + term
        return out

    def pairs(self, i: np.ndarray, j: np.ndarray) -> np.ndarray:
        out = np.zeros(i.size)
        for g in self.groups:
            out += self._group(g, self.end[g][i], self.start[g][j]) * self.weights[g]
        return out

    def shares(self, pivot: int, left: str = "end") -> np.ndarray:
        """(N, G) each group's weighted distance of every window to ``pivot``'s start window."""
        lf = self.end if left == "end" else self.start
        return np.stack(
            [
                self._group(g, lf[g], self.start[g][pivot][None]) * self.weights[g]
                for g in self.groups
            ],
            axis=1,
        )

    def stacked(self, left: str = "end") -> np.ndarray:
        """(N, D) features scaled by their weights: ``|F_a − F_b|² = Σ_g (w_g · |Δf_g|)²`` when
        every group has one vector (feet: the sum of both feet's squares)."""
        lf = self.end if left == "end" else self.start
        if not self.groups:
            return np.zeros((self.n, 0))
        return np.concatenate(
            [lf[g].reshape(self.n, -1) * self.weights[g] for g in self.groups], axis=1
        )
