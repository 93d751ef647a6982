"""BVH writing of an ASF rig: one BVH joint per ASF bone, so BVH forward kinematics gives our joint
positions (docs/formats.md, "BVH"). A BVH rig is written on its own hierarchy (``bvhrig``)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial.transform import Rotation

if TYPE_CHECKING:
    from ..core.skeleton import Skeleton
    from ..motion.kinematics import Rig


BVH_ROTATION = "ZXY"  # channel order (intrinsic: R = Rz · Rx · Ry), as in the CMU BVH conversions


def bvh_rotations(rig: Rig, local_rotations: np.ndarray) -> np.ndarray:
    """Per joint the rotation a BVH joint carries, as quaternions (F, J, 4): ``C·M·Cᵀ``.

    BVH joint b sits at the *start* of ASF bone b (its OFFSET is the parent bone's vector), so its
    global rotation must be ``G_b``; relative to the parent that is ``C_b M_b C_bᵀ`` = ``G_p⁻¹ G_b``
    (for the root the global rotation itself). With identity rotations the rest pose is the ASF
    rest pose. Conjugating by C just turns the quaternion's axis: ``(v, w) → (C v, w)``.
    """
    q = np.array(local_rotations, dtype=float)
    q[..., :3] = np.einsum("jab,fjb->fja", rig.axes, q[..., :3])
    return q


def unwrap_degrees(angles: np.ndarray) -> np.ndarray:
    """Unwrap along frames (axis 0) in place: add multiples of 360° so steps stay within ±180°."""
    return DegreeUnwrap()(angles)


def frame_time_text(fps: float) -> str:
    """``1/fps`` as the shortest decimal that reads back as exactly that float.

    A fixed 8 decimals wrote 1/120 s as 0.00833333, which importers read as 120.000048 fps (Blender
    then sets a fractional frame rate); ``0.008333333333333333`` reads back as 1/120 exactly.
    """
    return np.format_float_positional(1.0 / fps, unique=True, trim="-")


class DegreeUnwrap:
    """``unwrap_degrees`` fed in consecutive chunks (in place), the same bits as one call on the
    whole: the previous chunk's last raw angle and the turns so far are carried (whole numbers,
    so their running sum is exact)."""

    def __init__(self) -> None:
        self.last: np.ndarray | None = None
        self.turns: np.ndarray | None = None

    def __call__(self, angles: np.ndarray) -> np.ndarray:
        if angles.shape[0] == 0:
            return angles
        raw_last = angles[-1].copy()
        if self.last is None:
            if angles.shape[0] > 1:
                k = np.cumsum(np.round(np.diff(angles, axis=0) / 360.0), axis=0)
                angles[1:] -= 360.0 * k
                self.turns = k[-1]
            else:
                self.turns = np.zeros(angles.shape[1:])
        else:
            d = np.diff(np.concatenate([self.last[None], angles]), axis=0)
            k = np.concatenate([self.turns[None], np.round(d / 360.0)]).cumsum(axis=0)[1:]
            angles -= 360.0 * k
            self.turns = k[-1]
        self.last = raw_last
        return angles


def channel_orders(rig: Rig, order: str | Sequence[str] = BVH_ROTATION) -> list[str]:
    """Per joint its rotation channels' order (intrinsic, e.g. ``ZXY``), ``""`` for a bone without
    dofs (``CHANNELS 0``: it never moves, so a reader sees the same bones move as the ASF says)."""
    orders = [order] * rig.n_joints if isinstance(order, str) else list(order)
    if len(orders) != rig.n_joints or any(sorted(o) != ["X", "Y", "Z"] for o in orders):
        raise ValueError(f"expected one rotation order (a permutation of XYZ) per joint: {orders}")
    return [o if (j == 0 or rig.rot_dofs[j]) else "" for j, o in enumerate(orders)]


def bvh_header(
    skeleton: Skeleton,
    n_frames: int,
    fps: float,
    decimals: int = 6,
    order: str | Sequence[str] = BVH_ROTATION,
) -> bytes:
    """The HIERARCHY and MOTION header of the BVH ``format_bvh`` writes (``n_frames`` frames)."""
    from ..motion.kinematics import Rig

    rig = Rig.from_skeleton(skeleton)
    orders = channel_orders(rig, order)
    children: dict[int, list[int]] = {i: [] for i in range(rig.n_joints)}
    for i, p in enumerate(rig.parents.tolist()):
        if p >= 0:
            children[p].append(i)
    lines: list[str] = ["HIERARCHY"]

    def off(v: np.ndarray) -> str:
        return " ".join(
            f"{x:.{decimals}f}" for x in (np.round(np.asarray(v, dtype=float), decimals) + 0.0)
        )

    def emit(i: int, depth: int) -> None:
        pad = "  " * depth
        chans = [f"{a}rotation" for a in orders[i]]
        if i == 0:
            lines.append(f"ROOT {rig.names[0]}")
            lines.append("{")
            lines.append(f"  OFFSET {off(np.zeros(3))}")
            chans = ["Xposition", "Yposition", "Zposition"] + chans
        else:
            lines.append(f"{pad}JOINT {rig.names[i]}")
            lines.append(pad + "{")
            lines.append(f"{pad}  OFFSET {off(rig.offsets[rig.parents[i]])}")
        lines.append(f"{pad}  CHANNELS {len(chans)} {' '.join(chans)}".rstrip())
        for c in children[i]:
            emit(c, depth + 1)
        if not children[i]:
            lines.extend(
                [
                    f"{pad}  End Site",
                    pad + "  {",
                    f"{pad}    OFFSET {off(rig.offsets[i])}",
                    pad + "  }",
                ]
            )
        lines.append(pad + "}")

    emit(0, 0)
    lines += ["MOTION", f"Frames: {n_frames}", f"Frame Time: {frame_time_text(fps)}"]
    return ("\n".join(lines) + "\n").encode("ascii")


def bvh_rows(
    rig: Rig,
    root_translation: np.ndarray,
    local_rotations: np.ndarray,
    decimals: int = 6,
    unwrap: DegreeUnwrap | None = None,
    order: str | Sequence[str] = BVH_ROTATION,
) -> bytes:
    """BVH motion rows of a pose (or of one chunk of it: pass the same ``unwrap`` to every
    chunk). Rig joints are already depth first, the order the hierarchy lists them."""
    import warnings

    from .textformat import format_table

    n = local_rotations.shape[0]
    if not n:
        return b""
    orders = channel_orders(rig, order)
    moving = [j for j, o in enumerate(orders) if o]
    rot = bvh_rotations(rig, local_rotations)[:, moving]
    ang = np.empty((n, len(moving), 3))
    for o in sorted(set(orders) - {""}):  # one decomposition per distinct order
        k = [i for i, j in enumerate(moving) if orders[j] == o]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # gimbal lock: the angles still give the same matrix
            ang[:, k] = (
                Rotation.from_quat(rot[:, k].reshape(-1, 4))
                .as_euler(o, degrees=True)
                .reshape(n, len(k), 3)
            )
    ang = (unwrap or DegreeUnwrap())(ang)
    table = np.concatenate([root_translation, ang.reshape(n, -1)], axis=1)
    return format_table(table, decimals)


def format_bvh(
    skeleton: Skeleton,
    root_translation: np.ndarray,
    local_rotations: np.ndarray,
    fps: float,
    decimals: int = 6,
    order: str | Sequence[str] = BVH_ROTATION,
) -> bytes:
    """BVH text whose forward kinematics reproduces the ASF joint positions (see ``write_bvh``);
    ``order``: the rotation channels' order, one for every joint or one per joint."""
    from ..motion.kinematics import Rig

    rig = Rig.from_skeleton(skeleton)
    n = local_rotations.shape[0]
    if local_rotations.shape[1] != rig.n_joints or root_translation.shape != (n, 3):
        raise ValueError(f"expected pose arrays for {rig.n_joints} joints and {n} frames")
    head = bvh_header(skeleton, n, fps, decimals, order)
    return head + bvh_rows(rig, root_translation, local_rotations, decimals, order=order)


def write_bvh(
    path: str | os.PathLike,
    skeleton: Skeleton,
    root_translation: np.ndarray,
    local_rotations: np.ndarray,
    fps: float = 120.0,
    order: str | Sequence[str] = BVH_ROTATION,
) -> None:
    """Write a pose (our layout: root translation + local ``M_j`` quaternions) as BVH, atomically.

    One BVH joint per ASF bone, named after it, placed at the bone's start: OFFSET = the parent
    bone's ``direction · length`` (zero under the root), an End Site carries a leaf bone's own
    vector. Rotations are ``C·M·Cᵀ`` in ZXY channels (or ``order``; none for a bone without dofs),
    so BVH joint positions equal our FK's bone ends (a bone's end = its children's BVH joint, or
    its End Site for a leaf).
    """
    from .atomic import write_bytes

    write_bytes(
        path,
        format_bvh(
            skeleton,
            np.asarray(root_translation, dtype=float),
            np.asarray(local_rotations, dtype=float),
            fps,
            order=order,
        ),
    )
