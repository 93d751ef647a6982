"""mgpipe viewer: the page holds the frames it says (checked against our FK), is small, byte-
identical for equal inputs, needs no network, and renders in headless Chromium without a
JavaScript error.

Inputs come from the real stages on four clips of the embedded walk dataset (data/walk), once per
session. Timing lives in benchmarks/bench_viewer.py, not here.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from conftest import REPO, WALK
from PIL import Image

from mgpipe.cli.main import main
from mgpipe.core.errors import InputError
from mgpipe.graph.segments import read_segments
from mgpipe.io.amc import parse_amc
from mgpipe.io.pathtable import read_path
from mgpipe.motion.kinematics import motion_positions
from mgpipe.viz.viewer import (
    BLEND_COLOR,
    DATA_ID,
    SCENE_ID,
    SIDE_COLORS,
    build_html,
    frame_step,
    load_motion,
    read_viewer_data,
    write_viewer,
)
from mgpipe.viz.viewer import page as viewer_page

CLIPS = ("16_15", "16_16", "16_21", "16_32")
FRAMES = 2400  # 20 s at 120 fps


@pytest.fixture(scope="session")
def walk(tmp_path_factory) -> dict[str, Path]:
    """segments.h5, a 20 s synthesized walk.amc and its path.tsv, by the real stages."""
    root = tmp_path_factory.mktemp("viewer_walk")
    clips = []
    for c in CLIPS:
        out = root / "clips" / f"{c}.h5"
        assert main(["convert", str(WALK / "16.asf"), str(WALK / f"{c}.amc"), "-o", str(out)]) == 0
        clips.append(str(out))
    f = {k: root / n for k, n in [("segments", "segments.h5"), ("amc", "walk.amc")]}
    f["path"] = root / "path.tsv"
    seg, dist, graph = str(f["segments"]), str(root / "distances.h5"), str(root / "graph.graphml")
    for argv in (
        ["segment", *clips, "-o", seg, "--length", "30", "--blend", "10"],
        ["distances", seg, "-o", dist, "--no-progress"],
        ["graph", dist, seg, "-o", graph],
        ["synthesize", graph, seg, "-o", str(f["amc"]), "--frames", str(FRAMES)]
        + ["--seed", "0", "--path", str(f["path"])],
    ):
        assert main(argv) == 0, argv
    return f


@pytest.fixture(scope="session")
def page(walk, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("viewer_page") / "viewer.html"
    write_viewer(out, walk["segments"], walk["amc"], walk["path"], title="walk")
    return out


def fk_metres(walk) -> np.ndarray:
    """(F, J, 3) joint positions of the AMC by our FK, in metres (computed here, not by the
    viewer)."""
    seg = read_segments(walk["segments"], frames=False)
    return motion_positions(seg.skeleton, parse_amc(walk["amc"], seg.skeleton), seg.rig) * (
        seg.meters_per_unit
    )


# --------------------------------------------------------------------------------------------
# the embedded data


def test_embedded_frames_are_the_fk_positions(walk, page):
    data = read_viewer_data(page.read_text(encoding="utf-8"))
    pos = fk_metres(walk)
    step = data["step"]
    assert step == 4 and data["fps"] == 120 and data["fps_view"] == 30
    assert data["frames"] == list(range(0, FRAMES, step))
    assert data["positions"].shape == (FRAMES // step, pos.shape[1], 3)
    err = np.abs(data["positions"] - pos[data["frames"]]).max()
    assert err < 1e-4, err
    # negative control: one frame off is far off (the check can tell frames apart)
    assert np.abs(data["positions"][1:] - pos[data["frames"][:-1]]).max() > 1e-2
    seg = read_segments(walk["segments"], frames=False)
    assert data["joints"] == seg.joint_names
    assert [j for _, j in data["bones"]] == list(range(1, len(seg.joint_names)))


def test_page_states_what_it_embeds(walk, page, capsys, tmp_path):
    text = page.read_text(encoding="utf-8")
    data = read_viewer_data(text)
    k = len(data["frames"])
    assert f"{k} frames embedded (every 4th frame: 30 per second)" in text
    assert f"{FRAMES} frames at 120 fps (20.0 s)" in text
    out = tmp_path / "v.html"
    argv = ["viewer", "--segments", str(walk["segments"]), "--amc", str(walk["amc"])]
    assert main(argv + ["--path", str(walk["path"]), "-o", str(out), "--title", "walk"]) == 0
    said = capsys.readouterr().out
    assert (
        f"{FRAMES} frames (20.0 s at 120 fps), {k} embedded (every 4th frame, 30 per second)"
        in (said)
    )


def test_walk_and_transitions_are_the_path(walk, page):
    data = read_viewer_data(page.read_text(encoding="utf-8"))
    rows = read_path(walk["path"])
    assert [r[:2] for r in data["rows"]] == [[r["output_start"], r["output_stop"]] for r in rows]
    assert [data["clips"][r[2]] for r in data["rows"]] == [r["clip"] for r in rows]
    seams = [r["output_start"] for r in rows if r["transition"]]
    assert seams, "the walk has transitions"
    assert [w[0] for w in data["windows"]] == seams
    assert all(w[1] - w[0] == 10 for w in data["windows"])  # Nb = 10 frames blended


def test_first_pose_drawn_by_the_figure_is_frame_0(walk, page):
    """The scene figure's skeleton trace (plotly axes X, Y, Z = world z, x, y) at frame 0."""
    text = page.read_text(encoding="utf-8")
    data = read_viewer_data(text)
    a = text.index('id="mgpipe-viewer-figures">') + len('id="mgpipe-viewer-figures">')
    figs = json.loads(text[a : text.index("</script>", a)])
    tr = figs["scene"]["data"][2]
    xyz = np.array([tr["x"], tr["y"], tr["z"]], dtype=float).T  # None → nan
    pos0 = fk_metres(walk)[0]
    bones = np.array(data["bones"])
    ends = xyz[1 : 3 * len(bones) : 3]  # each bone's second vertex = its child joint
    np.testing.assert_allclose(ends, pos0[bones[:, 1]][:, [2, 0, 1]], atol=1e-4)


def test_bones_are_coloured_by_side_as_in_the_gif(walk, page):
    """Left limbs blue, right red, spine and head grey (the GIF's colours; issue 22 #12), in the
    scene's figure trace at frame 0 and in the player's colours for a blend frame."""
    text = page.read_text(encoding="utf-8")
    data = read_viewer_data(text)
    a = text.index('id="mgpipe-viewer-figures">') + len('id="mgpipe-viewer-figures">')
    scene = json.loads(text[a : text.index("</script>", a)])["scene"]
    colour = scene["data"][2]["line"]["color"]
    names = data["joints"]
    child = {names[j]: 3 * i for i, (_, j) in enumerate(data["bones"])}
    blue, red, grey = "#1f77b4", "#d62728", "#373737"  # render.animation's LEFT, RIGHT, CENTRE
    assert list(SIDE_COLORS) == [grey, blue, red]
    for bone, want in [("lfemur", blue), ("ltibia", blue), ("lhumerus", blue), ("lhipjoint", blue)]:
        assert colour[child[bone]] == colour[child[bone] + 1] == want, bone
    for bone in ("rfemur", "rfoot", "rradius", "rclavicle"):
        assert colour[child[bone]] == colour[child[bone] + 1] == red, bone
    for bone in ("lowerback", "thorax", "head"):
        assert colour[child[bone]] == grey, bone
    assert colour[3 * len(data["bones"])] == grey  # the head's ball
    legend = {t["name"]: t["line"]["color"] for t in scene["data"][3:]}
    assert legend["left limbs"] == blue and legend["right limbs"] == red
    assert legend["spine and head (orange while blending)"] == grey


# --------------------------------------------------------------------------------------------
# size, determinism, self-containment, errors


def test_size_and_determinism(walk, page, tmp_path):
    size = page.stat().st_size
    assert size < 10e6, f"{size / 1e6:.1f} MB for a 20 s walk (target < 10 MB)"
    again = tmp_path / "again.html"
    write_viewer(again, walk["segments"], walk["amc"], walk["path"], title="walk")
    assert again.read_bytes() == page.read_bytes()
    other = tmp_path / "other.html"
    write_viewer(other, walk["segments"], walk["amc"], walk["path"], title="walk", fps_view=60)
    assert other.read_bytes() != page.read_bytes()
    assert len(read_viewer_data(other.read_text(encoding="utf-8"))["frames"]) == FRAMES // 2


def test_self_contained(page):
    """No external scripts, styles or frames: plotly.js and the data are inside the page."""
    text = page.read_text(encoding="utf-8")
    assert "<script src" not in text.replace("\n", " ")
    assert "<link" not in text and "<iframe" not in text
    assert "Plotly.newPlot" in text and len(text) > 3e6  # plotly.js inlined


def test_path_not_matching_the_motion_is_an_input_error(walk, tmp_path):
    short = tmp_path / "short.tsv"
    lines = Path(walk["path"]).read_text().splitlines()
    short.write_text("\n".join(lines[:-3]) + "\n")
    out = tmp_path / "v.html"
    with pytest.raises(InputError, match="covering the AMC's 2400 frames"):
        write_viewer(out, walk["segments"], walk["amc"], short)
    argv = ["viewer", "--segments", str(walk["segments"]), "--amc", str(walk["amc"])]
    assert main(argv + ["--path", str(short), "-o", str(out)]) == 2
    assert main(argv + ["--path", str(walk["path"]), "-o", str(out), "--fps-view", "0"]) == 2
    assert not out.exists() and not list(tmp_path.glob(".v.html.*"))


def test_fps_view_error_names_the_parameter_and_the_cli_its_flag():
    """The library names its parameter (``fps_view``, the argparse dest), so the CLI's
    translation shows the flag the user typed."""
    from mgpipe.cli.main import build_parser, option_flags

    with pytest.raises(InputError) as err:
        frame_step(120.0, 0.0)
    assert err.value.param == "fps_view"
    flags = option_flags(build_parser().commands["viewer"])
    assert str(err.value.as_option(flags)) == "--fps-view: expected a number > 0, found 0"


# --------------------------------------------------------------------------------------------
# the page's files: package data, valid JavaScript


def test_page_parts_are_package_data_with_their_tokens():
    """page.html, viewer.css and player.js are declared package data (a non-editable install has
    them) and each keeps the tokens the page fills in."""
    import tomllib

    declared = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))
    patterns = declared["tool"]["setuptools"]["package-data"]["mgpipe.viz.viewer"]
    folder = Path(viewer_page.__file__).parent
    files = sorted(p.name for p in folder.iterdir() if p.is_file() and p.suffix != ".py")
    assert sorted(viewer_page.ASSETS) == files
    assert all(any(Path(f).match(pat) for pat in patterns) for f in files), (files, patterns)
    for name in viewer_page.ASSETS:
        assert viewer_page.asset(name) == (folder / name).read_text(encoding="utf-8")
    css, js = viewer_page.viewer_css(), viewer_page.player_js()
    assert f"#{SCENE_ID} " in css and f"background: {BLEND_COLOR};" in css
    assert f'getElementById("{DATA_ID}")' in js and "SCENE_ID" not in js


def test_player_script_is_valid_javascript(tmp_path):
    """``node --check`` parses the player as the page embeds it (eslint lints it in .ci/run)."""
    import shutil
    import subprocess

    node = shutil.which("node")
    if node is None:
        pytest.skip("node is not installed (Debian: apt-get install -y nodejs)")
    for name, text in [("player.js", viewer_page.asset("player.js")), ("filled.js", None)]:
        path = tmp_path / name
        path.write_text(text if text is not None else viewer_page.player_js(), encoding="utf-8")
        out = subprocess.run([node, "--check", str(path)], capture_output=True, text=True)
        assert out.returncode == 0, out.stderr
    broken = tmp_path / "broken.js"
    broken.write_text(viewer_page.player_js().replace("})();", "}));", 1), encoding="utf-8")
    assert subprocess.run([node, "--check", str(broken)], capture_output=True).returncode != 0


# --------------------------------------------------------------------------------------------
# in a browser


def _browser():
    from browser import Chromium, chromium_path

    if chromium_path() is None:
        pytest.skip("chromium is not installed (Debian: apt-get install -y chromium)")
    pytest.importorskip("websocket", reason="websocket-client is not installed (the test extra)")
    return Chromium(1280, 800)


def _hex_rgb(color: str) -> np.ndarray:
    return np.array([int(color[i : i + 2], 16) for i in (1, 3, 5)])


def _pixels_near(img: np.ndarray, color: str, tol: int = 24) -> int:
    return int((np.abs(img[..., :3].astype(int) - _hex_rgb(color)).max(axis=-1) <= tol).sum())


WAIT = """(async () => {{ const V = window.mgpipeViewer; await V.ready; V.seek({k});
  while (V.shown() !== {k}) await new Promise(r => requestAnimationFrame(r)); }})()"""

TRACE_COLOURS = f"document.getElementById('{SCENE_ID}').data[2].line.color"

RESTARTS = """(async () => { const V = window.mgpipeViewer;
  for (let i = 0; i < 8; i++) {
    V.seek(0); V.setPlaying(true);
    for (let j = 0; j < 3; j++) await new Promise(r => requestAnimationFrame(r));
    V.setPlaying(false);
    while (V.shown() < 0) await new Promise(r => requestAnimationFrame(r));
  } })()"""


@pytest.mark.slow
def test_renders_in_chromium(walk, page, tmp_path):
    """Opened by headless Chromium: no JavaScript error, no network request, a picture that is
    not blank and shows the bones in their side colours, the spine orange and BLEND label during a
    blend, and
    playback that moves on with the clock."""
    with _browser() as b:
        b.send("Network.enable")
        b.open(page)
        b.evaluate(WAIT.format(k=0))
        shot = b.screenshot(tmp_path / "viewer.png")
        rest_colours = b.evaluate(TRACE_COLOURS)
        img = np.asarray(Image.open(shot).convert("RGB"))
        data = b.evaluate("window.mgpipeViewer.data.windows[1]")
        k_blend = int(np.ceil((data[0] + 4) / 4))  # an embedded frame inside the second blend
        b.evaluate(WAIT.format(k=k_blend))
        blend_img = np.asarray(Image.open(b.screenshot(tmp_path / "blend.png")).convert("RGB"))
        blend_colours = b.evaluate(TRACE_COLOURS)
        d = b.evaluate("window.mgpipeViewer.data")
        bone_sides = d["bone_sides"]
        named_sides = {d["joints"][j]: s for (_, j), s in zip(d["bones"], bone_sides)}
        label = b.evaluate("document.getElementById('mg-blend').textContent")
        # starting to play right after a jump, repeatedly (the first tick's clock may read
        # earlier than the jump: that once drew frame -1)
        b.evaluate(RESTARTS)
        b.evaluate("window.mgpipeViewer.setPlaying(true)")
        b.evaluate("new Promise(r => setTimeout(r, 1500))")
        shown = b.evaluate("window.mgpipeViewer.shown()")
        errors = b.errors()
        warnings = [  # plotly's console.warn (issue 22 #12: 8 "Invalid color specifier")
            json.dumps(e["params"].get("args", []))
            for e in b.events
            if e["method"] == "Runtime.consoleAPICalled" and "Invalid color" in json.dumps(e)
        ]
        requests = [
            e["params"]["request"]["url"]
            for e in b.events
            if e["method"] == "Network.requestWillBeSent"
        ]
    assert errors == []
    assert warnings == []
    assert all(u.startswith(("file:", "data:", "blob:", "about:")) for u in requests), requests
    assert img.shape[:2] == (800, 1280)
    assert img.reshape(-1, 3).std(axis=0).mean() > 10, "the screenshot is blank"
    # the bones the player drew keep their sides (clip colours share the blue and red, so the
    # trace is read, not the pixels); the spine and head turn orange while blending
    centre, left, right = SIDE_COLORS
    n = 3 * len(bone_sides)
    for colours, mid in ((rest_colours, centre), (blend_colours, BLEND_COLOR)):
        want = [(mid, left, right)[s] for s in bone_sides for _ in range(3)]
        assert colours[:n] == want
        assert colours[n : n + 3] == [mid] * 3  # the head's ball
    assert {"ltibia": 1, "rtibia": 2, "thorax": 0}.items() <= named_sides.items()
    assert _pixels_near(img, BLEND_COLOR) < 50  # frame 0 is no blend...
    assert _pixels_near(blend_img, BLEND_COLOR) > 300  # ...but this one is (the spine and head)
    assert label.startswith("BLEND ")
    assert shown > k_blend, "playback did not move on"


@pytest.mark.slow
def test_a_broken_page_is_caught(walk, tmp_path):
    """Negative control for the browser test: a page whose player fails reports the error."""
    page, _ = build_html(load_motion(walk["segments"], walk["amc"], walk["path"]))
    bad = tmp_path / "bad.html"
    bad.write_text(page.replace("Plotly.newPlot(gd,", "Plotly.noSuchCall(gd,"), encoding="utf-8")
    with _browser() as b:
        b.open(bad)
        b.evaluate("new Promise(r => setTimeout(r, 300))")
        errors = b.errors()
    assert any("noSuchCall" in e for e in errors), errors
