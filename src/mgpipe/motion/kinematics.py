"""Forward kinematics in the CMU convention and conversions between AMC dofs and quaternions.

A pose is held as ``root_translation`` (frames × 3) plus ``local`` (frames × joints × 4, scipy
``xyzw`` quaternions): joint j's local rotation ``M_j`` expressed in its own ASF ``axis`` frame
(for the root: the RX RY RZ rotation). Joints without dofs carry the identity. Everything is
vectorised over frames; the only Python loops run over the ~31 joints.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from ..core.errors import InputError
from ..core.skeleton import CMU_FEET, ROOT, Motion, Skeleton
from .rotations import Unwrap, euler_matrices, quats_to_angles


@dataclass(frozen=True)
class Rig:
    """Array form of a skeleton for FK: joints in parent-before-child order, root first."""

    names: list[str]
    parents: np.ndarray  # (J,) index of parent, -1 for the root
    offsets: np.ndarray  # (J, 3) direction · length, global rest frame
    axes: np.ndarray  # (J, 3, 3) C: the bone's axis frame
    rot_dofs: list[str]  # per joint, rotation dof axes in channel order, e.g. "xyz", "xz", ""
    feet: tuple[str, str] | None = CMU_FEET  # the foot bones (``Skeleton.feet``)

    @classmethod
    def from_skeleton(cls, skel: Skeleton) -> Rig:
        names = skel.joint_names
        index = {n: i for i, n in enumerate(names)}
        parents = np.array([-1] + [index[skel.parents[n]] for n in names[1:]], dtype=np.int64)
        offsets = np.zeros((len(names), 3))
        axes = np.zeros((len(names), 3, 3))
        rot_dofs = []
        for i, n in enumerate(names):
            if n == ROOT:
                axes[i] = Rotation.from_euler(
                    skel.root_axis.lower(), skel.root_orientation, degrees=True
                ).as_matrix()
                rot_dofs.append("".join(d[1] for d in skel.dofs_of(ROOT) if d.startswith("r")))
                continue
            b = skel.bones[n]
            offsets[i] = b.direction * b.length
            axes[i] = Rotation.from_euler(b.axis_order.lower(), b.axis, degrees=True).as_matrix()
            if any(d.startswith("t") or d == "l" for d in b.dof):
                raise InputError(
                    skel.path,
                    b.dof_line,
                    f"expected only rotation dofs on bone {n!r}",
                    f"found {' '.join(b.dof)} (translating bones are not supported)",
                )
            rot_dofs.append("".join(d[1] for d in b.dof))
        return cls(
            names=names,
            parents=parents,
            offsets=offsets,
            axes=axes,
            rot_dofs=rot_dofs,
            feet=skel.feet,
        )

    @property
    def n_joints(self) -> int:
        return len(self.names)


def motion_to_pose(
    skel: Skeleton, motion: Motion, rig: Rig | None = None, as_matrix: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """AMC channels → (root_translation (F,3), local rotations (F,J,4) quaternions or (F,J,3,3))."""
    rig = rig or Rig.from_skeleton(skel)
    n = motion.n_frames
    scale = np.pi / 180.0 if motion.angle_unit == "deg" else 1.0
    local = np.zeros((n, rig.n_joints, 3, 3))
    local[:] = np.eye(3)
    cols = motion.column_index
    root_t = np.zeros((n, 3))
    for k, d in enumerate("xyz"):
        key = (ROOT, "t" + d)
        root_t[:, k] = motion.channels[:, cols[key]] if key in cols else skel.root_position[k]
    for j, name in enumerate(rig.names):
        seq = rig.rot_dofs[j]
        if seq:
            angles = motion.channels[:, [cols[(name, "r" + a)] for a in seq]] * scale
            local[:, j] = euler_matrices(seq, angles)
    if as_matrix:
        return root_t, local
    return root_t, Rotation.from_matrix(local.reshape(-1, 3, 3)).as_quat().reshape(
        n, rig.n_joints, 4
    )


def forward_kinematics(
    rig: Rig, root_translation: np.ndarray, local: np.ndarray, rotations: bool = True
) -> tuple[np.ndarray, np.ndarray | None]:
    """Global joint positions (F,J,3; bone *ends*, root = translation) and rotations (F,J,3,3).

    ``G_b = G_parent · C · M · C⁻¹`` and ``p_b = p_parent + G_b · offset`` (docs/design.md §4).
    ``local`` is (F,J,4) quaternions or (F,J,3,3) matrices. ``rotations=False`` skips the global
    rotations (returns None for them): half the work when only positions are wanted.
    """
    n = local.shape[0]
    if local.shape[-1] == 4:
        m = Rotation.from_quat(local.reshape(-1, 4)).as_matrix().reshape(n, rig.n_joints, 3, 3)
    else:
        m = local
    # Work with H_j = G_j · C_j (the bone's axis frame in world): H_j = H_p · (C_pᵀ C_j) · M_j, so
    # per joint there is one batched 3×3 product and the rest are products with constants.
    h: list[np.ndarray] = []
    pos: list[np.ndarray] = []
    glob: list[np.ndarray] = []
    for j in range(rig.n_joints):
        p = rig.parents[j]
        c = rig.axes[j]
        mj = np.ascontiguousarray(m[:, j])
        if p < 0:
            hj = (c @ mj) if not np.allclose(c, np.eye(3)) else mj
            pj = np.asarray(root_translation, dtype=float)
        else:
            k = rig.axes[p].T @ c
            hj = (h[p].reshape(-1, 3) @ k).reshape(n, 3, 3) @ mj
            pj = pos[p] + hj @ (c.T @ rig.offsets[j])
        h.append(hj)
        pos.append(pj)
        if rotations:
            glob.append((hj.reshape(-1, 3) @ c.T).reshape(n, 3, 3))
    return np.stack(pos, axis=1), (np.stack(glob, axis=1) if rotations else None)


def motion_positions(skel: Skeleton, motion: Motion, rig: Rig | None = None) -> np.ndarray:
    """Global joint positions straight from AMC channels (the common case)."""
    rig = rig or Rig.from_skeleton(skel)
    root_t, local = motion_to_pose(skel, motion, rig, as_matrix=True)
    return forward_kinematics(rig, root_t, local, rotations=False)[0]


def pose_to_channels(
    rig: Rig,
    motion_template: Motion,
    root_translation: np.ndarray,
    local: np.ndarray,
    unwraps: dict[str, Unwrap] | None = None,
) -> np.ndarray:
    """Pose → AMC channel matrix laid out like ``motion_template`` (its bone order and unit).

    Each bone's rotation is decomposed in a three-axis sequence that starts with its own dofs in
    order and puts the missing axis where its angle is zero for rotations made from those dofs, so
    1- and 2-dof bones get their original values back. Angles are unwrapped over frames so the
    curves stay continuous (no ±180° jumps) for viewers and interpolation. For a motion converted
    in consecutive chunks pass the same ``unwraps`` (bone → :class:`Unwrap`) to every call: the
    channels then equal one call on the whole motion, bit for bit.
    """
    degrees = motion_template.angle_unit == "deg"
    n = local.shape[0]
    out = np.zeros((n, len(motion_template.channel_bones)))
    index = {name: j for j, name in enumerate(rig.names)}
    cols = motion_template.column_index
    for k, d in enumerate("xyz"):
        if (ROOT, "t" + d) in cols:
            out[:, cols[(ROOT, "t" + d)]] = root_translation[:, k]
    for name in motion_template.bone_order:
        j = index[name]
        seq = rig.rot_dofs[j]
        if not seq:
            continue
        state = None if unwraps is None else unwraps.setdefault(name, Unwrap())
        angles = quats_to_angles(local[:, j], seq, degrees=degrees, unwrap=state)
        for a, col in zip(seq, angles.T):
            out[:, cols[(name, "r" + a)]] = col
    return out
