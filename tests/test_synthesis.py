"""Synthesis: the walk, the assembled motion, its files, errors, and the quality targets (§6)."""

from __future__ import annotations

import hashlib
from pathlib import Path

import networkx as nx
import numpy as np
import pytest
from conftest import FIXTURES, REPO, dataset_file, dataset_files
from scipy.spatial.transform import Rotation

from mgpipe.cli.main import main
from mgpipe.core.skeleton import Motion
from mgpipe.evaluate.metrics import evaluate, motion_metrics
from mgpipe.graph.build import build_graph
from mgpipe.graph.distance import compute_distances
from mgpipe.graph.graph_file import write_graph
from mgpipe.graph.segments import Segments, write_segments
from mgpipe.io import pathtable
from mgpipe.io.amc import parse_amc
from mgpipe.io.asf import parse_asf, parse_asf_text
from mgpipe.io.bvh import read_bvh
from mgpipe.io.pathtable import read_path
from mgpipe.io.store import read_clip, write_clip
from mgpipe.motion.blend import GroundTransform
from mgpipe.motion.kinematics import Rig, forward_kinematics, motion_positions, pose_to_channels
from mgpipe.motion.rotations import rot_y
from mgpipe.synth import assembly, writer
from mgpipe.synth.assembly import assemble
from mgpipe.synth.synthesis import synthesize
from mgpipe.synth.walk import plan_walk
from mgpipe.synth.walkgraph import load_graph
from mgpipe.synth.writer import write_outputs

L, NB = 30, 10


# ---- helpers ------------------------------------------------------------------------------------


def tiny_walk(skel, n: int, phase: float, turn: float) -> Motion:
    """A smooth synthetic 'walk' on the 3-bone tiny skeleton: root advancing along a curve."""
    t = np.arange(n) / 120.0
    heading = turn * t + phase
    x = np.cumsum(10 * np.sin(heading)) / 120.0
    z = np.cumsum(10 * np.cos(heading)) / 120.0
    w = 2 * np.pi * 1.5 * t + phase
    cols = [
        x,
        17 + 0.3 * np.sin(2 * w),
        z,
        3 * np.sin(w),
        np.degrees(heading) + 5 * np.sin(w),
        2 * np.cos(w),
        30 * np.sin(w),
        5 * np.sin(w + 1),
        3 * np.cos(w),
        20 + 20 * np.sin(w + 1),
        4 * np.sin(w),
    ]
    return Motion(
        channels=np.stack(cols, axis=1),
        channel_bones=["root"] * 6 + ["thigh"] * 3 + ["shin"] * 2,
        channel_dofs=["tx", "ty", "tz", "rx", "ry", "rz", "rx", "ry", "rz", "rx", "rz"],
        bone_order=["root", "thigh", "shin"],
        frame_numbers=np.arange(1, n + 1),
        angle_unit="deg",
        header=["# synthetic"],
        path="",
    )


def save_clip(path: Path, skel, motion: Motion, name: str) -> Path:
    sha = hashlib.sha256(motion.channels.tobytes() + name.encode()).hexdigest()
    write_clip(path, skel, motion, fps=120.0, name=name, source_sha256=sha)
    return path


def graph_file(path: Path, seg: Segments, succ: dict[int, dict[int, float]]) -> Path:
    """A GraphML written by hand following docs/formats.md (weights normalised here)."""
    g = nx.DiGraph()
    g.graph["segments_fingerprint"] = seg.fingerprint
    nat = seg.natural_next()
    for i in succ:
        c = int(seg.seg_clip[i])
        g.add_node(
            i,
            clip=seg.clip_names[c],
            clip_index=c,
            start=int(seg.seg_start[i]),
            stop=int(seg.seg_stop[i]),
        )
    for i, out in succ.items():
        tot = sum(out.values())
        for j, w in out.items():
            g.add_edge(i, j, weight=w / tot, distance=0.0, natural=bool(nat[i] == j))
    nx.write_graphml(g, path)
    return path


def built_graph(path: Path, seg: Segments, metric: str = "joint_angle") -> Path:
    """The other stages' real graph: distances + the report's rules + pruning, at their defaults."""
    r = build_graph(compute_distances(seg, metric).distances, seg, threshold="auto")
    write_graph(path, r, seg, segments_fingerprint=seg.fingerprint)
    return path


def rotate_shift(rig: Rig, root_t: np.ndarray, local: np.ndarray, angle: float, shift) -> tuple:
    """A copy turned by ``angle`` about the vertical through the origin and shifted on the
    ground."""
    c = rig.axes[0]
    t = root_t @ rot_y(angle).T + np.array([shift[0], 0.0, shift[1]])
    q = local.copy()
    turn = Rotation.from_matrix(c.T @ rot_y(angle) @ c)
    q[:, 0] = (turn * Rotation.from_quat(local[:, 0])).as_quat()
    return t, q


def rot_err(q0: np.ndarray, q1: np.ndarray) -> float:
    return float(
        (Rotation.from_quat(q0.reshape(-1, 4)).inv() * Rotation.from_quat(q1.reshape(-1, 4)))
        .magnitude()
        .max()
    )


# ---- fixtures -----------------------------------------------------------------------------------


@pytest.fixture(scope="session")
def tiny(tmp_path_factory):
    """Two synthetic clips of the tiny skeleton → segments → real graph."""
    tmp = tmp_path_factory.mktemp("tiny_synth")
    skel = parse_asf(FIXTURES / "tiny.asf")
    clips = [
        save_clip(
            tmp / f"c{k}.h5", skel, tiny_walk(skel, 420 + 40 * k, 0.7 * k, 0.4 - 0.3 * k), f"c{k}"
        )
        for k in range(2)
    ]
    seg = write_segments(tmp / "segments.h5", clips, L, NB)
    return tmp, seg, built_graph(tmp / "graph.graphml", seg)


@pytest.fixture(scope="session", params=["walk", "walker_fwd3"])
def walker(request, tmp_path_factory, converted):
    """A real dataset converted, segmented (L=30, Nb=10), graphs for both distance metrics: the
    embedded walk (CMU 16, 16 clips) and the shared walker_fwd3 (3 long clips; skips without it)."""
    name = request.param
    asf, amcs = dataset_files(name)
    tmp = tmp_path_factory.mktemp(f"{name}_synth")
    seg = write_segments(tmp / "segments.h5", converted(name), L, NB)
    graphs = {
        m: built_graph(tmp / f"graph_{m}.graphml", seg, m) for m in ("joint_angle", "pointcloud")
    }
    rig = seg.rig
    sources = [
        motion_metrics(
            seg.positions[seg.clip_offset[c] : seg.clip_offset[c + 1]],
            rig.names,
            seg.fps,
            seg.meters_per_unit,
        )
        for c in range(len(seg.clip_names))
    ]
    return {
        "tmp": tmp,
        "seg": seg,
        "graphs": graphs,
        "rig": rig,
        "sources": sources,
        "name": name,
        "asf": asf,
        "amcs": amcs,
    }


# ---- the seam of a known transition ------------------------------------------------------------


def _seam_case(tmp: Path, skel, motion: Motion, k: int):
    """Clip A and A' = A[L−Nb:] turned 90° and shifted; walk A_0…A_k → A'_k → … (start 0).

    A'_k begins with A's frames stop_k − Nb …, i.e. exactly the frames the blend overlaps, so the
    re-aligned output must equal A itself (the natural continuation) wherever it is defined.
    """
    rig = Rig.from_skeleton(skel)
    a = save_clip(tmp / "A.h5", skel, motion, "A")
    clip = read_clip(a)
    t, q = rotate_shift(
        rig,
        clip.root_translation[L - NB :],
        clip.local_rotations[L - NB :],
        np.pi / 2,
        (37.0, -12.0),
    )
    moved = Motion(
        **{
            **motion.__dict__,
            "channels": pose_to_channels(rig, motion, t, q),
            "frame_numbers": np.arange(1, t.shape[0] + 1),
        }
    )
    b = save_clip(tmp / "B.h5", skel, moved, "A_turned")
    seg = write_segments(tmp / "seg.h5", [a, b], L, NB)
    nat = seg.natural_next()
    first_b = int(np.flatnonzero(seg.seg_clip == 1)[0])
    succ: dict[int, dict[int, float]] = {}
    for i in range(seg.n):
        succ[i] = {int(nat[i]): 1.0} if nat[i] >= 0 else {0: 1.0}
    succ[k] = {first_b + k: 1.0}
    g = load_graph(graph_file(tmp / "seam.graphml", seg, succ), seg)
    n = clip.n_frames - NB
    return seg, g, clip, n


@pytest.mark.parametrize("root_axis", ["0 0 0", "10 -20 30"])
def test_seam_of_a_turned_copy_is_invisible_synthetic(tmp_path, root_axis):
    text = (
        (FIXTURES / "tiny.asf").read_text().replace("orientation 0 0 0", f"orientation {root_axis}")
    )
    skel = parse_asf_text(text, "tiny_axis.asf")
    seg, g, clip, n = _seam_case(tmp_path, skel, tiny_walk(skel, 300, 0.2, 0.5), k=3)
    s = synthesize(g, seg, n, seed=0, start=0, foot_cleanup="off")
    assert s.walk.transition.sum() >= 1 and s.blended.sum() == NB
    np.testing.assert_allclose(s.root_translation, clip.root_translation[:n], atol=1e-9)
    assert rot_err(s.local_rotations, clip.local_rotations[:n]) < 1e-9


@pytest.mark.parametrize(
    "dataset, amc, a", [("walk", "16_32.amc", 100), ("walker_fwd3", "walk_fwd_curve1.AMC", 1000)]
)
def test_seam_of_a_turned_copy_is_invisible_walker(tmp_path, dataset, amc, a):
    skel = parse_asf(dataset_files(dataset)[0])
    m = parse_amc(dataset_file(dataset, amc), skel)
    m.channels, m.frame_numbers = m.channels[a : a + 400], m.frame_numbers[a : a + 400]
    seg, g, clip, n = _seam_case(tmp_path, skel, m, k=4)
    s = synthesize(g, seg, n, seed=0, start=0, foot_cleanup="off")
    np.testing.assert_allclose(s.root_translation, clip.root_translation[:n], atol=1e-9)
    assert rot_err(s.local_rotations, clip.local_rotations[:n]) < 1e-9
    rig = Rig.from_skeleton(skel)
    pos = forward_kinematics(rig, s.root_translation, s.local_rotations)[0]
    np.testing.assert_allclose(pos, clip.positions[:n], atol=1e-8)


def test_seam_test_can_fail_without_alignment(tmp_path, monkeypatch):
    """Negative control: skip the re-alignment and the copy lands 90° off, metres away."""
    skel = parse_asf(FIXTURES / "tiny.asf")
    seg, g, clip, n = _seam_case(tmp_path, skel, tiny_walk(skel, 300, 0.2, 0.5), k=3)
    monkeypatch.setattr(assembly, "align", lambda *a, **k: GroundTransform())
    s = synthesize(g, seg, n, seed=0, start=0, foot_cleanup="off")
    assert np.abs(s.root_translation - clip.root_translation[:n]).max() > 10
    assert rot_err(s.local_rotations, clip.local_rotations[:n]) > 1.0


# ---- walk and assembly --------------------------------------------------------------------------


def test_natural_frames_are_the_source_frames(tiny):
    tmp, seg, gpath = tiny
    g = load_graph(gpath, seg)
    s = synthesize(g, seg, 2000, seed=3, foot_cleanup="off")
    rows = read_path_rows(s, seg)
    lq = seg.local_rotations
    for r in rows:
        base = int(seg.clip_offset[seg.clip_names.index(r["clip"])])
        src = slice(base + r["source_start"], base + r["source_stop"])
        out = slice(r["output_start"], r["output_stop"])
        keep = ~s.blended[out]
        # every joint but the root: bit-identical outside the blends
        assert np.array_equal(s.local_rotations[out][keep, 1:], lq[src][keep, 1:])
    first = rows[0]
    assert first["transition"] == 0
    end = next(r["output_start"] for r in rows if r["transition"])  # the first run ends here
    a = int(seg.clip_offset[seg.clip_names.index(first["clip"])]) + first["source_start"]
    # the first run has the identity transform: root included, bit for bit
    assert np.array_equal(s.root_translation[:end], seg.root_translation[a : a + end])
    assert np.array_equal(s.local_rotations[:end], lq[a : a + end])


def read_path_rows(s, seg):
    return [dict(zip(pathtable.PATH_COLUMNS, r)) for r in writer.path_rows(s.walk, seg)]


def test_walk_rows_tile_the_output_and_follow_the_graph(tiny):
    tmp, seg, gpath = tiny
    g = load_graph(gpath, seg)
    n = 1777
    s = synthesize(g, seg, n, seed=11, foot_cleanup="off")
    rows = read_path_rows(s, seg)
    assert rows[0]["output_start"] == 0 and rows[-1]["output_stop"] == n
    nat = seg.natural_next()
    for a, b in zip(rows, rows[1:]):
        assert b["output_start"] == a["output_stop"]
        assert b["node"] in g.targets[a["node"]]
        assert b["transition"] == int(nat[a["node"]] != b["node"])
    for r in rows:
        i = r["node"]
        assert r["source_start"] == seg.seg_start[i] and r["source_stop"] <= seg.seg_stop[i]
        assert r["source_stop"] - r["source_start"] == r["output_stop"] - r["output_start"] > 0
        assert r["clip"] == seg.clip_names[seg.seg_clip[i]]
    # blended frames: exactly the first Nb of every transition row
    want = np.zeros(n, dtype=bool)
    for r in rows:
        if r["transition"]:
            want[r["output_start"] : r["output_start"] + NB] = True
    assert np.array_equal(s.blended, want[:n])
    assert s.root_translation.shape == (n, 3) and s.local_rotations.shape[0] == n


def test_shorter_output_is_a_prefix(tiny):
    tmp, seg, gpath = tiny
    g = load_graph(gpath, seg)
    long = synthesize(g, seg, 1500, seed=5, foot_cleanup="off")
    short = synthesize(g, seg, 613, seed=5, foot_cleanup="off")
    assert np.array_equal(long.root_translation[:613], short.root_translation)
    assert np.array_equal(long.local_rotations[:613], short.local_rotations)


def test_hard_cut_has_no_blends_but_the_same_walk(tiny):
    tmp, seg, gpath = tiny
    g = load_graph(gpath, seg)
    walk = plan_walk(g, seg, 1200, seed=2)
    soft, hard = assemble(seg, walk), assemble(seg, walk, hard_cut=True)
    assert soft.blended.any()
    keep = ~soft.blended
    assert np.array_equal(soft.local_rotations[keep][:, 1:], hard.local_rotations[keep][:, 1:])
    assert not np.allclose(soft.local_rotations[soft.blended], hard.local_rotations[soft.blended])


# ---- command line and files ---------------------------------------------------------------------


def _run(tmp, seg, gpath, name, *extra):
    out = tmp / f"{name}.amc"
    path = tmp / f"{name}.tsv"
    code = main(
        [
            "synthesize",
            str(gpath),
            str(seg.path),
            "-o",
            str(out),
            "--path",
            str(path),
            *map(str, extra),
        ]
    )
    return code, out, path


def test_cli_same_seed_same_bytes_other_seed_other_walk(tiny, tmp_path):
    tmp, seg, gpath = tiny
    c1, a1, p1 = _run(tmp_path, seg, gpath, "a", "--frames", 1500, "--seed", 4)
    c2, a2, p2 = _run(tmp_path, seg, gpath, "b", "--frames", 1500, "--seed", 4)
    c3, a3, p3 = _run(tmp_path, seg, gpath, "c", "--frames", 1500, "--seed", 5)
    assert c1 == c2 == c3 == 0
    assert a1.read_bytes() == a2.read_bytes() and p1.read_bytes() == p2.read_bytes()
    assert p1.read_bytes() != p3.read_bytes() and a1.read_bytes() != a3.read_bytes()
    rows = read_path(p1)
    assert list(rows[0]) == list(pathtable.PATH_COLUMNS)
    assert rows[-1]["output_stop"] == 1500
    skel = seg.skeleton
    m = parse_amc(a1, skel)
    assert m.n_frames == 1500 and m.frame_numbers[0] == 1
    assert m.bone_order == seg.amc_template.bone_order


def test_cli_start_node_and_bvh(tiny, tmp_path):
    tmp, seg, gpath = tiny
    g = load_graph(gpath, seg)
    start = int(g.nodes[len(g.nodes) // 2])
    code, out, path = _run(tmp_path, seg, gpath, "s", "--frames", 300, "--start", start)
    assert code == 0 and read_path(path)[0]["node"] == start
    bvh = tmp_path / "s.bvh"
    assert (
        main(
            [
                "synthesize",
                str(gpath),
                str(seg.path),
                "-o",
                str(bvh),
                "--frames",
                "300",
                "--start",
                str(start),
            ]
        )
        == 0
    )
    b = read_bvh(bvh)
    s = synthesize(g, seg, 300, seed=0, start=start, foot_cleanup="off")
    rig = seg.rig
    pos = forward_kinematics(rig, s.root_translation, s.local_rotations)[0]
    pb = b.positions()
    ends = [
        b.names.index(rig.names[int(np.flatnonzero(rig.parents == j)[0])])
        if (rig.parents == j).any()
        else b.names.index(rig.names[j] + "_End")
        for j in range(1, rig.n_joints)
    ]
    np.testing.assert_allclose(pb[:, ends], pos[:, 1:], atol=1e-3)
    np.testing.assert_allclose(pb[:, 0], pos[:, 0], atol=1e-5)


def _dead_end_graph(tmp, seg):
    nat = seg.natural_next()
    succ = {i: ({int(nat[i]): 1.0} if nat[i] >= 0 else {}) for i in range(seg.n)}
    return graph_file(tmp / "dead.graphml", seg, succ)


def test_cli_errors_exit_2_without_output(tiny, tmp_path, capsys):
    tmp, seg, gpath = tiny
    other = write_segments(tmp_path / "other.h5", [tmp / "c0.h5"], L, NB)  # another dataset
    not_graph = tmp_path / "x.graphml"
    not_graph.write_text("not xml at all")
    cases = {
        "start": (gpath, seg.path, ["--frames", "100", "--start", "99999"], "--start"),
        "frames0": (gpath, seg.path, ["--frames", "0"], "--frames"),
        "frames-": (gpath, seg.path, ["--frames", "-5"], "--frames"),
        "dead": (_dead_end_graph(tmp_path, seg), seg.path, ["--frames", "100"], "dead end"),
        "fingerprint": (gpath, other.path, ["--frames", "100"], "segments_fingerprint"),
        "missing": (tmp_path / "nope.graphml", seg.path, ["--frames", "100"], "no such file"),
        "garbage": (not_graph, seg.path, ["--frames", "100"], "GraphML"),
    }
    for name, (g, s, extra, msg) in cases.items():
        out, path = tmp_path / f"{name}.amc", tmp_path / f"{name}.tsv"
        code = main(["synthesize", str(g), str(s), "-o", str(out), "--path", str(path), *extra])
        err = capsys.readouterr().err
        assert code == 2, name
        assert err.startswith("ERROR ") and msg in err, (name, err)
        assert not out.exists() and not path.exists(), name
        assert not list(tmp_path.glob(f".{name}.amc.*")), name


def test_unknown_start_in_library_is_an_input_error(tiny):
    from mgpipe.core.errors import InputError

    tmp, seg, gpath = tiny
    g = load_graph(gpath, seg)
    missing = next(i for i in range(seg.n + 1) if i not in g.targets)
    with pytest.raises(InputError):
        plan_walk(g, seg, 100, seed=0, start=missing)


# ---- real data: files read back, Euler channels, quality targets ---------------------------------


@pytest.fixture(scope="session")
def walker_outputs(walker):
    """7200 frames (one minute) at the defaults, seed 0: blended and hard-cut, per graph metric."""
    out = {}
    for metric, gpath in walker["graphs"].items():
        g = load_graph(gpath, walker["seg"])
        walk = plan_walk(g, walker["seg"], 7200, seed=0)
        for cut in (False, True):
            s = assemble(walker["seg"], walk, hard_cut=cut, rig=walker["rig"])
            amc = walker["tmp"] / f"{metric}_{'hard' if cut else 'blend'}.amc"
            tsv = amc.with_suffix(".tsv")
            write_outputs(amc, walker["seg"], s, path_tsv=tsv)
            out[metric, cut] = {"synth": s, "amc": amc, "tsv": tsv, "graph": g}
    return out


@pytest.mark.slow
def test_written_amc_reproduces_the_synthesized_pose(walker, walker_outputs):
    o = walker_outputs["joint_angle", False]
    skel = walker["seg"].skeleton
    back = motion_positions(skel, parse_amc(o["amc"], skel), walker["rig"])
    s = o["synth"]
    pos = forward_kinematics(walker["rig"], s.root_translation, s.local_rotations)[0]
    assert np.abs(back - pos).max() < 1e-4  # 6 decimals in the file


def _rotation_steps(angles: np.ndarray) -> np.ndarray:
    """(F − 1,) degrees each frame's rotation turns from the last (AMC rx ry rz channels)."""
    r = Rotation.from_euler("xyz", angles, degrees=True)
    return np.degrees((r[:-1].inv() * r[1:]).magnitude())


def test_euler_channels_stay_continuous_across_joins(walker, walker_outputs):
    """pose_to_channels unwraps over frames: at the joins (blended frames) no channel jumps, and
    bones change no faster than 1.5× the fastest change the captured clips have (+0.5°).

    (The root's channels can swing fast where the heading passes ±90°: XYZ Euler gimbal lock, the
    same as in the source files, and a join can fall there (seed 0's frame 2315: 75° in the
    channels, 0.7° of rotation); FK is unaffected, see the read-back test. The root is judged by
    the rotation's own step.)"""
    o = walker_outputs["joint_angle", False]
    skel = walker["seg"].skeleton
    tpl = walker["seg"].amc_template
    out = parse_amc(o["amc"], skel).channels
    srcs = [parse_amc(p, skel).channels for p in walker["amcs"]]
    joins = o["synth"].blended[1:] | o["synth"].blended[:-1]
    for bone in tpl.bone_order:
        k = [
            i
            for i, (b, d) in enumerate(zip(tpl.channel_bones, tpl.channel_dofs))
            if b == bone and d.startswith("r")
        ]
        step = np.abs(np.diff(out[:, k], axis=0))[joins].max()
        if bone == "root":  # its channels swing at gimbal lock (heading ±90°), a join or not:
            # judge the rotation itself (AMC's xyz order: M = Rz·Ry·Rx)
            step = _rotation_steps(out[:, k])[joins].max()
            src = max(_rotation_steps(c[:, k]).max() for c in srcs)
            assert step <= 1.5 * src + 0.5, (bone, step, src)
            continue
        assert step < 45, (bone, step)
        src = max(np.abs(np.diff(c[:, k], axis=0)).max() for c in srcs)
        assert step <= 1.5 * src + 0.5, (bone, step, src)


def _ratios(walker, amc, tsv):
    rep = evaluate(amc, walker["asf"], [], path=tsv)
    o = rep["output"]
    src = walker["sources"]
    return o, {
        k: o[k] / max(s[k] for s in src)
        for k in ("root_step_max", "accel_max", "accel_p999", "skating")
    }


#: Distinct clips a minute of output visits: all 3 of walker_fwd3's long clips; of the walk's 16
#: short ones at least 12 (measured 14–15 at seeds 0–3 on the joint-angle graph, 13 on the point
#: cloud one at seed 0: the graph keeps every clip, but a walk spends about 1.4% of its steps in
#: 16_47, so a minute can miss it).
MIN_CLIPS = {"walker_fwd3": 3, "walk": 12}


@pytest.mark.slow
@pytest.mark.parametrize("metric", ["joint_angle", "pointcloud"])
def test_quality_targets_walker_fwd3(walker, walker_outputs, metric):
    o = walker_outputs[metric, False]
    m, r = _ratios(walker, o["amc"], o["tsv"])
    assert r["root_step_max"] <= 1.5, r
    assert r["accel_max"] <= 2.0, r
    assert r["accel_p999"] <= 1.5, r
    assert m["clips_visited"] >= MIN_CLIPS[walker["name"]], m
    if metric == "pointcloud":
        assert r["skating"] <= 1.3, r


def test_skating_target_joint_angle_graph(walker, walker_outputs):
    o = walker_outputs["joint_angle", False]
    _, r = _ratios(walker, o["amc"], o["tsv"])
    assert r["skating"] <= 1.3, r


def _seam_accel(walker, o) -> np.ndarray:
    """Largest joint acceleration (m/s²) around each transition's blend window."""
    s = o["synth"]
    pos = forward_kinematics(walker["rig"], s.root_translation, s.local_rotations)[0]
    seg = walker["seg"]
    acc = (
        np.linalg.norm(np.diff(pos, 2, axis=0), axis=-1).max(axis=1)
        * seg.fps**2
        * seg.meters_per_unit
    )
    rows = writer.path_rows(s.walk, seg)
    starts = [r[5] for r in rows if r[7] == 1]
    return np.array([acc[max(a - 3, 0) : a + seg.blend + 2].max() for a in starts])


@pytest.mark.slow
@pytest.mark.parametrize("metric", ["joint_angle", "pointcloud"])
def test_hard_cut_is_detected_as_worse(walker, walker_outputs, metric):
    """The acceleration metrics can fail: cutting without a blend spikes them.

    The whole-motion max is not the detector here: the sources' own max is one marker-noise spike
    at a toe (about 1300 m/s²) that a walk may replay either way. Per seam and at the 99.9th
    percentile the cut stands out.
    """
    _, soft = _ratios(walker, walker_outputs[metric, False]["amc"], None)
    _, hard = _ratios(walker, walker_outputs[metric, True]["amc"], None)
    soft_seams = _seam_accel(walker, walker_outputs[metric, False])
    hard_seams = _seam_accel(walker, walker_outputs[metric, True])
    assert np.median(hard_seams) > 3 * np.median(soft_seams), (
        np.median(soft_seams),
        np.median(hard_seams),
    )
    # seam by seam (the same walk, so the same seams): the cut is the worse one nearly everywhere
    assert np.mean(hard_seams > soft_seams) >= 0.95, np.mean(hard_seams > soft_seams)
    if walker["name"] == "walker_fwd3":
        assert hard["accel_p999"] > 4 * soft["accel_p999"] and hard["accel_p999"] > 1.5, (
            soft,
            hard,
        )
        assert hard_seams.max() > 2 * soft_seams.max(), (soft_seams.max(), hard_seams.max())
    else:
        # walk: CMU's finger and toe markers are noisier (per-clip p99.9 170–875 m/s², walker
        # ≤ 150), so over a whole minute a cut rises less above that floor (measured 1.7–3.9×),
        # and the largest seam of either walk can be a noisy source frame beside the seam
        # (16_17 frame 474: 2,400 m/s²) rather than the cut (measured 1.9×)
        assert hard["accel_p999"] > soft["accel_p999"], (soft, hard)


@pytest.mark.parametrize("seed", range(4))
def test_one_minute_visits_all_three_clips(walker, seed):
    g = load_graph(walker["graphs"]["joint_angle"], walker["seg"])
    s = synthesize(g, walker["seg"], 7200, seed=seed, foot_cleanup="off")
    rows = writer.path_rows(s.walk, walker["seg"])
    assert len({r[2] for r in rows}) >= MIN_CLIPS[walker["name"]]
    assert len({r[1] for r in rows}) > 100


# ---- fast text output ---------------------------------------------------------------------------


@pytest.mark.parametrize("decimals", [0, 2, 3, 6, 9])
def test_fixed_point_text_matches_printf(decimals):
    """Same text as '%.{d}f' with trailing zeros dropped, except possibly at exact ties (and
    where |x|·10^d exceeds float precision, ~1e15, which the AMC/BVH writers never approach)."""
    from mgpipe.io.textformat import format_table

    rng = np.random.default_rng(decimals)
    v = rng.normal(size=(400, 7)) * 10.0 ** rng.integers(-8, min(7, 13 - decimals), size=(400, 7))
    v[0] = [0.0, -0.0, 1e-12, -1e-12, 1e3, -123.75, 7]
    text = format_table(v, decimals).decode()
    assert text.count("\n") == 400 and not text.startswith(" ")

    def ref(x: float) -> str:
        t = f"{x:.{decimals}f}"
        t = t.rstrip("0").rstrip(".") if "." in t else t
        return "0" if t in ("-0", "") else t

    got = text.split()
    want = [ref(x) for x in v.ravel()]
    same = np.array([a == b for a, b in zip(got, want)])
    assert same.mean() > 0.999, [(a, b) for a, b, s in zip(got, want, same) if not s][:5]
    np.testing.assert_allclose(
        np.array(got, float), v.ravel(), atol=0.5 * 10.0**-decimals * (1 + 1e-9)
    )


def test_fast_amc_writer_reads_back_like_write_amc(tmp_path):
    from mgpipe.io.amc import write_amc

    skel = parse_asf(FIXTURES / "tiny.asf")
    m = tiny_walk(skel, 50, 0.3, 0.2)
    m.channels[3] = -m.channels[3]
    write_amc(tmp_path / "fast.amc", m, decimals=writer.AMC_DECIMALS)
    write_amc(tmp_path / "ref.amc", m)
    a, b = parse_amc(tmp_path / "fast.amc", skel), parse_amc(tmp_path / "ref.amc", skel)
    assert a.bone_order == b.bone_order and a.channel_bones == b.channel_bones
    assert np.array_equal(a.frame_numbers, b.frame_numbers)
    np.testing.assert_allclose(a.channels, b.channels, atol=5e-7)
    lines = (tmp_path / "fast.amc").read_text().splitlines()
    assert lines[:3] == ["# synthetic", ":FULLY-SPECIFIED", ":DEGREES"] and lines[3] == "1"
    assert lines[4].startswith("root ") and "  " not in lines[4]


@pytest.mark.parametrize("length, nb", [(12, 10), (10, 10), (30, 1), (30, 2)])
def test_odd_windows_overlapping_or_tiny_blends(tmp_path, tiny, length, nb):
    """L < 2·Nb (a segment's blend-in and blend-out overlap), Nb = L, Nb = 1 (a cut), Nb = 2."""
    tmp, _, _ = tiny
    seg = write_segments(tmp_path / "s.h5", [tmp / "c0.h5", tmp / "c1.h5"], length, nb)
    g = load_graph(built_graph(tmp_path / "g.graphml", seg), seg)
    s = synthesize(g, seg, 900, seed=1, foot_cleanup="off")
    rows = read_path_rows(s, seg)
    assert sum(r["transition"] for r in rows) > 5
    assert rows[-1]["output_stop"] == 900 and np.isfinite(s.root_translation).all()
    np.testing.assert_allclose(np.linalg.norm(s.local_rotations, axis=-1), 1, atol=1e-9)
    step = np.linalg.norm(np.diff(s.root_translation[:, [0, 2]], axis=0), axis=1)
    src = np.linalg.norm(np.diff(seg.root_translation[:, [0, 2]], axis=0), axis=1)
    clip_edge = np.isin(np.arange(1, seg.root_translation.shape[0]), seg.clip_offset)
    assert step.max() <= 3 * src[~clip_edge].max()  # aligned: no jumps on the ground


def test_inertialize_changes_only_the_transition_windows(tiny):
    """Same walk, other transition method: natural frames are the same bits; the window's first
    frame is the outgoing motion's in both (w₀ = 0, the switch), the blended ones differ."""
    tmp, seg, gpath = tiny
    g = load_graph(gpath, seg)
    walk = plan_walk(g, seg, 1200, seed=2)
    soft = assemble(seg, walk)
    inert = assemble(seg, walk, transition="inertialize")
    assert np.array_equal(soft.blended, inert.blended) and soft.blended.any()
    keep = ~soft.blended
    assert np.array_equal(soft.local_rotations[keep], inert.local_rotations[keep])
    assert np.array_equal(soft.root_translation[keep], inert.root_translation[keep])
    mid = soft.blended & np.roll(soft.blended, 1) & np.roll(soft.blended, -1)
    assert not np.allclose(soft.local_rotations[mid], inert.local_rotations[mid])
    again = assemble(seg, walk, transition="inertialize")
    assert np.array_equal(again.local_rotations, inert.local_rotations)  # deterministic
    with pytest.raises(ValueError, match="transition"):
        assemble(seg, walk, transition="crossfade")


def test_cli_transition_option_is_recorded_and_streams_like_memory(tiny, tmp_path):
    """``--transition inertialize``: the header says so; the streamed file equals the in-memory
    synthesis written by ``write_outputs``."""
    tmp, seg, gpath = tiny
    out = tmp_path / "i.amc"
    code = main(
        ["synthesize", str(gpath), str(seg.path), "-o", str(out), "--frames", "900"]
        + ["--seed", "4", "--transition", "inertialize", "--foot-cleanup", "off"]
    )
    assert code == 0
    head = out.read_text().splitlines()[:3]
    assert head[1] == "# fps: 120"  # the source's frame rate, then the run's own line
    assert head[2].startswith("# mgpipe ") and "transition=inertialize" in head[2], head
    g = load_graph(gpath, seg)
    s = synthesize(g, seg, 900, seed=4, transition="inertialize", foot_cleanup="off")
    mem = tmp_path / "m.amc"
    write_outputs(mem, seg, s)
    body = lambda p: p.read_text().split(":DEGREES", 1)[1]  # noqa: E731
    assert body(out) == body(mem)


# ---- settings: one registry, one enum, parameters named as the flags ----------------------------


def _synthesize_option(dest: str):
    from mgpipe.cli.main import build_parser

    command = build_parser().commands["synthesize"]
    return next(a for a in command._actions if a.dest == dest)


def test_transition_registry_is_the_cli_choices_and_the_schema_enum():
    import yaml

    from mgpipe.motion.blend import DEFAULT_TRANSITION, TRANSITIONS

    schema = yaml.safe_load((REPO / "workflow/schemas/config.schema.yaml").read_text())
    prop = schema["properties"]["synthesis"]["properties"]["transition"]
    option = _synthesize_option("transition")
    assert list(TRANSITIONS) == prop["enum"] == list(option.choices)
    assert DEFAULT_TRANSITION == prop["default"] == option.default
    for name, fn in TRANSITIONS.items():  # the help reads the registry
        first = fn.__doc__.strip().split("\n")[0].rstrip(".").replace("``", "")
        assert f"{name}: {first[:1].lower() + first[1:]}" in option.help


def test_a_registered_transition_is_what_assembly_calls(tiny, monkeypatch):
    """Adding a method is one function and one registry line: assembly looks it up by name."""
    from mgpipe.motion import blend

    tmp, seg, gpath = tiny
    walk = plan_walk(load_graph(gpath, seg), seg, 600, seed=2)
    calls = []

    def cut(a_t, a_q, b_t, b_q, weights):
        calls.append(weights.size)
        return b_t.copy(), b_q.copy()

    monkeypatch.setitem(blend.TRANSITIONS, "cut", cut)
    s = assemble(seg, walk, transition="cut")
    assert calls and set(calls) == {seg.blend} and len(calls) == int(walk.transition.sum())
    soft = assemble(seg, walk)
    assert not np.array_equal(s.local_rotations[s.blended], soft.local_rotations[soft.blended])


def test_foot_cleanup_is_one_enum_with_one_default():
    from mgpipe.synth.footskate import DEFAULT_FOOT_CLEANUP, FOOT_CLEANUP, CleanupParams

    option = _synthesize_option("foot_cleanup")
    assert list(option.choices) == list(FOOT_CLEANUP) == ["all", "seams", "off"]
    assert option.default == DEFAULT_FOOT_CLEANUP == CleanupParams().scope == "all"


def test_cleanup_params_are_checked_once_when_made():
    from mgpipe.core.errors import InputError
    from mgpipe.synth.footskate import CleanupParams, cleanup_params

    assert cleanup_params("off") is None and cleanup_params("seams").scope == "seams"
    for kw, name in (
        ({"scope": "off"}, "scope"),
        ({"ease_seconds": -0.1}, "ease_seconds"),
        ({"knee_sigma": float("nan")}, "knee_sigma"),
        ({"max_lower": -1.0}, "max_lower"),
        ({"leash": 0.0}, "leash"),
    ):
        with pytest.raises(InputError) as err:
            CleanupParams(**kw)
        assert err.value.param == name and str(err.value).startswith(f"{name}: ")
    with pytest.raises(InputError, match="^foot_cleanup: expected one of all, seams, off"):
        cleanup_params("none")


def test_library_errors_name_parameters_the_cli_shows_as_flags(tiny, tmp_path):
    """synth's errors name its parameters; every one the command sets is an argparse dest, so
    the command prints the flag (``n_frames`` → ``--frames``)."""
    from mgpipe.cli.main import build_parser, option_flags
    from mgpipe.core.errors import InputError
    from mgpipe.synth.follow import FollowParams
    from mgpipe.synth.synthesis import write_synthesis

    tmp, seg, gpath = tiny
    g = load_graph(gpath, seg)
    flags = option_flags(build_parser().commands["synthesize"])
    cases = {
        "n_frames": lambda: write_synthesis(tmp_path / "a.amc", g, seg, 0, 0),
        "fmt": lambda: write_synthesis(tmp_path / "a.amc", g, seg, 10, 0, fmt="xyz"),
        "foot_cleanup": lambda: write_synthesis(tmp_path / "a.amc", g, seg, 10, 0, foot_cleanup=""),
        "transition": lambda: write_synthesis(tmp_path / "a.amc", g, seg, 10, 0, transition="x"),
        "start": lambda: plan_walk(g, seg, 10, 0, start=seg.n + 5),
        "horizon": lambda: FollowParams(horizon=0).check(),
        "commit": lambda: FollowParams(commit=5).check(),
        "transition_cost": lambda: FollowParams(transition_cost=-1).check(),
        "tolerance": lambda: FollowParams(tolerance=0).check(),
    }
    want = {
        "n_frames": "--frames",
        "fmt": "--format",
        "foot_cleanup": "--foot-cleanup",
        "transition": "--transition",
        "start": "--start",
        "horizon": "--horizon",
        "commit": "--commit",
        "transition_cost": "--transition-cost",
        "tolerance": "--tolerance",
    }
    for param, call in cases.items():
        with pytest.raises(InputError) as err:
            call()
        assert err.value.param == param, (param, str(err.value))
        shown = str(err.value.as_option(flags))
        assert shown.startswith(f"{want[param]}: expected"), shown
    assert not list(tmp_path.iterdir())  # nothing written
