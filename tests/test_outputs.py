"""Outputs never destroy inputs (issue 11): refused when they resolve to an input, exit 2.

Each case runs a command whose output is one of its inputs — by the same name, through
``./x/../``, an absolute path, a symbolic or a hard link — and checks the one-line error names
both files and the input is byte for byte unchanged. Also: fetch's lock and manifest never write
through a planted link, and outputs that cannot be written are one clear error.
"""

from __future__ import annotations

import errno
import hashlib
import os
import shutil
import tempfile
from pathlib import Path

import pytest
from hostile import ERROR_LINE, run

SYN = ["synthesize", "graph.graphml", "segments.h5"]
MET = ["metrics", "out.amc", "--asf", "tiny.asf", "--sources", "w1.amc"]
RENDER = ["render", "--segments", "segments.h5", "--distances", "distances.h5"]
RENDER += ["--graph", "graph.graphml", "--amc", "out.amc", "--path", "path.tsv"]
RENDER += ["--dataset", "t", "--no-mp4"]


def sha(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()


def symlink(target: str, link: str):
    return lambda d: os.symlink(target, d / link)


def hardlink(target: str, link: str):
    return lambda d: os.link(d / target, d / link)


def mkdir(name: str):
    return lambda d: (d / name).mkdir()


CASES = {
    "convert -o the AMC": (["convert", "tiny.asf", "w1.amc", "-o", "w1.amc"], "w1.amc", None),
    "convert -o the ASF": (["convert", "tiny.asf", "w1.amc", "-o", "tiny.asf"], "tiny.asf", None),
    "convert -o ./x/../AMC": (
        ["convert", "tiny.asf", "w1.amc", "-o", "./x/../w1.amc"],
        "w1.amc",
        mkdir("x"),
    ),
    "convert -o a symlink to the AMC": (
        ["convert", "tiny.asf", "w1.amc", "-o", "l.h5"],
        "w1.amc",
        symlink("w1.amc", "l.h5"),
    ),
    "convert -o a hard link to the AMC": (
        ["convert", "tiny.asf", "w1.amc", "-o", "h.amc"],
        "w1.amc",
        hardlink("w1.amc", "h.amc"),
    ),
    "convert -o the AMC's absolute path": (
        ["convert", "tiny.asf", "w1.amc", "-o", "ABS/w1.amc"],
        "w1.amc",
        None,
    ),
    "export -o the clip": (["export", "c1.h5", "-o", "c1.h5"], "c1.h5", None),
    "export -o a symlink to the clip": (
        ["export", "c1.h5", "-o", "l.bvh"],
        "c1.h5",
        symlink("c1.h5", "l.bvh"),
    ),
    "segment -o a clip": (["segment", "c1.h5", "c2.h5", "-o", "c2.h5"], "c2.h5", None),
    "distances -o the segments": (
        ["distances", "segments.h5", "-o", "segments.h5"],
        "segments.h5",
        None,
    ),
    "graph -o the distances": (
        ["graph", "distances.h5", "segments.h5", "-o", "distances.h5"],
        "distances.h5",
        None,
    ),
    "graph's JSON beside -o is the distances": (
        ["graph", "d.json", "segments.h5", "-o", "d.graphml"],
        "d.json",
        lambda d: shutil.copy(d / "distances.h5", d / "d.json"),
    ),
    "synthesize -o the segments": (SYN + ["-o", "segments.h5", "-n", "50"], "segments.h5", None),
    "synthesize -o the graph": (SYN + ["-o", "graph.graphml", "-n", "50"], "graph.graphml", None),
    "synthesize --path the graph": (
        SYN + ["-o", "s.amc", "-n", "50", "--path", "graph.graphml"],
        "graph.graphml",
        None,
    ),
    "synthesize --path the segments via ./x/../": (
        SYN + ["-o", "s.amc", "-n", "50", "--path", "x/../segments.h5"],
        "segments.h5",
        mkdir("x"),
    ),
    "metrics --json the motion": (MET + ["--json", "out.amc"], "out.amc", None),
    "metrics --json the ASF": (MET + ["--json", "tiny.asf"], "tiny.asf", None),
    "metrics --json a source via a symlink": (
        MET + ["--json", "m.json"],
        "w1.amc",
        symlink("w1.amc", "m.json"),
    ),
    "metrics --json the path.tsv": (
        MET + ["--path", "path.tsv", "--json", "path.tsv"],
        "path.tsv",
        None,
    ),
    "render --gif the AMC": (RENDER + ["--plots-dir", "pl", "--gif", "out.amc"], "out.amc", None),
    "render: a figure's name in --plots-dir is an input": (
        ["render", "--segments", "segments.h5", "--distances", "pl/distances.png"]
        + RENDER[5:]
        + ["--plots-dir", "pl"],
        "pl/distances.png",
        lambda d: ((d / "pl").mkdir(), shutil.copy(d / "distances.h5", d / "pl/distances.png")),
    ),
}


@pytest.mark.parametrize("name", list(CASES))
def test_an_output_that_is_an_input_is_refused(work: Path, capsys, name: str) -> None:
    argv, victim, setup = CASES[name]
    if setup:
        setup(work)
    argv = [a.replace("ABS/", f"{work}/") for a in argv]
    before = sha(work / victim)
    assert run(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and ERROR_LINE.fullmatch(err[0]), err
    assert "not an input" in err[0] and Path(victim).name in err[0]
    assert sha(work / victim) == before
    assert not list(work.rglob(".*.tmp"))


def test_two_outputs_that_are_one_file_are_refused(work: Path, capsys) -> None:
    assert run(SYN + ["-o", "s.amc", "-n", "50", "--path", "./s.amc"]) == 2
    assert "different files" in capsys.readouterr().err
    assert not (work / "s.amc").exists()


@pytest.mark.parametrize(
    "argv",
    [
        ["convert", "-o", "d.h5", "--name=-x", "--", "tiny.asf", "-dash.amc"],
        ["convert", "--", "tiny.asf", "-dash.amc", "-o", "d.h5", "--name=-x"],
        ["convert", "--name=-x", "--", "tiny.asf", "-dash.amc", "--output", "d.h5"],
    ],
    ids=["options first", "options after the files", "long option after the files"],
)
def test_a_clip_named_with_a_dash_converts(work: Path, argv: list[str]) -> None:
    import h5py

    shutil.copy(work / "w1.amc", work / "-dash.amc")
    assert run(argv) == 0
    with h5py.File(work / "d.h5") as h5:
        assert h5.attrs["name"] == "-x" and h5.attrs["source_amc"] == "-dash.amc"


# ---- outputs that cannot be written -----------------------------------------------------------


@pytest.mark.parametrize(
    "argv, setup, found",
    [
        (["convert", "tiny.asf", "w1.amc", "-o", "x"], mkdir("x"), "found a folder"),
        (["convert", "tiny.asf", "w1.amc", "-o", "tiny.asf/o.h5"], None, "is a file"),
        (SYN + ["-o", "w1.amc/s.amc", "-n", "50"], None, "is a file"),
        (MET + ["--json", "x"], mkdir("x"), "found a folder"),
        (RENDER + ["--plots-dir", "w1.amc"], None, "found a file"),
    ],
    ids=["-o folder", "-o under a file", "synthesize under a file", "--json folder", "plots file"],
)
def test_an_output_that_cannot_be_written_is_one_error(work, capsys, argv, setup, found) -> None:
    if setup:
        setup(work)
    before = {p: sha(p) for p in work.iterdir() if p.is_file()}
    assert run(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and ERROR_LINE.fullmatch(err[0]) and found in err[0], err
    assert {p: sha(p) for p in work.iterdir() if p.is_file()} == before


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_a_read_only_folder_is_one_error(work: Path, capsys) -> None:
    (work / "ro").mkdir()
    os.chmod(work / "ro", 0o555)
    try:
        assert run(["convert", "tiny.asf", "w1.amc", "-o", "ro/o.h5"]) == 2
        assert "not writable" in capsys.readouterr().err
    finally:
        os.chmod(work / "ro", 0o755)


def test_a_folder_that_refuses_the_temp_file_is_one_error(work, capsys, monkeypatch) -> None:
    """What a read-only file system does to root (root passes the access check)."""

    def refuse(*a, **k):
        raise OSError(errno.EROFS, "Read-only file system")

    monkeypatch.setattr(tempfile, "mkstemp", refuse)
    assert run(["convert", "tiny.asf", "w1.amc", "-o", "o.h5"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("ERROR o.h5: expected to be able to create a file in its folder")
    assert "Read-only file system" in err


# ---- fetch ---------------------------------------------------------------------------------


@pytest.fixture
def mirror(work: Path) -> Path:
    m = work / "m" / "16"
    m.mkdir(parents=True)
    shutil.copy(work / "tiny.asf", m / "16.asf")
    shutil.copy(work / "w1.amc", m / "16_01.amc")
    return work / "m"


@pytest.mark.parametrize("name", [".SHA256SUMS.lock", "SHA256SUMS"])
def test_fetch_never_writes_through_a_planted_link(work, mirror, capsys, name) -> None:
    (work / "r" / "16").mkdir(parents=True)
    victim = work / "w2.amc"
    before = sha(victim)
    os.symlink(victim, work / "r" / "16" / name)
    assert run(["fetch", "16", "1", "--mirror", mirror, "--dest", "r"]) == 2
    err = capsys.readouterr().err
    assert name in err and "link" in err
    assert sha(victim) == before


def test_fetch_never_creates_a_file_through_a_dangling_link(work, mirror, capsys) -> None:
    (work / "r" / "16").mkdir(parents=True)
    os.symlink(work / "victim", work / "r" / "16" / ".SHA256SUMS.lock")
    assert run(["fetch", "16", "--mirror", mirror, "--dest", "r"]) == 2
    assert not (work / "victim").exists()


def test_fetch_lock_is_never_truncated(work, mirror) -> None:
    """A lock file that holds bytes (nothing of ours) keeps them: no O_TRUNC."""
    (work / "r" / "16").mkdir(parents=True)
    lock = work / "r" / "16" / ".SHA256SUMS.lock"
    lock.write_text("keep")
    assert run(["fetch", "16", "1", "--mirror", mirror, "--dest", "r"]) == 0
    assert lock.read_text() == "keep"


def test_fetch_into_the_mirror_itself_is_refused(work, mirror, capsys) -> None:
    before = sha(mirror / "16" / "16.asf")
    assert run(["fetch", "16", "--mirror", mirror, "--dest", mirror]) == 2
    assert "another folder than the mirror" in capsys.readouterr().err
    assert sha(mirror / "16" / "16.asf") == before
    assert not (mirror / "16" / "SHA256SUMS").exists()


def test_fetch_binary_manifest_is_one_error(work, mirror, capsys) -> None:
    (work / "r" / "16").mkdir(parents=True)
    (work / "r" / "16" / "SHA256SUMS").write_bytes(b"\xff\xfe\x00")
    assert run(["fetch", "16", "--mirror", mirror, "--dest", "r"]) == 2
    assert "delete it" in capsys.readouterr().err


def test_fetch_dest_under_a_file_is_one_error(work, mirror, capsys) -> None:
    assert run(["fetch", "16", "--mirror", mirror, "--dest", "w1.amc"]) == 2
    assert "is a file" in capsys.readouterr().err


def test_every_command_that_writes_declares_its_inputs_and_outputs() -> None:
    """A new command with an output option must say what it reads and writes (``io``), so the
    output-is-an-input check covers it."""
    from mgpipe.cli.main import build_parser

    writers = {"output", "json", "gif", "mp4", "plots_dir", "path", "dest"}
    for name, sub in build_parser().commands.items():
        dests = {a.dest for a in sub._actions}
        if name in ("fetch",):  # fetch checks each target against its source itself
            continue
        if dests & writers - ({"path"} if name in ("metrics", "render", "viewer") else set()):
            assert sub.get_default("io") is not None, name
