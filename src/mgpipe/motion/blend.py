"""Re-aligning a segment to where the motion is, and blending across a transition (docs/design.md
§1.5–1.6).

Poses are ``root_translation`` (F,3) plus ``local`` (F,J,4) scipy ``xyzw`` quaternions, joint 0
being the root's local rotation ``M_root`` (global ``G_root = C_root · M_root · C_rootᵀ``).
Alignment only rotates about the vertical Y axis and shifts in the ground plane, so only the root
changes; every other joint's local rotation is carried through untouched.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from .rotations import quat_mul, root_facing, slerp, yaw_in_root_frame


def blend_weights(nb: int) -> np.ndarray:
    """``w_i = ½ sin(iπ/(Nb−1) − π/2) + ½``, i = 0…Nb−1: 0 → 1 with zero slope at both ends.

    ``Nb = 1`` has no interior; its single weight is 1 (a cut straight to the new segment).
    """
    if nb < 1:
        raise ValueError(f"blend window must be ≥ 1 frame, got {nb}")
    if nb == 1:
        return np.ones(1)
    i = np.arange(nb)
    w = 0.5 * np.sin(i * np.pi / (nb - 1) - np.pi / 2) + 0.5
    w[0], w[-1] = 0.0, 1.0  # exact ends: the first blended frame is segment i's, the last is j's
    return w


def root_global(root_local: np.ndarray, c_root: np.ndarray) -> np.ndarray:
    """Root local quaternions (…,4) → global rotation matrices ``C · M · Cᵀ`` (…,3,3)."""
    return c_root @ Rotation.from_quat(root_local).as_matrix() @ c_root.T


@dataclass(frozen=True)
class GroundTransform:
    """Rotation by ``angle`` about Y and a ground-plane shift taking ``origin`` to ``target``.

    ``T_d[n] = R_y(angle) · (T[n] − origin) + target`` in (x, z); height y stays as captured;
    ``G_d[n] = R_y(angle) · G[n]``. One transform holds for a whole run of natural successors.
    """

    angle: float = 0.0
    origin: tuple[float, float] = (0.0, 0.0)  # (x, z) of the source point that lands on target
    target: tuple[float, float] = (0.0, 0.0)

    @property
    def is_identity(self) -> bool:
        return self.angle == 0.0 and self.origin == self.target

    def apply(
        self, root_translation: np.ndarray, root_local: np.ndarray, c_root: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Transformed (root_translation (F,3), root local quaternions (F,4)); identity → inputs."""
        if self.is_identity:
            return root_translation, root_local
        c, s = np.cos(self.angle), np.sin(self.angle)
        x = root_translation[:, 0] - self.origin[0]
        z = root_translation[:, 2] - self.origin[1]
        t = np.empty_like(root_translation)
        t[:, 0] = c * x + s * z + self.target[0]
        t[:, 1] = root_translation[:, 1]
        t[:, 2] = -s * x + c * z + self.target[1]
        # G' = R_y G  ⇔  M' = (Cᵀ R_y C) M for the root's local rotation.
        return t, quat_mul(yaw_in_root_frame(self.angle, c_root), root_local)


def align(
    source_t0: np.ndarray,
    source_q0: np.ndarray,
    dest_t0: np.ndarray,
    dest_q0: np.ndarray,
    c_root: np.ndarray,
) -> GroundTransform:
    """The transform putting a segment's first frame (``source_*``) where the motion is
    (``dest_*``).

    ``angle = θ_d − θ_o`` (facing of the destination minus facing of the source first frame),
    ``origin`` = the source first frame's ground position, ``target`` = the destination's.
    """
    theta_o = root_facing(root_global(source_q0, c_root))
    theta_d = root_facing(root_global(dest_q0, c_root))
    return GroundTransform(
        angle=float(theta_d - theta_o),
        origin=(float(source_t0[0]), float(source_t0[2])),
        target=(float(dest_t0[0]), float(dest_t0[2])),
    )


def blend(
    a_translation: np.ndarray,
    a_local: np.ndarray,
    b_translation: np.ndarray,
    b_local: np.ndarray,
    weights: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """The report's sinusoidal blend: lerp the root position, slerp every joint, frame by frame.

    ``a_*`` is the outgoing motion (weight ``1 − w``), ``b_*`` the incoming one (weight ``w``);
    shapes (Nb,3) and (Nb,J,4), ``weights`` (Nb,).
    """
    w = np.asarray(weights, dtype=float)
    t = (1.0 - w)[:, None] * a_translation + w[:, None] * b_translation
    q = slerp(a_local, b_local, w[:, None])
    return t, q


def decay_quintic(x0: np.ndarray, v0: np.ndarray, nb: int) -> np.ndarray:
    """(Nb, …) an offset decaying from ``x0`` with velocity ``v0`` (per frame) at frame 0 to
    zero, with zero velocity and acceleration, at frame ``Nb − 1`` (a quintic with zero initial
    acceleration, docs/design.md "Inertialization")."""
    if nb <= 1:
        return np.zeros((nb,) + np.shape(x0))
    t1 = float(nb - 1)
    a = -(6.0 * v0 * t1 + 12.0 * x0) / (2.0 * t1**5)
    b = (16.0 * v0 * t1 + 30.0 * x0) / (2.0 * t1**4)
    c = -(12.0 * v0 * t1 + 20.0 * x0) / (2.0 * t1**3)
    t = np.arange(nb, dtype=float).reshape((nb,) + (1,) * np.ndim(x0))
    out = x0 + t * (v0 + t * t * (c + t * (b + t * a)))
    out[-1] = 0.0  # exact: the window's last frame is the incoming segment's
    return out


def inertialize(
    a_translation: np.ndarray,
    a_local: np.ndarray,
    b_translation: np.ndarray,
    b_local: np.ndarray,
    weights: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Inertialization: the new segment plus the old one's offset at the switch, decaying.

    Precisely: the incoming motion (``b_*``, (Nb,3) and (Nb,J,4)) from the window's first frame
    on, plus the offset from the outgoing one (``a_*``) there, decaying to zero over the window
    (``decay_quintic``) from the offset's value and velocity at the switch. So frame 0 is the
    outgoing pose moving at the outgoing speed, the last frame is the incoming one; only the
    outgoing window's first two frames are used. Rotations: the offset ``a ⊗ b⁻¹`` per joint as
    a rotation vector, each component decayed. ``weights`` (the ``Transition`` signature's) is
    not used: the decay is its own."""
    nb = a_translation.shape[0]
    if nb < 2:
        return b_translation.copy(), b_local.copy()
    t = b_translation + decay_quintic(
        a_translation[0] - b_translation[0],
        (a_translation[1] - a_translation[0]) - (b_translation[1] - b_translation[0]),
        nb,
    )
    conj = np.array([-1.0, -1.0, -1.0, 1.0])
    off = quat_mul(a_local[:2], b_local[:2] * conj)  # (2, J, 4): a = off ⊗ b
    off = np.where(off[..., 3:] < 0, -off, off)  # the short way round
    r = Rotation.from_quat(off.reshape(-1, 4)).as_rotvec().reshape(off.shape[:-1] + (3,))
    decayed = decay_quintic(r[0], r[1] - r[0], nb)  # (Nb, J, 3)
    q_off = (
        Rotation.from_rotvec(decayed.reshape(-1, 3)).as_quat().reshape(decayed.shape[:-1] + (4,))
    )
    q = quat_mul(q_off, b_local)
    q[-1] = b_local[-1]
    return t, q


#: A transition method: the aligned outgoing window (``a_translation`` (Nb,3), ``a_local``
#: (Nb,J,4)), the incoming one (``b_*``) and the report's weights (``blend_weights(Nb)``) →
#: the window as output (translation, local rotations).
Transition = Callable[
    [np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]
]

#: The transition methods by name: ``synthesis`` calls the one it is given, and the CLI's
#: ``--transition`` (choices; help from each docstring's first line) and the workflow schema's
#: ``synthesis.transition`` enum list these keys. A new method is one function and one line here.
TRANSITIONS: dict[str, Transition] = {
    "blend": blend,
    "inertialize": inertialize,
}
DEFAULT_TRANSITION = "blend"  # the report's
