"""Play a clip recorded on one ASF on another (CMU subjects pooled on one skeleton).

CMU skeletons share bone names, hierarchy, dofs and bone axes; only lengths and directions differ
per subject. Where a bone's axis (and dof order) agree, its AMC values play directly on the target.
Where they differ, the rotation goes through the bone's rest-frame rotation
``L = C_s·M_s·C_sᵀ`` (the same for both skeletons) and is re-expressed as
``M_t = C_tᵀ·L·C_t`` on the target's dofs — exact for 3 dofs, projected for 1 and 2 (the loss is
reported). Axes are compared as rotations, not as numbers: subject 03 writes its arm axes as
``-180 -30 -90`` where the others write ``180 -30 -90`` (the same frame). A clip whose bones,
hierarchy or dofs differ from the target's is refused (one line naming the file and the bone).

Root translation is scaled by the ratio of leg lengths (target / source: femur + tibia, mean of
both sides), so strides and hip height stay plausible on the target. (docs/formats.md,
"Retargeted clips".)
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from ..core.errors import InputError
from ..core.skeleton import ROOT, Motion, Skeleton
from .rotations import euler_matrices, quats_to_angles

LEG_BONES = (("lfemur", "ltibia"), ("rfemur", "rtibia"))
AXIS_TOLERANCE_DEG = 1e-9  # axes closer than this (as rotations) play directly


@dataclass(frozen=True)
class RetargetPlan:
    """How a source skeleton's clips play on a target skeleton."""

    source: str  # source ASF path
    target: str  # target ASF path
    direct: tuple[str, ...]  # bones (root included) whose values are copied
    converted: tuple[str, ...]  # bones re-expressed through their rest-frame rotation
    root_scale: float  # target / source leg length
    axis_deg: dict[str, float]  # per converted bone: angle between the two axis frames

    @property
    def identity(self) -> bool:
        return not self.converted and self.root_scale == 1.0


def _name(skel: Skeleton) -> str:
    return Path(skel.path).name or "the target skeleton"


def leg_length(skel: Skeleton) -> float:
    """Femur + tibia, mean of both sides (ASF units); a skeleton without them is refused."""
    sides = []
    for femur, tibia in LEG_BONES:
        if femur not in skel.bones or tibia not in skel.bones:
            raise InputError(
                skel.path,
                None,
                f"expected leg bones {femur!r} and {tibia!r} to scale root translation",
                "found none",
            )
        sides.append(skel.bones[femur].length + skel.bones[tibia].length)
    return float(np.mean(sides))


def _axis(skel: Skeleton, bone: str) -> np.ndarray:
    if bone == ROOT:
        return Rotation.from_euler(
            skel.root_axis.lower(), skel.root_orientation, degrees=True
        ).as_matrix()
    b = skel.bones[bone]
    return Rotation.from_euler(b.axis_order.lower(), b.axis, degrees=True).as_matrix()


def _rot_dofs(skel: Skeleton, bone: str) -> str:
    return "".join(d[1] for d in skel.dofs_of(bone) if d.startswith("r"))


def plan_retarget(source: Skeleton, target: Skeleton) -> RetargetPlan:
    """Check that ``source``'s clips fit ``target`` bone by bone; raise naming the first misfit."""
    tname = _name(target)
    for b in target.bones:
        if b not in source.bones:
            raise InputError(source.path, None, f"expected bone {b!r} of {tname}", "found none")
    for b in source.bones:
        if b not in target.bones:
            raise InputError(
                source.path, None, f"expected only bones of {tname}", f"found bone {b!r}"
            )
    for b, p in target.parents.items():
        if source.parents[b] != p:
            raise InputError(
                source.path,
                None,
                f"expected bone {b!r} under {p!r} as in {tname}",
                f"found it under {source.parents[b]!r}",
            )
    for b in [ROOT] + list(target.bones):
        want, got = target.dofs_of(b), source.dofs_of(b)
        if sorted(want) != sorted(got):
            raise InputError(
                source.path,
                None,
                f"expected bone {b!r} with dofs {' '.join(want) or 'none'} as in {tname}",
                f"found {' '.join(got) or 'none'}",
            )
    direct, converted, axis_deg = [], [], {}
    for b in [ROOT] + list(target.bones):
        if not _rot_dofs(target, b):
            direct.append(b)
            continue
        angle = float(
            np.degrees(Rotation.from_matrix(_axis(source, b).T @ _axis(target, b)).magnitude())
        )
        if angle <= AXIS_TOLERANCE_DEG and _rot_dofs(source, b) == _rot_dofs(target, b):
            direct.append(b)
        else:
            converted.append(b)
            axis_deg[b] = angle
    same = source.text == target.text and source.text != ""
    scale = 1.0 if same else leg_length(target) / leg_length(source)
    return RetargetPlan(
        source=source.path,
        target=target.path,
        direct=tuple(direct),
        converted=tuple(converted),
        root_scale=float(scale),
        axis_deg=axis_deg,
    )


def retarget_motion(
    source: Skeleton, motion: Motion, target: Skeleton, plan: RetargetPlan | None = None
) -> tuple[Motion, dict[str, float]]:
    """``motion`` (an AMC on ``source``) as an AMC on ``target``, and the projection loss (max
    degrees per converted 1- or 2-dof bone).

    Same bone order, header and angle unit as the source file; each bone's columns in the
    target's dof order. Root translation × ``plan.root_scale``.
    """
    plan = plan or plan_retarget(source, target)
    cols = motion.column_index
    bones, dofs = [], []
    for b in motion.bone_order:
        for d in target.dofs_of(b):
            bones.append(b)
            dofs.append(d)
    out = np.zeros((motion.n_frames, len(bones)))
    where = {(b, d): k for k, (b, d) in enumerate(zip(bones, dofs))}
    to_rad = np.pi / 180.0 if motion.angle_unit == "deg" else 1.0
    converted = set(plan.converted)
    loss: dict[str, float] = {}
    for (b, d), k in where.items():
        if b in converted and d.startswith("r"):
            continue
        v = motion.channels[:, cols[(b, d)]]
        out[:, k] = v * plan.root_scale if (b == ROOT and d.startswith("t")) else v
    for b in plan.converted:
        seq_s, seq_t = _rot_dofs(source, b), _rot_dofs(target, b)
        m = euler_matrices(seq_s, motion.channels[:, [cols[(b, "r" + a)] for a in seq_s]] * to_rad)
        cs, ct = _axis(source, b), _axis(target, b)
        q = Rotation.from_matrix(ct.T @ cs @ m @ cs.T @ ct)
        ang = quats_to_angles(q.as_quat(), seq_t, degrees=False)
        back = Rotation.from_euler(seq_t, ang)
        loss[b] = float(np.degrees((back.inv() * q).magnitude()).max()) if ang.size else 0.0
        for a, col in zip(seq_t, ang.T):
            out[:, where[(b, "r" + a)]] = col / to_rad
    moved = dataclasses.replace(motion, channels=out, channel_bones=bones, channel_dofs=dofs)
    return moved, loss


def fit_report(sources: list[Skeleton], target: Skeleton) -> list[tuple[str, str | None]]:
    """(source ASF path, None if its clips fit ``target`` else the one-line reason) for each."""
    out: list[tuple[str, str | None]] = []
    for skel in sources:
        try:
            plan_retarget(skel, target)
        except InputError as err:
            out.append((skel.path, str(err)))
        else:
            out.append((skel.path, None))
    return out
