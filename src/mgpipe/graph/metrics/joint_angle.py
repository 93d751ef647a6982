"""``joint_angle``, the report's metric (docs/design.md §1.2).

Geodesic angle ``2·arccos|<q1, q2>|`` between local joint rotations, summed over bones with dofs
and frames. The root is compared by its global rotation with the facing (yaw about Y) removed, so
heading and ground position never count: transitions are re-aligned anyway. Stored normalised as
mean degrees per bone-with-dofs per frame (weighted: by the sum of weights) so a threshold means
the same for any ``Nb`` or skeleton; ``raw`` keeps the report's plain (weighted) sum in degrees.

The root's motion over the window (``root_motion``) adds ``Σ_g w_g·|Δf_g|``, w in degrees per
m/s (per rad/s for the turn rate), to the normalised distance: a near-standing window no longer
passes for a walking one.

A weighted sum of SO(3) geodesic angles is an ℓ1 product of metrics, and so is each bone's share
of it and each root-motion group: the sparse search bounds the sum share by share
(``pivot_shares``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial.transform import Rotation

from ...core.errors import InputError
from ...motion.rotations import root_facing, rot_y
from .base import Index, Metric
from .root_motion import RootMotion, resolve

if TYPE_CHECKING:
    from ...motion.kinematics import Rig
    from ..segments import Segments

# Blocks of 64 rows, tiles of ~2^17 cells (1 MB: acc and tmp stay in L2) so each (4 × tile)
# slice of the right features is read from cache.
_ROWS = 64
_TILE_CELLS = 1 << 17


def root_tilt(root_local: np.ndarray, root_axis: np.ndarray) -> np.ndarray:
    """Root rotation with the facing removed, as (…, 4) xyzw quaternions.

    ``G = C·M·Cᵀ`` is decomposed as ``G = R_y(θ)·R_rest`` with ``θ = atan2(G[0,2], G[2,2])``
    (the root facing of docs/design.md §1.5); ``R_rest`` (tilt and roll) is what is compared.
    """
    shape = root_local.shape[:-1]
    m = Rotation.from_quat(root_local.reshape(-1, 4)).as_matrix()
    if not np.allclose(root_axis, np.eye(3)):
        m = root_axis @ m @ root_axis.T
    rest = np.swapaxes(rot_y(root_facing(m)), -1, -2) @ m
    return Rotation.from_matrix(rest).as_quat().reshape(shape + (4,))


def bone_weights(seg: Segments, rig: Rig, weights: Mapping[str, float]) -> np.ndarray:
    """(J,) weight per joint: 1 for bones with dofs (the root always counts), 0 for the rest."""
    w = np.array([1.0 if (j == 0 or rig.rot_dofs[j]) else 0.0 for j in range(rig.n_joints)])
    index = {n: j for j, n in enumerate(seg.joint_names)}
    for name, value in weights.items():
        if name not in index:
            raise InputError.of_param(
                "weights", "expected --weights to name bones of the skeleton", f"found {name!r}"
            )
        j = index[name]
        if w[j] == 0.0 and value != 0.0:
            raise InputError.of_param(
                "weights",
                "expected --weights only on bones with dofs (others never move)",
                f"found {name!r}",
            )
        w[j] = value
    if w.sum() <= 0:
        raise InputError.of_param(
            "weights", "expected --weights with a positive sum", "found all zero"
        )
    return w


class JointAngle(Metric):
    """Features: the window's quaternions as (K, N, 4), K = Nb·B (frame offset, bone) terms;
    a matrix block is K products of (r, 4)·(4, c), each followed by ``arccos``."""

    name = "joint_angle"
    units = "deg per bone per frame"
    summary = "the report's, mean degrees per bone per frame"
    block_rows = _ROWS
    raw_units = "deg (sum over bones and frames)"
    # walk's p90 |Δv| over auto-threshold transitions (0.32 m/s) costs its median natural-successor
    # distance (3.2); turn rate scaled by the same edges' p90 (0.54 rad/s): docs/design.md §1.2
    root_defaults = {"horizontal": 10.0, "vertical": 10.0, "turn": 6.0, "feet": 0.0}
    root_units = "deg per bone per frame per m/s (turn: per rad/s)"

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
        self.root = RootMotion(seg, last, first, self.root_weights)
        rig = seg.rig
        w = bone_weights(seg, rig, weights)
        joints = np.flatnonzero(w > 0)
        q = seg.local_rotations
        ql = q[last[:, :, None], joints]  # (N, Nb, B, 4)
        qf = q[first[:, :, None], joints]
        if joints[0] == 0:  # root: compare tilt/roll only
            ql[:, :, 0] = root_tilt(ql[:, :, 0], rig.axes[0])
            qf[:, :, 0] = root_tilt(qf[:, :, 0], rig.axes[0])
        nb, b = ql.shape[1], ql.shape[2]
        # (K, N, 4) both, K = Nb·B (frame offset, bone) pairs; the right one is used transposed.
        self.left = np.ascontiguousarray(ql.reshape(self.n, nb * b, 4).transpose(1, 0, 2))
        self.right = np.ascontiguousarray(qf.reshape(self.n, nb * b, 4).transpose(1, 0, 2))
        self.k_weight = np.tile(w[joints], nb)
        self.unweighted = bool(np.all(self.k_weight == 1.0))
        self.scale = 1.0 / (nb * w[joints].sum())  # raw → mean degrees per bone per frame
        self.raw_scale = 1.0 / self.scale
        self.k_group = np.tile(np.arange(b), nb)  # (K,) bone of each (frame, bone) term

    def cross(
        self, rows: Index, cols: Index, left: str = "end"
    ) -> tuple[np.ndarray, np.ndarray | None]:
        lq = (self.left if left == "end" else self.right)[:, rows]  # (K, r, 4)
        rq = self.right[:, cols]  # (K, c, 4)
        r, n = lq.shape[1], rq.shape[1]
        raw = np.empty((r, n))
        tile = max(256, _TILE_CELLS // max(r, 1))  # a tile of ~1 MB stays in cache
        acc = np.empty((r, min(tile, n)))
        tmp = np.empty_like(acc)
        for c0 in range(0, n, tile):
            c1 = min(c0 + tile, n)
            w = c1 - c0
            at, tt = acc[:, :w], tmp[:, :w]
            at[:] = 0.0
            for k in range(lq.shape[0]):
                np.matmul(lq[k], rq[k, c0:c1].T, out=tt)
                np.abs(tt, out=tt)
                np.minimum(tt, 1.0, out=tt)
                np.arccos(tt, out=tt)
                if not self.unweighted:
                    tt *= self.k_weight[k]
                at += tt
            raw[:, c0:c1] = at
        raw *= 360.0 / np.pi  # 2·arccos, in degrees
        d = raw * self.scale
        if self.root.active:
            d += self.root.cross(rows, cols, left)
            raw = d * self.raw_scale
        return d, raw

    def pairs(self, i: np.ndarray, j: np.ndarray) -> np.ndarray:
        """The same terms as ``cross``, summed in the same order; the 4-term dot products are
        rounded without BLAS, so entries may differ from the matrix's in the last bits."""
        dot = np.einsum("kpc,kpc->kp", self.left[:, i], self.right[:, j])
        np.abs(dot, out=dot)
        np.minimum(dot, 1.0, out=dot)
        np.arccos(dot, out=dot)
        if not self.unweighted:
            dot *= self.k_weight[:, None]
        d = dot.sum(axis=0) * (360.0 / np.pi) * self.scale
        return d + self.root.pairs(i, j) if self.root.active else d

    def bone_distances(self, pivot: int, left: str = "end") -> np.ndarray:
        """(N, B) each bone's share of d(window, start window of ``pivot``) — every share is
        itself a metric (a sum of geodesic angles), so per-bone pivot bounds add up."""
        lq = self.left if left == "end" else self.right
        dot = np.einsum("knc,kc->kn", lq, self.right[:, pivot])
        np.abs(dot, out=dot)
        np.minimum(dot, 1.0, out=dot)
        ang = np.arccos(dot, out=dot) * (self.k_weight * (360.0 / np.pi) * self.scale)[:, None]
        out = np.zeros((int(self.k_group.max()) + 1, self.n))
        np.add.at(out, self.k_group, ang)
        return out.T.copy()

    def shares(self, pivot: int, left: str = "end") -> np.ndarray:
        """(N, B + G) the bones' shares and the root-motion groups' terms of d(window, start
        window of ``pivot``)."""
        bones = self.bone_distances(pivot, left)
        if not self.root.active:
            return bones
        return np.concatenate([bones, self.root.shares(pivot, left)], axis=1)

    def pivot_shares(self, pivots: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(m, N, B + G) per-share distances of end and of start windows to the pivots.

        d = Σ_s d_s over bones and root-motion groups, and every d_s is a metric, so
        Σ_s max_k |d_s(end_i, p_k) − d_s(start_j, p_k)| is a lower bound much tighter than the
        whole-window one (measured in benchmarks/bench_sparse.py)."""
        end = np.stack([self.shares(int(p)) for p in pivots])
        start = np.stack([self.shares(int(p), left="start") for p in pivots])
        return end, start
