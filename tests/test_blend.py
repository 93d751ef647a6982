"""Alignment and blending (docs/design.md §1.5–1.6) against hand-computed values and rotation
identities."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from mgpipe.motion.blend import (
    GroundTransform,
    align,
    blend,
    blend_weights,
    decay_quintic,
    inertialize,
    root_global,
)
from mgpipe.motion.rotations import quat_mul, root_facing, rot_y, slerp

RNG = np.random.default_rng(7)


def _angle_between(q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
    return (Rotation.from_quat(q0).inv() * Rotation.from_quat(q1)).magnitude()


def test_blend_weights_formula_and_shape():
    w = blend_weights(10)
    i = np.arange(10)
    np.testing.assert_allclose(w, 0.5 * np.sin(i * np.pi / 9 - np.pi / 2) + 0.5, atol=1e-15)
    assert w[0] == 0.0 and w[-1] == 1.0
    assert np.all(np.diff(w) > 0)
    np.testing.assert_allclose(w + w[::-1], 1.0, atol=1e-15)  # symmetric S-curve
    assert blend_weights(2).tolist() == [0.0, 1.0]
    assert blend_weights(1).tolist() == [1.0]
    with pytest.raises(ValueError):
        blend_weights(0)


def test_rot_y_turns_z_towards_x():
    np.testing.assert_allclose(rot_y(np.pi / 2) @ [0, 0, 1], [1, 0, 0], atol=1e-15)
    np.testing.assert_allclose(rot_y(0.3), Rotation.from_euler("y", 0.3).as_matrix(), atol=1e-15)


def test_facing_angle_adds_a_yaw():
    g = Rotation.random(50, random_state=1).as_matrix()
    a = RNG.uniform(-np.pi, np.pi, 50)
    d = root_facing(rot_y(a) @ g) - root_facing(g)
    np.testing.assert_allclose(np.angle(np.exp(1j * (d - a))), 0, atol=1e-12)
    assert root_facing(np.eye(3)) == 0.0
    np.testing.assert_allclose(root_facing(rot_y(1.0)), 1.0, atol=1e-15)


def test_quat_mul_matches_scipy():
    a, b = Rotation.random(20, random_state=2), Rotation.random(20, random_state=3)
    got = Rotation.from_quat(quat_mul(a.as_quat(), b.as_quat()))
    assert np.allclose((got.inv() * (a * b)).magnitude(), 0, atol=1e-12)


def test_slerp_is_geodesic_with_constant_speed():
    q0 = Rotation.random(30, random_state=4).as_quat()
    q1 = Rotation.random(30, random_state=5).as_quat()
    total = _angle_between(q0, q1)
    for t in (0.0, 0.25, 0.5, 0.9, 1.0):
        qt = slerp(q0, q1, np.full(30, t))
        np.testing.assert_allclose(np.linalg.norm(qt, axis=1), 1, atol=1e-12)
        np.testing.assert_allclose(_angle_between(q0, qt), t * total, atol=1e-9)
        np.testing.assert_allclose(_angle_between(qt, q1), (1 - t) * total, atol=1e-9)


def test_slerp_takes_the_short_way_for_antipodal_signs():
    """q and −q are one rotation: slerp must not swing the long way round."""
    q0 = Rotation.from_euler("z", 10, degrees=True).as_quat()
    q1 = -Rotation.from_euler("z", 30, degrees=True).as_quat()
    mid = Rotation.from_quat(slerp(q0, q1, 0.5))
    np.testing.assert_allclose(mid.as_euler("xyz", degrees=True), [0, 0, 20], atol=1e-9)


def test_slerp_of_equal_rotations_is_finite_and_exact_at_ends():
    q = Rotation.random(5, random_state=6).as_quat()
    out = slerp(q, q, np.linspace(0, 1, 5))
    assert np.isfinite(out).all()
    np.testing.assert_allclose(_angle_between(q, out), 0, atol=1e-7)
    q1 = Rotation.random(5, random_state=8).as_quat()
    np.testing.assert_allclose(slerp(q, q1, 0.0), q, atol=1e-15)


def test_slerp_broadcasts_over_frames_and_joints():
    q0 = Rotation.random(12, random_state=9).as_quat().reshape(4, 3, 4)
    q1 = Rotation.random(12, random_state=10).as_quat().reshape(4, 3, 4)
    t = np.linspace(0, 1, 4)[:, None]
    out = slerp(q0, q1, t)
    assert out.shape == (4, 3, 4)
    for f in range(4):
        for j in range(3):
            ref = Rotation.from_quat([q0[f, j], q1[f, j]])
            want = Slerp([0, 1], ref)([t[f, 0]])
            assert _angle_between(out[f, j][None], want.as_quat())[0] < 1e-9


def test_identity_transform_returns_the_source_bits():
    t = RNG.normal(size=(6, 3))
    q = Rotation.random(6, random_state=11).as_quat()
    t2, q2 = GroundTransform().apply(t, q, np.eye(3))
    assert t2 is t and q2 is q


def test_transform_by_hand():
    """90° about Y, origin (1, 2) → target (10, 20): (x, z) − origin rotated, height kept."""
    tf = GroundTransform(angle=np.pi / 2, origin=(1.0, 2.0), target=(10.0, 20.0))
    t = np.array([[1.0, 5.0, 2.0], [2.0, 6.0, 2.0], [1.0, 7.0, 3.0]])
    q = Rotation.identity(3).as_quat()
    t2, q2 = tf.apply(t, q, np.eye(3))
    # R_y(90°): (x, z) → (z, −x)
    np.testing.assert_allclose(t2, [[10, 5, 20], [10, 6, 19], [11, 7, 20]], atol=1e-12)
    np.testing.assert_allclose(
        Rotation.from_quat(q2).as_matrix(), np.broadcast_to(rot_y(np.pi / 2), (3, 3, 3)), atol=1e-12
    )


@pytest.mark.parametrize("c_euler", [(0, 0, 0), (10, -25, 40)])
def test_align_puts_first_frame_on_target_facing_and_ground_point(c_euler):
    """With any root axis C: the aligned first frame has the destination's facing and (x, z)."""
    c = Rotation.from_euler("xyz", c_euler, degrees=True).as_matrix()
    src_t = RNG.normal(size=(8, 3)) * 10
    src_q = Rotation.random(8, random_state=12).as_quat()
    dst_t = np.array([3.0, 99.0, -4.0])
    dst_q = Rotation.random(random_state=13).as_quat()
    tf = align(src_t[0], src_q[0], dst_t, dst_q, c)
    t2, q2 = tf.apply(src_t, src_q, c)
    np.testing.assert_allclose(t2[0, [0, 2]], dst_t[[0, 2]], atol=1e-12)
    np.testing.assert_allclose(t2[:, 1], src_t[:, 1])  # height as captured
    g_src, g_new = root_global(src_q, c), root_global(q2, c)
    np.testing.assert_allclose(
        root_facing(g_new[0]), root_facing(root_global(dst_q, c)), atol=1e-12
    )
    # every frame: G' = R_y(angle) G, and ground distances to the first frame are kept
    np.testing.assert_allclose(g_new, rot_y(tf.angle) @ g_src, atol=1e-12)
    np.testing.assert_allclose(
        np.linalg.norm(t2[:, [0, 2]] - t2[0, [0, 2]], axis=1),
        np.linalg.norm(src_t[:, [0, 2]] - src_t[0, [0, 2]], axis=1),
        atol=1e-12,
    )


def test_blend_endpoints_and_root_lerp():
    nb, j = 5, 3
    at, bt = RNG.normal(size=(nb, 3)), RNG.normal(size=(nb, 3))
    aq = Rotation.random(nb * j, random_state=14).as_quat().reshape(nb, j, 4)
    bq = Rotation.random(nb * j, random_state=15).as_quat().reshape(nb, j, 4)
    w = blend_weights(nb)
    t, q = blend(at, aq, bt, bq, w)
    np.testing.assert_allclose(t[0], at[0])
    np.testing.assert_allclose(t[-1], bt[-1])
    np.testing.assert_allclose(t[2], 0.5 * (at[2] + bt[2]), atol=1e-15)  # w = ½ at the middle
    assert _angle_between(q[0], aq[0]).max() < 1e-12
    assert _angle_between(q[-1], bq[-1]).max() < 1e-12
    half = _angle_between(aq[2], q[2]) - _angle_between(q[2], bq[2])
    np.testing.assert_allclose(half, 0, atol=1e-9)


def test_root_frame_yaw_matches_scipy():
    from mgpipe.motion.rotations import yaw_in_root_frame

    c = Rotation.from_euler("xyz", [10, -20, 30], degrees=True).as_matrix()
    q = yaw_in_root_frame(0.7, c)
    np.testing.assert_allclose(Rotation.from_quat(q).as_matrix(), c.T @ rot_y(0.7) @ c, atol=1e-12)


# ---- inertialization ----------------------------------------------------------------------------


def test_decay_quintic_starts_with_the_offset_and_its_velocity_and_ends_at_rest():
    nb = 41  # fine steps: the discrete differences approach the derivatives
    x0, v0 = np.array([2.0, -1.0]), np.array([0.05, 0.1])
    x = decay_quintic(x0, v0, nb)
    assert x.shape == (nb, 2)
    assert np.array_equal(x[0], x0) and np.array_equal(x[-1], np.zeros(2))
    assert np.allclose(x[1] - x[0], v0, atol=0.01)  # (x(1) − x(0)) = v0 + O(1/T²) per frame
    # zero velocity and acceleration at the end: the last step is x'''(T)/6 = 10·x0/T³ + 4·v0/T²
    # (a linear decay's would be x0/T = 0.05)
    t1 = nb - 1
    assert np.all(np.abs(x[-1] - x[-2]) <= 1.1 * (10 * np.abs(x0) / t1**3 + 4 * np.abs(v0) / t1**2))
    assert np.array_equal(decay_quintic(np.zeros(3), np.zeros(3), 7), np.zeros((7, 3)))


def test_inertialize_switches_at_the_first_frame_and_lands_on_the_incoming_motion():
    nb, j = 10, 4
    rng = np.random.default_rng(3)
    qa = Rotation.random(nb * j, random_state=1).as_quat().reshape(nb, j, 4)
    # the incoming motion: the outgoing one turned by a small offset, so the offset is known
    off = Rotation.from_rotvec(rng.normal(scale=0.2, size=(j, 3)))
    qb = np.stack(
        [(off.inv() * Rotation.from_quat(qa[k])).as_quat() for k in range(nb)]
    )  # b_k = off⁻¹ ⊗ a_k: a constant offset (zero offset velocity)
    ta = rng.normal(size=(nb, 3))
    tb = ta + [0.0, 0.05, 0.0]
    t, q = inertialize(ta, qa, tb, qb)
    assert np.allclose(t[0], ta[0]) and np.array_equal(t[-1], tb[-1])
    same = np.abs(np.sum(q[0] * qa[0], axis=-1))
    assert np.allclose(same, 1.0)  # frame 0 is the outgoing pose
    assert np.array_equal(q[-1], qb[-1])  # the last is the incoming one
    # the offset shrinks monotonically (a constant offset, no velocity to carry)
    angle = [
        (Rotation.from_quat(q[k]) * Rotation.from_quat(qb[k]).inv()).magnitude().max()
        for k in range(nb)
    ]
    assert all(a >= b - 1e-12 for a, b in zip(angle, angle[1:]))
    assert angle[0] == pytest.approx(off.magnitude().max())
