"""The hand-written rotation kernels, all in one place (matrices act on column vectors; quaternions
are scipy's ``xyzw``; Euler sequences are extrinsic, first axis applied first, as AMC dofs are).

Each kernel's ``Not scipy:`` line says why it is not ``scipy.spatial.transform.Rotation``, as
measured by ``benchmarks/bench_rotations.py`` (scipy 1.17, 10⁵ rotations unless said, one BLAS
thread, CPU time; every kernel equals scipy's result to 1e-12). Where scipy is faster it is not
bit-identical (it normalises quaternions, goes through them for matrices), and each such swap was
run through the outputs check: where that changed an output file the kernel stays.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

AXIS_INDEX = {"x": 0, "y": 1, "z": 2}
_OTHER = {"x": "yz", "y": "xz", "z": "xy"}

# --------------------------------------------------------------------------------------------
# matrices from angles


def axis_rotation(axis: str, angles: np.ndarray | float) -> np.ndarray:
    """(…,3,3) rotations about one principal axis (right-handed), angles in radians.

    Not scipy: ``from_euler(axis).as_matrix()`` is 1.6× faster (2.2× slower at 300) but differs
    in the last bit, which changes every clip's stored positions (checked).
    """
    angles = np.asarray(angles, dtype=float)
    c, s = np.cos(angles), np.sin(angles)
    out = np.zeros(angles.shape + (3, 3))
    i = "xyz".index(axis)
    a, b = (i + 1) % 3, (i + 2) % 3
    out[..., i, i] = 1.0
    out[..., a, a] = c
    out[..., b, b] = c
    out[..., b, a] = s
    out[..., a, b] = -s
    return out


def euler_matrices(seq: str, angles: np.ndarray) -> np.ndarray:
    """Extrinsic rotations in ``seq`` order (first axis applied first), angles (F, len(seq)) in
    radians.

    Not scipy: 4.9× faster than ``from_euler(seq).as_matrix()``.
    """
    m = axis_rotation(seq[0], angles[:, 0])
    for k in range(1, len(seq)):
        m = axis_rotation(seq[k], angles[:, k]) @ m
    return m


def rot_y(theta: np.ndarray | float) -> np.ndarray:
    """(…,3,3) rotations by ``theta`` radians about +Y (maps +Z towards +X).

    Not scipy: as ``axis_rotation`` (scipy's last bit changes the joint-angle distances, checked).
    """
    return axis_rotation("y", theta)


def turn(v: np.ndarray, axis: int, angle: np.ndarray) -> np.ndarray:
    """Vectors (K,3) turned by ``angle`` (K,) about a principal axis: ``axis_rotation`` applied
    without building the (K,3,3) matrices.

    Not scipy: 1.6× faster than ``from_euler(axis).apply(v)``.
    """
    c, s = np.cos(angle), np.sin(angle)
    a, b = (axis + 1) % 3, (axis + 2) % 3
    out = v.copy()
    out[:, a] = c * v[:, a] - s * v[:, b]
    out[:, b] = s * v[:, a] + c * v[:, b]
    return out


def post_turn(m: np.ndarray, axis: int, angle: np.ndarray) -> np.ndarray:
    """``M · axis_rotation(axis, angle)`` for (K,3,3) and (K,) without the product (two columns
    mix).

    Not scipy: 1.6× faster than ``M @ from_euler(axis).as_matrix()``.
    """
    c, s = np.cos(angle)[:, None], np.sin(angle)[:, None]
    a, b = (axis + 1) % 3, (axis + 2) % 3
    out = m.copy()
    out[:, :, a] = c * m[:, :, a] + s * m[:, :, b]
    out[:, :, b] = c * m[:, :, b] - s * m[:, :, a]
    return out


# --------------------------------------------------------------------------------------------
# quaternions


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """``xyzw`` quaternions (…,4) → (…,3,3).

    Not scipy: ``from_quat(q).as_matrix()`` is 2.7× faster (1.2× at 300) but normalises each
    quaternion first, which changes a cleaned motion (walker_back_side ``paths/line.amc``, checked).
    """
    x, y, z, w = (q[..., i] for i in range(4))
    out = np.empty(q.shape[:-1] + (3, 3))
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    out[..., 0, 0] = 1 - 2 * (yy + zz)
    out[..., 0, 1] = 2 * (xy - wz)
    out[..., 0, 2] = 2 * (xz + wy)
    out[..., 1, 0] = 2 * (xy + wz)
    out[..., 1, 1] = 1 - 2 * (xx + zz)
    out[..., 1, 2] = 2 * (yz - wx)
    out[..., 2, 0] = 2 * (xz - wy)
    out[..., 2, 1] = 2 * (yz + wx)
    out[..., 2, 2] = 1 - 2 * (xx + yy)
    return out


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of ``xyzw`` quaternions, broadcast over leading axes (``a`` applied
    last).

    Not scipy: 13× faster than composing ``Rotation`` objects (5× at 300).
    """
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ],
        axis=-1,
    )


def slerp(q0: np.ndarray, q1: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Spherical interpolation of unit quaternions, vectorised over any leading axes.

    ``q`` and ``−q`` are the same rotation, so ``q1`` is flipped onto ``q0``'s hemisphere first
    (shortest arc). Nearly equal rotations fall back to a normalised lerp (no 0/0).
    ``t`` broadcasts against ``q0[..., 0]``.

    Not scipy: 17× faster than ``r0 * from_rotvec((r0⁻¹ r1).as_rotvec() · t)``, as ``Slerp`` does
    (5× at 300, a 10×31 blend window; earlier: a 100k-frame assembly 2.2 s with scipy, 0.83 s).
    """
    q0 = np.asarray(q0, dtype=float)
    q1 = np.asarray(q1, dtype=float)
    t = np.asarray(t, dtype=float)
    dot = np.sum(q0 * q1, axis=-1)
    q1 = np.where((dot < 0)[..., None], -q1, q1)
    dot = np.clip(np.abs(dot), 0.0, 1.0)
    omega = np.arccos(dot)
    so = np.sin(omega)
    tiny = so < 1e-9
    safe = np.where(tiny, 1.0, so)
    s0 = np.where(tiny, 1.0 - t, np.sin((1.0 - t) * omega) / safe)
    s1 = np.where(tiny, t, np.sin(t * omega) / safe)
    out = s0[..., None] * q0 + s1[..., None] * q1
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


def yaw_in_root_frame(angle: float, c_root: np.ndarray) -> np.ndarray:
    """Quaternion of ``Cᵀ · R_y(angle) · C``: the same turn about the world's Y axis seen in the
    root's axis frame, i.e. about ``Cᵀ ŷ`` (so ``G' = R_y G`` ⇔ ``M' = q ⊗ M``).

    Not scipy: 3.5× faster per call (one per transition) than ``from_rotvec(angle · Cᵀ ŷ)``.
    """
    axis = c_root.T @ np.array([0.0, 1.0, 0.0])
    return np.append(np.sin(angle / 2) * axis, np.cos(angle / 2))


# --------------------------------------------------------------------------------------------
# matrices applied


def in_rest_axes(c: np.ndarray, m: np.ndarray) -> np.ndarray:
    """``C·M·Cᵀ`` over (K,3,3) for one constant ``C`` (a bone's ASF axes): its local rotation
    in the parent's rest frame. ``M·Cᵀ`` as one (3K,3)·(3,3) product: 2.3× faster than the two
    batched products (one BLAS thread, 7,000 frames).

    Not scipy: 17× faster than composing ``from_matrix`` objects (which re-orthonormalise).
    """
    if np.array_equal(c, np.eye(3)):
        return m
    return np.matmul(c, (m.reshape(-1, 3) @ c.T).reshape(m.shape))


def rotate(g: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``G·v`` for rotations (K,3,3) and one vector (3,) (as one matrix–vector product: 2.6–5×
    faster than ``einsum``).

    Not scipy: 62× faster than ``from_matrix(G).apply(v)``.
    """
    return g.reshape(-1, 3) @ v if g.ndim == 2 else (g.reshape(-1, 3) @ v).reshape(g.shape[:-1])


def rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(K,3,3) smallest rotations taking unit vectors ``a`` onto ``b`` (never antiparallel here:
    corrections are small): about ``a × b`` by the angle between them.

    Scipy (``from_rotvec``): the hand-written ``I + [v]× + (v vᵀ − |v|² I)/(1 + c)`` was not
    faster (1.3× slower at 10⁵, 1.2× faster at 300), and scipy leaves every output unchanged
    (checked).
    """
    v = np.cross(a, b)
    s = np.linalg.norm(v, axis=-1, keepdims=True)
    angle = np.arctan2(s, np.sum(a * b, axis=-1, keepdims=True))
    rotvec = v / np.where(s > 0, s, 1.0) * angle
    return Rotation.from_rotvec(rotvec.reshape(-1, 3)).as_matrix().reshape(v.shape[:-1] + (3, 3))


def root_facing(g_root: np.ndarray) -> np.ndarray:
    """Facing about Y of global root rotations (…,3,3): ``θ = atan2(R[0,2], R[2,2])``.

    Not scipy: 30× faster than ``from_matrix(G).as_euler("YXZ")[:, 0]``.
    """
    return np.arctan2(g_root[..., 0, 2], g_root[..., 2, 2])


# --------------------------------------------------------------------------------------------
# Euler angles (AMC dofs) back from rotations


def full_sequence(seq: str) -> tuple[str, list[int]]:
    """A 1–3 axis dof sequence as three Euler axes (missing ones inserted where they read as zero)
    and which of the three angles the dofs are."""
    if len(seq) == 3:
        return seq, [0, 1, 2]
    if len(seq) == 2:
        missing = ({"x", "y", "z"} - set(seq)).pop()
        return seq[0] + missing + seq[1], [0, 2]
    return seq + _OTHER[seq], [0]


def euler_angles(m: np.ndarray, seq: str) -> np.ndarray:
    """(K,3,3) → (K, len(seq)) extrinsic angles for ``seq`` (``M = R_last ⋯ R_first``); for 1 or 2
    axes the missing ones are assumed zero and sit where ``quats_to_angles`` puts them.
    Closed form (Tait–Bryan, any axis order).

    Not scipy: 8× faster than ``from_matrix(M).as_euler`` (which re-orthonormalises each matrix).
    """
    full, take = full_sequence(seq)
    i, j, k = (AXIS_INDEX[c] for c in full)
    s = 1.0 if (i, j, k) in ((0, 1, 2), (1, 2, 0), (2, 0, 1)) else -1.0
    out = np.stack(
        [
            np.arctan2(s * m[:, k, j], m[:, k, k]),
            np.arcsin(np.clip(-s * m[:, k, i], -1.0, 1.0)),
            np.arctan2(s * m[:, j, i], m[:, i, i]),
        ],
        axis=1,
    )
    return out[:, take]


def euler_quats(seq: str, angles: np.ndarray) -> np.ndarray:
    """``xyzw`` quaternions (K,4) of extrinsic rotations ``seq`` (first axis first), exactly the
    matrices ``euler_matrices`` builds (a product of axis half-angle quaternions,
    each applied as its two-term Hamilton product).

    Not scipy: 14× faster than ``from_euler(seq).as_quat()``, with the very same bits.
    """
    q = np.zeros((angles.shape[0], 4))
    q[:, 3] = 1.0
    for n, axis in enumerate(seq):
        s, c = np.sin(0.5 * angles[:, n]), np.cos(0.5 * angles[:, n])
        i = AXIS_INDEX[axis]
        j, k = (i + 1) % 3, (i + 2) % 3
        if n == 0:
            q[:, i], q[:, 3] = s, c
            continue
        r = np.empty_like(q)
        r[:, i] = c * q[:, i] + s * q[:, 3]
        r[:, j] = c * q[:, j] - s * q[:, k]
        r[:, k] = c * q[:, k] + s * q[:, j]
        r[:, 3] = c * q[:, 3] - s * q[:, i]
        q = r
    return q


def quats_to_angles(
    quats: np.ndarray, seq: str, degrees: bool = True, unwrap: Unwrap | None = None
) -> np.ndarray:
    """Quaternions (F,4) → angles (F, len(seq)) for an extrinsic dof sequence of 1–3 axes,
    unwrapped over frames (``unwrap``: carried state, for consecutive chunks of one motion).

    Scipy inside (``as_euler``); this adds the dof sequence's missing axes and the unwrapping.
    """
    full, take = full_sequence(seq)
    rot = Rotation.from_quat(quats)
    ang = rot.as_euler(full, degrees=False)[:, take]
    ang = (unwrap or Unwrap())(ang)
    return np.degrees(ang) if degrees else ang


class Unwrap:
    """``np.unwrap(p, axis=0)`` fed in consecutive chunks along axis 0, bit for bit the same as
    one call on the whole (numpy's steps, with the last raw value and the running correction
    carried; the running sum stays sequential, as numpy's ``cumsum`` is).

    Not scipy: no counterpart (numpy's ``np.unwrap``, made resumable).
    """

    def __init__(self) -> None:
        self.last: np.ndarray | None = None  # last raw value of the previous chunk
        self.correction: np.ndarray | None = None  # cumulative correction at that value

    def __call__(self, p: np.ndarray) -> np.ndarray:
        p = np.asarray(p, dtype=float)
        if p.shape[0] == 0:
            return p.copy()
        full = p if self.last is None else np.concatenate([self.last[None], p])
        dd = np.diff(full, axis=0)
        ddmod = np.mod(dd - -np.pi, 2 * np.pi) + -np.pi
        np.copyto(ddmod, np.pi, where=(ddmod == -np.pi) & (dd > 0))
        ph = ddmod - dd
        np.copyto(ph, 0, where=abs(dd) < np.pi)
        up = np.array(p, copy=True)
        if self.last is None:
            c = ph.cumsum(axis=0)
            up[1:] = p[1:] + c
            self.correction = c[-1] if c.shape[0] else np.zeros(p.shape[1:])
        else:
            c = np.concatenate([self.correction[None], ph]).cumsum(axis=0)[1:]
            up[:] = p + c
            self.correction = c[-1]
        self.last = p[-1].copy()
        return up


# --------------------------------------------------------------------------------------------
# vector and angle helpers


def unit(v: np.ndarray) -> np.ndarray:
    """Vectors (…,3) scaled to length 1, a zero vector kept zero (not scipy: no counterpart)."""
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0, n, 1.0)


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Angles (radians) wrapped into [−π, π) (not scipy: no counterpart)."""
    return (a + np.pi) % (2 * np.pi) - np.pi
