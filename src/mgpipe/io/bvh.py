"""BVH reading (to check our kinematics against independent conversions), joint positions, and
writing."""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial.transform import Rotation

from ..core.errors import InputError

if TYPE_CHECKING:
    from ..core.skeleton import Skeleton
    from ..motion.kinematics import Rig


@dataclass
class BVH:
    names: list[str]  # joints and end sites ("<parent>_End"), parent-before-child
    parents: np.ndarray
    offsets: np.ndarray  # (J, 3)
    channels: list[list[str]]  # per joint, e.g. ["Xposition", ..., "Zrotation", ...]
    motion: np.ndarray  # (frames, total channels)
    frame_time: float

    def positions(self) -> np.ndarray:
        """Global joint positions (frames × joints × 3) by BVH forward kinematics."""
        n = self.motion.shape[0]
        pos = np.zeros((n, len(self.names), 3))
        rot = np.zeros((n, len(self.names), 3, 3))
        col = 0
        for j, chans in enumerate(self.channels):
            vals = self.motion[:, col : col + len(chans)]
            col += len(chans)
            trans = np.zeros((n, 3)) + self.offsets[j]
            rseq, rcols = "", []
            for k, c in enumerate(chans):
                if c.lower().endswith("position"):
                    trans[:, "xyz".index(c[0].lower())] = vals[:, k]
                else:
                    rseq += c[0].upper()
                    rcols.append(k)
            local = (
                Rotation.from_euler(rseq, vals[:, rcols], degrees=True).as_matrix()
                if rseq
                else np.broadcast_to(np.eye(3), (n, 3, 3))
            )
            p = self.parents[j]
            if p < 0:
                pos[:, j] = trans
                rot[:, j] = local
            else:
                pos[:, j] = pos[:, p] + np.einsum("fab,fb->fa", rot[:, p], trans)
                rot[:, j] = rot[:, p] @ local
        return pos


def read_bvh(path: str | os.PathLike) -> BVH:
    path = str(path)
    with open(path, encoding="utf-8") as fh:
        lines = fh.read().splitlines()
    names: list[str] = []
    parents: list[int] = []
    offsets: list[list[float]] = []
    channels: list[list[str]] = []
    stack: list[int] = []
    i = 0
    pending: int | None = None
    while i < len(lines):
        toks = lines[i].split()
        i += 1
        if not toks:
            continue
        key = toks[0].upper()
        if key in ("ROOT", "JOINT", "END"):
            name = toks[1] if key != "END" else f"{names[stack[-1]]}_End"
            names.append(name)
            parents.append(stack[-1] if stack else -1)
            offsets.append([0.0, 0.0, 0.0])
            channels.append([])
            pending = len(names) - 1
        elif key == "{":
            assert pending is not None
            stack.append(pending)
        elif key == "}":
            stack.pop()
        elif key == "OFFSET":
            offsets[stack[-1]] = [float(t) for t in toks[1:4]]
        elif key == "CHANNELS":
            channels[stack[-1]] = toks[2 : 2 + int(toks[1])]
        elif key == "MOTION":
            break
    try:
        n = int(lines[i].split(":")[1])
        ft = float(lines[i + 1].split(":")[1])
        data = np.array(" ".join(lines[i + 2 : i + 2 + n]).split(), dtype=np.float64)
    except (IndexError, ValueError):
        raise InputError(
            path, i + 1, "expected 'Frames:', 'Frame Time:' and motion rows", "found something else"
        ) from None
    total = sum(len(c) for c in channels)
    if data.size != n * total:
        raise InputError(
            path, i + 3, f"expected {n} rows of {total} values", f"found {data.size} values"
        )
    return BVH(
        names=names,
        parents=np.array(parents),
        offsets=np.array(offsets),
        channels=channels,
        motion=data.reshape(n, total),
        frame_time=ft,
    )


# --------------------------------------------------------------------------------------------
# writing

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


def bvh_header(skeleton: Skeleton, n_frames: int, fps: float, decimals: int = 6) -> bytes:
    """The HIERARCHY and MOTION header of the BVH ``format_bvh`` writes (``n_frames`` frames)."""
    from ..motion.kinematics import Rig

    rig = Rig.from_skeleton(skeleton)
    children: dict[int, list[int]] = {i: [] for i in range(rig.n_joints)}
    for i, p in enumerate(rig.parents.tolist()):
        if p >= 0:
            children[p].append(i)
    chan_rot = " ".join(f"{a}rotation" for a in BVH_ROTATION)
    lines: list[str] = ["HIERARCHY"]

    def off(v: np.ndarray) -> str:
        return " ".join(
            f"{x:.{decimals}f}" for x in (np.round(np.asarray(v, dtype=float), decimals) + 0.0)
        )

    def emit(i: int, depth: int) -> None:
        pad = "  " * depth
        if i == 0:
            lines.append(f"ROOT {rig.names[0]}")
            lines.append("{")
            lines.append(f"  OFFSET {off(np.zeros(3))}")
            lines.append(f"  CHANNELS 6 Xposition Yposition Zposition {chan_rot}")
        else:
            lines.append(f"{pad}JOINT {rig.names[i]}")
            lines.append(pad + "{")
            lines.append(f"{pad}  OFFSET {off(rig.offsets[rig.parents[i]])}")
            lines.append(f"{pad}  CHANNELS 3 {chan_rot}")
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
) -> bytes:
    """BVH motion rows of a pose (or of one chunk of it: pass the same ``unwrap`` to every
    chunk). Rig joints are already depth first, the order the hierarchy lists them."""
    import warnings

    from .textformat import format_table

    n = local_rotations.shape[0]
    if not n:
        return b""
    rot = bvh_rotations(rig, local_rotations)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # gimbal lock: the angles still give the same matrix
        ang = Rotation.from_quat(rot.reshape(-1, 4)).as_euler(BVH_ROTATION, degrees=True)
    ang = (unwrap or DegreeUnwrap())(ang.reshape(n, rig.n_joints, 3))
    table = np.concatenate([root_translation, ang.reshape(n, -1)], axis=1)
    return format_table(table, decimals)


def format_bvh(
    skeleton: Skeleton,
    root_translation: np.ndarray,
    local_rotations: np.ndarray,
    fps: float,
    decimals: int = 6,
) -> bytes:
    """BVH text whose forward kinematics reproduces the ASF joint positions (see ``write_bvh``)."""
    from ..motion.kinematics import Rig

    rig = Rig.from_skeleton(skeleton)
    n = local_rotations.shape[0]
    if local_rotations.shape[1] != rig.n_joints or root_translation.shape != (n, 3):
        raise ValueError(f"expected pose arrays for {rig.n_joints} joints and {n} frames")
    head = bvh_header(skeleton, n, fps, decimals)
    return head + bvh_rows(rig, root_translation, local_rotations, decimals)


def write_bvh(
    path: str | os.PathLike,
    skeleton: Skeleton,
    root_translation: np.ndarray,
    local_rotations: np.ndarray,
    fps: float = 120.0,
) -> None:
    """Write a pose (our layout: root translation + local ``M_j`` quaternions) as BVH, atomically.

    One BVH joint per ASF bone, named after it, placed at the bone's start: OFFSET = the parent
    bone's ``direction · length`` (zero under the root), an End Site carries a leaf bone's own
    vector. Rotations are ``C·M·Cᵀ`` in ZXY channels, so BVH joint positions equal our FK's bone
    ends (a bone's end = its children's BVH joint, or its End Site for a leaf).
    """
    from .atomic import write_bytes

    write_bytes(
        path,
        format_bvh(
            skeleton,
            np.asarray(root_translation, dtype=float),
            np.asarray(local_rotations, dtype=float),
            fps,
        ),
    )
