"""The hand-written rotation kernels (mgpipe.motion.rotations) against their scipy equivalents.

Each kernel runs on 10⁵ rotations (the size of a long clip's joint, or of a cleanup's legs) and
must equal scipy's ``Rotation`` result to 1e-12; the ratio printed is scipy's time over the
kernel's (> 1: the kernel is faster), fastest CPU time of interleaved rounds, one BLAS thread (as
the IK runs). ``yaw_in_root_frame`` makes one quaternion per transition, so it is timed per call.
``bit-identical`` says whether scipy's result has the very same bits (only then could scipy
replace the kernel without changing an output file). The last row is the hand-written
``rotation_between`` that scipy replaced (not faster, and the outputs stayed byte-identical),
kept here to show why.

Run: python benchmarks/bench_rotations.py [N]
"""

from __future__ import annotations

import sys

import numpy as np
from common import interleaved  # noqa: E402  (benchmarks/ is on sys.path when run)
from scipy.spatial.transform import Rotation as R

from mgpipe.core.blas import blas_one_thread
from mgpipe.motion import rotations as rot

TOL = 1e-12


def hand_rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The hand-written ``rotation_between`` that scipy replaced:
    ``I + [v]× + (v vᵀ − |v|² I)/(1 + c)`` with ``v = a × b``."""
    v = np.cross(a, b)
    f = 1.0 / np.maximum(1.0 + np.sum(a * b, axis=-1), 1e-12)
    out = v[..., :, None] * (v * f[..., None])[..., None, :]
    diag = 1.0 - np.sum(v * v, axis=-1) * f
    for i in range(3):
        out[..., i, i] += diag
    out[..., 0, 1] -= v[..., 2]
    out[..., 0, 2] += v[..., 1]
    out[..., 1, 0] += v[..., 2]
    out[..., 1, 2] -= v[..., 0]
    out[..., 2, 0] -= v[..., 1]
    out[..., 2, 1] += v[..., 0]
    return out


def _same_rotation(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Quaternions ``b`` with the sign of ``a`` (``q`` and ``−q`` are one rotation)."""
    return np.where((np.sum(a * b, axis=-1) < 0)[..., None], -b, b)


def cases(n: int) -> list[tuple[str, object, object, object]]:
    """(name, kernel, scipy equivalent, comparison of their results) at ``n`` rotations."""
    rng = np.random.default_rng(20260612)
    q = R.random(n, random_state=rng).as_quat()
    q1 = R.random(n, random_state=rng).as_quat()
    # joint-like angles: the middle Euler angle away from gimbal lock, as captured joints are
    ang = rng.uniform(-1.2, 1.2, (n, 3))
    a1 = ang[:, 0]
    m = rot.euler_matrices("zxy", ang)
    c = R.from_euler("xyz", [10.0, -20.0, 30.0], degrees=True).as_matrix()
    v = rng.normal(size=3)
    vs = rng.normal(size=(n, 3))
    u0 = rot.unit(rng.normal(size=(n, 3)))
    u1 = rot.unit(u0 + 0.3 * rng.normal(size=(n, 3)))  # IK corrections: never antiparallel
    t = rng.uniform(0.0, 1.0, n)
    y = np.array([0.0, 1.0, 0.0])
    yaws = rng.uniform(-np.pi, np.pi, 1000)

    def slerp_scipy() -> np.ndarray:
        r0, r1 = R.from_quat(q), R.from_quat(q1)
        return (r0 * R.from_rotvec((r0.inv() * r1).as_rotvec() * t[:, None])).as_quat()

    def as_is(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return a, b

    def signed(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return a, _same_rotation(a, b)

    def angles(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return a, a + rot.wrap_angle(b - a)

    return [
        (
            "axis_rotation",
            lambda: rot.axis_rotation("x", a1),
            lambda: R.from_euler("x", a1[:, None]).as_matrix(),
            as_is,
        ),
        (
            "euler_matrices",
            lambda: rot.euler_matrices("zxy", ang),
            lambda: R.from_euler("zxy", ang).as_matrix(),
            as_is,
        ),
        ("rot_y", lambda: rot.rot_y(a1), lambda: R.from_euler("y", a1[:, None]).as_matrix(), as_is),
        (
            "turn",
            lambda: rot.turn(vs, 0, a1),
            lambda: R.from_euler("x", a1[:, None]).apply(vs),
            as_is,
        ),
        (
            "post_turn",
            lambda: rot.post_turn(m, 0, a1),
            lambda: m @ R.from_euler("x", a1[:, None]).as_matrix(),
            as_is,
        ),
        (
            "quat_to_matrix",
            lambda: rot.quat_to_matrix(q),
            lambda: R.from_quat(q).as_matrix(),
            as_is,
        ),
        (
            "quat_mul",
            lambda: rot.quat_mul(q, q1),
            lambda: (R.from_quat(q) * R.from_quat(q1)).as_quat(),
            signed,
        ),
        ("slerp", lambda: rot.slerp(q, q1, t), slerp_scipy, signed),
        (
            "in_rest_axes",
            lambda: rot.in_rest_axes(c, m),
            lambda: (R.from_matrix(c) * R.from_matrix(m) * R.from_matrix(c).inv()).as_matrix(),
            as_is,
        ),
        ("rotate", lambda: rot.rotate(m, v), lambda: R.from_matrix(m).apply(v), as_is),
        (
            "root_facing",
            lambda: rot.root_facing(m),
            lambda: R.from_matrix(m).as_euler("YXZ")[:, 0],
            angles,
        ),
        (
            "euler_angles",
            lambda: rot.euler_angles(m, "zxy"),
            lambda: R.from_matrix(m).as_euler("zxy"),
            angles,
        ),
        (
            "euler_quats",
            lambda: rot.euler_quats("zxy", ang),
            lambda: R.from_euler("zxy", ang).as_quat(),
            signed,
        ),
        (
            "yaw_in_root_frame (per call)",
            lambda: [rot.yaw_in_root_frame(a, c) for a in yaws],
            lambda: [R.from_rotvec(a * (c.T @ y)).as_quat() for a in yaws],
            lambda a, b: (np.array(a), _same_rotation(np.array(a), np.array(b))),
        ),
        # replaced by scipy: "kernel" is the old hand-written formula, "scipy" what runs now
        (
            "rotation_between (now scipy)",
            lambda: hand_rotation_between(u0, u1),
            lambda: rot.rotation_between(u0, u1),
            as_is,
        ),
    ]


def main() -> int:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 100_000
    print(f"{'kernel':30s} {'kernel ms':>10s} {'scipy ms':>10s} {'ratio':>7s}  bit-identical")
    bad = []
    with blas_one_thread():
        for name, kernel, scipy, compare in cases(n):
            ours, theirs = compare(kernel(), scipy())
            err = float(np.max(np.abs(np.asarray(ours) - np.asarray(theirs))))
            if not err <= TOL:
                bad.append(f"{name}: differs from scipy by {err:.1e}")
            same = np.array_equal(np.asarray(ours), np.asarray(theirs))
            times = interleaved({"kernel": kernel, "scipy": scipy}, repeat=5)
            k, s = times["kernel"][1], times["scipy"][1]
            per = 1 / 1000 if "per call" in name else 1.0
            print(
                f"{name:30s} {k * 1e3 * per:10.3f} {s * 1e3 * per:10.3f} {s / k:6.1f}x  "
                f"{'yes' if same else 'no'} (max diff {err:.1e})"
            )
    assert not bad, "; ".join(bad)
    return 0


if __name__ == "__main__":
    sys.exit(main())
