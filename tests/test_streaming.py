"""Synthesis streams (issue 11): chunks of any size give the same bytes as one piece, memory does
not grow with --frames, a request the disk cannot hold is refused up front, and a full disk
mid-write leaves nothing behind."""

from __future__ import annotations

import errno
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from hostile import ERROR_LINE, build_tiny_pipeline, run

from mgpipe.graph.segments import read_segments
from mgpipe.motion.rotations import Unwrap
from mgpipe.synth import writer
from mgpipe.synth.synthesis import synthesize, write_synthesis
from mgpipe.synth.walk import MAX_FRAMES, plan_walk
from mgpipe.synth.walkgraph import load_graph
from mgpipe.synth.writer import write_outputs


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> Path:
    return build_tiny_pipeline(tmp_path_factory.mktemp("pipeline") / "p")


@pytest.fixture(scope="module")
def loaded(built: Path):
    seg = read_segments(built / "segments.h5")
    return seg, load_graph(built / "graph.graphml", seg)


def test_unwrap_in_chunks_is_numpy_unwrap_bit_for_bit() -> None:
    rng = np.random.default_rng(7)
    for _ in range(100):
        n = int(rng.integers(1, 300))
        p = np.cumsum(rng.normal(0, 2.5, size=(n, 2)), axis=0)
        cuts = sorted({0, n, *rng.integers(0, n, size=4).tolist()})
        u = Unwrap()
        got = np.concatenate([u(p[a:b]) for a, b in zip(cuts[:-1], cuts[1:])])
        assert got.tobytes() == np.unwrap(p, axis=0).tobytes()


@pytest.mark.parametrize("fmt", ["amc", "bvh"])
@pytest.mark.parametrize("hard_cut", [False, True])
def test_any_chunking_gives_the_same_bytes(loaded, tmp_path: Path, fmt, hard_cut) -> None:
    seg, graph = loaded
    n = 1777
    whole = synthesize(graph, seg, n, seed=3, hard_cut=hard_cut, foot_cleanup="off")
    ref, ref_tsv = tmp_path / f"ref.{fmt}", tmp_path / "ref.tsv"
    write_outputs(ref, seg, whole, fmt=fmt, path_tsv=ref_tsv, chunk=n)
    for chunk, batch in [(1, 1), (7, 3), (64, 2), (500, 4096), (8192, 5)]:
        out, tsv = tmp_path / f"o{chunk}.{fmt}", tmp_path / f"o{chunk}.tsv"
        w = write_synthesis(
            out,
            graph,
            seg,
            n,
            3,
            hard_cut=hard_cut,
            fmt=fmt,
            path_tsv=tsv,
            chunk=chunk,
            batch=batch,
            foot_cleanup="off",
        )
        assert out.read_bytes() == ref.read_bytes(), (chunk, batch)
        assert tsv.read_bytes() == ref_tsv.read_bytes(), (chunk, batch)
        assert w.start == int(whole.walk.nodes[0]) and w.n_frames == n
    walk = plan_walk(graph, seg, n, 3)
    assert np.array_equal(walk.nodes, whole.walk.nodes)


def test_a_shorter_output_is_a_prefix_of_a_longer_one(loaded, tmp_path: Path) -> None:
    seg, graph = loaded
    write_synthesis(tmp_path / "a.amc", graph, seg, 5000, 1, chunk=300, foot_cleanup="off")
    write_synthesis(tmp_path / "b.amc", graph, seg, 1234, 1, chunk=50, foot_cleanup="off")
    a = (tmp_path / "a.amc").read_text().split("\n1235\n")[0]
    assert (tmp_path / "b.amc").read_text() == a + "\n"


@pytest.mark.slow
def test_memory_does_not_grow_with_frames(built: Path, tmp_path: Path) -> None:
    """Peak RSS of a child process for 20,000 and 400,000 frames: the same within 40 MB
    (holding the pose in memory costs ~130 bytes per frame here: 50 MB more for the larger)."""
    code = textwrap.dedent(
        """
        import resource, sys
        from mgpipe.cli.main import main
        rc = main([*sys.argv[1:]])
        print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
        sys.exit(rc)
        """
    )
    peaks = []
    for n in (20_000, 400_000):
        argv = [sys.executable, "-c", code, "synthesize", str(built / "graph.graphml")]
        argv += [str(built / "segments.h5"), "-o", str(tmp_path / f"{n}.amc"), "-n", str(n)]
        argv += ["--path", str(tmp_path / f"{n}.tsv")]
        r = subprocess.run(argv, capture_output=True, text=True, check=True)
        peaks.append(int(r.stdout.split()[-1]) / 1024)  # MB
    assert peaks[1] - peaks[0] < 40, peaks


def test_a_request_the_disk_cannot_hold_is_refused_up_front(built, tmp_path, monkeypatch, capsys):
    import shutil

    real = shutil.disk_usage
    monkeypatch.setattr(
        shutil, "disk_usage", lambda p: real(p)._replace(free=50_000_000)
    )  # 50 MB free
    out = tmp_path / "s.amc"
    argv = ["synthesize", built / "graph.graphml", built / "segments.h5", "-o", out]
    assert run(argv + ["-n", str(MAX_FRAMES), "--path", tmp_path / "p.tsv"]) == 2
    err = capsys.readouterr().err.strip()
    assert ERROR_LINE.fullmatch(err) and "expected room for" in err and "free" in err, err
    assert not out.exists() and not list(tmp_path.glob(".*"))


def test_a_full_disk_mid_write_leaves_nothing(built, tmp_path, monkeypatch, capsys) -> None:
    """ENOSPC after some chunks (a real small tmpfs needs root; this fakes the write failure)."""
    real_open = open
    calls = {"n": 0}

    class Full:
        def __init__(self, fh):
            self.fh = fh

        def write(self, data):
            calls["n"] += 1
            if calls["n"] > 3:
                raise OSError(errno.ENOSPC, "No space left on device")
            return self.fh.write(data)

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.fh.close()

    def fake_open(path, mode="r", *a, **k):
        fh = real_open(path, mode, *a, **k)
        return Full(fh) if "w" in mode and Path(path).name.startswith(".s.amc.") else fh

    monkeypatch.setattr(writer, "open", fake_open, raising=False)
    out = tmp_path / "s.amc"
    argv = ["synthesize", built / "graph.graphml", built / "segments.h5", "-o", out]
    assert run(argv + ["-n", "200000", "--path", tmp_path / "p.tsv"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"ERROR {out}: expected room on the disk to write it, found the disk full"
    assert sorted(os.listdir(tmp_path)) == []


@pytest.mark.parametrize("value", ["0", "-1", str(MAX_FRAMES + 1), "1e3", "1_000", "x"])
def test_frames_out_of_range_are_one_error(built, tmp_path, capsys, value) -> None:
    out = tmp_path / "s.amc"
    argv = ["synthesize", built / "graph.graphml", built / "segments.h5", "-o", out]
    assert run(argv + [f"--frames={value}"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("ERROR --frames: expected a frame count ≥ 1 and ≤ 1000000000"), err
    assert not out.exists()


def test_max_frames_is_documented_in_help(capsys) -> None:
    with pytest.raises(SystemExit):
        run(["synthesize", "--help"])
    # the cap as a number a user reads, not the constant's name (issue 22 #10)
    assert f"{MAX_FRAMES:,}" in " ".join(capsys.readouterr().out.split())
