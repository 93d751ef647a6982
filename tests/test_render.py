"""mgpipe render: every figure and the animation exist, have their size, show something, and the
seam detector flags real seams. Inputs are fabricated to the file contract (docs/formats.md) from
truncated real clips (the embedded walk), so these tests do not depend on the distances, graph or
synthesis code; one end-to-end test runs the real stages when they are installed.

Timing lives in benchmarks/bench_render.py, not here.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import h5py
import networkx as nx
import numpy as np
import pytest
from conftest import WALK
from PIL import Image

from mgpipe.cli.main import main
from mgpipe.core.errors import InputError
from mgpipe.core.skeleton import Motion
from mgpipe.evaluate import metrics
from mgpipe.graph.segments import write_segments
from mgpipe.io.amc import parse_amc, write_amc
from mgpipe.io.asf import parse_asf
from mgpipe.io.h5 import FORMAT_VERSION
from mgpipe.io.pathtable import PATH_REQUIRED
from mgpipe.io.store import write_clip
from mgpipe.viz import render
from mgpipe.viz.render import animation, camera, canvas, figures, inputs

CLIPS = ("16_32", "16_11", "16_18")  # the embedded walk's three longest: a walk, a veer, a turn
FRAMES_PER_CLIP = 500
L, NB = 30, 10


# --------------------------------------------------------------------------------------------
# fabricated stage outputs, written to the contract


def _fabricate(root: Path, cut_every: int = 4) -> dict[str, Path]:
    """segments.h5 (real, truncated clips), distances.h5, graph.graphml + .json, OUT.amc, path.tsv.

    The walk follows natural edges and every ``cut_every`` segments jumps to another clip's segment
    with a *hard cut and no alignment*: the root teleports there, a seam no source clip contains.
    """
    skel = parse_asf(WALK / "16.asf")
    clip_files, motions = [], []
    for name in CLIPS:
        m = parse_amc(WALK / f"{name}.amc", skel)
        m.channels, m.frame_numbers = (
            m.channels[:FRAMES_PER_CLIP],
            m.frame_numbers[:FRAMES_PER_CLIP],
        )
        p = root / "clips" / f"{name}.h5"
        write_clip(
            p, skel, m, fps=120.0, name=name, source_sha256=f"{name}-first-{FRAMES_PER_CLIP}"
        )
        clip_files.append(p)
        motions.append(m)
    seg = write_segments(root / "segments.h5", clip_files, L, NB)
    n = seg.n
    # distances: pose (root-relative joint positions) at the end of i vs the start of j
    rel = seg.positions - seg.positions[:, :1]
    a, b = rel[seg.seg_row_stop - 1], rel[seg.seg_row_start]
    d = np.linalg.norm(a[:, None] - b[None], axis=-1).mean(axis=-1) * seg.meters_per_unit * 100
    with h5py.File(root / "distances.h5", "w") as h5:
        h5["distances"] = d
        h5.attrs.update(
            format="mgpipe-distances",
            format_version=FORMAT_VERSION,
            metric="fabricated",
            units="cm per joint",
            blend=NB,
            segments_fingerprint=seg.fingerprint,
        )
    off = ~np.eye(n, dtype=bool)
    t = float(np.percentile(d[off], 5))
    nxt = seg.natural_next()
    g = nx.DiGraph()
    removed = [0]  # pretend pruning removed segment 0
    for i in range(1, n):
        g.add_node(
            str(i),
            clip=seg.clip_names[seg.seg_clip[i]],
            clip_index=int(seg.seg_clip[i]),
            start=int(seg.seg_start[i]),
            stop=int(seg.seg_stop[i]),
        )
    for i in range(1, n):
        out = {int(j): float(d[i, j]) for j in np.flatnonzero((d[i] < t) & off[i]) if j != 0}
        if nxt[i] > 0:
            out.setdefault(int(nxt[i]), float(d[i, nxt[i]]))
        for j, dist in out.items():
            g.add_edge(
                str(i), str(j), weight=1.0 / len(out), distance=dist, natural=bool(j == nxt[i])
            )
    g.graph.update(threshold=t, removed_nodes=",".join(map(str, removed)), scc_fraction=(n - 1) / n)
    nx.write_graphml(g, root / "graph.graphml")
    (root / "graph.json").write_text(json.dumps({"threshold": t, "removed_nodes": removed}))
    # walk: natural runs, then a hard cut into another clip
    per_clip = [np.flatnonzero(seg.seg_clip == k) for k in range(len(CLIPS))]
    nodes, trans, k, clip = [], [], 0, 0
    i = int(per_clip[0][1])
    while len(nodes) < 3 * len(per_clip[0]):
        nodes.append(i)
        trans.append(bool(len(nodes) > 1 and k == 0))
        k = (k + 1) % cut_every
        if k == 0 or nxt[i] < 0:
            clip = (clip + 1) % len(CLIPS)
            cand = per_clip[clip][1:-cut_every]
            i, k = int(cand[(7 * len(nodes)) % len(cand)]), 0
        else:
            i = int(nxt[i])
    lengths = seg.seg_stop[nodes] - seg.seg_start[nodes]
    starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    chans = np.concatenate(
        [motions[seg.seg_clip[s]].channels[seg.seg_start[s] : seg.seg_stop[s]] for s in nodes]
    )
    m0 = motions[0]
    write_amc(
        root / "out.amc",
        Motion(
            channels=chans,
            channel_bones=m0.channel_bones,
            channel_dofs=m0.channel_dofs,
            bone_order=m0.bone_order,
            frame_numbers=np.arange(1, len(chans) + 1),
            angle_unit=m0.angle_unit,
        ),
    )
    rows = ["\t".join(PATH_REQUIRED)]
    for step, (s, o, ln, tr) in enumerate(zip(nodes, starts, lengths, trans)):
        rows.append(
            f"{step}\t{s}\t{seg.clip_names[seg.seg_clip[s]]}\t{seg.seg_start[s]}\t{seg.seg_stop[s]}"
            f"\t{o}\t{o + ln}\t{int(tr)}"
        )
    (root / "path.tsv").write_text("\n".join(rows) + "\n")
    return {
        "segments": root / "segments.h5",
        "distances": root / "distances.h5",
        "graph": root / "graph.graphml",
        "amc": root / "out.amc",
        "path": root / "path.tsv",
        "frames": len(chans),
    }


@pytest.fixture(scope="module")
def fab(tmp_path_factory) -> dict:
    return _fabricate(tmp_path_factory.mktemp("render_inputs"))


def _cli(fab: dict, out: Path, *extra: str) -> int:
    return main(
        [
            "render",
            "--segments",
            str(fab["segments"]),
            "--distances",
            str(fab["distances"]),
            "--graph",
            str(fab["graph"]),
            "--amc",
            str(fab["amc"]),
            "--path",
            str(fab["path"]),
            "--dataset",
            "walker_test",
            "--plots-dir",
            str(out / "plots"),
            "--gif",
            str(out / "walk.gif"),
            "--no-mp4",
            *extra,
        ]
    )


@pytest.fixture(scope="module")
def rendered(fab, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("render_out")
    assert _cli(fab, out) == 0
    return out


# --------------------------------------------------------------------------------------------
# outputs


def _not_blank(im: Image.Image, min_std: float = 10.0) -> float:
    a = np.asarray(im.convert("RGB"), dtype=float)
    assert a.std() > min_std, "image is (nearly) uniform"
    return float(a.std())


@pytest.mark.slow
@pytest.mark.parametrize("name", list(render.FIGURES))
def test_figure_exists_with_size_and_content(rendered, name):
    p = rendered / "plots" / f"{name}.png"
    assert p.exists()
    im = Image.open(p)
    assert im.format == "PNG"
    size = figures.graph_figsize(len(CLIPS)) if name == "graph" else render.FIGSIZE[name]
    assert im.size == (round(size[0] * render.DPI), round(size[1] * render.DPI))
    _not_blank(im)
    assert "Software" not in im.info  # no version stamp: same inputs, same bytes


def test_gif_frame_count_size_and_motion(rendered, fab):
    im = Image.open(rendered / "walk.gif")
    assert im.format == "GIF"
    assert im.size == render.GIF_SIZE
    assert im.n_frames == 300  # 10 s at 30 fps; the walk is longer than 10 s
    assert fab["frames"] / 120 > 10
    blue = np.array(animation.LEFT)
    figure_px, frames = [], []
    for k in (0, 100, 299):
        im.seek(k)
        a = np.asarray(im.convert("RGB"), dtype=int)
        frames.append(a)
        _not_blank(Image.fromarray(a.astype(np.uint8)))
        figure_px.append(int((np.abs(a - blue).sum(-1) < 30).sum()))
    assert min(figure_px) > 100, f"left-side bones hardly visible: {figure_px} px"
    assert np.abs(frames[0] - frames[1]).sum() > 0, "animation does not change"


def test_gif_frames_the_figure_and_its_head_shows_the_facing(rendered):
    """The figure fills the rows between the text and the timeline, no empty upper half of ground
    (on these frames the limbs begin 14–19 % down those rows and span 74–81 % of them; with the
    fixed 110 px/m camera aimed 0.9 m up it was 28–51 % and 49–57 %), and the head carries a nose
    in the facing colour."""
    im = Image.open(rendered / "walk.gif")
    top, bottom = animation.TEXT_TOP, im.size[1] - animation.TEXT_BOTTOM
    for k in (0, 150, 299):
        im.seek(k)
        a = np.asarray(im.convert("RGB"), dtype=int)[top:bottom]
        body = (np.abs(a - np.array(animation.LEFT)).sum(-1) < 30) | (
            np.abs(a - np.array(animation.RIGHT)).sum(-1) < 30
        )
        rows = np.flatnonzero(body.any(axis=1)) / (bottom - top)
        assert rows.min() < 0.25, f"frame {k}: limbs start {rows.min():.0%} down the free rows"
        assert np.ptp(rows) > 0.65, f"frame {k}: limbs span {np.ptp(rows):.0%} of the free rows"
        nose = (np.abs(a - np.array(animation.NOSE)).sum(-1) < 30).sum()
        assert nose > 5, f"frame {k}: no nose on the head ({nose} px)"


def test_nose_points_where_the_figure_walks(fab):
    """On screen the nose points the way the root moves over the next half second, wherever the
    walk is straight (on curves the hips turn ahead of the path) and crosses the screen (the 34
    such frames of this walk)."""
    inp = render.load_inputs(
        fab["segments"], fab["distances"], fab["graph"], fab["amc"], fab["path"], "t"
    )
    frames = animation.animation_frames(inp, 30.0, 10.0)
    fig = animation.stage_figure(inp, frames, animation.DEFAULT_CAMERA, (960, 720))
    nose_du = fig.nose[:, 1, 0] - fig.nose[:, 0, 0]
    root = inp.positions[:, 0] * inp.mpu
    mid, ahead = np.minimum(frames + 30, len(root) - 1), np.minimum(frames + 60, len(root) - 1)
    walk_du = np.diff(fig.camera.project(np.stack([root[frames], root[ahead]], 1))[..., 0])[:, 0]
    first, second = root[mid] - root[frames], root[ahead] - root[mid]
    turn = np.abs(
        np.angle(
            np.exp(
                1j * (np.arctan2(second[:, 0], second[:, 2]) - np.arctan2(first[:, 0], first[:, 2]))
            )
        )
    )
    starts = inputs.transition_windows(inp)[:, 0]
    cut = np.array([np.any((starts > f) & (starts <= f + 60)) for f in frames])  # root teleports
    # straight, and both clearly across the screen (a nose seen end-on has no sign to compare)
    straight = (turn < np.radians(5)) & ~cut & (np.abs(walk_du) > 10) & (np.abs(nose_du) > 20)
    assert straight.sum() > 30
    agree = np.sign(nose_du[straight]) == np.sign(walk_du[straight])
    assert agree.mean() > 0.95, f"nose along the walk in {agree.mean():.0%} of frames"


def test_gif_timing_averages_fps_out(rendered):
    im = Image.open(rendered / "walk.gif")
    total = 0
    for k in range(im.n_frames):
        im.seek(k)
        total += im.info["duration"]
    assert abs(total - 10_000) <= 10  # centisecond durations alternate to hit 30 fps


def test_no_frame_to_animate_names_the_parameter_and_the_cli_its_flag(fab, tmp_path):
    from mgpipe.cli.main import build_parser, option_flags

    inp = render.load_inputs(
        fab["segments"], fab["distances"], fab["graph"], fab["amc"], fab["path"], "t"
    )
    with pytest.raises(InputError) as err:
        render.render_animation(inp, tmp_path / "a.gif", fps_out=30.0, seconds=0.01)
    assert err.value.param == "seconds" and not (tmp_path / "a.gif").exists()
    flags = option_flags(build_parser().commands["render"])
    assert str(err.value.as_option(flags)).startswith("--seconds: expected at least one output")


def test_every_registered_figure_has_a_caption_a_function_and_a_target():
    """The figure registry is the one list: each figure is drawn by render (its function, the
    render stage's code hash covers its module), asked for by the workflow's targets and
    captioned in the report, and no caption is left over from a figure that is gone."""
    from mgpipe.viz.registry import REGISTRY
    from mgpipe.workflow import codehash
    from mgpipe.workflow.targets import CAPTIONS, path_targets, render_targets

    reports = Path(__file__).resolve().parents[1] / "workflow" / "report"
    names = [f.name for f in REGISTRY]
    assert list(render.FIGURES) == names and len(set(names)) == len(names)
    render_code = codehash.stage_files("render")
    for f in REGISTRY:
        assert render.FIGURES[f.name] is f.load(), f.name
        assert (reports / f.caption).is_file(), f"{f.name}: no workflow/report/{f.caption}"
        assert CAPTIONS[f.name] == f.caption
        assert f"results/d/plots/{f.name}.png" in render_targets("d")
        assert f"results/d/paths/p/plots/{f.name}.png" in path_targets("d", "p")
        module = f.function.split(":")[0].removeprefix("mgpipe.").replace(".", "/") + ".py"
        assert codehash.PACKAGE_ROOT / module in render_code, f"{f.function}: not in the hash"
    captions = {p.name for p in reports.glob("plot_*.rst")}
    assert captions == {f.caption for f in REGISTRY}, "captions without a registered figure"


@pytest.mark.slow
def test_short_output_gives_fewer_frames_and_custom_rate(fab, tmp_path):
    assert _cli(fab, tmp_path, "--seconds", "100", "--fps-out", "5") == 0
    n = Image.open(tmp_path / "walk.gif").n_frames
    assert n == int(np.ceil(fab["frames"] / 24))  # the whole output at every 24th frame


@pytest.mark.slow
def test_render_is_deterministic(fab, rendered, tmp_path):
    assert _cli(fab, tmp_path) == 0
    for name in render.FIGURES:
        assert (tmp_path / "plots" / f"{name}.png").read_bytes() == (
            rendered / "plots" / f"{name}.png"
        ).read_bytes(), name
    assert (tmp_path / "walk.gif").read_bytes() == (rendered / "walk.gif").read_bytes()


def test_no_temp_files_left(rendered):
    left = [p.name for p in rendered.rglob("*") if p.name.startswith(".")]
    assert left == []


# --------------------------------------------------------------------------------------------
# what the figures show


def test_hard_cuts_stand_out_as_seams(fab):
    inp = render.load_inputs(
        fab["segments"], fab["distances"], fab["graph"], fab["amc"], fab["path"], "t"
    )
    win = inputs.transition_windows(inp)
    assert win.shape[0] == int(inp.path.transition.sum()) > 5
    for fn in (metrics.mean_joint_acceleration, metrics.max_joint_acceleration):
        src = figures.source_values(inp.seg, fn)
        peaks = figures.seam_peaks(fn(inp.positions, inp.fps, inp.mpu), win)
        # a teleport of the root is a jump no captured motion makes
        assert (peaks > np.percentile(src, 99.9)).all(), fn.__name__
    # …and natural edges leave the output equal to the sources: no seam outside the cuts
    acc = metrics.mean_joint_acceleration(inp.positions, inp.fps, inp.mpu)
    quiet = np.ones(acc.shape[0], dtype=bool)
    for s0, _ in win:
        quiet[max(s0 - 2, 0) : s0 + 2] = False
    assert (
        np.nanmax(acc[quiet])
        <= figures.source_values(inp.seg, metrics.mean_joint_acceleration).max() + 1e-6
    )


def test_output_clip_index_follows_path(fab):
    inp = render.load_inputs(
        fab["segments"], fab["distances"], fab["graph"], fab["amc"], fab["path"], "t"
    )
    idx = inputs.output_clip_index(inp)
    assert idx.shape == (inp.positions.shape[0],)
    for k in range(inp.path.n):
        a, b = inp.path.output_start[k], inp.path.output_stop[k]
        assert (idx[a:b] == inp.seg.seg_clip[inp.path.node[k]]).all()


def test_removed_nodes_from_json_and_missing_nodes(fab):
    inp = render.load_inputs(
        fab["segments"], fab["distances"], fab["graph"], fab["amc"], fab["path"], "t"
    )
    assert inp.removed.tolist() == [0]
    assert inp.threshold > 0


# --------------------------------------------------------------------------------------------
# pure helpers (no data)


def test_joint_acceleration_recovers_constant_acceleration():
    fps, mpu, acc = 120.0, 0.5, 3.0  # 3 m/s² along x, in half-metre units
    t = np.arange(50) / fps
    pos = np.zeros((50, 2, 3))
    pos[:, :, 0] = (0.5 * acc * t**2 / mpu)[:, None]
    pos[:, 1, 0] *= 2  # joint 1 accelerates twice as hard
    mx = metrics.max_joint_acceleration(pos, fps, mpu)
    mean = metrics.mean_joint_acceleration(pos, fps, mpu)
    assert np.isnan(mx[[0, -1]]).all()
    np.testing.assert_allclose(mx[1:-1], 2 * acc, rtol=1e-9)
    np.testing.assert_allclose(mean[1:-1], 1.5 * acc, rtol=1e-9)
    speed = metrics.root_speed(pos, fps, mpu)
    np.testing.assert_allclose(speed[1:], (t[1:] + t[:-1]) / 2 * acc, rtol=1e-9)


def test_seam_peaks_matches_a_loop():
    rng = np.random.default_rng(3)
    v = rng.random(200)
    v[50] = np.nan
    win = np.array([[0, 10], [45, 55], [190, 200], [120, 130]])
    expect = [np.nanmax(v[max(a - 2, 0) : b + 2]) for a, b in win]
    np.testing.assert_allclose(figures.seam_peaks(v, win), expect)
    assert figures.seam_peaks(v, np.zeros((0, 2), dtype=int)).shape == (0,)


def test_view_basis_is_a_right_handed_rotation():
    b = camera.view_basis(np.radians([0.0, 33.0, 210.0]), 22.0)
    for m in b:
        np.testing.assert_allclose(m @ m.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(m) == pytest.approx(
            -1.0
        )  # rows right, up, into-screen: left-handed screen
        assert m[1, 1] > 0  # world up is screen up
    # azimuth 0 looks along +Z; +X is then on the screen's left (right-handed world, Y up)
    np.testing.assert_allclose(
        b[0, 2], [0, -np.sin(np.radians(22)), np.cos(np.radians(22))], atol=1e-12
    )
    assert b[0, 0, 0] == pytest.approx(-1.0)


def test_project_puts_target_at_anchor_and_up_is_up():
    basis = camera.view_basis(np.array([0.3]), 20.0)
    tgt = np.array([[[1.0, 0.9, -2.0]]])
    pts = tgt + np.array([[[0, 0, 0], [0, 1.0, 0]]])
    uvd = camera.project(pts, tgt, basis, 100.0, (240, 360 * 0.62))
    np.testing.assert_allclose(uvd[0, 0, :2], [240, 360 * 0.62])
    assert uvd[0, 1, 1] < uvd[0, 0, 1]  # higher in the world = higher on screen


def test_hip_facing_from_hips():
    names = ["root", "lhipjoint", "rhipjoint"]
    parents = np.array([-1, 0, 0])
    pos = np.zeros((4, 3, 3))
    for f, ang in enumerate(np.radians([0.0, 90.0, 180.0, -45.0])):
        left = np.array([np.cos(ang), 0, -np.sin(ang)])  # rest: left hip at +X, facing +Z
        pos[f, 1], pos[f, 2] = left * 0.1, -left * 0.1
    np.testing.assert_allclose(
        np.degrees(camera.hip_facing(pos, names, parents)), [0, 90, 180, -45], atol=1e-9
    )


def test_sides_pairs_only_true_left_right_names():
    s = camera.body_sides(
        ["root", "lowerback", "lfemur", "rfemur", "lhand", "head", "rhand", "ltoes"]
    )
    assert s.tolist() == [0, 0, 1, 2, 1, 0, 2, 0]


def test_clip_colors_distinct_for_many_clips():
    for n in (1, 3, 10, 15, 129):
        c = canvas.clip_colors(n)
        assert c.shape == (n, 3)
        assert len({tuple(np.round(x, 6)) for x in c}) == n


def test_gif_palette_fits_and_holds_drawing_colours():
    pal = animation.gif_palette(np.array([[1, 2, 3]] * 300))
    table = np.array(pal.getpalette()[:768]).reshape(-1, 3)
    for c in (animation.BG, animation.LEFT, animation.RIGHT, animation.TEXT, animation.FLASH):
        assert (table == c).all(axis=1).any(), c


# --------------------------------------------------------------------------------------------
# bad input


def test_path_table_errors_name_the_line(tmp_path):
    p = tmp_path / "path.tsv"
    p.write_text(
        "\t".join(PATH_REQUIRED) + "\n0\t1\tc\t0\t30\t0\t30\t0\n1\t2\tc\t30\tx\t30\t60\t0\n"
    )
    with pytest.raises(InputError) as e:
        render.read_path_table(p)
    assert e.value.line == 3 and "source_stop" in str(e.value)
    p.write_text("step\tnode\n0\t1\n")
    with pytest.raises(InputError, match="columns"):
        render.read_path_table(p)
    with pytest.raises(InputError):
        render.read_path_table(tmp_path / "missing.tsv")


def test_wrong_distance_shape_exits_2(fab, tmp_path, capsys):
    bad = tmp_path / "d.h5"
    with h5py.File(bad, "w") as h5:
        h5["distances"] = np.zeros((3, 3))
        h5.attrs.update(
            format="mgpipe-distances",
            format_version=FORMAT_VERSION,
            metric="m",
            units="u",
            blend=NB,
            segments_fingerprint="x",
        )
    rc = main(
        [
            "render",
            "--segments",
            str(fab["segments"]),
            "--distances",
            str(bad),
            "--graph",
            str(fab["graph"]),
            "--amc",
            str(fab["amc"]),
            "--path",
            str(fab["path"]),
            "--dataset",
            "x",
            "--plots-dir",
            str(tmp_path / "p"),
        ]
    )
    assert rc == 2
    assert "ERROR" in capsys.readouterr().err
    assert not (tmp_path / "p").exists() or not any((tmp_path / "p").iterdir())


# --------------------------------------------------------------------------------------------
# end to end with the real stages, when they are installed


@pytest.mark.slow
def test_render_real_pipeline_outputs(fab, tmp_path):
    import argparse

    from mgpipe.cli.main import build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    missing = {"distances", "graph", "synthesize"} - set(sub.choices)
    if missing:
        pytest.skip(f"stages not installed yet: {sorted(missing)}")
    seg = fab["segments"]
    assert main(["distances", str(seg), "-o", str(tmp_path / "distances.h5")]) == 0
    assert (
        main(
            [
                "graph",
                str(tmp_path / "distances.h5"),
                str(seg),
                "-o",
                str(tmp_path / "graph.graphml"),
            ]
        )
        == 0
    )
    assert (
        main(
            [
                "synthesize",
                str(tmp_path / "graph.graphml"),
                str(seg),
                "-o",
                str(tmp_path / "out.amc"),
                "--frames",
                "1800",
                "--seed",
                "0",
                "--path",
                str(tmp_path / "path.tsv"),
            ]
        )
        == 0
    )
    assert (
        main(
            [
                "render",
                "--segments",
                str(seg),
                "--distances",
                str(tmp_path / "distances.h5"),
                "--graph",
                str(tmp_path / "graph.graphml"),
                "--amc",
                str(tmp_path / "out.amc"),
                "--path",
                str(tmp_path / "path.tsv"),
                "--dataset",
                "walker_test",
                "--plots-dir",
                str(tmp_path / "plots"),
                "--gif",
                str(tmp_path / "w.gif"),
                "--no-mp4",
            ]
        )
        == 0
    )
    for name in render.FIGURES:
        _not_blank(Image.open(tmp_path / "plots" / f"{name}.png"))
    assert Image.open(tmp_path / "w.gif").n_frames == min(300, int(np.ceil(1800 / 4)))


@pytest.mark.skipif(shutil.which("ffmpeg") is None, reason="ffmpeg not on PATH: no MP4 is written")
def test_mp4_beside_gif_when_ffmpeg_exists(fab, tmp_path):
    assert (
        main(
            [
                "render",
                "--segments",
                str(fab["segments"]),
                "--distances",
                str(fab["distances"]),
                "--graph",
                str(fab["graph"]),
                "--amc",
                str(fab["amc"]),
                "--path",
                str(fab["path"]),
                "--dataset",
                "x",
                "--plots-dir",
                str(tmp_path / "plots"),
                "--gif",
                str(tmp_path / "w.gif"),
                "--seconds",
                "2",
            ]
        )
        == 0
    )
    mp4 = tmp_path / "w.mp4"
    assert mp4.exists() and mp4.stat().st_size > 1000
    probe = shutil.which("ffprobe")
    if probe:
        out = subprocess.run(
            [
                probe,
                "-v",
                "error",
                "-count_frames",
                "-select_streams",
                "v:0",
                "-show_entries",
                "stream=nb_read_frames",
                "-of",
                "csv=p=0",
                str(mp4),
            ],
            capture_output=True,
            text=True,
        )
        assert out.stdout.strip() == "60"


@pytest.mark.slow
def test_walk_without_transitions_renders(fab, tmp_path):
    """A walk along natural edges only (no seams to mark) still gives every output."""
    import dataclasses

    inp = render.load_inputs(
        fab["segments"], fab["distances"], fab["graph"], fab["amc"], fab["path"], "t"
    )
    seg = inp.seg
    nodes = np.flatnonzero(seg.seg_clip == 1)[1:]
    lengths = seg.seg_stop[nodes] - seg.seg_start[nodes]
    starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    path = render.PathTable(
        node=nodes,
        clip=[seg.clip_names[1]] * nodes.size,
        output_start=starts,
        output_stop=starts + lengths,
        transition=np.zeros(nodes.size, dtype=bool),
    )
    rows = slice(int(seg.seg_row_start[nodes[0]]), int(seg.seg_row_stop[nodes[-1]]))
    plain = dataclasses.replace(inp, path=path, positions=seg.positions[rows])
    times = render.render_all(plain, tmp_path / "plots", tmp_path / "a.gif", seconds=2.0)
    assert set(times) == set(render.FIGURES) | {"animation"}
    for name in render.FIGURES:
        _not_blank(Image.open(tmp_path / "plots" / f"{name}.png"))
    assert Image.open(tmp_path / "a.gif").n_frames == 60


@pytest.mark.slow
def test_mp4_frames_are_piped_to_ffmpeg(fab, tmp_path, monkeypatch):
    """Our side of the ffmpeg protocol, with a stand-in ffmpeg that records its input."""
    bindir = tmp_path / "bin"
    bindir.mkdir()
    fake = bindir / "ffmpeg"
    fake.write_text('#!/bin/sh\nfor a; do last=$a; done\necho "$@" > "$0.args"\nwc -c > "$last"\n')
    fake.chmod(0o755)
    monkeypatch.setenv("PATH", f"{bindir}:{__import__('os').environ['PATH']}")
    assert (
        main(
            [
                "render",
                "--segments",
                str(fab["segments"]),
                "--distances",
                str(fab["distances"]),
                "--graph",
                str(fab["graph"]),
                "--amc",
                str(fab["amc"]),
                "--path",
                str(fab["path"]),
                "--dataset",
                "x",
                "--plots-dir",
                str(tmp_path / "plots"),
                "--gif",
                str(tmp_path / "w.gif"),
                "--seconds",
                "1",
            ]
        )
        == 0
    )
    mp4 = tmp_path / "w.mp4"
    w, h = render.GIF_SIZE
    assert int(mp4.read_text().strip()) == w * h * 3 * 30
    assert not list(tmp_path.glob(".w.mp4.*"))  # written through a temp name, then renamed
    args = (bindir / "ffmpeg.args").read_text().split()
    assert args[args.index("-s") + 1] == f"{w}x{h}" and args[args.index("-r") + 1] == "30"
    assert args[args.index("-pix_fmt") + 1] == "rgb24" and "libx264" in args
