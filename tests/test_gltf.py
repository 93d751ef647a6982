"""glTF out: the file reads back as our motion (nodes' world positions = our FK at the source's
frame times), the Khronos glTF-Validator reports no error, Blender's importer and three.js (in
headless Chromium) put the joints where our FK does, and three.js shows the body moving.

The tools are a package away (.ci/run installs them: apt ``blender python3-numpy``, npm
``gltf-validator`` and ``three`` into the repository's git-ignored ``node_modules``); each test
skips, saying which, when its tool is absent.
"""

from __future__ import annotations

import functools
import http.server
import json
import shutil
import subprocess
import threading
from pathlib import Path

import numpy as np
import pytest
from conftest import dataset_file

from mgpipe.cli.main import main
from mgpipe.io.store import convert, read_clip
from mgpipe.motion.kinematics import Rig

REPO = Path(__file__).resolve().parents[1]
NODE_MODULES = REPO / "node_modules"
JS = Path(__file__).resolve().parent / "js"
BLENDER_SCRIPT = Path(__file__).resolve().parent / "blender" / "glb_joints.py"


@pytest.fixture(scope="module")
def walk_clip(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("gltf")
    convert(dataset_file("walk", "16.asf"), dataset_file("walk", "16_17.amc"), d / "c.h5")
    assert main(["export", str(d / "c.h5"), "-o", str(d / "c.glb")]) == 0
    return d


def node_for_position(rig: Rig, names: list[str]) -> dict[str, int]:
    """glTF node (by name) → the FK joint whose position it is: node b sits at bone b's start
    (its parent's end), the root at the root, ``<leaf>_end`` at the leaf's end."""
    out = {rig.names[0]: 0}
    for j in range(1, rig.n_joints):
        out[rig.names[j]] = int(rig.parents[j])
        if not (rig.parents == j).any():
            out[rig.names[j] + "_end"] = j
    assert set(out) <= set(names), set(out) - set(names)
    return out


def read_accessor(doc, blob: bytes, k: int) -> np.ndarray:
    acc = doc.accessors[k]
    view = doc.bufferViews[acc.bufferView]
    width = {"SCALAR": 1, "VEC3": 3, "VEC4": 4, "MAT4": 16}[acc.type]
    dtype = {5126: np.float32, 5123: np.uint16, 5125: np.uint32}[acc.componentType]
    a = np.frombuffer(blob, dtype, acc.count * width, view.byteOffset + (acc.byteOffset or 0))
    return a.reshape(acc.count, width)


def glb_world_positions(path: Path) -> tuple[list[str], np.ndarray, np.ndarray]:
    """(node names, key times, (F, nodes, 3) world positions) by the file's own transforms."""
    import pygltflib
    from scipy.spatial.transform import Rotation

    doc = pygltflib.GLTF2().load(str(path))
    blob = doc.binary_blob()
    anim = doc.animations[0]
    times = read_accessor(doc, blob, anim.samplers[0].input)[:, 0]
    f = times.size
    joints = doc.skins[0].joints
    parent = {c: i for i, n in enumerate(doc.nodes) for c in n.children}
    trans = {
        i: np.tile(np.array(doc.nodes[i].translation or [0, 0, 0], float), (f, 1)) for i in joints
    }
    rot = {i: np.tile([0.0, 0.0, 0.0, 1.0], (f, 1)) for i in joints}
    for ch in anim.channels:
        out = read_accessor(doc, blob, anim.samplers[ch.sampler].output).astype(float)
        (trans if ch.target.path == "translation" else rot)[ch.target.node] = out
    world_p, world_r = {}, {}
    for i in joints:  # parents come first
        r = Rotation.from_quat(rot[i])
        if i in parent and parent[i] in world_p:
            world_p[i] = world_p[parent[i]] + world_r[parent[i]].apply(trans[i])
            world_r[i] = world_r[parent[i]] * r
        else:
            world_p[i], world_r[i] = trans[i], r
    names = [doc.nodes[i].name for i in joints]
    return names, times, np.stack([world_p[i] for i in joints], axis=1)


def fk_positions(clip_dir: Path, names: list[str]) -> np.ndarray:
    """Our FK positions (metres) of the clip in the glb's node order."""
    c = read_clip(clip_dir / "c.h5")
    rig = Rig.from_skeleton(c.skeleton)
    which = node_for_position(rig, names)
    return c.positions[:, [which[n] for n in names]] * c.skeleton.meters_per_unit


def test_glb_reads_back_as_our_motion_at_the_source_frame_times(walk_clip):
    names, times, world = glb_world_positions(walk_clip / "c.glb")
    c = read_clip(walk_clip / "c.h5")
    assert times.size == c.n_frames
    np.testing.assert_allclose(times, np.arange(c.n_frames) / 120.0, atol=1e-6)
    err = np.abs(world - fk_positions(walk_clip, names)).max()
    assert err < 1e-5, err
    import pygltflib

    doc = pygltflib.GLTF2().load(str(walk_clip / "c.glb"))
    assert doc.extras["fps"] == 120.0 and doc.asset.version == "2.0"
    assert len(doc.skins[0].joints) == len(names) and doc.meshes[0].primitives[0].attributes.COLOR_0


def test_glb_is_deterministic_and_written_by_synthesize(tmp_path, walk_clip):
    assert main(["export", str(walk_clip / "c.h5"), "-o", str(tmp_path / "again.glb")]) == 0
    assert (tmp_path / "again.glb").read_bytes() == (walk_clip / "c.glb").read_bytes()


def test_the_readback_can_fail(tmp_path, walk_clip):
    """Negative control: another clip's FK does not match this file."""
    names, _, world = glb_world_positions(walk_clip / "c.glb")
    other = tmp_path / "o"
    other.mkdir()
    convert(dataset_file("walk", "16.asf"), dataset_file("walk", "16_11.amc"), other / "c.h5")
    theirs = fk_positions(other, names)
    n = min(len(theirs), len(world))
    assert np.abs(world[:n] - theirs[:n]).max() > 0.1


# --------------------------------------------------------------------------------------------
# the real tools


def _node_tool(package: str) -> Path:
    if shutil.which("node") is None:
        pytest.skip("node is not installed (.ci/run uses Debian's nodejs/npm)")
    where = NODE_MODULES / package
    if not where.is_dir():
        pytest.skip(f"npm package {package} is not installed: npm install (.ci/run does)")
    return where


@pytest.mark.slow
def test_khronos_validator_reports_no_error(walk_clip):
    _node_tool("gltf-validator")
    run = subprocess.run(
        ["node", str(JS / "validate_gltf.cjs"), str(walk_clip / "c.glb")],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=REPO,
    )
    assert run.returncode == 0, run.stderr
    report = json.loads(run.stdout)
    issues = report["issues"]
    assert issues["numErrors"] == 0, issues["messages"]
    assert issues["numWarnings"] == 0, issues["messages"]
    assert report["info"]["animationCount"] == 1 and report["info"]["hasSkins"]


def blender_import(glb: Path, out: Path, frames: list[int]) -> dict:
    if shutil.which("blender") is None:
        pytest.skip(
            "Blender is not installed (apt-get install blender python3-numpy; .ci/run does)"
        )
    run = subprocess.run(
        ["blender", "-b", "--factory-startup", "--python", str(BLENDER_SCRIPT), "--"]
        + [str(glb), str(out)]
        + [str(f) for f in frames],
        capture_output=True,
        text=True,
        timeout=300,
    )
    if not out.exists():
        if "No module named 'numpy'" in run.stdout + run.stderr:
            pytest.skip("Blender's glTF importer needs NumPy: apt-get install python3-numpy")
        raise AssertionError(run.stdout[-3000:] + run.stderr[-3000:])
    return json.loads(out.read_text())


@pytest.mark.slow
def test_blender_imports_it_with_our_joint_positions(tmp_path, walk_clip):
    frames = [0, 1, 57, 200, 411]
    got = blender_import(walk_clip / "c.glb", tmp_path / "j.json", frames)
    names, _, _ = glb_world_positions(walk_clip / "c.glb")
    fk = fk_positions(walk_clip, names)
    worst = 0.0
    for f in frames:
        bones = got["frames"][str(f)]
        assert set(bones) == set(names)
        for k, n in enumerate(names):
            x, y, z = bones[n]  # Blender is Z up: (x, y, z) = glTF (x, -z, y)
            worst = max(worst, float(np.abs(np.array([x, z, -y]) - fk[f, k]).max()))
    assert worst < 1e-5, worst


class _Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args) -> None:
        pass


def serve(folder: Path) -> tuple[http.server.ThreadingHTTPServer, str]:
    handler = functools.partial(_Quiet, directory=str(folder))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server, f"http://127.0.0.1:{server.server_address[1]}"


@pytest.mark.slow
def test_three_js_plays_it_and_the_body_moves(tmp_path, walk_clip):
    from browser import Chromium, chromium_path
    from PIL import Image, ImageChops

    three = _node_tool("three")
    if chromium_path() is None:
        pytest.skip("Chromium is not installed (.ci/run installs it)")
    site = tmp_path / "site"
    site.mkdir()
    shutil.copy(JS / "gltf_player.html", site / "index.html")
    shutil.copy(walk_clip / "c.glb", site / "c.glb")
    (site / "three").symlink_to(three)
    server, url = serve(site)
    try:
        with Chromium(width=640, height=480) as b:
            since = len(b.events)
            b.send("Page.navigate", url=f"{url}/index.html")
            b.wait_event("Page.loadEventFired", since)
            b.evaluate(
                "new Promise(r => { const w = () => window.playerReady ? r(1) : setTimeout(w, 50);"
                " w(); })"
            )
            info = b.evaluate(f"window.player.load('{url}/c.glb')")
            c = read_clip(walk_clip / "c.h5")
            assert info["keys"] == c.n_frames and info["skinned"] == 1
            assert info["fps"] == 120.0
            assert abs(info["step"] - 1 / 120) < 1e-6
            assert abs(info["duration"] - (c.n_frames - 1) / 120) < 1e-5
            names, _, _ = glb_world_positions(walk_clip / "c.glb")
            fk = fk_positions(walk_clip, names)
            worst = 0.0
            for f in (0, 90, 300):
                got = b.evaluate(f"window.player.pose({f} / 120)")
                assert set(got) == set(names)
                worst = max(
                    worst,
                    max(
                        float(np.abs(np.array(got[n]) - fk[f, k]).max())
                        for k, n in enumerate(names)
                    ),
                )
            assert worst < 1e-5, worst
            shots = []
            for f in (60, 120):  # half a second apart: a step of the walk
                b.evaluate(f"window.player.show({f} / 120)")
                shots.append(b.screenshot(tmp_path / f"three_{f}.png"))
            assert not b.errors(), b.errors()
    finally:
        server.shutdown()
    a, z = (Image.open(s).convert("RGB") for s in shots)
    diff = np.asarray(ImageChops.difference(a, z).convert("L")) > 40
    body = np.asarray(a.convert("L")) < 200  # the body is darker than the floor and sky
    assert body.mean() > 0.01, "no body drawn"
    assert diff.mean() > 0.003, f"the body did not move: {diff.mean():.4f} of the pixels changed"
