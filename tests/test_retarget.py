"""Retargeting CMU clips onto another subject's skeleton (pooled datasets)."""

from __future__ import annotations

import re

import numpy as np
import pytest
from conftest import data_path
from test_mirror import walk_data

from mgpipe.cli.main import main
from mgpipe.core.errors import InputError
from mgpipe.graph.segments import write_segments
from mgpipe.io.amc import parse_amc
from mgpipe.io.asf import parse_asf, parse_asf_text
from mgpipe.io.store import convert, read_clip
from mgpipe.motion.kinematics import Rig, forward_kinematics, motion_to_pose
from mgpipe.motion.retarget import fit_report, leg_length, plan_retarget, retarget_motion


def edited_asf(text: str, bone: str, key: str, value: str) -> str:
    """ASF text with one field of one bone replaced (or removed when ``value`` is '')."""
    head, sep, rest = text.partition(f"name {bone}")
    block, end, tail = rest.partition("end")
    line = re.compile(rf"^(\s*){key}\b.*$", re.M)
    assert line.search(block), (bone, key)
    block = line.sub(lambda m: f"{m.group(1)}{key} {value}" if value else "", block)
    if key == "dof":
        block = re.sub(r"^\s*limits.*\n(\s*\(.*\n)*", "", block, flags=re.M)
    return head + sep + block + end + tail


def asf_file(tmp_path, text: str, name: str = "target.asf"):
    p = tmp_path / name
    p.write_text(text)
    return p


def scaled_subject(tmp_path, subject: str, factor: float):
    """Subject 16's ASF with every bone ``factor`` times as long, as ``{subject}/{subject}.asf``:
    another subject that fits 16.asf bone for bone, made from the embedded data alone."""
    head, sep, bones = walk_data("16.asf").read_text().partition(":bonedata")
    bones = re.sub(
        r"^(\s*length\s+)(\S+)",
        lambda m: f"{m.group(1)}{float(m.group(2)) * factor:.6f}",
        bones,
        flags=re.M,
    )
    return asf_file(tmp_path, head + sep + bones, f"{subject}.asf")


def test_every_cmu_subject_fits_subject_16():
    """All 15 subjects of cmu_multi_subject play on 16.asf bone for bone, values copied: their
    axes agree as rotations (03 writes its arm axes as -180 -30 -90, the others 180 -30 -90)."""
    asfs = sorted(data_path("cmu_multi_subject").glob("*/*.asf"))
    assert len(asfs) == 15
    target = parse_asf(walk_data("16.asf"))
    assert all(reason is None for _, reason in fit_report([parse_asf(a) for a in asfs], target))
    s03 = parse_asf(data_path("cmu_multi_subject", "03", "03.asf"))
    assert s03.bones["lhumerus"].axis[0] == -180.0 and target.bones["lhumerus"].axis[0] == 180.0
    plan = plan_retarget(s03, target)
    assert plan.converted == () and "lhumerus" in plan.direct
    assert plan.root_scale == pytest.approx(leg_length(target) / leg_length(s03))


@pytest.mark.parametrize("source", ["scaled", "cmu"])
def test_retargeted_clip_plays_the_same_angles(tmp_path, source):
    """Values copied, root translation scaled by the leg ratio; every bone's global rotation is
    the source's; the clip file names its subject and the ASF it was recorded on. Sources: a
    16_15 recorded on subject 16 with bones 1.1× as long ("90"), and CMU subject 02's 02_01."""
    if source == "scaled":
        subject, src_asf, amc = "90", scaled_subject(tmp_path, "90", 1.1), walk_data("16_15.amc")
    else:
        subject = "02"
        src_asf = data_path("cmu_multi_subject", "02", "02.asf")
        amc = data_path("cmu_multi_subject", "02", "02_01.amc")
    tgt_asf = walk_data("16.asf")
    out = tmp_path / "clip.h5"
    assert (
        main(["convert", str(src_asf), str(amc), "--retarget", str(tgt_asf), "-o", str(out)]) == 0
    )
    clip = read_clip(out)
    src, tgt = parse_asf(src_asf), parse_asf(tgt_asf)
    motion = parse_amc(amc, src)
    scale = leg_length(tgt) / leg_length(src)
    assert (clip.subject, clip.root_scale) == (subject, pytest.approx(scale))
    assert clip.skeleton_sha256 == tgt.sha256 and clip.recorded_asf_sha256 == src.sha256
    cols, new = motion.column_index, clip.motion.column_index
    for key, k in cols.items():
        factor = scale if key[0] == "root" and key[1].startswith("t") else 1.0
        np.testing.assert_array_equal(
            clip.motion.channels[:, new[key]], motion.channels[:, k] * factor
        )
    rs, rt = Rig.from_skeleton(src), Rig.from_skeleton(tgt)
    g_src = forward_kinematics(rs, *motion_to_pose(src, motion, rs))[1]
    g_tgt = forward_kinematics(rt, clip.root_translation, clip.local_rotations)[1]
    np.testing.assert_allclose(g_tgt, g_src, atol=1e-12)
    # strides scale with the legs
    step = lambda p: np.linalg.norm(np.diff(p[:, 0, [0, 2]], axis=0), axis=1).sum()  # noqa: E731
    p_src = forward_kinematics(rs, *motion_to_pose(src, motion, rs), rotations=False)[0]
    assert step(clip.positions) / step(p_src) == pytest.approx(scale, rel=1e-9)


def test_differing_axes_convert_through_global_rotations(tmp_path):
    """Where the target's axis differs the global rotation is kept: exactly for 3 dofs and for a
    1-dof bone whose axis turns about its own dof; projected (loss reported) otherwise."""
    src = parse_asf(walk_data("16.asf"))
    text = src.text
    text = edited_asf(text, "lfemur", "axis", "10 -25 40 XYZ")  # 3 dofs
    text = edited_asf(text, "ltibia", "axis", "30 0 20 XYZ")  # rx: turned about x only
    text = edited_asf(text, "rtibia", "axis", "0 25 -20 XYZ")  # rx: turned off its axis
    tgt = parse_asf_text(text, str(asf_file(tmp_path, text)))
    plan = plan_retarget(src, tgt)
    assert set(plan.converted) == {"lfemur", "ltibia", "rtibia"}
    motion = parse_amc(walk_data("16_15.amc"), src)
    moved, loss = retarget_motion(src, motion, tgt, plan)
    rs, rt = Rig.from_skeleton(src), Rig.from_skeleton(tgt)
    g_src = forward_kinematics(rs, *motion_to_pose(src, motion, rs))[1]
    g_tgt = forward_kinematics(rt, *motion_to_pose(tgt, moved, rt))[1]
    err = np.abs(g_tgt - g_src).max(axis=(0, 2, 3))
    idx = {n: j for j, n in enumerate(rs.names)}
    assert err[idx["lfemur"]] < 1e-9 and err[idx["ltibia"]] < 1e-9
    assert loss["lfemur"] < 1e-9 and loss["ltibia"] < 1e-9
    assert loss["rtibia"] > 1.0 and err[idx["rtibia"]] > 1e-3  # projected: it can fail


@pytest.mark.parametrize(
    "bone, key, value, message",
    [
        ("lfoot", "dof", "rx ry rz", "expected bone 'lfoot' with dofs rx ry rz"),
        ("lthumb", "dof", "", "expected bone 'lthumb' with dofs none"),
        ("lfoot", "name", "lpaw", "expected bone 'lpaw'"),
    ],
)
def test_misfits_are_refused_in_one_line(tmp_path, capsys, bone, key, value, message):
    src = walk_data("16.asf")
    text = parse_asf(src).text
    if key == "name":  # rename the bone everywhere: the source then lacks the target's bone
        text = re.sub(rf"\b{bone}\b", value, text)
    else:
        text = edited_asf(text, bone, key, value)
    tgt = asf_file(tmp_path, text)
    with pytest.raises(InputError, match=re.escape(message)) as err:
        plan_retarget(parse_asf(src), parse_asf(tgt))
    assert err.value.file == str(src)
    out = tmp_path / "x.h5"
    code = main(
        ["convert", str(src), str(walk_data("16_15.amc")), "--retarget", str(tgt), "-o", str(out)]
    )
    lines = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith(f"ERROR {src}: {message}")
    assert not out.exists() and list(tmp_path.glob("*.h5*")) == []


def test_hierarchy_misfit(tmp_path):
    src = parse_asf(walk_data("16.asf"))
    text = re.sub(r"\n\s*lfoot ltoes\s*\n", "\n", src.text).replace(
        "ltibia lfoot", "ltibia lfoot ltoes"
    )
    tgt = parse_asf_text(text, "moved.asf")
    with pytest.raises(InputError, match="'ltoes' under 'ltibia'.*found it under 'lfoot'"):
        plan_retarget(src, tgt)


@pytest.mark.parametrize("source", ["scaled", "cmu"])
def test_pooled_segments_record_subjects(tmp_path, source):
    """Clips of three subjects on one skeleton: one segments file, each clip's subject kept;
    the same AMC retargeted from another ASF is another clip for the fingerprint. Subjects: two
    made from 16.asf (bones 1.1× and 0.9× as long: "90", "91"), or CMU subjects 02 and 07."""
    tgt = walk_data("16.asf")
    if source == "scaled":
        others = [
            (scaled_subject(tmp_path, "90", 1.1), walk_data("16_21.amc"), "16_21"),
            (scaled_subject(tmp_path, "91", 0.9), walk_data("16_22.amc"), "16_22"),
        ]
        # the first clip recorded on the other ASF instead: same AMC bytes, other motion
        again = (others[1][0], others[0][1], others[0][2])
    else:
        others = []
        for subj, trial in (("02", "02_01"), ("07", "07_05-walk")):
            folder = data_path("cmu_multi_subject", subj)
            others.append((next(folder.glob("*.asf")), folder / f"{trial}.amc", trial))
        # 02_01 recorded on 01.asf instead: same AMC bytes, other motion
        again = (data_path("cmu_multi_subject", "01", "01.asf"), others[0][1], others[0][2])
    clips = []
    for asf, amc, name in others:
        convert(asf, amc, tmp_path / f"{name}.h5", retarget=tgt)
        clips.append(tmp_path / f"{name}.h5")
    convert(tgt, walk_data("16_15.amc"), tmp_path / "16_15.h5")
    clips.append(tmp_path / "16_15.h5")
    seg = write_segments(tmp_path / "seg.h5", clips, 30, 10)
    assert seg.clip_subjects == (["90", "91"] if source == "scaled" else ["02", "07"]) + ["16"]
    assert seg.skeleton_sha256 == parse_asf(tgt).sha256
    convert(again[0], again[1], tmp_path / "again.h5", retarget=tgt, name=again[2])
    other = write_segments(tmp_path / "seg2.h5", [tmp_path / "again.h5"] + clips[1:], 30, 10)
    assert other.clip_sha256 == seg.clip_sha256 and other.fingerprint != seg.fingerprint
