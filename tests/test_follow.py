"""Path following: specs, shapes, tracking, the search and its command line (docs/follow.md)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from conftest import WALK

from mgpipe.cli.main import main
from mgpipe.core.errors import InputError
from mgpipe.evaluate.metrics import evaluate
from mgpipe.graph.build import build_graph
from mgpipe.graph.distance import compute_distances
from mgpipe.graph.graph_file import write_graph
from mgpipe.graph.segments import write_segments
from mgpipe.io.pathtable import read_path
from mgpipe.io.store import convert
from mgpipe.motion.blend import root_global
from mgpipe.motion.rotations import root_facing
from mgpipe.synth.assembly import assemble
from mgpipe.synth.follow import FollowParams, plan_follow
from mgpipe.synth.ground_path import follow_metrics, load_path, path_from_spec, track
from mgpipe.synth.walkgraph import load_graph

# ---- paths ------------------------------------------------------------------------------------


def test_shapes_have_their_size_length_and_start():
    line = load_path("line:12")
    assert line.length == 12 and line.heading == 0.0
    assert np.allclose(line.points[[0, -1]], [[0, 0], [0, 12]])
    assert np.allclose(np.diff(line.points, axis=0), [0, line.step])

    circle = load_path("circle:3")
    assert circle.length == pytest.approx(2 * math.pi * 3)
    r = np.linalg.norm(circle.points - [3.0, 0.0], axis=1)
    assert np.abs(r - 3).max() < 1e-3
    assert abs(circle.heading) < 0.01  # starts at the origin heading +z

    f8 = load_path("figure8:3")
    assert f8.length == pytest.approx(4 * math.pi * 3)
    half = f8.points.shape[0] // 2
    assert np.linalg.norm(f8.points[half]) < 0.05  # back through the origin after one circle
    assert f8.points[: half - 5, 0].min() > -1e-9 and f8.points[half + 5 : -5, 0].max() < 1e-9

    zz = load_path("zigzag:5:40")
    assert zz.length == pytest.approx(40)
    d = np.diff(zz.points, axis=0)
    heading = np.degrees(np.arctan2(d[:, 0], d[:, 1]))
    assert set(np.round(heading).astype(int)) == {45, -45}  # legs at ±45°: 90° corners
    corners = np.flatnonzero(np.diff(np.sign(heading)))
    assert np.allclose(np.diff(corners) * zz.step, 5.0, atol=zz.step)


def test_loops_repeat_and_points_follow_the_spec():
    p = load_path("circle:2:30")  # more than one lap
    assert p.length == pytest.approx(30)
    lap = 2 * math.pi * 2
    assert np.allclose(p.at(np.array([1.0]))[0], p.at(np.array([1.0 + lap]))[0], atol=1e-3)
    sq = path_from_spec({"points": [[0, 0], [0, 4], [4, 4], [4, 0]], "loop": True})
    assert sq.length == pytest.approx(16) and np.allclose(sq.points[-1], [0, 0])
    open_ = path_from_spec({"points": [[1, 2], [4, 6]]})
    assert open_.length == pytest.approx(5) and open_.heading == pytest.approx(math.atan2(3, 4))
    x, z = open_.at(np.array([-1.0, 2.5, 7.5]))  # clamped before, extended past the end
    assert np.allclose(np.stack([x, z], 1), [[1, 2], [2.5, 4], [5.5, 8]])


def test_a_json_file_and_inline_json_give_the_same_path(tmp_path):
    spec = {"points": [[0, 0], [0, 3], [2, 5]], "loop": False}
    f = tmp_path / "p.json"
    f.write_text(json.dumps(spec))
    a, b = load_path(str(f)), load_path(json.dumps(spec))
    assert np.array_equal(a.points, b.points)


BAD_PATHS = {
    "one point": ('{"points": [[0, 0]]}', "at least two points"),
    "no points": ('{"points": []}', "at least two points"),
    "NaN": ('{"points": [[0, 0], [NaN, 1]]}', "finite"),
    "zero length": ('{"points": [[1, 1], [1, 1], [1, 1]]}', "non-zero length"),
    "unknown shape": ("spiral:3", "expected a shape among line, circle, figure8, zigzag"),
    "size 0": ("circle:0", "> 0"),
    "size text": ("circle:big", "size in metres"),
    "point not a pair": ('{"points": [[0, 0], [1, 2, 3]]}', "[x, z]"),
    "long open path": ('{"points": [[0, 0], [0, 1]], "length": 5}', "length ≤"),
    "not json": ("{points: 1}", "expected JSON"),
    "no such file": ("nowhere.json", "no such file"),
}


@pytest.mark.parametrize("name", sorted(BAD_PATHS))
def test_bad_paths_are_input_errors(name):
    text, msg = BAD_PATHS[name]
    with pytest.raises(InputError) as err:
        load_path(text)
    assert msg in str(err.value), str(err.value)


def test_track_stays_on_its_branch_where_a_figure_eight_crosses():
    p = load_path("figure8:3")
    s = np.linspace(0, p.length, 3000)
    x, z = p.at(s)
    # a walker 0.2 m to the right of the path (right of heading +z is −x)
    d = np.gradient(np.stack([x, z], 1), axis=0)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    xz = np.stack([x, z], 1) + 0.2 * np.stack([-d[:, 1], d[:, 0]], 1)
    ts, td = track(p, xz)
    assert np.abs(ts - s)[10:-10].max() < 0.05  # no jump to the other loop at the crossing
    assert np.abs(td[10:-10] - 0.2).max() < 1e-3
    m = follow_metrics(p, xz, fps=120.0, source_speed=1.0)
    assert m["deviation_mean_m"] == pytest.approx(0.2, abs=0.01)
    assert m["finished"] and m["progress_fraction"] > 0.99
    assert m["progress_ratio"] == pytest.approx(p.length / (3000 / 120.0), rel=0.01)


# ---- the search on real data --------------------------------------------------------------------


@pytest.fixture(scope="session")
def walk16(tmp_path_factory):
    """CMU subject 16 walking (the embedded dataset): segments L=30, Nb=10 and the default graph."""
    root = WALK
    tmp = tmp_path_factory.mktemp("follow16")
    clips = []
    for amc in sorted(root.glob("*.amc")):
        convert(root / "16.asf", amc, tmp / f"{amc.stem}.h5")
        clips.append(tmp / f"{amc.stem}.h5")
    seg = write_segments(tmp / "segments.h5", clips, 30, 10)
    r = build_graph(compute_distances(seg, "joint_angle").distances, seg, threshold="auto")
    gpath = tmp / "graph.graphml"
    write_graph(gpath, r, seg, segments_fingerprint=seg.fingerprint)
    return {"tmp": tmp, "seg": seg, "graph": load_graph(gpath, seg), "gpath": gpath, "root": root}


def _follow(w, spec, **kw):
    path = load_path(spec)
    walk, stats = plan_follow(w["graph"], w["seg"], path, **kw)
    synth = assemble(w["seg"], walk)
    xz = synth.root_translation[:, [0, 2]] * w["seg"].meters_per_unit
    return path, walk, stats, synth, xz


@pytest.mark.slow
def test_the_walk_is_a_graph_walk_the_assembly_shares(walk16):
    seg, g = walk16["seg"], walk16["graph"]
    _, walk, stats, synth, xz = _follow(walk16, "zigzag:3:12")
    nat = seg.natural_next()
    for a, b, tr in zip(walk.nodes[:-1], walk.nodes[1:], walk.transition[1:]):
        assert b in g.targets[int(a)]
        assert tr == (nat[a] != b)
    length = seg.seg_stop - seg.seg_start
    step = length[walk.nodes[:-1]] - np.where(walk.transition[1:], seg.blend, 0)
    assert np.array_equal(np.diff(walk.output_start), step)
    assert np.array_equal(walk.output_stop[:-1], walk.output_start[1:])
    assert walk.total == walk.output_stop[-1] and walk.total - seg.blend >= walk.n_frames
    # the planner's model of the root (tables + alignment rule) is what assembly builds
    off = ~synth.blended
    assert np.abs(stats.planned[off] - xz[off]).max() < 1e-6
    assert np.abs(stats.planned - xz).max() < 0.05  # inside blends: between the two tracks


def test_starts_on_the_first_point_facing_along_the_first_segment(walk16):
    seg = walk16["seg"]
    spec = json.dumps({"points": [[2.0, -1.0], [5.0, 3.0], [5.0, 9.0]]})
    path, walk, _, synth, xz = _follow(walk16, spec)
    assert np.allclose(xz[0], [2.0, -1.0], atol=1e-9)
    face = root_facing(root_global(synth.local_rotations[0, 0], seg.rig.axes[0]))
    assert face == pytest.approx(math.atan2(3.0, 4.0), abs=1e-9)
    s, _ = track(path, xz)
    assert s[-1] >= path.length - 1e-6 and s[-2] < path.length  # ends when the path is done


def test_same_inputs_same_walk_and_frames_cap(walk16):
    _, a, _, _, _ = _follow(walk16, "circle:3")
    _, b, _, _, _ = _follow(walk16, "circle:3")
    assert np.array_equal(a.nodes, b.nodes) and a.n_frames == b.n_frames
    assert a.start == b.start
    _, c, stats, synth, _ = _follow(walk16, "circle:3", max_frames=600)
    assert c.n_frames == 600 and synth.root_translation.shape[0] == 600
    assert not stats.finished
    assert np.array_equal(c.nodes[: c.nodes.size - 3], a.nodes[: c.nodes.size - 3])


def test_follows_a_line_and_a_figure_eight_closely(walk16):
    """A short version of the issue's targets (the full ones are in benchmarks/bench_follow.py)."""
    path, walk, stats, _, xz = _follow(walk16, "line:15")
    m = follow_metrics(path, xz, walk16["seg"].fps, stats.source_speed)
    assert m["finished"] and m["deviation_mean_m"] <= 0.15, m
    assert m["progress_ratio"] >= 0.9, m
    path, walk, stats, _, xz = _follow(walk16, "figure8:3", max_frames=2400)
    m = follow_metrics(path, xz, walk16["seg"].fps, stats.source_speed)
    assert m["deviation_mean_m"] <= 0.20 and m["deviation_p95_m"] <= 0.50, m
    assert m["progress_ratio"] >= 0.9, m


def test_the_horizon_is_as_given_or_by_the_graphs_connectivity(walk16):
    _, _, stats, _, _ = _follow(walk16, "line:3")
    g = walk16["graph"]
    deg = np.mean([g.targets[int(i)].size for i in g.nodes])
    assert deg >= 4 and stats.horizon == 2.5  # the embedded walk: ~7 successors per node
    _, _, stats, _, _ = _follow(walk16, "line:3", params=FollowParams(horizon=1.5))
    assert stats.horizon == 1.5
    with pytest.raises(InputError, match="commit"):
        FollowParams(horizon=0.5, commit=1.0).check()
    FollowParams(commit=2.5).check()  # auto horizon: the commit fits the shortest
    with pytest.raises(InputError, match="shortest automatic"):
        FollowParams(commit=2.6).check()


def test_without_the_search_a_walk_does_not_follow(walk16):
    """The deviation figure can fail: random walks from the same start and placement leave the
    path (the start the planner picks begins a long straight clip, so one seed alone may not)."""
    from mgpipe.synth.walk import plan_walk

    path, walk, _, _, xz = _follow(walk16, "line:15")
    followed = follow_metrics(path, xz, walk16["seg"].fps)["deviation_mean_m"]
    devs = []
    for seed in range(8):
        rnd = plan_walk(
            walk16["graph"], walk16["seg"], walk.n_frames, seed=seed, start=int(walk.nodes[0])
        )
        rnd.start = walk.start
        xz = assemble(walk16["seg"], rnd).root_translation[:, [0, 2]]
        m = follow_metrics(path, xz * walk16["seg"].meters_per_unit, walk16["seg"].fps)
        devs.append(m["deviation_mean_m"])
    assert np.median(devs) > 5 * followed and max(devs) > 0.5, (followed, devs)


def test_transition_cost_trades_seams_for_deviation(walk16):
    _, free, _, _, xz0 = _follow(walk16, "zigzag:4:16", params=FollowParams(transition_cost=0.0))
    _, dear, _, _, xz1 = _follow(walk16, "zigzag:4:16", params=FollowParams(transition_cost=0.1))
    assert dear.transition.sum() < free.transition.sum()


# ---- command line -------------------------------------------------------------------------------


def test_cli_follow_writes_the_motion_and_metrics_measure_it(walk16, tmp_path, capsys):
    seg = walk16["seg"]
    out, tsv, js = tmp_path / "f.amc", tmp_path / "f.tsv", tmp_path / "m.json"
    args = [str(walk16["gpath"]), seg.path, "-o", str(out), "--path", str(tsv)]
    assert main(["synthesize", *args, "--follow", "line:8"]) == 0
    said = capsys.readouterr().out
    assert "followed the whole path (8.0 m) in" in said and "deviation mean" in said
    rows = read_path(tsv)
    assert rows[0]["output_start"] == 0 and rows[-1]["output_stop"] > 0
    asf = walk16["root"] / "16.asf"
    srcs = sorted(walk16["root"].glob("*.amc"))
    assert main(["metrics", str(out), "--asf", str(asf), "--sources", *map(str, srcs[:3]),
                 "--follow", "line:8", "--json", str(js)]) == 0  # fmt: skip
    rep = json.loads(js.read_text())
    assert rep["follow"]["finished"] and rep["follow"]["deviation_mean_m"] < 0.15
    again = evaluate(out, asf, [], follow="line:8")["follow"]
    assert again["deviation_max_m"] == rep["follow"]["deviation_max_m"]


@pytest.mark.slow
def test_cli_follow_reports_every_corner_and_names_the_limit(walk16, tmp_path, capsys):
    """A zigzag's corners: the log says how many were kept and warns for each other one with
    the limit; metrics.json has the same outcomes (from the written motion) and the table."""
    seg = walk16["seg"]
    out, js = tmp_path / "z.amc", tmp_path / "m.json"
    args = [str(walk16["gpath"]), seg.path, "-o", str(out), "--follow", "zigzag:3", "--frames"]
    assert main(["synthesize", *args, "1440"]) == 0
    said = capsys.readouterr()
    line = [x for x in said.out.splitlines() if x.startswith("corners: ")]
    assert len(line) == 1, said.out
    kept, total = (int(v) for v in line[0].split()[1:4:2])
    warned = [x for x in said.err.splitlines() if ": corner at " in x]
    assert all("limit: " in x for x in warned), warned
    asf = walk16["root"] / "16.asf"
    srcs = sorted(walk16["root"].glob("*.amc"))
    assert main(["metrics", str(out), "--asf", str(asf), "--sources", *map(str, srcs),
                 "--follow", "zigzag:3", "--json", str(js)]) == 0  # fmt: skip
    f = json.loads(js.read_text())["follow"]
    rows = [r for r in f["corners"] if r["reached"]]
    assert total == len(f["corners"]) == 7 and len(rows) >= 3  # 12 s: past three corners
    assert sum(r["outcome"] == "kept" for r in f["corners"]) == kept
    assert len(warned) == len(rows) - kept  # one per corner reached and not kept
    for r in rows:
        assert (r["outcome"] == "kept") == (r["deviation_max_m"] <= 0.25 and r["pace"] >= 0.7), r
        assert r["needs_radius_m"] == pytest.approx(0.25 / (1 - math.sqrt(0.5)), rel=1e-3)
    assert any(r["left_deg_s"] for r in f["turning_table"] if r["left_deg_s"] is not None)


def test_cli_follow_a_finished_path_says_no_warning(walk16, tmp_path, capsys):
    """line:4 ends where the planned track ends it; the written root falls a few millimetres
    short (the blends): that is finished, not "the frame cap"."""
    seg = walk16["seg"]
    out = tmp_path / "f.amc"
    assert (
        main(["synthesize", str(walk16["gpath"]), seg.path, "-o", str(out), "--follow", "line:4"])
        == 0
    )
    assert "WARNING" not in capsys.readouterr().err
    m = evaluate(out, walk16["root"] / "16.asf", [], follow="line:4")["follow"]
    assert m["finished"] and m["progress_m"] > 4.0 - 0.02, m


def test_cli_follow_unreachable_path_warns_but_writes(walk16, tmp_path, capsys):
    seg = walk16["seg"]
    out = tmp_path / "tight.amc"
    tight = json.dumps({"points": [[0, 0], [0, 1], [0.3, 1], [0.3, 0]], "loop": True, "length": 8})
    code = main(["synthesize", str(walk16["gpath"]), seg.path, "-o", str(out), "--follow", tight])
    err = capsys.readouterr().err
    assert code == 0 and out.exists()
    assert "WARNING" in err and "does not follow this path within 0.5 m" in err, err


@pytest.mark.parametrize("name", ["one point", "NaN", "zero length", "unknown shape"])
def test_cli_bad_path_one_line_exit_2_nothing_written(walk16, tmp_path, capsys, name):
    seg = walk16["seg"]
    out = tmp_path / "bad.amc"
    text = BAD_PATHS[name][0]
    code = main(["synthesize", str(walk16["gpath"]), seg.path, "-o", str(out), "--follow", text])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("ERROR ") and err.count("\n") == 1, err
    assert not out.exists()


# ---- figures ----------------------------------------------------------------------------------


@pytest.mark.slow
def test_render_draws_the_path_under_the_trajectory_and_on_the_ground(walk16, tmp_path):
    from PIL import Image

    from mgpipe.io.graphml import GraphArrays
    from mgpipe.motion.kinematics import forward_kinematics
    from mgpipe.synth.writer import write_outputs
    from mgpipe.viz.render import RenderInputs, read_path_table, render_animation
    from mgpipe.viz.render.animation import TARGET
    from mgpipe.viz.render.figures import plot_trajectory

    seg = walk16["seg"]
    path, _, _, synth, _ = _follow(walk16, "zigzag:3:12")
    tsv = tmp_path / "z.tsv"
    write_outputs(tmp_path / "z.amc", seg, synth, path_tsv=tsv)
    inp = RenderInputs(
        dataset="walk",
        seg=seg,
        distances=np.zeros((seg.n, seg.n)),
        distance_units="deg",
        metric="joint_angle",
        graph=GraphArrays.empty(),
        threshold=1.0,
        removed=np.zeros(0, dtype=np.int64),
        positions=forward_kinematics(seg.rig, synth.root_translation, synth.local_rotations)[0],
        path=read_path_table(tsv),
    )

    def band(png):  # pixels of the path's grey band (matplotlib "0.78")
        a = np.asarray(Image.open(png).convert("RGB")).astype(int)
        return int((np.abs(a - 199).max(axis=-1) <= 1).sum())

    def purple(gif):  # pixels of the path's colour over the GIF's frames
        im, n = Image.open(gif), 0
        for k in range(0, im.n_frames, 10):
            im.seek(k)
            a = np.asarray(im.convert("RGB")).astype(int)
            n += int((np.abs(a - np.array(TARGET)).max(axis=-1) <= 12).sum())
        return n

    plot_trajectory(inp, tmp_path / "plain.png")
    render_animation(inp, tmp_path / "plain.gif", seconds=3.0)
    inp.target = path
    plot_trajectory(inp, tmp_path / "path.png")
    render_animation(inp, tmp_path / "path.gif", seconds=3.0)
    assert band(tmp_path / "path.png") > band(tmp_path / "plain.png") + 1000
    assert purple(tmp_path / "plain.gif") == 0 and purple(tmp_path / "path.gif") > 500


def test_the_log_says_when_the_frame_cap_ended_the_path_as_asked():
    """Issue 22 #4: 'followed 61.4 of 400.0 m in 60.0 s' read as a failure when --frames capped
    it; the log says the cap asked for it."""
    from mgpipe.cli.commands.synthesize import _followed

    m = {"progress_m": 61.4, "seconds": 60.0}
    assert _followed(m, 400.0, False, 7200) == (
        "followed the first 61.4 m of the 400.0 m path in 60.0 s, as long as --frames 7200 asked"
    )
    assert _followed(m, 61.4, True, None) == "followed the whole path (61.4 m) in 60.0 s"
    assert _followed(m, 400.0, False, None) == "followed 61.4 of 400.0 m in 60.0 s"


@pytest.mark.parametrize("arg", ['{"shape": "blob"}', "circle:abc"])
def test_an_inline_path_error_names_the_option_as_every_error_does(built, tmp_path, capsys, arg):
    """Issue 22 #12: errors named options two ways (``ERROR <--follow>:``, ``ERROR --frames:``)."""
    argv = [str(built / "graph.graphml"), str(built / "segments.h5"), "-o", str(tmp_path / "o.amc")]
    assert main(["synthesize", *argv, "--follow", arg]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith("ERROR --follow: expected "), line
