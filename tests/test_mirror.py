"""Mirrored clips: FK of the mirror is the reflection of the source, exact dofs, turns swap."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import WALK, data_path
from scipy.spatial.transform import Rotation

from mgpipe.core.errors import InputError
from mgpipe.evaluate.metrics import evaluate, turns
from mgpipe.graph.build import build_graph
from mgpipe.graph.distance import compute_distances
from mgpipe.graph.graph_file import write_graph
from mgpipe.graph.segments import write_segments
from mgpipe.io.amc import parse_amc
from mgpipe.io.asf import parse_asf
from mgpipe.io.pathtable import read_path
from mgpipe.io.store import convert, read_clip
from mgpipe.motion.blend import root_global
from mgpipe.motion.kinematics import Rig, forward_kinematics, motion_to_pose
from mgpipe.motion.mirror import (
    MIRROR_SUFFIX,
    mirror_clip,
    mirror_plan,
    mirror_pose,
    mirror_residual,
    mirrored_rig,
    partner_names,
    posture_offsets,
    skeleton_asymmetry,
)
from mgpipe.motion.rotations import root_facing
from mgpipe.synth.synthesis import synthesize
from mgpipe.synth.walkgraph import load_graph
from mgpipe.synth.writer import write_outputs
from mgpipe.viz.render import read_path_table


def walk_data(*parts: str):
    """CMU subject 16: the embedded dataset (data/walk)."""
    return WALK.joinpath(*parts)


CASES = {
    "cmu16": lambda: (walk_data("16.asf"), walk_data("16_17.amc")),
    "walker": lambda: (
        data_path("walker_fwd3", "walker.ASF"),
        data_path("walker_fwd3", "walk_fwd_curve1.AMC"),
    ),
}


def pose_of(case: str):
    asf, amc = CASES[case]()
    skel = parse_asf(asf)
    motion = parse_amc(amc, skel)
    rig = Rig.from_skeleton(skel)
    t, q = motion_to_pose(skel, motion, rig)
    return skel, motion, rig, t, q


def test_partners():
    names = ["root", "lhipjoint", "lfemur", "rhipjoint", "rfemur", "lowerback", "lonely"]
    assert partner_names(names) == [
        "root",
        "rhipjoint",
        "rfemur",
        "lhipjoint",
        "lfemur",
        "lowerback",
        "lonely",
    ]


@pytest.mark.parametrize("case", sorted(CASES))
def test_plane_is_the_hips_axis(case):
    """Derived from the rest pose: the hips' left-right axis is x (to 1e-4°), and every right
    bone's axis is the mirror of its left one's, so each conjugator is a signed diagonal."""
    _, _, rig, _, _ = pose_of(case)
    plan = mirror_plan(rig)
    assert plan.snapped and plan.hip_axis_deg < 1e-4
    np.testing.assert_array_equal(plan.normal, [1.0, 0.0, 0.0])
    assert plan.exact.all()
    diag = np.abs(plan.conjugators[:, [0, 1, 2], [0, 1, 2]])
    assert np.all(diag == 1.0)


def test_plane_follows_a_turned_skeleton():
    """A skeleton whose rest pose faces 30° off +z: the plane turns with it (not the ASF's x),
    and the mirror on the reflected rig is still exact."""
    _, _, rig, t, q = pose_of("cmu16")
    ry = Rotation.from_euler("y", 30, degrees=True).as_matrix()
    turned = dataclasses.replace(rig, offsets=rig.offsets @ ry.T, axes=ry @ rig.axes)
    plan = mirror_plan(turned)
    assert not plan.snapped
    np.testing.assert_allclose(plan.normal, ry @ [1.0, 0.0, 0.0], atol=1e-5)
    t2, q2, loss = mirror_pose(plan, turned, t, q)
    p = forward_kinematics(turned, t, q, rotations=False)[0]
    p2 = forward_kinematics(mirrored_rig(turned, plan), t2, q2, rotations=False)[0]
    # the hip axis is 4e-5° off x in 16.asf, so 1- and 2-dof bones lose that much here
    assert loss.max() < 1e-3
    assert mirror_residual(plan, turned, p, p2).max() < 1e-3


@pytest.mark.parametrize("case", sorted(CASES))
def test_mirror_fk_is_the_reflection(case):
    """On the reflected skeleton every mirrored joint is the reflection of its source joint to
    1e-6 units; nothing is lost projecting 1- and 2-dof bones; mirroring twice is the identity."""
    skel, _, rig, t, q = pose_of(case)
    plan = mirror_plan(rig)
    t2, q2, loss = mirror_pose(plan, rig, t, q)
    assert loss.max() < 1e-9
    p = forward_kinematics(rig, t, q, rotations=False)[0]
    p2 = forward_kinematics(mirrored_rig(rig, plan), t2, q2, rotations=False)[0]
    err = mirror_residual(plan, rig, p, p2)
    assert err.max() < 1e-6, err.max()
    # the same pose on the source rig is off by the skeleton's own asymmetry (cm, not µm)
    same = mirror_residual(plan, rig, p, forward_kinematics(rig, t2, q2, rotations=False)[0])
    assert same.max() * skel.meters_per_unit > 0.005
    t3, q3, _ = mirror_pose(plan, rig, t2, q2)
    np.testing.assert_allclose(t3, t, atol=1e-12)
    np.testing.assert_allclose(np.abs(np.sum(q3 * q, axis=-1)), 1.0, atol=1e-12)


def test_mirror_detects_a_wrong_reflection():
    """The FK check can fail: mirroring without swapping the bones is not a reflection."""
    _, _, rig, t, q = pose_of("cmu16")
    plan = mirror_plan(rig)
    wrong = dataclasses.replace(plan, partner=np.arange(rig.n_joints))
    t2, q2, _ = mirror_pose(wrong, rig, t, q)
    p = forward_kinematics(rig, t, q, rotations=False)[0]
    p2 = forward_kinematics(mirrored_rig(rig, plan), t2, q2, rotations=False)[0]
    assert mirror_residual(plan, rig, p, p2).max() > 1.0


@pytest.mark.parametrize("case", sorted(CASES))
def test_one_and_two_dof_bones_stay_exact(case, tmp_path):
    """A mirrored clip's channels: each bone's values are its partner's, rx kept and ry, rz
    negated (mirror across x), for 1-, 2- and 3-dof bones alike."""
    asf, amc = CASES[case]()
    convert(asf, amc, tmp_path / "c.h5")
    clip = read_clip(tmp_path / "c.h5")
    m = mirror_clip(clip)
    assert m.name == clip.name + MIRROR_SUFFIX
    src, dst = clip.motion, m.motion
    assert dst.channel_bones == src.channel_bones and dst.channel_dofs == src.channel_dofs
    cols = src.column_index
    partner = dict(zip(clip.joint_names, partner_names(clip.joint_names)))
    checked = 0
    for (bone, dof), k in cols.items():
        if bone == "root" or not dof.startswith("r"):
            continue
        want = src.channels[:, cols[(partner[bone], dof)]] * (1.0 if dof == "rx" else -1.0)
        diff = (dst.channels[:, k] - want + 180.0) % 360.0 - 180.0
        assert np.abs(diff).max() < 1e-9, (bone, dof)
        checked += clip.skeleton.dof_count(bone) < 3
    assert checked > 10  # the 1- and 2-dof bones are among them
    np.testing.assert_allclose(m.root_translation[:, 0], -clip.root_translation[:, 0])
    np.testing.assert_allclose(m.root_translation[:, 1:], clip.root_translation[:, 1:])


def test_symmetric_skeleton_mirrors_in_place():
    """Where left and right bones are exact mirrors the reflected rig is the rig itself, so the
    mirrored clip on its own skeleton is the exact reflection."""
    _, _, rig, t, q = pose_of("cmu16")
    plan = mirror_plan(rig)
    off = rig.offsets.copy()
    for j, k in enumerate(plan.partner.tolist()):
        if rig.names[j][0] == "l" and k != j:
            off[k] = plan.reflection @ off[j]
        elif k == j:
            off[j, 0] = 0.0
    sym = dataclasses.replace(rig, offsets=off)
    np.testing.assert_allclose(mirrored_rig(sym, plan).offsets, sym.offsets, atol=1e-15)
    t2, q2, _ = mirror_pose(plan, sym, t, q)
    p = forward_kinematics(sym, t, q, rotations=False)[0]
    p2 = forward_kinematics(sym, t2, q2, rotations=False)[0]
    assert mirror_residual(plan, sym, p, p2).max() < 1e-6


def test_asymmetry_is_reported():
    skel = parse_asf(walk_data("16.asf"))
    a = skeleton_asymmetry(skel)
    assert {"lfemur", "lfoot", "lclavicle", "thorax"} <= set(a) and "rfemur" not in a
    assert a["lfemur"]["direction_deg"] < 1e-9  # femurs mirror; their lengths differ
    assert abs(a["lfemur"]["length_ratio"] - 7.12417 / 7.03466) < 1e-3
    assert a["lfoot"]["direction_deg"] > 1.0


def test_mirror_refuses_unmatched_partners():
    _, _, rig, _, _ = pose_of("cmu16")
    dofs = list(rig.rot_dofs)
    dofs[rig.names.index("rfoot")] = "xyz"
    with pytest.raises(InputError, match="'lfoot' and 'rfoot'"):
        mirror_plan(dataclasses.replace(rig, rot_dofs=dofs))


def test_turns_swap_when_mirrored():
    """16_17 turns 90° left; its mirror turns as much right (and the sway cancels in both)."""
    _, _, rig, t, q = pose_of("cmu16")
    plan = mirror_plan(rig)
    _, q2, _ = mirror_pose(plan, rig, t, q)
    left, right = turns(root_facing(root_global(q[:, 0], rig.axes[0])), 120.0)
    left2, right2 = turns(root_facing(root_global(q2[:, 0], rig.axes[0])), 120.0)
    assert 80 < left < 110 and right < 10
    assert (left2, right2) == pytest.approx((right, left), abs=1e-6)


def test_turns_of_a_known_heading():
    fps = 120.0
    t = np.arange(1200) / fps
    steady = np.radians(9.0) * t  # 90° left over 10 s
    sway = np.radians(5.0) * np.sin(2 * np.pi * t)  # a 1 s gait cycle
    left, right = turns(steady + sway, fps)
    assert left == pytest.approx(90.0, abs=1.0) and right < 0.5
    left, right = turns(-steady, fps)
    assert right == pytest.approx(90.0, abs=0.5) and left == 0.0


def test_segments_mirror_to_path_and_metrics(tmp_path):
    """segment --mirror: each clip then its mirror; the walk's path.tsv names subject and mirror;
    the readers (synthesis, render) accept it; sources' turns balance."""
    clips = []
    for c in ("16_17", "16_19", "16_15"):
        convert(walk_data("16.asf"), walk_data(f"{c}.amc"), tmp_path / f"{c}.h5")
        clips.append(tmp_path / f"{c}.h5")
    plain = write_segments(tmp_path / "plain.h5", clips, 30, 10)
    seg = write_segments(tmp_path / "seg.h5", clips, 30, 10, mirror=True)
    assert seg.clip_names == ["16_17", "16_19", "16_15"] + [
        f"16_{k}{MIRROR_SUFFIX}" for k in (17, 19, 15)
    ]
    assert seg.clip_mirrored.tolist() == [False] * 3 + [True] * 3
    assert seg.clip_subjects == ["16"] * 6 and plain.clip_subjects == ["16"] * 3
    assert seg.n == 2 * plain.n and seg.fingerprint != plain.fingerprint
    np.testing.assert_array_equal(seg.positions[: plain.positions.shape[0]], plain.positions)
    rig = seg.rig
    first = slice(seg.clip_offset[3], seg.clip_offset[4])
    redo = forward_kinematics(rig, seg.root_translation[first], seg.local_rotations[first])[0]
    np.testing.assert_allclose(seg.positions[first], redo, atol=1e-9)

    d = compute_distances(seg)
    res = build_graph(d.distances, seg, auto_coverage=0.5)
    write_graph(tmp_path / "g.graphml", res, seg, segments_fingerprint=seg.fingerprint)
    synth = synthesize(
        load_graph(tmp_path / "g.graphml", seg), seg, 3000, seed=1, foot_cleanup="off"
    )
    write_outputs(tmp_path / "out.amc", seg, synth, path_tsv=tmp_path / "path.tsv")
    header = (tmp_path / "path.tsv").read_text().splitlines()[0].split("\t")
    assert header[8:10] == ["subject", "mirrored"]
    rows = read_path(tmp_path / "path.tsv")
    assert all(r["subject"] == "16" for r in rows)
    assert all(r["mirrored"] == int(str(r["clip"]).endswith(MIRROR_SUFFIX)) for r in rows)
    assert read_path_table(tmp_path / "path.tsv").node.size == len(rows)

    rep = evaluate(
        tmp_path / "out.amc",
        walk_data("16.asf"),
        [tmp_path / "seg.h5"],
        path=tmp_path / "path.tsv",
    )
    assert [s["name"] for s in rep["sources"]] == seg.clip_names
    tb = rep["turn_balance"]
    assert tb["sources_left_deg"] == pytest.approx(tb["sources_right_deg"], rel=1e-9)
    assert tb["sources_left_deg"] > 180
    by = {s["name"]: s for s in rep["sources"]}
    assert by["16_17~mirror"]["accel_p999"] == pytest.approx(by["16_17"]["accel_p999"], rel=0.05)


@pytest.mark.parametrize("case", tuple(CASES))
def test_posture_offsets_keep_the_actors_mean_posture(case):
    """Mirrored about the mean posture, every 3-dof bone's mean rotation is the captured one's
    (the chordal mean commutes with the left factor c_k); without offsets the exact mirror sits
    degrees off it (CMU 16's hands: 35–38°)."""
    _, _, rig, t, q = pose_of(case)
    plan = mirror_plan(rig)
    offsets = posture_offsets(plan, rig, q)
    _, plain, _ = mirror_pose(plan, rig, t, q)
    _, kept, _ = mirror_pose(plan, rig, t, q, offsets)
    gap_plain, gap_kept = [], []
    for k in range(1, rig.n_joints):
        if len(rig.rot_dofs[k]) != 3:
            continue
        own = Rotation.from_quat(q[:, k]).mean()
        gap_kept.append((own.inv() * Rotation.from_quat(kept[:, k]).mean()).magnitude())
        gap_plain.append((own.inv() * Rotation.from_quat(plain[:, k]).mean()).magnitude())
    assert np.degrees(max(gap_kept)) < 1e-6
    assert np.degrees(max(gap_plain)) > 1.0
    np.testing.assert_array_equal(offsets[0], [0.0, 0.0, 0.0, 1.0])  # the root is left alone
