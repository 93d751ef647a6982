"""Left–right mirrored motion: swap ``l*``/``r*`` bones and reflect across the sagittal plane.

A reflection ``P = I − 2nnᵀ`` (``n``: the skeleton's left-right axis) maps a pose with global
rotations ``G_b`` and positions ``p_b`` to one with ``G'_b' = P·G_b·P`` and ``p'_b' = P·p_b``, where
``b'`` is b's partner (``lfemur`` ↔ ``rfemur``; midline bones are their own). In each bone's own
axis and dofs that is ``M'_b' = A_b·M_b·A_bᵀ`` with ``A_b = C_b'ᵀ·P·C_b`` (docs/formats.md,
"Mirrored clips"). CMU-style ASFs give every right bone the mirrored axis of its left one, so
``A_b`` is a signed diagonal and 1- and 2-dof bones map onto their own dofs exactly (a dof keeps or
flips its sign); where it is not, the rotation is projected onto the partner's dofs and the loss
is reported.

The plane is derived, not assumed: ``n`` is the rest pose's hip axis (end of the left hip bone
minus end of the right one) made horizontal; when it is within ``SNAP_DEG`` of a coordinate axis
(CMU and walker ASFs: 4e-5° and 8e-5° from x) that axis is used, which keeps the dof mapping
exact. Mirroring plays the reflected angles on the same skeleton; where its left and right bones
differ in length or direction (every CMU subject: hips, feet and clavicles by 1–8°) the mirrored
joint positions differ from the reflection by that much (``mirror_residual``); on the reflected
skeleton (``mirrored_rig``) they match it exactly.

Actors are not symmetric either: CMU 16 holds its hands 38° and its lower neck 20° off the mirror
of their partners on average (benchmarks/mirror_gap.py), so an exact mirror sits ~10° per bone
from every captured pose and no transition joins the two halves. ``posture_offsets`` keeps the
actor's own mean posture instead: bone k gets ``c_k · mirror(q_j)`` with
``c_k = q̄_k · m̄_k⁻¹`` (q̄_k the mean of k's captured rotations, m̄_k that of the mirrored ones
that land on k), so the motion is mirrored about the actor's posture, not about the skeleton's
plane (docs/formats.md, "Mirrored clips").
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from ..core.clip import Clip
from ..core.errors import InputError
from ..core.skeleton import ROOT, Skeleton
from .kinematics import Rig, forward_kinematics, pose_to_channels
from .rotations import quats_to_angles

MIRROR_SUFFIX = "~mirror"
SNAP_DEG = 0.01  # hip axis this close to a coordinate axis ⇒ that axis (exact dof mapping)
_EXACT = 1e-9  # |A − round(A)| below this ⇒ A is a signed permutation: use it rounded


def partner_names(names: list[str]) -> list[str]:
    """Mirror partner of each joint: ``l<x>`` ↔ ``r<x>`` when both exist, else itself."""
    have = set(names)
    out = []
    for n in names:
        other = {"l": "r", "r": "l"}.get(n[:1], "") + n[1:]
        out.append(other if len(n) > 1 and other in have else n)
    return out


@dataclass(frozen=True)
class MirrorPlan:
    """Everything a mirror of poses on one rig needs (J joints)."""

    normal: np.ndarray  # (3,) unit normal of the sagittal plane, pointing to the left
    reflection: np.ndarray  # (3, 3) P = I − 2 n nᵀ
    partner: np.ndarray  # (J,) index of each joint's mirror joint
    conjugators: np.ndarray  # (J, 3, 3) A_j = C_partnerᵀ · P · C_j
    exact: np.ndarray  # (J,) bool: A_j is a signed permutation (dofs map exactly)
    hip_axis_deg: float  # angle between the hips' rest-pose axis and the normal used
    snapped: bool  # the normal is a coordinate axis (hip axis within SNAP_DEG of it)


def rest_positions(rig: Rig) -> np.ndarray:
    """(J, 3) joint positions (bone ends) of the rest pose: every dof 0, root at the origin."""
    ident = np.tile([0.0, 0.0, 0.0, 1.0], (1, rig.n_joints, 1))
    return forward_kinematics(rig, np.zeros((1, 3)), ident, rotations=False)[0][0]


def sagittal_normal(rig: Rig) -> tuple[np.ndarray, float, bool]:
    """(normal, angle of the hip axis to it in degrees, snapped to a coordinate axis).

    The hip axis is the rest-pose end of the first left bone under the root minus that of its
    right partner (CMU: ``lhipjoint`` − ``rhipjoint``), with its vertical (Y) part removed.
    """
    partner = partner_names(rig.names)
    index = {n: i for i, n in enumerate(rig.names)}
    pairs = [
        (j, index[partner[j]])
        for j in range(1, rig.n_joints)
        if rig.names[j][0] == "l" and partner[j] != rig.names[j]
    ]
    if not pairs:
        raise InputError.of_param(
            "mirror", "expected left/right bones named l*/r* to mirror", "found none"
        )
    under_root = [p for p in pairs if rig.parents[p[0]] == 0]
    left, right = (under_root or pairs)[0]
    rest = rest_positions(rig)
    axis = rest[left] - rest[right]
    axis[1] = 0.0
    norm = np.linalg.norm(axis)
    if norm < 1e-9:
        raise InputError.of_param(
            "mirror",
            f"expected {rig.names[left]!r} and {rig.names[right]!r} apart in the rest pose",
            "found them at the same ground point",
        )
    axis /= norm
    k = int(np.argmax(np.abs(axis)))
    snap = np.zeros(3)
    snap[k] = np.sign(axis[k])
    off = float(np.degrees(np.arccos(np.clip(abs(axis[k]), -1.0, 1.0))))
    if off <= SNAP_DEG:
        return snap, off, True
    return axis, 0.0, False


def mirror_plan(rig: Rig) -> MirrorPlan:
    """The reflection, partners and per-joint conjugators of ``rig`` (checks partners' dofs)."""
    n, off, snapped = sagittal_normal(rig)
    p = np.eye(3) - 2.0 * np.outer(n, n)
    index = {name: i for i, name in enumerate(rig.names)}
    partner = np.array([index[m] for m in partner_names(rig.names)], dtype=np.int64)
    for j, k in enumerate(partner.tolist()):
        if sorted(rig.rot_dofs[j]) != sorted(rig.rot_dofs[k]):
            raise InputError.of_param(
                "mirror",
                f"expected {rig.names[j]!r} and {rig.names[k]!r} to have the same dofs to mirror",
                f"found {rig.rot_dofs[j] or 'none'} and {rig.rot_dofs[k] or 'none'}",
            )
    a = np.swapaxes(rig.axes[partner], -1, -2) @ p @ rig.axes
    rounded = np.round(a)
    exact = np.all(np.abs(a - rounded) < _EXACT, axis=(1, 2))
    a[exact] = rounded[exact]
    return MirrorPlan(
        normal=n,
        reflection=p,
        partner=partner,
        conjugators=a,
        exact=exact,
        hip_axis_deg=off,
        snapped=snapped,
    )


def mirror_pose(
    plan: MirrorPlan,
    rig: Rig,
    root_translation: np.ndarray,
    local: np.ndarray,
    offsets: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mirrored (root translation (F,3), local rotations (F,J,4) xyzw, projection loss (J,) deg).

    Joint ``partner[j]`` of the result holds ``A_j·M_j·A_jᵀ`` (with ``offsets``, (J, 4) from
    ``posture_offsets``: ``c_k·A_j·M_j·A_jᵀ``, k the partner); for 1- and 2-dof joints it is then
    projected onto the partner's dofs (what its AMC channels can hold). The loss is the largest
    angle that projection removed per joint (0 for exact plans without offsets).
    """
    f, nj = local.shape[:2]
    t = np.asarray(root_translation, dtype=float) @ plan.reflection.T
    m = Rotation.from_quat(local.reshape(-1, 4)).as_matrix().reshape(f, nj, 3, 3)
    out = np.empty_like(np.asarray(local, dtype=float))
    loss = np.zeros(nj)
    for j in range(nj):
        k = int(plan.partner[j])
        a = plan.conjugators[j]
        q = Rotation.from_matrix(a @ m[:, j] @ a.T).as_quat()
        if offsets is not None and k > 0:
            q = (Rotation.from_quat(offsets[k]) * Rotation.from_quat(q)).as_quat()
        out[:, k], loss[k] = _on_dofs(q, rig.rot_dofs[k])
    return t, out, loss


def _on_dofs(q: np.ndarray, seq: str) -> tuple[np.ndarray, float]:
    """Rotations (F, 4) projected onto a bone's dofs (what its AMC channels can hold) and the
    largest angle removed, degrees."""
    f = q.shape[0]
    if 0 < len(seq) < 3 and f:
        snapped = Rotation.from_euler(seq, quats_to_angles(q, seq, degrees=False))
        loss = float(np.degrees((snapped.inv() * Rotation.from_quat(q)).magnitude()).max())
        return snapped.as_quat(), loss
    if not seq:
        return np.tile([0.0, 0.0, 0.0, 1.0], (f, 1)), 0.0
    return q, 0.0


def posture_offsets(plan: MirrorPlan, rig: Rig, local: np.ndarray) -> np.ndarray:
    """(J, 4) ``c_k = q̄_k · m̄_k⁻¹`` per bone with dofs (identity for the root and bones without):
    q̄_k the mean of bone k's rotations over the captured frames ``local`` (F, J, 4), m̄_k the mean
    of the mirrored rotations landing on k. ``mirror_pose(…, offsets=c)`` then keeps the actor's
    mean posture (mean rotations: scipy's chordal mean, deterministic)."""
    _, mirrored, _ = mirror_pose(plan, rig, np.zeros((local.shape[0], 3)), local)
    out = np.tile([0.0, 0.0, 0.0, 1.0], (rig.n_joints, 1))
    for k in range(1, rig.n_joints):
        if rig.rot_dofs[k] and local.shape[0]:
            own = Rotation.from_quat(local[:, k]).mean()
            out[k] = (own * Rotation.from_quat(mirrored[:, k]).mean().inv()).as_quat()
    return out


def mirrored_rig(rig: Rig, plan: MirrorPlan) -> Rig:
    """The reflected skeleton: bone ``b'`` gets ``P·(direction·length)`` of b, axes unchanged.

    Poses mirrored by ``mirror_pose`` play on it as the exact reflection of the source (the check
    that the rotations are right); on ``rig`` itself they differ by the skeleton's asymmetry.
    """
    offsets = np.empty_like(rig.offsets)
    offsets[plan.partner] = rig.offsets @ plan.reflection.T
    return dataclasses.replace(rig, offsets=offsets)


def mirror_residual(
    plan: MirrorPlan, rig: Rig, positions: np.ndarray, mirrored_positions: np.ndarray
) -> np.ndarray:
    """(F, J) distance of each mirrored joint from the reflection of its source joint (units)."""
    target = positions[:, np.argsort(plan.partner)] @ plan.reflection.T
    return np.linalg.norm(mirrored_positions - target, axis=-1)


def mirror_clip(
    clip: Clip,
    plan: MirrorPlan | None = None,
    rig: Rig | None = None,
    offsets: np.ndarray | None = None,
) -> Clip:
    """The clip's mirror on the same skeleton: named ``<name>~mirror``, channels in the source's
    layout and angle unit, positions by FK; ``offsets`` (``posture_offsets``) keep the actor's
    mean posture."""
    rig = rig or Rig.from_skeleton(clip.skeleton)
    plan = plan or mirror_plan(rig)
    t, q, _ = mirror_pose(plan, rig, clip.root_translation, clip.local_rotations, offsets)
    positions, _ = forward_kinematics(rig, t, q, rotations=False)
    channels = pose_to_channels(rig, clip.motion, t, q)
    motion = dataclasses.replace(clip.motion, channels=channels)
    return dataclasses.replace(
        clip,
        name=clip.name + MIRROR_SUFFIX,
        motion=motion,
        positions=positions,
        root_translation=t,
        local_rotations=q,
    )


def skeleton_asymmetry(skel: Skeleton) -> dict[str, dict[str, float]]:
    """Per left or midline bone: length ratio partner/bone and the angle (deg) between the
    partner's direction and the bone's reflected one (a midline bone is its own partner: a spine
    leaning sideways) — why mirrored positions on the same skeleton are not exact."""
    rig = Rig.from_skeleton(skel)
    plan = mirror_plan(rig)
    out: dict[str, dict[str, float]] = {}
    for name, other in zip(rig.names, partner_names(rig.names)):
        if name == ROOT or (name[0] == "r" and other != name):
            continue
        b, c = skel.bones[name], skel.bones[other]
        cos = float(np.clip((plan.reflection @ b.direction) @ c.direction, -1.0, 1.0))
        out[name] = {
            "length_ratio": c.length / b.length if b.length else float("nan"),
            "direction_deg": float(np.degrees(np.arccos(cos))),
        }
    return out
