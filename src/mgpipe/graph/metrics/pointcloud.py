"""``pointcloud`` (Kovar et al. 2002).

Global joint positions over the window, optimally aligned by a rotation about Y plus a
ground-plane translation (Kovar's closed form), mean squared distance per joint per frame in
metres² (so it does not depend on the ASF length unit). Its square root is the distance between
windows modulo those motions, a metric: the sparse search bounds √d (``triangle``).

The root's motion over the window (``root_motion``) adds ``Σ_g (w_g·|Δf_g|)²``, w in seconds (a
velocity difference over w seconds is a displacement counted like a joint's; turn rate: metres ×
seconds per radian). Its features are heading-free, so they join the heights, which the ground
alignment leaves alone: √d stays a metric.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np

from ...core.errors import InputError
from .base import Index, Metric
from .root_motion import RootMotion, resolve

if TYPE_CHECKING:
    from ..segments import Segments

# Blocks of up to 256 rows (the right features, Nb·J·3 per segment, are re-read once per block)
# and column tiles of 4096 (bounded temporaries at N = 20 000).
_ROWS = 256
_COLS = 4096


def joint_weights(seg: Segments, weights: Mapping[str, float]) -> np.ndarray:
    """(J,) point weights for the point cloud: every joint 1 unless overridden."""
    w = np.ones(len(seg.joint_names))
    index = {n: j for j, n in enumerate(seg.joint_names)}
    for name, value in weights.items():
        if name not in index:
            raise InputError.of_param(
                "weights", "expected --weights to name joints of the skeleton", f"found {name!r}"
            )
        w[index[name]] = value
    if w.sum() <= 0:
        raise InputError.of_param(
            "weights", "expected --weights with a positive sum", "found all zero"
        )
    return w


def _cloud(p: np.ndarray, w: np.ndarray) -> tuple[tuple[np.ndarray, ...], np.ndarray]:
    """Centred ground coordinates (weights folded in) and Σw|p−p̄_xz|² per segment."""
    xbar = p[:, :, 0] @ w
    zbar = p[:, :, 2] @ w
    x = p[:, :, 0] - xbar[:, None]
    z = p[:, :, 2] - zbar[:, None]
    y = p[:, :, 1]
    sw = np.sqrt(w)
    const = (x * x + z * z + y * y) @ w
    return (x * sw, z * sw, y * sw), const


class PointCloud(Metric):
    """Features: each window's centred, weighted point coordinates; a block is three matrix
    products (Σw(a·b) and Σw(a×b) on the ground, Σw·y·y') and the closed-form optimum."""

    name = "pointcloud"
    units = "m^2 per joint per frame"
    summary = "Kovar, mean squared m² per joint per frame"
    block_rows = _ROWS
    # (w·0.32 m/s)² = walk's median natural-successor distance (0.0028 m²), as joint_angle's
    root_defaults = {"horizontal": 0.17, "vertical": 0.17, "turn": 0.1, "feet": 0.0}
    root_units = "s (turn: m·s per rad)"

    def __init__(
        self,
        seg: Segments,
        weights: Mapping[str, float],
        last: np.ndarray,
        first: np.ndarray,
        root_motion: Mapping[str, float] | None = None,
    ) -> None:
        self.n = seg.n
        self.root_weights = resolve(root_motion, self.root_defaults)
        root = RootMotion(seg, last, first, self.root_weights)
        nb = seg.blend
        w = joint_weights(seg, weights)
        pw = np.broadcast_to(w, (nb, w.size)).ravel()
        pw = pw / pw.sum()  # Kovar: weights sum to 1
        mpu = seg.meters_per_unit
        pl = (seg.positions[last] * mpu).reshape(self.n, -1, 3)  # (N, P, 3), P = Nb·J
        pr = (seg.positions[first] * mpu).reshape(self.n, -1, 3)
        (lx, lz, ly), self.left_const = _cloud(pl, pw)
        (rx, rz, ry), self.right_const = _cloud(pr, pw)
        if root.active:  # d += |F_a − F_b|²: beside the heights, untouched by the alignment
            fl, fr = root.stacked("end"), root.stacked("start")
            ly, ry = np.concatenate([ly, fl], axis=1), np.concatenate([ry, fr], axis=1)
            self.left_const = self.left_const + (fl * fl).sum(axis=1)
            self.right_const = self.right_const + (fr * fr).sum(axis=1)
        # Right-hand features stored (N, ·) so a column tile is a contiguous row slice.
        self.left_xz = np.ascontiguousarray(np.concatenate([lx, lz], axis=1))
        self.left_y = ly
        self.right_c = np.ascontiguousarray(np.concatenate([rx, rz], axis=1))
        self.right_s = np.ascontiguousarray(np.concatenate([rz, -rx], axis=1))
        self.right_y = ry

    def cross(
        self, rows: Index, cols: Index, left: str = "end"
    ) -> tuple[np.ndarray, np.ndarray | None]:
        # Σw(a·b) and Σw(a×b) of the centred ground coordinates: the optimal rotation about Y
        # leaves Σw|a|² + Σw|b|² − 2·sqrt(Sc² + Ss²) in the plane (Kovar et al. 2002, closed form).
        if left == "end":
            l_xz, l_y, l_c = self.left_xz[rows], self.left_y[rows], self.left_const[rows]
        else:  # a start window as the left one: its features are the right ones (un-rotated)
            l_xz, l_y, l_c = self.right_c[rows], self.right_y[rows], self.right_const[rows]
        r_c, r_s = self.right_c[cols], self.right_s[cols]
        r_y, r_k = self.right_y[cols], self.right_const[cols]
        r, n = l_xz.shape[0], r_c.shape[0]
        d = np.empty((r, n))
        for c0 in range(0, n, _COLS):
            c1 = min(c0 + _COLS, n)
            sc = l_xz @ r_c[c0:c1].T
            ss = l_xz @ r_s[c0:c1].T
            dt = np.hypot(sc, ss, out=sc)
            dt += l_y @ r_y[c0:c1].T
            dt *= -2.0
            dt += l_c[:, None]
            dt += r_k[None, c0:c1]
            d[:, c0:c1] = dt
        np.maximum(d, 0.0, out=d)  # rounding can dip below zero at d ≈ 0
        return d, None

    def pairs(self, i: np.ndarray, j: np.ndarray) -> np.ndarray:
        lxz = self.left_xz[i]
        sc = np.einsum("pc,pc->p", lxz, self.right_c[j])
        ss = np.einsum("pc,pc->p", lxz, self.right_s[j])
        yy = np.einsum("pc,pc->p", self.left_y[i], self.right_y[j])
        d = -2.0 * (np.hypot(sc, ss) + yy) + self.left_const[i] + self.right_const[j]
        return np.maximum(d, 0.0)

    def triangle(self, d: np.ndarray) -> np.ndarray:
        return np.sqrt(d)
