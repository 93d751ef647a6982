"""BVH export: BVH forward kinematics of the written file reproduces our joint positions."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import dataset_file
from scipy.spatial.transform import Rotation

from mgpipe.cli.main import main
from mgpipe.io.amc import parse_amc
from mgpipe.io.asf import parse_asf
from mgpipe.io.bvh import read_bvh
from mgpipe.io.bvhwrite import write_bvh
from mgpipe.io.store import convert
from mgpipe.motion.kinematics import Rig, forward_kinematics, motion_to_pose


def bone_end_columns(rig: Rig, bvh) -> list[int]:
    """BVH joint holding each ASF joint's position: the root itself; for a bone its end, i.e. its
    first child's BVH joint, or its End Site for a leaf."""
    cols = [bvh.names.index(rig.names[0])]
    for j in range(1, rig.n_joints):
        kids = np.flatnonzero(rig.parents == j)
        cols.append(bvh.names.index(rig.names[kids[0]] if kids.size else rig.names[j] + "_End"))
    return cols


def bvh_error(tmp_path, skel, root_t, local) -> float:
    rig = Rig.from_skeleton(skel)
    out = tmp_path / "x.bvh"
    write_bvh(out, skel, root_t, local, fps=120.0)
    b = read_bvh(out)
    ours = forward_kinematics(rig, root_t, local)[0]
    return float(np.abs(b.positions()[:, bone_end_columns(rig, b)] - ours).max())


def test_tiny_random_poses(tmp_path, tiny_asf):
    skel = parse_asf(tiny_asf)
    rig = Rig.from_skeleton(skel)
    n = 50
    rng = np.random.default_rng(0)
    local = Rotation.random(n * rig.n_joints, random_state=1).as_quat().reshape(n, rig.n_joints, 4)
    local[:, [j for j, d in enumerate(rig.rot_dofs) if not d]] = [0, 0, 0, 1]
    assert bvh_error(tmp_path, skel, rng.normal(size=(n, 3)) * 20, local) < 1e-4


def test_rest_pose_is_the_asf_rest_pose(tmp_path, tiny_asf):
    skel = parse_asf(tiny_asf)
    rig = Rig.from_skeleton(skel)
    local = np.zeros((1, rig.n_joints, 4))
    local[..., 3] = 1
    write_bvh(tmp_path / "rest.bvh", skel, np.zeros((1, 3)), local, fps=120)
    b = read_bvh(tmp_path / "rest.bvh")
    np.testing.assert_allclose(b.motion, 0, atol=1e-12)
    pos = b.positions()[0, bone_end_columns(rig, b)]
    # bone ends at rest: sums of direction·length down the chain (hip 2 right, thigh/shin 7 down)
    np.testing.assert_allclose(pos, [[0, 0, 0], [2, 0, 0], [2, -7, 0], [2, -14, 0]], atol=1e-6)
    text = (tmp_path / "rest.bvh").read_text()
    assert text.count("JOINT") == rig.n_joints - 1 and text.count("End Site") == 1
    assert "Frames: 1" in text and "Frame Time: 0.00833333" in text


@pytest.mark.parametrize(
    "folder, asf, amc",
    [
        ("walk", "16.asf", "16_17.amc"),
        ("walker_fwd3", "walker.ASF", "walk_fwd_circle.AMC"),
        ("cmu_multi_subject/01", "01.asf", "01_01.amc"),
    ],
)
def test_real_clips(tmp_path, folder, asf, amc):
    skel = parse_asf(dataset_file(folder, asf))
    m = parse_amc(dataset_file(folder, amc), skel)
    m.channels, m.frame_numbers = m.channels[:800], m.frame_numbers[:800]
    t, q = motion_to_pose(skel, m)
    err = bvh_error(tmp_path, skel, t, q)
    assert err < 1e-3, err


@pytest.mark.parametrize(
    "folder, asf, amc",
    [("walk", "16.asf", "16_19.amc"), ("walker_fwd3", "walker.ASF", "walk_fwd_curve2.AMC")],
)
def test_wrong_channel_order_is_detected(tmp_path, folder, asf, amc):
    """Negative control: reading our ZXY angles as XYZ breaks the match."""
    skel = parse_asf(dataset_file(folder, asf))
    m = parse_amc(dataset_file(folder, amc), skel)
    m.channels, m.frame_numbers = m.channels[:200], m.frame_numbers[:200]
    t, q = motion_to_pose(skel, m)
    rig = Rig.from_skeleton(skel)
    write_bvh(tmp_path / "a.bvh", skel, t, q, fps=120)
    bad = tmp_path / "bad.bvh"
    bad.write_text(
        (tmp_path / "a.bvh")
        .read_text()
        .replace("Zrotation Xrotation Yrotation", "Xrotation Yrotation Zrotation")
    )
    b = read_bvh(bad)
    ours = forward_kinematics(rig, t, q)[0]
    assert np.abs(b.positions()[:, bone_end_columns(rig, b)] - ours).max() > 0.5


@pytest.mark.parametrize(
    "folder, asf, amc, frames",
    [
        ("walk", "16.asf", "16_11.amc", 534),
        ("walker_fwd3", "walker.ASF", "walk_fwd_curve1.AMC", 4960),
    ],
)
@pytest.mark.slow
def test_cli_export_bvh(tmp_path, folder, asf, amc, frames):
    clip = tmp_path / "c.h5"
    convert(dataset_file(folder, asf), dataset_file(folder, amc), clip)
    assert main(["export", str(clip), "-o", str(tmp_path / "c.bvh")]) == 0  # by extension
    b = read_bvh(tmp_path / "c.bvh")
    assert b.motion.shape[0] == frames
    assert abs(b.frame_time - 1 / 120) < 1e-8
    from mgpipe.io.store import read_clip

    c = read_clip(clip)
    rig = Rig.from_skeleton(c.skeleton)
    err = np.abs(b.positions()[:, bone_end_columns(rig, b)] - c.positions).max()
    assert err < 1e-3, err


@pytest.mark.parametrize("fps", [120.0, 60.0, 30.0, 25.0, 24.0])
def test_frame_time_reads_back_as_the_frame_rate(tmp_path, tiny_asf, fps):
    """Importers compute fps = 1 / Frame Time: 0.00833333 gave 120.000048, so the written time must
    read back as 1/fps exactly (1/120 s: at least 0.008333333)."""
    skel = parse_asf(tiny_asf)
    rig = Rig.from_skeleton(skel)
    local = np.zeros((2, rig.n_joints, 4))
    local[..., 3] = 1
    out = tmp_path / "t.bvh"
    write_bvh(out, skel, np.zeros((2, 3)), local, fps=fps)
    line = next(ln for ln in out.read_text().splitlines() if ln.startswith("Frame Time:"))
    text = line.split(":", 1)[1].strip()
    assert 1.0 / float(text) == fps, text
    assert read_bvh(out).frame_time == 1.0 / fps
    if fps == 120.0:
        assert text.startswith("0.008333333"), text
