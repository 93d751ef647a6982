"""Forward kinematics against an independent BVH conversion, and dof ↔ quaternion conversions."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import WALK, data_path, dataset_file
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from mgpipe.io.amc import parse_amc
from mgpipe.io.asf import parse_asf
from mgpipe.io.bvh import read_bvh
from mgpipe.motion.kinematics import (
    Rig,
    forward_kinematics,
    motion_positions,
    motion_to_pose,
    pose_to_channels,
)
from mgpipe.motion.rotations import euler_matrices, quats_to_angles

# ASF bone whose END equals the BVH joint's position (docs/design.md §4).
BVH_PAIRS = {
    "root": "Hips",
    "lhipjoint": "LeftUpLeg",
    "lfemur": "LeftLeg",
    "ltibia": "LeftFoot",
    "lfoot": "LeftToeBase",
    "ltoes": "LeftToeBase_End",
    "rhipjoint": "RightUpLeg",
    "rfemur": "RightLeg",
    "rtibia": "RightFoot",
    "rfoot": "RightToeBase",
    "rtoes": "RightToeBase_End",
    "lowerback": "Spine",
    "upperback": "Spine1",
}


def test_fk_matches_reference_bvh():
    asf = data_path("cmu_multi_subject", "01", "01.asf")
    amc = data_path("cmu_multi_subject", "01", "01_01.amc")
    bvh = read_bvh(data_path("reference", "01_01.bvh"))
    skel = parse_asf(asf)
    motion = parse_amc(amc, skel)
    rig = Rig.from_skeleton(skel)
    pos = motion_positions(skel, motion, rig)
    ref = bvh.positions()[1:]  # BVH frame 1 is a rest pose
    assert pos.shape[0] == ref.shape[0] == 2751
    errs = {
        a: np.abs(pos[:, rig.names.index(a)] - ref[:, bvh.names.index(b)]).max()
        for a, b in BVH_PAIRS.items()
    }
    assert max(errs.values()) < 1e-3, errs


def test_fk_detects_a_wrong_convention():
    """The reference test can fail: swapping the Euler order breaks the match."""
    asf = data_path("cmu_multi_subject", "01", "01.asf")
    skel = parse_asf(asf)
    motion = parse_amc(data_path("cmu_multi_subject", "01", "01_01.amc"), skel)
    bvh = read_bvh(data_path("reference", "01_01.bvh"))
    rig = Rig.from_skeleton(skel)
    wrong = Rig(rig.names, rig.parents, rig.offsets, rig.axes, [s[::-1] for s in rig.rot_dofs])
    pos = motion_positions(skel, motion, wrong)
    ref = bvh.positions()[1:]
    j = rig.names.index("ltoes")
    assert np.abs(pos[:, j] - ref[:, bvh.names.index("LeftToeBase_End")]).max() > 0.1


def test_fk_matches_a_bone_by_bone_evaluation_on_the_embedded_walk():
    """Offline counterpart of the BVH reference: FK of a real turn (16_17, every 9th frame) on
    16.asf equals the ASF rules evaluated bone by bone with plain scipy: a bone's global rotation
    is its parent's · C · M · C⁻¹ (C its axis, M its dofs' angles), its end its parent's end +
    that rotation · direction · length."""
    skel = parse_asf(WALK / "16.asf")
    motion = parse_amc(WALK / "16_17.amc", skel)
    rig = Rig.from_skeleton(skel)
    pos = motion_positions(skel, motion, rig)
    # 16.asf: root at the origin, unrotated; every dof line in x, y, z order
    assert not skel.root_orientation.any() and not skel.root_position.any()
    assert all(list(b.dof) == sorted(b.dof) for b in skel.bones.values())
    col = motion.column_index
    R = lambda seq, a: Rotation.from_euler(seq, a, degrees=True).as_matrix()  # noqa: E731
    for f in range(0, motion.n_frames, 9):
        ch = motion.channels[f]
        g = {"root": R("xyz", [ch[col["root", d]] for d in ("rx", "ry", "rz")])}
        end = {"root": np.array([ch[col["root", d]] for d in ("tx", "ty", "tz")])}
        for name in skel.joint_names[1:]:
            b, parent = skel.bones[name], skel.parents[name]
            c = R(b.axis_order.lower(), b.axis)
            m = np.eye(3)
            if b.dof:
                m = R("".join(d[1] for d in b.dof), [ch[col[name, d]] for d in b.dof])
            g[name] = g[parent] @ c @ m @ c.T
            end[name] = end[parent] + g[name] @ (b.direction * b.length)
        want = np.array([end[n] for n in rig.names])
        np.testing.assert_allclose(pos[f], want, rtol=0, atol=1e-9)


def test_fk_from_quaternions_equals_from_matrices(tiny_asf, tiny_amc):
    skel = parse_asf(tiny_asf)
    motion = parse_amc(tiny_amc, skel)
    rig = Rig.from_skeleton(skel)
    t, m = motion_to_pose(skel, motion, rig, as_matrix=True)
    _, q = motion_to_pose(skel, motion, rig)
    p1, g1 = forward_kinematics(rig, t, m)
    p2, g2 = forward_kinematics(rig, t, q)
    np.testing.assert_allclose(p1, p2, atol=1e-9)
    np.testing.assert_allclose(g1, g2, atol=1e-9)


def test_fk_by_hand(tiny_asf, tiny_amc):
    """Frame 1 of the tiny clip, computed with plain scipy, bone by bone."""
    skel = parse_asf(tiny_asf)
    motion = parse_amc(tiny_amc, skel)
    rig = Rig.from_skeleton(skel)
    pos = motion_positions(skel, motion, rig)[0]
    R = lambda seq, a: Rotation.from_euler(seq, a, degrees=True).as_matrix()  # noqa: E731
    g_root = R("xyz", [0, 90, 0])
    c = R("xyz", [0, 0, 20])
    g_hip = g_root
    g_thigh = g_hip @ c @ R("xyz", [10, 20, 30]) @ c.T
    g_shin = g_thigh @ c @ R("xz", [40, 5]) @ c.T
    p_root = np.array([1, 17, 2.0])
    p_hip = p_root + g_hip @ [2, 0, 0]
    p_thigh = p_hip + g_thigh @ [0, -7, 0]
    p_shin = p_thigh + g_shin @ [0, -7, 0]
    np.testing.assert_allclose(pos, [p_root, p_hip, p_thigh, p_shin], atol=1e-12)


@pytest.mark.parametrize("seq", ["x", "y", "z", "xz", "yz", "xy", "zx", "xyz", "zyx", "yxz"])
@settings(max_examples=40, deadline=None)
@given(data=st.data())
def test_dofs_round_trip(seq, data):
    """Rotations made from a bone's dofs convert back to the same dof values."""
    n = len(seq)
    lim = [170.0] * n
    if n == 3:
        lim[1] = 85.0  # away from gimbal lock
    angles = np.array([[data.draw(st.floats(-lo, lo)) for lo in lim] for _ in range(3)])
    q = Rotation.from_matrix(euler_matrices(seq, np.radians(angles))).as_quat()
    back = quats_to_angles(q, seq, degrees=True)
    # unwrap across the 3 samples may shift by 360; compare modulo 360
    diff = (back - angles + 180.0) % 360.0 - 180.0
    np.testing.assert_allclose(diff, 0, atol=1e-7)


@pytest.mark.parametrize(
    "folder, asf, amc",
    [("walk", "16.asf", "16_17.amc"), ("walker_fwd3", "walker.ASF", "walk_fwd_curve1.AMC")],
)
def test_pose_to_channels_reproduces_source(folder, asf, amc):
    skel = parse_asf(dataset_file(folder, asf))
    motion = parse_amc(dataset_file(folder, amc), skel)
    motion.channels = motion.channels[:600]
    motion.frame_numbers = motion.frame_numbers[:600]
    rig = Rig.from_skeleton(skel)
    t, q = motion_to_pose(skel, motion, rig)
    ch = pose_to_channels(rig, motion, t, q)
    # Same rotations ⇒ same positions, even where Euler angles differ by a turn.
    motion2 = type(motion)(**{**motion.__dict__, "channels": ch})
    np.testing.assert_allclose(
        motion_positions(skel, motion2, rig), motion_positions(skel, motion, rig), atol=1e-8
    )
    one_two = [
        k for k, b in enumerate(motion.channel_bones) if b != "root" and len(skel.bones[b].dof) < 3
    ]
    diff = (ch[:, one_two] - motion.channels[:, one_two] + 180) % 360 - 180
    assert np.abs(diff).max() < 1e-7
