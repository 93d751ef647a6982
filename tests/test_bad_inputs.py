"""Bad inputs to every stage after convert (issue 11): one typed error line, exit 2, never a
traceback — HDF5 files with a dataset missing or a corrupt chunk (named, with the rule that
rebuilds them), bad option values, binary or folder path.tsv, closed pipes."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
from hostile import ERROR_LINE, run

from mgpipe.io.h5 import FORMAT_VERSION

MGPIPE = [sys.executable, "-m", "mgpipe.cli.main"]
SYN = ["synthesize", "graph.graphml", "segments.h5", "-o", "s.amc"]
MET = ["metrics", "out.amc", "--asf", "tiny.asf", "--sources", "w1.amc"]
RENDER = ["render", "--segments", "segments.h5", "--distances", "distances.h5"]
RENDER += ["--graph", "graph.graphml", "--amc", "out.amc", "--path", "path.tsv"]
RENDER += ["--dataset", "t", "--no-mp4", "--plots-dir", "pl"]
HEADER = "step\tnode\tclip\tsource_start\tsource_stop\toutput_start\toutput_stop\ttransition\n"


def one_error(capsys, *needles: str) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and ERROR_LINE.fullmatch(err[0]), err
    for n in needles:
        assert n in err[0], (n, err[0])
    return err[0]


def delete(name: str, key: str):
    def edit(d: Path) -> None:
        with h5py.File(d / name, "r+") as h5:
            if key.startswith("@"):
                del h5.attrs[key[1:]]
            else:
                del h5[key]

    return edit


def set_attr(name: str, key: str, value):
    def edit(d: Path) -> None:
        with h5py.File(d / name, "r+") as h5:
            h5.attrs[key] = value

    return edit


def corrupt(name: str, dataset: str):
    """Flip 16 bytes inside the first stored chunk of ``dataset`` (a cache gone bad on disk)."""

    def edit(d: Path) -> None:
        with h5py.File(d / name) as h5:
            info = h5[dataset].id.get_chunk_info(0)
        raw = bytearray((d / name).read_bytes())
        mid = info.byte_offset + min(info.size // 2, 64)
        for k in range(mid, mid + 16):
            raw[k] ^= 0x5A
        (d / name).write_bytes(bytes(raw))

    return edit


def edit_array(name: str, dataset: str, fn):
    def edit(d: Path) -> None:
        with h5py.File(d / name, "r+") as h5:
            a = h5[dataset][()]
            fn(a)
            h5[dataset][...] = a

    return edit


def write(name: str, data: bytes | str):
    def edit(d: Path) -> None:
        p = d / name
        p.write_bytes(data) if isinstance(data, bytes) else p.write_text(data)

    return edit


def test_every_dataset_has_the_fletcher32_checksum(built: Path) -> None:
    for name in ("c1.h5", "segments.h5", "distances.h5"):
        with h5py.File(built / name) as h5:
            assert h5.attrs["format_version"] == FORMAT_VERSION
            names: list[str] = []
            h5.visit(names.append)
            sets = [h5[k] for k in names if isinstance(h5[k], h5py.Dataset)]
            assert sets and all(ds.fletcher32 for ds in sets), name


CASES = {
    # missing datasets and attributes: named, with the rule that rebuilds the file
    "export: dataset missing": (
        ["export", "c1.h5", "-o", "x.amc"],
        delete("c1.h5", "channels"),
        ["c1.h5: expected dataset 'channels'", "snakemake --forcerun convert"],
    ),
    "export: attribute missing": (
        ["export", "c1.h5", "-o", "x.bvh"],
        delete("c1.h5", "@fps"),
        ["attribute '@fps'", "--forcerun convert"],
    ),
    "export: fps 0 in the file": (
        ["export", "c1.h5", "-o", "x.bvh"],
        set_attr("c1.h5", "fps", 0.0),
        ["expected @fps finite and > 0"],
    ),
    "info: dataset missing": (
        ["info", "c1.h5"],
        delete("c1.h5", "positions"),
        ["dataset 'positions'"],
    ),
    "segment: dataset missing": (
        ["segment", "c1.h5", "-o", "s2.h5"],
        delete("c1.h5", "local_rotations"),
        ["dataset 'local_rotations'", "--forcerun convert"],
    ),
    "segment: fps nan in a clip": (
        ["segment", "c1.h5", "-o", "s2.h5"],
        set_attr("c1.h5", "fps", float("nan")),
        ["expected @fps finite and > 0"],
    ),
    "distances: dataset missing": (
        ["distances", "segments.h5", "-o", "d2.h5"],
        delete("segments.h5", "segment_stop"),
        ["dataset 'segment_stop'", "--forcerun segment"],
    ),
    "graph: dataset missing": (
        ["graph", "distances.h5", "segments.h5", "-o", "g.graphml"],
        delete("distances.h5", "distances"),
        ["dataset 'distances'", "--forcerun distances"],
    ),
    "graph: an older layout": (
        ["graph", "distances.h5", "segments.h5", "-o", "g.graphml"],
        set_attr("distances.h5", "format_version", 1),
        ["expected format_version 2", "--forcerun distances"],
    ),
    # corrupt chunks: the checksum catches them
    "export: corrupt chunk": (
        ["export", "c1.h5", "-o", "x.amc"],
        corrupt("c1.h5", "channels"),
        ["c1.h5: corrupt dataset 'channels'", "rebuild it (snakemake --forcerun convert)"],
    ),
    "info: corrupt chunk": (["info", "c1.h5"], corrupt("c1.h5", "positions"), ["corrupt"]),
    "segment: corrupt chunk": (
        ["segment", "c1.h5", "-o", "s2.h5"],
        corrupt("c1.h5", "positions"),
        ["corrupt dataset 'positions'"],
    ),
    "distances: corrupt chunk": (
        ["distances", "segments.h5", "-o", "d2.h5"],
        corrupt("segments.h5", "local_rotations"),
        ["segments.h5: corrupt dataset 'local_rotations'", "--forcerun segment"],
    ),
    "graph: corrupt chunk (was: exit 0 with another graph)": (
        ["graph", "distances.h5", "segments.h5", "-o", "g.graphml"],
        corrupt("distances.h5", "distances"),
        ["distances.h5: corrupt dataset 'distances'", "--forcerun distances"],
    ),
    "synthesize: corrupt chunk": (
        SYN + ["-n", "100"],
        corrupt("segments.h5", "root_translation"),
        ["corrupt dataset 'root_translation'"],
    ),
    # values checked on read
    "graph: a negative distance (was: exit 0)": (
        ["graph", "distances.h5", "segments.h5", "-o", "g.graphml"],
        edit_array("distances.h5", "distances", lambda a: a.__setitem__((3, 7), -1.0)),
        ["distances.h5: expected finite distances ≥ 0", "found -1.0 at (3, 7)"],
    ),
    "graph: a NaN distance": (
        ["graph", "distances.h5", "segments.h5", "-o", "g.graphml"],
        edit_array("distances.h5", "distances", lambda a: a.__setitem__((2, 2), np.nan)),
        ["expected finite distances ≥ 0"],
    ),
    "distances: NaN rotation in segments": (
        ["distances", "segments.h5", "-o", "d2.h5"],
        edit_array("segments.h5", "local_rotations", lambda a: a.__setitem__((5, 2), np.nan)),
        ["segments.h5: expected finite numbers in dataset 'local_rotations'", "at row 5"],
    ),
    # option values
    "synthesize --seed -1": (SYN + ["-n", "9", "--seed=-1"], None, ["ERROR --seed: expected"]),
    "synthesize --seed 2**64": (SYN + ["-n", "9", f"--seed={2**64}"], None, ["ERROR --seed:"]),
    "synthesize --seed 2**63": (SYN + ["-n", "9", f"--seed={2**63}"], None, ["ERROR --seed:"]),
    "synthesize --seed 1.5": (SYN + ["-n", "9", "--seed=1.5"], None, ["ERROR --seed:"]),
    "synthesize --start -1": (SYN + ["-n", "9", "--start=-1"], None, ["ERROR --start:"]),
    "synthesize --format xyz": (SYN + ["-n", "9", "--format=xyz"], None, ["ERROR --format:"]),
    "segment --length 10**30": (
        ["segment", "c1.h5", "-o", "s2.h5", f"--length={10**30}"],
        None,
        ["ERROR --length: expected a frame count"],
    ),
    "segment --blend > --length": (
        ["segment", "c1.h5", "-o", "s2.h5", "-L", "5", "-b", "9"],
        None,
        ["ERROR --blend: expected --blend (Nb) ≤ --length (L)"],
    ),
    "graph --threshold nan": (
        ["graph", "distances.h5", "segments.h5", "-o", "g.graphml", "--threshold=nan"],
        None,
        ["ERROR --threshold:"],
    ),
    "graph --auto-quantile 2": (
        ["graph", "distances.h5", "segments.h5", "-o", "g.graphml", "--auto-quantile=2"],
        None,
        ["ERROR --auto-quantile:"],
    ),
    "graph --successor-factor inf": (
        ["graph", "distances.h5", "segments.h5", "-o", "g.graphml", "--successor-factor=inf"],
        None,
        ["ERROR --successor-factor:"],
    ),
    "distances --weights bad": (
        ["distances", "segments.h5", "-o", "d2.h5", "--weights", "thigh=x"],
        None,
        ["ERROR --weights:"],
    ),
    "metrics --fps 0 (was: ZeroDivisionError)": (
        MET + ["--fps=0"],
        None,
        ["ERROR --fps: expected a finite number > 0"],
    ),
    "metrics --fps -1": (MET + ["--fps=-1"], None, ["ERROR --fps:"]),
    "metrics --fps nan (was: nulls in the JSON)": (MET + ["--fps=nan"], None, ["ERROR --fps:"]),
    "metrics --fps inf": (MET + ["--fps=inf"], None, ["ERROR --fps:"]),
    "convert --fps 0": (
        ["convert", "tiny.asf", "w1.amc", "-o", "c.h5", "--fps=0"],
        None,
        ["ERROR --fps:"],
    ),
    "convert --fps nan": (
        ["convert", "tiny.asf", "w1.amc", "-o", "c.h5", "--fps=nan"],
        None,
        ["ERROR --fps:"],
    ),
    "render --fps-out nan": (RENDER + ["--gif", "a.gif", "--fps-out=nan"], None, ["--fps-out"]),
    "render --seconds inf": (RENDER + ["--gif", "a.gif", "--seconds=inf"], None, ["--seconds"]),
    "render --fps-out 0": (RENDER + ["--fps-out=0"], None, ["ERROR --fps-out:"]),
    "fetch --timeout nan": (
        ["fetch", "16", "--mirror", "m", "--dest", "r", "--timeout=nan"],
        None,
        ["ERROR --timeout:"],
    ),
    "fetch subject x": (["fetch", "x", "--mirror", "m", "--dest", "r"], None, ["ERROR subject:"]),
    # path.tsv
    "metrics: binary path.tsv": (
        MET + ["--path", "path.tsv"],
        write("path.tsv", bytes(range(256))),
        ["path.tsv:", "binary data"],
    ),
    "metrics: path.tsv is a folder": (MET + ["--path", "."], None, ["found a folder"]),
    "metrics: path.tsv with a huge integer": (
        MET + ["--path", "path.tsv"],
        write("path.tsv", HEADER + "\t".join(["1" + "0" * 400, "0", "c"] + ["1"] * 5) + "\n"),
        ["path.tsv:2: expected a non-negative integer"],
    ),
    "render: binary path.tsv": (RENDER, write("path.tsv", b"\x00\xff" * 100), ["binary data"]),
    "render: graph.json broken": (RENDER, write("graph.json", "{"), ["graph.json:1:"]),
}


@pytest.mark.parametrize("name", list(CASES))
def test_one_typed_error(work: Path, capsys, name: str) -> None:
    argv, setup, needles = CASES[name]
    if setup:
        setup(work)
    assert run(argv) == 2
    one_error(capsys, *needles)
    assert not list(work.rglob(".*.tmp"))


@pytest.mark.parametrize(
    "shell",
    [
        "{mg} info segments.h5 | head -c 0",
        "{mg} synthesize graph.graphml segments.h5 -o s.amc -n 20000 | true",
        "{mg} metrics out.amc --asf tiny.asf --sources w1.amc w2.amc | head -c 1",
    ],
    ids=["info | head -c 0", "synthesize | true", "metrics | head -c 1"],
)
@pytest.mark.slow
def test_a_closed_pipe_exits_quietly(work: Path, shell: str) -> None:
    cmd = shell.format(mg=" ".join(MGPIPE))
    r = subprocess.run(["bash", "-o", "pipefail", "-c", cmd], capture_output=True, text=True)
    assert r.stderr == "" and r.returncode in (0, 141), (r.returncode, r.stderr)


@pytest.mark.slow
def test_an_unexpected_error_is_one_line_and_debug_shows_it(work: Path, monkeypatch) -> None:
    code = (
        "import sys, mgpipe.io.store as s\n"
        "def boom(*a, **k): raise RuntimeError('kaputt')\n"
        "s.describe = boom\n"
        "import mgpipe.cli.commands.clip as c; c.describe = boom\n"
        "from mgpipe.cli.main import main; sys.exit(main(['info', 'c1.h5']))\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 1 and "Traceback" not in r.stderr
    assert r.stderr.strip() == (
        "ERROR mgpipe info: unexpected RuntimeError: kaputt "
        "(a bug in mgpipe; MGPIPE_DEBUG=1 shows the traceback)"
    )
    monkeypatch.setenv("MGPIPE_DEBUG", "1")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 1 and "Traceback" in r.stderr and "kaputt" in r.stderr


def test_memory_error_while_reading_an_amc_is_typed(work: Path, capsys, monkeypatch) -> None:
    import mgpipe.io.amc as amc

    real = amc.split_lines

    def no_memory(text: str) -> list[str]:
        if text.startswith(":FULLY-SPECIFIED"):  # the AMC, not the ASF
            raise MemoryError
        return real(text)

    monkeypatch.setattr(amc, "split_lines", no_memory)
    assert run(["convert", "tiny.asf", "w1.amc", "-o", "c.h5"]) == 2
    one_error(capsys, "w1.amc: expected an AMC file that fits in memory")


def test_usage_errors_are_one_line(capsys) -> None:
    assert run(["convert", "a.asf"]) == 2
    one_error(capsys, "ERROR --output: expected -o/--output, found none")
    assert run(["convert", "a.asf", "-o", "x.h5"]) == 2  # an AMC is optional only after a BVH
    one_error(capsys, "ERROR amc: expected ASF AMC, or one .bvh file, found only a.asf")
    assert run(["nosuchcommand"]) == 2
    one_error(capsys, "ERROR COMMAND: invalid choice")
    assert run(["info", "x.h5", "--bogus"]) == 2
    one_error(capsys, "ERROR --bogus:")
