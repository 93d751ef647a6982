"""A BVH dataset through the whole workflow, next to its ASF/AMC twin.

Four embedded walks (CMU subject 16) converted at 60 fps and written as BVH by ``mgpipe export``
form the BVH dataset; the same AMC files at ``fps: 60`` form its twin. One Snakemake run builds
both: the BVH dataset's every target (graph, motion as AMC and BVH, metrics, viewer, GIF,
figures) and its .glb. The graph must be the twin's (same nodes and edges, weights to 1e-6), the
motion the twin's (joint positions to 1e-5 m), and the 60 fps must reach every output.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import networkx as nx
import numpy as np
import pytest
import yaml
from conftest import REPO, WALK

from mgpipe.cli.main import main
from mgpipe.io.amc import amc_fps, parse_amc
from mgpipe.io.bvh import read_bvh
from mgpipe.io.store import read_clip

pytestmark = pytest.mark.slow  # runs Snakemake

CLIPS = ["16_19", "16_21", "16_22", "16_58"]  # sorted, as the BVH glob lists them
FPS = 60.0
FRAMES = 240  # 4 s at 60 fps


def snakemake(workdir, *targets: str) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "-d", str(workdir)]
    env = {"MPLBACKEND": "Agg", **os.environ}
    proc = subprocess.run(
        [*cmd, "-c2", *targets], capture_output=True, text=True, timeout=900, env=env
    )
    assert proc.returncode == 0, proc.stderr[-4000:]
    return proc


@pytest.fixture(scope="module")
def twins(tmp_path_factory):
    d = tmp_path_factory.mktemp("bvhds")
    (d / "bvh").mkdir()
    for c in CLIPS:
        h5 = d / f"{c}.h5"
        assert (
            main(
                ["convert", str(WALK / "16.asf"), str(WALK / f"{c}.amc"), "-o", str(h5)]
                + ["--fps", "60"]
            )
            == 0
        )
        assert main(["export", str(h5), "-o", str(d / "bvh" / f"{c}.bvh")]) == 0
    cfg = {
        "datasets": {
            "amc": {
                "asf": str(WALK / "16.asf"),
                "amc": [str(WALK / f"{c}.amc") for c in CLIPS],
                "fps": FPS,
            },
            "bvh": {"bvh": [str(d / "bvh" / "*.bvh")]},
        },
        "synthesis": {"frames": FRAMES},
    }
    (d / "config.yaml").write_text(yaml.safe_dump(cfg))
    proc = snakemake(d, "bvh", "results/bvh.glb", "results/amc/graph.graphml", "results/amc.glb")
    return d, proc


def test_the_frame_time_is_the_fps_and_the_feet_guess_is_printed(twins):
    d, proc = twins
    assert read_bvh(d / "bvh" / "16_21.bvh").frame_time == 1 / FPS
    assert "dataset 'bvh': feet lfoot, rfoot (guessed from the joint names" in proc.stderr
    assert read_clip(d / "results/bvh/clips/16_21.h5").fps == FPS


def test_same_graph_as_the_amc_twin(twins):
    d, _ = twins
    a = nx.read_graphml(d / "results/amc/graph.graphml")
    b = nx.read_graphml(d / "results/bvh/graph.graphml")
    assert a.number_of_edges() > 50
    assert set(a.nodes) == set(b.nodes) and set(a.edges) == set(b.edges)
    worst = max(abs(a.edges[e]["weight"] - b.edges[e]["weight"]) for e in a.edges)
    assert worst < 1e-6, worst
    assert a.graph["threshold"] == pytest.approx(b.graph["threshold"], abs=1e-6)


def test_same_motion_as_the_amc_twin(twins, tmp_path):
    """Both synthesized as BVH (no projection onto the ASF's fewer dofs): the BVH dataset's on its
    own hierarchy, the twin's one joint per ASF bone — the same hierarchy, which mgpipe wrote.
    With hard cuts (the same walk, no blend) they agree to 1e-5 m; blended frames differ by up to
    ~2e-5 m (measured 1.7e-5 at seed 0) because the ASF's 1- and 2-dof bones snap a blend onto
    their dofs, where the BVH rig's bones have all three."""
    d, _ = twins
    mpu = read_clip(d / "results/bvh/clips/16_21.h5").skeleton.meters_per_unit
    errors = {}
    for extra in (["--hard-cut"], []):
        out = {}
        for ds in ("amc", "bvh"):
            out[ds] = tmp_path / f"{ds}{len(extra)}.bvh"
            res = d / "results" / ds
            cmd = ["synthesize", str(res / "graph.graphml"), str(res / "segments.h5")]
            cmd += ["-o", str(out[ds]), "-n", str(FRAMES), "--seed", "0"]
            assert main([*cmd, "--foot-cleanup", "off", *extra]) == 0
        a, b = read_bvh(out["amc"]), read_bvh(out["bvh"])
        assert a.names == b.names and a.n_frames == b.n_frames == FRAMES
        errors[bool(extra)] = float(np.abs(a.positions() - b.positions()).max()) * mpu
        travelled = float(np.ptp(a.positions()[:, 0], axis=0).max()) * mpu
        assert travelled > 1.0  # it walks: the bound is not met by standing still
    assert errors[True] < 1e-5, errors
    assert errors[False] < 5e-5, errors


def test_the_fps_reaches_every_output(twins):
    d, _ = twins
    res = d / "results"
    skel = read_clip(res / "bvh/clips/16_21.h5").skeleton
    motion = parse_amc(res / "bvh.amc", skel)
    assert amc_fps(motion.header) == FPS and motion.n_frames == FRAMES
    bvh = read_bvh(res / "bvh.bvh")
    assert bvh.frame_time == pytest.approx(1 / FPS, abs=1e-6) and bvh.n_frames == FRAMES
    assert "HIERARCHY\nROOT root" in (res / "bvh.bvh").read_text()[:100]
    import pygltflib

    for glb in ("bvh.glb", "amc.glb"):  # a BVH rig's and an ASF's
        doc = pygltflib.GLTF2().load(str(res / glb))
        acc = doc.accessors[doc.animations[0].samplers[0].input]
        assert acc.count == FRAMES and acc.max[0] == pytest.approx((FRAMES - 1) / FPS, abs=1e-5)
        assert doc.extras["fps"] == FPS
    html = (res / "bvh/viewer.html").read_text()
    assert re.search(r'"fps": ?60(\.0)?[,}]', html), "viewer without the 60 fps"
    from PIL import Image

    gif = Image.open(res / "bvh/bvh.gif")
    total = 0
    for k in range(gif.n_frames):
        gif.seek(k)
        total += gif.info["duration"]
    assert total == pytest.approx(1000 * FRAMES / FPS, rel=0.02)  # plays in real time
    metrics = json.loads((res / "bvh/metrics.json").read_text())
    assert metrics["fps"] == FPS and metrics["output"]["seconds"] == pytest.approx(4.0)
    assert metrics["output"]["skating"] is not None, "no foot contacts on the BVH rig"
    info = subprocess.run(
        [sys.executable, "-m", "mgpipe", "info", str(res / "bvh/clips/16_21.h5")],
        capture_output=True,
        text=True,
        check=True,
    )
    assert "at 60 fps" in info.stdout


@pytest.fixture(scope="module")
def blender_built(twins):
    """Blender imports the BVH clips and writes them again (its own BVH writer: tab-indented,
    position channels on joints below the root, its own channel orders), and that dataset
    builds."""
    import shutil

    d, _ = twins
    if shutil.which("blender") is None:
        pytest.skip("Blender is not installed (apt-get install blender; .ci/run does)")
    (d / "blender").mkdir(exist_ok=True)
    pairs = []
    for c in CLIPS:
        pairs += [str(d / "bvh" / f"{c}.bvh"), str(d / "blender" / f"{c}.bvh")]
    script = Path(__file__).resolve().parent / "blender" / "bvh_roundtrip.py"
    run = subprocess.run(
        ["blender", "-b", "--factory-startup", "--python", str(script), "--", *pairs],
        capture_output=True,
        text=True,
        timeout=600,
    )
    written = d / "blender" / f"{CLIPS[-1]}.bvh"
    assert written.exists(), run.stdout[-3000:] + run.stderr[-3000:]
    cfg = yaml.safe_load((d / "config.yaml").read_text())
    cfg["datasets"]["blender"] = {"bvh": [str(d / "blender" / "*.bvh")]}
    (d / "config.yaml").write_text(yaml.safe_dump(cfg))
    snakemake(d, "results/blender/graph.graphml", "results/blender.bvh")
    return d


def test_a_bvh_written_by_blender_builds(blender_built):
    d = blender_built
    text = (d / "blender" / f"{CLIPS[-1]}.bvh").read_text()
    assert "\tJOINT ltibia" in text and "CHANNELS 6 Xposition" in text.split("JOINT", 2)[2]
    a = nx.read_graphml(d / "results/amc/graph.graphml")
    b = nx.read_graphml(d / "results/blender/graph.graphml")
    assert set(a.nodes) == set(b.nodes) and b.number_of_edges() > 50
    assert read_bvh(d / "results/blender.bvh").frame_time == pytest.approx(1 / FPS, abs=1e-6)


@pytest.mark.xfail(
    strict=True,
    reason="Blender's writer gives the zero-length hip bones rotation channels, so its rig has 31 "
    "rotating bones to the ASF's 29; joint_angle is a mean per bone, and since main added the "
    "root-motion term (absolute weights) to it, the graph is no longer scale-free: 94 edges vs 95",
)
def test_a_bvh_written_by_blender_builds_the_same_graph(blender_built):
    d = blender_built
    a = nx.read_graphml(d / "results/amc/graph.graphml")
    b = nx.read_graphml(d / "results/blender/graph.graphml")
    assert set(a.edges) == set(b.edges)
    worst = max(abs(a.edges[e]["weight"] - b.edges[e]["weight"]) for e in a.edges)
    assert worst < 1e-5, worst
