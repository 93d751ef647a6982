"""Hostile-but-fair audit of every ``mgpipe`` command (issue 11): run it, it prints counts.

    python tests/hostile_audit.py [--only CATEGORY] [--fuzz N] [-v]

Categories (each case is one command run in a fresh folder, through the real ``mgpipe`` entry
point, except the fuzz which calls the parsers in-process):

- ``malformed``: malformed (or valid but unusual) ASF/AMC files and options for ``convert``;
- ``fuzz``: seeded mutations of the fixture and embedded files through both AMC parsers and the
  ASF parser: any exception other than ``InputError`` is a crash, and the fast and careful AMC
  parsers must give the same result or the same error (same file, same line);
- ``downstream``: bad inputs and values for export, info, segment, distances, graph, synthesize,
  metrics, render and fetch;
- ``security``: outputs that resolve to an input (same name, ``./x/../``, symlinks), fetch's lock
  and manifest through planted symlinks, read-only / directory / under-a-file outputs, a full disk.

A case fails when the command shows a traceback, exits with another status than expected, prints
an error that is not one line of the documented form (README: ``ERROR <file>:<line>: …``,
``ERROR <file>: …`` or ``ERROR <option>: …``), changes an input, leaves a temp file, or (for the
cases marked so) silently accepts a bad value. Not a test: it is slow (a few minutes) and some
cases need root (a read-only and a full tmpfs); those are skipped without it.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import random
import re
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from hostile import mutate  # noqa: E402

HERE = Path(__file__).resolve().parent
FIXTURES = HERE / "fixtures"
DATA = HERE.parents[0].parent / "shared" / "data"
WALK = DATA / "cmu16_walk"
MGPIPE = str(
    Path(sys.executable).parent / "mgpipe"
)  # --src DIR: python -m mgpipe.cli.main from DIR
ERROR_FORMS = (
    re.compile(r"^ERROR (?P<file>[^\s:][^:]*):(?P<line>\d+): \S.*$"),
    re.compile(r"^ERROR (?P<file>[^\s:][^:]*): \S.*$"),
    re.compile(r"^ERROR (?P<opt>--?[a-z][a-z0-9-]*): \S.*$"),
)


@dataclass
class Case:
    category: str
    name: str
    argv: list[str]
    # "error" (exit 2, one ERROR line), "ok" (exit 0), "quiet" (exit 0/141, silent),
    # "safe" (exit 0 or one clean refusal; the inputs checked untouched either way)
    expect: str = "error"
    setup: Callable[[Path], None] | None = None
    check: Callable[[Path, subprocess.CompletedProcess], str | None] | None = None
    inputs: list[str] = field(default_factory=list)  # files that must be unchanged
    stdin: bytes | None = None
    shell: str | None = None  # run through sh -c (pipes), argv ignored
    env: dict[str, str] = field(default_factory=dict)
    prefix: list[str] = field(default_factory=list)  # e.g. prlimit
    needs_root: bool = False
    timeout: float = 120.0


def sha(path: Path) -> str | None:
    if path.is_symlink() and not path.exists():
        return "dangling"
    if not path.is_file():
        return None
    return hashlib.sha256(path.read_bytes()).hexdigest()


def snapshot(root: Path) -> dict[str, str | None]:
    return {str(p.relative_to(root)): sha(p) for p in root.rglob("*") if p.is_file()}


# ------------------------------------------------------------------------------------------
# fixtures

TINY_ASF = (FIXTURES / "tiny.asf").read_text()
TINY_AMC = (FIXTURES / "tiny.amc").read_text()


def sub(text: str, old: str, new: str, count: int = 1) -> str:
    assert old in text, old
    return text.replace(old, new, count)


def build_pipeline(base: Path) -> None:
    """Two cmu16_walk clips through convert, segment, distances, graph and synthesize."""
    base.mkdir(parents=True, exist_ok=True)
    shutil.copy(WALK / "16.asf", base / "16.asf")
    clips = []
    for t in ("11", "12"):
        shutil.copy(WALK / f"16_{t}.amc", base / f"16_{t}.amc")
        run([MGPIPE, "convert", "16.asf", f"16_{t}.amc", "-o", f"c{t}.h5"], base)
        clips.append(f"c{t}.h5")
    run([MGPIPE, "segment", *clips, "-o", "segments.h5"], base)
    run([MGPIPE, "distances", "segments.h5", "-o", "distances.h5"], base)
    run([MGPIPE, "graph", "distances.h5", "segments.h5", "-o", "graph.graphml"], base)
    run(
        [MGPIPE, "synthesize", "graph.graphml", "segments.h5", "-o", "out.amc", "-n", "600"]
        + ["--path", "path.tsv"],
        base,
    )
    (base / "tiny.asf").write_text(TINY_ASF)
    (base / "tiny.amc").write_text(TINY_AMC)
    run([MGPIPE, "convert", "tiny.asf", "tiny.amc", "-o", "tiny.h5"], base)


def run(argv: list[str], cwd: Path) -> None:
    if argv[0] == MGPIPE:
        argv = [*MGPIPE.split(), *argv[1:]]
    r = subprocess.run(argv, cwd=cwd, capture_output=True, text=True)
    if r.returncode:
        raise SystemExit(f"fixture step failed: {' '.join(argv)}\n{r.stderr}")


def h5_edit(path: Path, fn: Callable) -> None:
    import h5py

    with h5py.File(path, "r+") as h5:
        fn(h5)


# ------------------------------------------------------------------------------------------
# cases


def files(**named: str | bytes) -> Callable[[Path], None]:
    def setup(d: Path) -> None:
        for n, v in named.items():
            p = d / n.replace("__", ".")
            if isinstance(v, bytes):
                p.write_bytes(v)
            else:
                p.write_text(v)

    return setup


def malformed_cases() -> list[Case]:
    c: list[Case] = []

    def asf(name: str, text: str | bytes, expect: str = "error") -> None:
        c.append(
            Case(
                "malformed",
                f"asf: {name}",
                ["convert", "a.asf", "m.amc", "-o", "o.h5"],
                expect,
                setup=files(a__asf=text, m__amc=TINY_AMC),
                inputs=["a.asf", "m.amc"],
            )
        )

    def amc(name: str, text: str | bytes, expect: str = "error", check=None) -> None:
        c.append(
            Case(
                "malformed",
                f"amc: {name}",
                ["convert", "a.asf", "m.amc", "-o", "o.h5"],
                expect,
                setup=files(a__asf=TINY_ASF, m__amc=text),
                inputs=["a.asf", "m.amc"],
                check=check,
            )
        )

    A = TINY_ASF
    asf("empty", "")
    asf("comments only", "# nothing\n")
    asf("binary", bytes(range(256)) * 4)
    asf("NUL byte", sub(A, ":name tiny", ":name ti\x00ny"))
    asf("invalid UTF-8", A.encode() + b"\xff\xfe")
    asf("missing :root", re.sub(r":root.*?:bonedata", ":bonedata", A, flags=re.S))
    asf("missing :bonedata", re.sub(r":bonedata.*?:hierarchy", ":hierarchy", A, flags=re.S))
    asf("missing :hierarchy", A.split(":hierarchy")[0])
    asf("unknown section", sub(A, ":documentation", ":colours"))
    asf("duplicate section", A + ":units\n  mass 1\n")
    asf("text before a section", "hello\n" + A)
    asf("units line of 3 tokens", sub(A, "mass 1.0", "mass 1.0 kg"))
    asf("length unit 0", sub(A, "length 0.45", "length 0"))
    asf("length unit negative", sub(A, "length 0.45", "length -1"))
    asf("length unit nan", sub(A, "length 0.45", "length nan"))
    asf("angle unit grad", sub(A, "angle deg", "angle grad"))
    asf("root order bad dof", sub(A, "order TX TY TZ RX RY RZ", "order TX TY TW"))
    asf("root order duplicate", sub(A, "order TX TY TZ RX RY RZ", "order TX TX"))
    asf("root order empty", sub(A, "order TX TY TZ RX RY RZ", "order"))
    asf("root axis XXY", sub(A, "axis XYZ", "axis XXY"))
    asf("root position 2 numbers", sub(A, "position 0 0 0", "position 0 0"))
    asf("root position text", sub(A, "position 0 0 0", "position 0 a 0"))
    asf("root unknown key", sub(A, "position 0 0 0", "place 0 0 0"))
    asf("bone without end", sub(A, "axis 0 0 0 XYZ\n  end", "axis 0 0 0 XYZ"))
    asf("begin inside a bone", sub(A, "name hip", "name hip\n  begin"))
    asf("bone without name", sub(A, "name hip\n", ""))
    asf("bone without direction", sub(A, "direction 1 0 0\n", ""))
    asf("direction 2 numbers", sub(A, "direction 1 0 0", "direction 1 0"))
    asf("direction text", sub(A, "direction 1 0 0", "direction a b c"))
    asf("direction inf", sub(A, "direction 1 0 0", "direction inf 0 0"))
    asf("direction 1e200 (norm overflows)", sub(A, "direction 1 0 0", "direction 1e200 0 0"))
    asf("direction 1e-200 (norm underflows)", sub(A, "direction 1 0 0", "direction 1e-200 0 0"))
    asf("length 1e400", sub(A, "length 2", "length 1e400"))
    asf("length 1e308 (positions overflow)", sub(A, "length 7", "length 1e308", 2))
    asf(
        "axis 1e308 rad (inf after scaling)",
        sub(sub(A, "angle deg", "angle rad"), "axis 0 0 20", "axis 0 0 1e308"),
    )
    asf(
        "root orientation 1e308 rad",
        sub(sub(A, "angle deg", "angle rad"), "orientation 0 0 0", "orientation 1e308 0 0"),
    )
    asf("axis without order", sub(A, "axis 0 0 0 XYZ", "axis 0 0 0"))
    asf("axis order XYW", sub(A, "axis 0 0 0 XYZ", "axis 0 0 0 XYW"))
    asf("dof rw", sub(A, "dof rx rz", "dof rx rw"))
    asf("dof twice", sub(A, "dof rx rz", "dof rx rx"))
    asf("translating dof tx", sub(A, "dof rx rz", "dof tx rz"))
    asf("limits count mismatch", sub(A, "limits (-10.0 170.0) (-45 45)", "limits (-10.0 170.0)"))
    asf("limits of 3 numbers", sub(A, "(-45 45)", "(-45 45 3)"))
    asf("limits text", sub(A, "(-45 45)", "(-45 a)"))
    asf("limits nan", sub(A, "(-45 45)", "(nan 45)"))
    asf("unknown bone field", sub(A, "name hip", "name hip\n  colour red"))
    asf("bone named root", sub(A, "name hip", "name root"))
    asf("duplicate bone", sub(A, "name shin", "name thigh"))
    asf("id text", sub(A, "id 1", "id one"))
    asf("id 1e400", sub(A, "id 1", "id 1e400"))
    asf("hierarchy unknown bone", sub(A, "thigh shin", "thigh knee"))
    asf("hierarchy parent without children", sub(A, "thigh shin", "thigh"))
    asf("hierarchy root as a child", sub(A, "thigh shin", "thigh shin root"))
    asf("hierarchy two parents", sub(A, "thigh shin", "thigh shin\n    hip shin"))
    asf("hierarchy cycle", sub(A, "root hip\n", "root hip\n    shin hip\n"))
    asf("bone not attached to root", sub(A, "    root hip\n", ""))
    asf("token of 1 MB", sub(A, "name hip", "name hip\n  " + "x" * (1 << 20)))
    asf("valid: CRLF and BOM", "\ufeff" + A.replace("\n", "\r\n"), "ok")
    asf("valid: radians", sub(A, "angle deg", "angle rad"), "ok")

    M = TINY_AMC
    amc("empty", "")
    amc("binary", bytes(range(256)) * 4)
    amc("NUL byte", sub(M, "thigh 10", "thigh 1\x000"))
    amc("invalid UTF-8", M.encode() + b"\xff")
    amc("header only", ":FULLY-SPECIFIED\n:DEGREES\n")
    amc("unknown header keyword", sub(M, ":DEGREES", ":GRADIANS"))
    amc("truncated last frame", M.rsplit("shin", 1)[0])
    amc("missing bone", sub(M, "thigh 11 21 31\n", ""))
    amc("extra value", sub(M, "shin 40 5", "shin 40 5 6"))
    amc("missing value", sub(M, "shin 40 5", "shin 40"))
    amc("value text", sub(M, "shin 40 5", "shin 40 x"))
    amc("value nan", sub(M, "shin 40 5", "shin 40 nan"))
    amc("value inf", sub(M, "shin 40 5", "shin 40 inf"))
    amc("value 1e400", sub(M, "shin 40 5", "shin 40 1e400"))
    amc("value 1_000 (underscore)", sub(M, "shin 40 5", "shin 40 1_000"))
    amc("value with Arabic-Indic digits", sub(M, "shin 40 5", "shin 40 \u0665"))
    amc("value with fullwidth digits", sub(M, "shin 40 5", "shin 40 \uff15"))
    amc("frame gap", sub(M, "\n3\n", "\n4\n"))
    amc("frame repeated", sub(M, "\n3\n", "\n2\n"))
    amc("frame number beyond int64", sub(M, "\n1\n", "\n99999999999999999999\n"))
    amc("frame number 2**63-1 then gap", sub(M, "\n1\n", "\n9223372036854775807\n"))
    amc("frame number superscript two", sub(M, "\n2\n", "\n\u00b2\n"))
    amc("frame number Arabic-Indic", sub(M, "\n2\n", "\n\u0662\n"))
    amc(
        "frame number 1_0 (underscore)",
        sub(sub(sub(M, "\n1\n", "\n9\n"), "\n2\n", "\n1_0\n"), "\n3\n", "\n11\n"),
    )
    amc("unknown bone", sub(M, "shin 40 5", "knee 40 5"))
    amc("bone without dofs", sub(M, "shin 40 5", "shin 40 5\nhip 1"))
    amc("bone twice in a frame", sub(M, "shin 40 5", "shin 40 5\nshin 40 5"))
    amc("comment in the body", sub(M, "shin 40 5", "shin 40 5\n# note"))
    amc(
        "valid: bone order varies",
        sub(M, "thigh 11 21 31\nshin 41 6", "shin 41 6\nthigh 11 21 31"),
        "ok",
    )
    amc("valid: CRLF and tabs", M.replace("\n", "\r\n").replace(" ", "\t"), "ok")
    amc("valid: radians", sub(M, ":DEGREES", ":RADIANS"), "ok")
    amc("valid: +1 frame number", sub(M, "\n1\n", "\n+1\n"), "ok")

    # options and names
    def conv(name, extra, expect="error", check=None, amc_name="m.amc", setup=None):
        c.append(
            Case(
                "malformed",
                f"convert: {name}",
                ["convert", "a.asf", amc_name, "-o", "o.h5", *extra],
                expect,
                setup=setup or files(a__asf=TINY_ASF, m__amc=TINY_AMC),
                inputs=["a.asf", amc_name],
                check=check,
            )
        )

    for v in ("0", "-5", "nan", "inf", "1e400"):
        conv(f"--fps {v}", [f"--fps={v}"])
    conv("--name=-x works", ["--name=-x"], "ok", check=h5_attr("o.h5", "name", "-x"))
    c.append(
        Case(
            "malformed",
            "convert: -- then a clip named -dash.amc",
            ["convert", "-o", "o.h5", "--", "a.asf", "-dash.amc"],
            "ok",
            setup=lambda d: (
                d.joinpath("a.asf").write_text(TINY_ASF),
                d.joinpath("-dash.amc").write_text(TINY_AMC),
            ),
            inputs=["a.asf", "-dash.amc"],
        )
    )
    conv("missing AMC", [], amc_name="none.amc", setup=files(a__asf=TINY_ASF))
    conv(
        "AMC is a directory",
        [],
        amc_name="d",
        setup=lambda d: (d.joinpath("a.asf").write_text(TINY_ASF), d.joinpath("d").mkdir()),
    )
    c.append(
        Case(
            "malformed",
            "convert: 200 MB AMC under a 1 GB memory cap",
            ["convert", "a.asf", "big.amc", "-o", "o.h5"],
            "error",
            setup=big_amc,
            prefix=["prlimit", "--as=1000000000"],
            inputs=["a.asf"],
            timeout=300,
        )
    )
    return c


def h5_attr(name: str, key: str, want) -> Callable:
    def check(d: Path, r) -> str | None:
        import h5py

        with h5py.File(d / name) as h5:
            got = h5.attrs[key]
        return None if got == want else f"{name} @{key} = {got!r}, expected {want!r}"

    return check


def big_amc(d: Path) -> None:
    d.joinpath("a.asf").write_text(TINY_ASF)
    frame = "root 1.5 17.25 2.125 0.5 91.25 0.75\nthigh 11.5 21.25 31.125\nshin 41.5 6.25\n"
    n = 200_000_000 // (len(frame) + 8)
    with open(d / "big.amc", "w") as fh:
        fh.write(":FULLY-SPECIFIED\n:DEGREES\n")
        step = 100_000
        for a in range(1, n + 1, step):
            fh.write("".join(f"{i}\n{frame}" for i in range(a, min(a + step, n + 1))))


P = "p"  # the prepared pipeline folder, copied into each case's folder


def pipe(
    cat: str,
    name: str,
    argv: list[str],
    expect: str = "error",
    setup: Callable[[Path], None] | None = None,
    check=None,
    inputs: list[str] | None = None,
    **kw,
) -> Case:
    return Case(cat, name, argv, expect, setup=setup, check=check, inputs=inputs or [], **kw)


def write(name: str, data: str | bytes) -> Callable[[Path], None]:
    def setup(d: Path) -> None:
        p = d / name
        if p.exists() or p.is_symlink():
            p.unlink()
        if isinstance(data, bytes):
            p.write_bytes(data)
        else:
            p.write_text(data)

    return setup


def h5_mod(name: str, fn: Callable) -> Callable[[Path], None]:
    return lambda d: h5_edit(d / name, fn)


def corrupt_chunk(name: str, dataset: str) -> Callable[[Path], None]:
    """Flip bytes in the middle of a dataset's stored data (a cached file gone bad)."""

    def setup(d: Path) -> None:
        import h5py

        with h5py.File(d / name) as h5:
            ds = h5[dataset]
            off = ds.id.get_offset() if ds.chunks is None else ds.id.get_chunk_info(0).byte_offset
            size = ds.id.get_storage_size()
        raw = bytearray((d / name).read_bytes())
        mid = off + min(size // 2, 200)
        for k in range(mid, mid + 16):
            raw[k] ^= 0x5A
        (d / name).write_bytes(bytes(raw))

    return setup


def random_distances(d: Path) -> None:
    """4 KiB of random bytes written over the start of the distances matrix."""
    import h5py

    with h5py.File(d / "distances.h5") as h5:
        ds = h5["distances"]
        off = ds.id.get_offset() if ds.chunks is None else ds.id.get_chunk_info(0).byte_offset
    raw = bytearray((d / "distances.h5").read_bytes())
    raw[off : off + 4096] = random.Random(11).randbytes(4096)
    (d / "distances.h5").write_bytes(bytes(raw))


def graph_unchanged(d: Path, r) -> str | None:
    if r.returncode == 0 and (d / "g2.graphml").exists():
        a = (d / "g2.graphml").read_bytes()
        b = (d / "graph.graphml").read_bytes()
        return None if a == b else "exit 0 with a different graph"
    return None


def metrics_json_finite(d: Path, r) -> str | None:
    if r.returncode == 0 and "null" in (d / "m.json").read_text():
        return "exit 0 with nulls in the JSON"
    return None


SYN = ["synthesize", "graph.graphml", "segments.h5", "-o", "s.amc"]
MET = ["metrics", "out.amc", "--asf", "16.asf", "--sources", "16_11.amc"]
RENDER = [
    "render",
    "--segments",
    "segments.h5",
    "--distances",
    "distances.h5",
    "--graph",
    "graph.graphml",
    "--amc",
    "out.amc",
    "--path",
    "path.tsv",
    "--dataset",
    "w",
    "--no-mp4",
]


def downstream_cases() -> list[Case]:
    c: list[Case] = []
    D = "downstream"
    clip_in = ["c11.h5"]
    # export / info
    c.append(pipe(D, "export: missing clip", ["export", "none.h5", "-o", "x.amc"]))
    c.append(pipe(D, "export: an AMC given as clip", ["export", "16_11.amc", "-o", "x.amc"]))
    c.append(pipe(D, "export: segments.h5 given as clip", ["export", "segments.h5", "-o", "x.amc"]))
    c.append(
        pipe(
            D,
            "export: dataset 'channels' missing",
            ["export", "c11.h5", "-o", "x.amc"],
            setup=h5_mod("c11.h5", lambda h: h.__delitem__("channels")),
        )
    )
    c.append(
        pipe(
            D,
            "export: corrupt chunk of channels",
            ["export", "c11.h5", "-o", "x.amc"],
            setup=corrupt_chunk("c11.h5", "channels"),
        )
    )
    c.append(
        pipe(
            D,
            "export: attribute fps missing",
            ["export", "c11.h5", "-o", "x.bvh"],
            setup=h5_mod("c11.h5", lambda h: h.attrs.__delitem__("fps")),
        )
    )
    c.append(
        pipe(
            D,
            "export: --format bvh with fps 0 in the file",
            ["export", "c11.h5", "-o", "x.bvh"],
            setup=h5_mod("c11.h5", lambda h: h.attrs.__setitem__("fps", 0.0)),
        )
    )
    c.append(pipe(D, "info: missing file", ["info", "none.h5"]))
    c.append(pipe(D, "info: a directory", ["info", "."]))
    c.append(pipe(D, "info: an AMC", ["info", "16_11.amc"]))
    c.append(
        pipe(
            D,
            "info: dataset 'positions' missing",
            ["info", "c11.h5"],
            setup=h5_mod("c11.h5", lambda h: h.__delitem__("positions")),
        )
    )
    c.append(
        pipe(
            D,
            "info: corrupt chunk of positions",
            ["info", "c11.h5"],
            setup=corrupt_chunk("c11.h5", "positions"),
        )
    )
    c.append(
        pipe(
            D,
            "info | head -c 0 (broken pipe)",
            [],
            "quiet",
            shell=f"{MGPIPE} info segments.h5 | head -c 0",
        )
    )
    # segment
    c.append(pipe(D, "segment: missing clip", ["segment", "none.h5", "-o", "s2.h5"]))
    c.append(pipe(D, "segment: an AMC as clip", ["segment", "16_11.amc", "-o", "s2.h5"]))
    c.append(pipe(D, "segment: --length 0", ["segment", *clip_in, "-o", "s2.h5", "-L", "0"]))
    c.append(pipe(D, "segment: --blend -1", ["segment", *clip_in, "-o", "s2.h5", "-b", "-1"]))
    c.append(
        pipe(
            D,
            "segment: --blend > --length",
            ["segment", *clip_in, "-o", "s2.h5", "-L", "5", "-b", "9"],
        )
    )
    c.append(
        pipe(D, "segment: --length 10**30", ["segment", *clip_in, "-o", "s2.h5", "-L", str(10**30)])
    )
    c.append(pipe(D, "segment: two skeletons", ["segment", "c11.h5", "tiny.h5", "-o", "s2.h5"]))
    c.append(pipe(D, "segment: clip too short (tiny)", ["segment", "tiny.h5", "-o", "s2.h5"]))
    c.append(
        pipe(
            D,
            "segment: dataset 'local_rotations' missing",
            ["segment", *clip_in, "-o", "s2.h5"],
            setup=h5_mod("c11.h5", lambda h: h.__delitem__("local_rotations")),
        )
    )
    c.append(
        pipe(
            D,
            "segment: corrupt chunk of positions",
            ["segment", *clip_in, "-o", "s2.h5"],
            setup=corrupt_chunk("c11.h5", "positions"),
        )
    )
    c.append(
        pipe(
            D,
            "segment: clip with fps nan",
            ["segment", *clip_in, "-o", "s2.h5"],
            setup=h5_mod("c11.h5", lambda h: h.attrs.__setitem__("fps", float("nan"))),
        )
    )
    # distances
    c.append(pipe(D, "distances: missing segments", ["distances", "none.h5", "-o", "d2.h5"]))
    c.append(pipe(D, "distances: a clip as segments", ["distances", "c11.h5", "-o", "d2.h5"]))
    c.append(
        pipe(
            D,
            "distances: --weights bad",
            ["distances", "segments.h5", "-o", "d2.h5", "--weights", "lfemur=x"],
        )
    )
    c.append(
        pipe(
            D,
            "distances: --weights unknown bone",
            ["distances", "segments.h5", "-o", "d2.h5", "--weights", "tail=2"],
        )
    )
    c.append(
        pipe(
            D,
            "distances: dataset 'segment_stop' missing",
            ["distances", "segments.h5", "-o", "d2.h5"],
            setup=h5_mod("segments.h5", lambda h: h.__delitem__("segment_stop")),
        )
    )
    c.append(
        pipe(
            D,
            "distances: corrupt chunk of local_rotations",
            ["distances", "segments.h5", "-o", "d2.h5"],
            setup=corrupt_chunk("segments.h5", "local_rotations"),
        )
    )
    c.append(
        pipe(
            D,
            "distances: NaN rotations in segments",
            ["distances", "segments.h5", "-o", "d2.h5"],
            setup=h5_mod("segments.h5", nan_rotation),
        )
    )
    # graph
    G = ["graph", "distances.h5", "segments.h5", "-o", "g2.graphml"]
    c.append(
        pipe(
            D,
            "graph: 4 KiB random bytes in distances",
            G,
            setup=random_distances,
            check=graph_unchanged,
        )
    )
    c.append(
        pipe(D, "graph: negative distance", G, setup=h5_mod("distances.h5", set_distance(-1.0)))
    )
    c.append(
        pipe(D, "graph: NaN distance", G, setup=h5_mod("distances.h5", set_distance(float("nan"))))
    )
    c.append(
        pipe(
            D,
            "graph: dataset 'distances' missing",
            G,
            setup=h5_mod("distances.h5", lambda h: h.__delitem__("distances")),
        )
    )
    c.append(
        pipe(
            D,
            "graph: corrupt chunk of distances",
            G,
            setup=corrupt_chunk("distances.h5", "distances"),
        )
    )
    c.append(
        pipe(
            D,
            "graph: segments swapped for a clip",
            ["graph", "distances.h5", "c11.h5", "-o", "g2.graphml"],
        )
    )
    c.append(
        pipe(
            D,
            "graph: distances of other segments",
            G,
            setup=h5_mod(
                "distances.h5", lambda h: h.attrs.__setitem__("segments_fingerprint", "0" * 16)
            ),
        )
    )
    for opt, v in (
        ("--threshold", "-1"),
        ("--threshold", "nan"),
        ("--threshold", "inf"),
        ("--auto-quantile", "2"),
        ("--auto-quantile", "nan"),
        ("--auto-coverage", "nan"),
        ("--auto-coverage", "1.5"),
        ("--successor-factor", "0"),
        ("--successor-factor", "nan"),
        ("--successor-factor", "inf"),
    ):
        c.append(pipe(D, f"graph: {opt} {v}", G + [f"{opt}={v}"]))
    # synthesize
    for v in ("0", "-1", "1e3", "x", str(10**10), str(10**30)):
        c.append(pipe(D, f"synthesize: --frames {v}", SYN + [f"--frames={v}"], timeout=30))
    for v in ("-1", str(2**64), "1.5", "x"):
        c.append(pipe(D, f"synthesize: --seed {v}", SYN + ["-n", "100", f"--seed={v}"]))
    c.append(pipe(D, "synthesize: --start out of range", SYN + ["-n", "100", "--start", "100000"]))
    c.append(pipe(D, "synthesize: --start -1", SYN + ["-n", "100", "--start=-1"]))
    c.append(
        pipe(
            D,
            "synthesize: graph of other segments",
            ["synthesize", "graph.graphml", "c11.h5", "-o", "s.amc", "-n", "100"],
        )
    )
    c.append(
        pipe(
            D,
            "synthesize: garbage graph",
            SYN + ["-n", "100"],
            setup=write("graph.graphml", "<graphml><graph>"),
        )
    )
    c.append(
        pipe(
            D,
            "synthesize: binary graph",
            SYN + ["-n", "100"],
            setup=write("graph.graphml", bytes(range(256))),
        )
    )
    c.append(
        pipe(
            D,
            "synthesize: graph is a directory",
            ["synthesize", ".", "segments.h5", "-o", "s.amc", "-n", "100"],
        )
    )
    c.append(pipe(D, "synthesize: --format xyz", SYN + ["-n", "100", "--format", "xyz"]))
    c.append(
        pipe(
            D,
            "synthesize: | true (broken pipe)",
            [],
            "quiet",
            shell=f"{MGPIPE} {' '.join(SYN)} -n 100000 | true",
        )
    )
    c.append(
        pipe(
            D,
            "synthesize: corrupt chunk in segments",
            SYN + ["-n", "100"],
            setup=corrupt_chunk("segments.h5", "root_translation"),
        )
    )
    # metrics
    for v in ("0", "-1", "nan", "inf"):
        c.append(
            pipe(
                D,
                f"metrics: --fps {v}",
                MET + [f"--fps={v}", "--json", "m.json"],
                check=metrics_json_finite,
            )
        )
    c.append(pipe(D, "metrics: missing motion", ["metrics", "none.amc", "--asf", "16.asf"]))
    c.append(
        pipe(
            D,
            "metrics: binary path.tsv",
            MET + ["--path", "path.tsv"],
            setup=write("path.tsv", bytes(range(256))),
        )
    )
    c.append(pipe(D, "metrics: path.tsv is a directory", MET + ["--path", "."]))
    c.append(
        pipe(
            D,
            "metrics: path.tsv header only",
            MET + ["--path", "path.tsv"],
            setup=write(
                "path.tsv",
                "step\tnode\tclip\tsource_start\tsource_stop\toutput_start\toutput_stop\ttransition\n",
            ),
        )
    )
    c.append(
        pipe(
            D,
            "metrics: path.tsv huge integer",
            MET + ["--path", "path.tsv"],
            setup=write(
                "path.tsv",
                "step\tnode\tclip\tsource_start\tsource_stop\toutput_start\toutput_stop\ttransition\n"
                + "\t".join(["1" + "0" * 5000] * 2 + ["c"] + ["1"] * 5)
                + "\n",
            ),
        )
    )
    c.append(
        pipe(
            D,
            "metrics: source on another skeleton",
            ["metrics", "out.amc", "--asf", "16.asf", "--sources", "tiny.amc"],
        )
    )
    # render
    c.append(
        pipe(
            D,
            "render: --plots-dir is a file",
            RENDER + ["--plots-dir", "16_11.amc"],
            inputs=["16_11.amc"],
        )
    )
    c.append(pipe(D, "render: --fps-out 0", RENDER + ["--plots-dir", "pl", "--fps-out", "0"]))
    c.append(
        pipe(
            D,
            "render: --fps-out nan",
            RENDER + ["--plots-dir", "pl", "--gif", "a.gif", "--fps-out", "nan"],
        )
    )
    c.append(
        pipe(
            D,
            "render: --seconds inf",
            RENDER + ["--plots-dir", "pl", "--gif", "a.gif", "--seconds", "inf"],
        )
    )
    c.append(
        pipe(
            D,
            "render: binary path.tsv",
            RENDER + ["--plots-dir", "pl"],
            setup=write("path.tsv", b"\x00\xff" * 100),
        )
    )
    c.append(
        pipe(
            D,
            "render: graph.json broken",
            RENDER + ["--plots-dir", "pl"],
            setup=write("graph.json", "{"),
        )
    )
    # fetch
    c.append(pipe(D, "fetch: subject x", ["fetch", "x", "--mirror", "m", "--dest", "r"]))
    c.append(pipe(D, "fetch: trial 1e3", ["fetch", "16", "1e3", "--mirror", "m", "--dest", "r"]))
    c.append(
        pipe(
            D, "fetch: no such mirror folder", ["fetch", "16", "--mirror", "nowhere", "--dest", "r"]
        )
    )
    c.append(
        pipe(
            D,
            "fetch: --timeout nan",
            ["fetch", "16", "--mirror", "http://127.0.0.1:9", "--dest", "r", "--timeout", "nan"],
        )
    )
    c.append(
        pipe(
            D,
            "fetch: --timeout -1",
            ["fetch", "16", "--mirror", "http://127.0.0.1:9", "--dest", "r", "--timeout=-1"],
        )
    )
    c.append(
        pipe(
            D,
            "fetch: --dest is a file",
            ["fetch", "16", "--mirror", "m", "--dest", "16_11.amc"],
            setup=mirror,
            inputs=["16_11.amc"],
        )
    )
    c.append(
        pipe(
            D,
            "fetch: binary manifest",
            ["fetch", "16", "--mirror", "m", "--dest", "r"],
            "safe",
            setup=lambda d: (
                mirror(d),
                (d / "r/16").mkdir(parents=True),
                (d / "r/16/SHA256SUMS").write_bytes(b"\xff\xfe\x00"),
            ),
        )
    )
    return c


def mirror(d: Path) -> None:
    (d / "m/16").mkdir(parents=True)
    shutil.copy(d / "16.asf", d / "m/16/16.asf")
    shutil.copy(d / "16_11.amc", d / "m/16/16_11.amc")


def nan_rotation(h5) -> None:
    q = h5["local_rotations"][()]
    q[5, 3] = float("nan")
    h5["local_rotations"][...] = q


def set_distance(v: float) -> Callable:
    def fn(h5) -> None:
        d = h5["distances"][()]
        d[3, 7] = v
        h5["distances"][...] = d

    return fn


def security_cases() -> list[Case]:
    c: list[Case] = []
    S = "security"

    def same(name: str, argv: list[str], victims: list[str], setup=None) -> None:
        c.append(pipe(S, name, argv, setup=setup, inputs=victims))

    conv = ["convert", "16.asf", "16_11.amc", "-o"]
    same("convert -o the AMC", conv + ["16_11.amc"], ["16_11.amc"])
    same("convert -o the ASF", conv + ["16.asf"], ["16.asf"])
    same(
        "convert -o ./x/../AMC",
        conv + ["./x/../16_11.amc"],
        ["16_11.amc"],
        setup=lambda d: (d / "x").mkdir(),
    )
    same(
        "convert -o symlink to the AMC",
        conv + ["link.h5"],
        ["16_11.amc"],
        setup=lambda d: os.symlink("16_11.amc", d / "link.h5"),
    )
    same("convert -o absolute path of the AMC", conv + ["ABS/16_11.amc"], ["16_11.amc"])
    same(
        "convert -o hard link to the AMC",
        conv + ["hard.amc"],
        ["16_11.amc"],
        setup=lambda d: os.link(d / "16_11.amc", d / "hard.amc"),
    )
    same("export -o the clip", ["export", "c11.h5", "-o", "c11.h5"], ["c11.h5"])
    same(
        "export -o symlink to the clip",
        ["export", "c11.h5", "-o", "l.amc"],
        ["c11.h5"],
        setup=lambda d: os.symlink("c11.h5", d / "l.amc"),
    )
    same("segment -o a clip", ["segment", "c11.h5", "c12.h5", "-o", "c12.h5"], ["c11.h5", "c12.h5"])
    same(
        "segment -o ./x/../clip",
        ["segment", "c11.h5", "-o", "./x/../c11.h5"],
        ["c11.h5"],
        setup=lambda d: (d / "x").mkdir(),
    )
    same(
        "distances -o the segments",
        ["distances", "segments.h5", "-o", "segments.h5"],
        ["segments.h5"],
    )
    same(
        "graph -o the distances",
        ["graph", "distances.h5", "segments.h5", "-o", "distances.h5"],
        ["distances.h5"],
    )
    same(
        "graph -o the segments",
        ["graph", "distances.h5", "segments.h5", "-o", "segments.h5"],
        ["segments.h5"],
    )
    same(
        "graph: its JSON beside = the distances",
        ["graph", "distances.json", "segments.h5", "-o", "distances.graphml"],
        ["distances.json"],
        setup=lambda d: shutil.copy(d / "distances.h5", d / "distances.json"),
    )
    same(
        "synthesize -o the segments", SYN[:3] + ["-o", "segments.h5", "-n", "100"], ["segments.h5"]
    )
    same(
        "synthesize -o the graph", SYN[:3] + ["-o", "graph.graphml", "-n", "100"], ["graph.graphml"]
    )
    same(
        "synthesize --path the graph",
        SYN + ["-n", "100", "--path", "graph.graphml"],
        ["graph.graphml"],
    )
    same(
        "synthesize --path the segments",
        SYN + ["-n", "100", "--path", "segments.h5"],
        ["segments.h5"],
    )
    same("synthesize --path = -o", SYN + ["-n", "100", "--path", "s.amc"], [])
    same("metrics --json the motion", MET + ["--json", "out.amc"], ["out.amc"])
    same("metrics --json the ASF", MET + ["--json", "16.asf"], ["16.asf"])
    same(
        "metrics --json a source via symlink",
        MET + ["--json", "l.json"],
        ["16_11.amc"],
        setup=lambda d: os.symlink("16_11.amc", d / "l.json"),
    )
    same(
        "metrics --json the path.tsv",
        MET + ["--path", "path.tsv", "--json", "path.tsv"],
        ["path.tsv"],
    )
    same("render --gif the AMC", RENDER + ["--plots-dir", "pl", "--gif", "out.amc"], ["out.amc"])
    same(
        "render --plots-dir holding distances.png = input",
        RENDER[:4] + ["pl/distances.png"] + RENDER[5:] + ["--plots-dir", "pl"],
        ["pl/distances.png"],
        setup=lambda d: (
            (d / "pl").mkdir(),
            shutil.copy(d / "distances.h5", d / "pl/distances.png"),
        ),
    )
    same(
        "render --mp4 the path.tsv",
        RENDER[:-1] + ["--plots-dir", "pl", "--gif", "a.gif", "--mp4", "path.tsv"],
        ["path.tsv"],
    )
    # fetch: lock, manifest, temp
    c.append(
        pipe(
            S,
            "fetch: planted symlink at .SHA256SUMS.lock",
            ["fetch", "16", "11", "--mirror", "m", "--dest", "r"],
            "safe",
            setup=lambda d: (
                mirror(d),
                (d / "r/16").mkdir(parents=True),
                os.symlink(d / "16.asf", d / "r/16/.SHA256SUMS.lock"),
            ),
            inputs=["16.asf"],
        )
    )
    c.append(
        pipe(
            S,
            "fetch: planted symlink at SHA256SUMS",
            ["fetch", "16", "11", "--mirror", "m", "--dest", "r"],
            "safe",
            setup=lambda d: (
                mirror(d),
                (d / "r/16").mkdir(parents=True),
                os.symlink(d / "16.asf", d / "r/16/SHA256SUMS"),
            ),
            inputs=["16.asf"],
        )
    )
    c.append(
        pipe(
            S,
            "fetch: planted dangling symlink at .SHA256SUMS.lock",
            ["fetch", "16", "--mirror", "m", "--dest", "r"],
            "safe",
            setup=lambda d: (
                mirror(d),
                (d / "r/16").mkdir(parents=True),
                os.symlink(d / "victim", d / "r/16/.SHA256SUMS.lock"),
            ),
            check=lambda d, r: (
                "created a file through the dangling link" if (d / "victim").exists() else None
            ),
        )
    )
    c.append(
        pipe(
            S,
            "fetch: the target is a symlink to an input",
            ["fetch", "16", "--mirror", "m", "--dest", "r"],
            setup=lambda d: (
                mirror(d),
                (d / "r/16").mkdir(parents=True),
                os.symlink(d / "m/16/16.asf", d / "r/16/16.asf"),
                (d / "m/16/16.asf").write_text(TINY_ASF),
            ),
            inputs=["m/16/16.asf"],
        )
    )
    same(
        "fetch --dest = the mirror",
        ["fetch", "16", "11", "--mirror", "m", "--dest", "m"],
        ["m/16/16.asf"],
        setup=lambda d: (mirror(d), (d / "m/16/16_11.amc").write_text("bad")),
    )
    # where an output cannot go
    c.append(
        pipe(S, "convert -o an existing directory", conv + ["x"], setup=lambda d: (d / "x").mkdir())
    )
    c.append(pipe(S, "convert -o under a file", conv + ["16.asf/o.h5"], inputs=["16.asf"]))
    c.append(
        pipe(
            S,
            "convert -o in a read-only folder",
            conv + ["ro/o.h5"],
            setup=ro_mount,
            needs_root=True,
        )
    )
    c.append(
        pipe(
            S,
            "synthesize -o under a file",
            SYN[:3] + ["-o", "16.asf/s.amc", "-n", "100"],
            inputs=["16.asf"],
        )
    )
    c.append(
        pipe(
            S,
            "synthesize -o an existing directory",
            SYN[:3] + ["-o", "pl", "-n", "100"],
            setup=lambda d: (d / "pl").mkdir(),
        )
    )
    c.append(
        pipe(
            S,
            "synthesize -o in a read-only folder",
            SYN[:3] + ["-o", "ro/s.amc", "-n", "100"],
            setup=ro_mount,
            needs_root=True,
        )
    )
    c.append(
        pipe(
            S,
            "metrics --json in a read-only folder",
            MET + ["--json", "ro/m.json"],
            setup=ro_mount,
            needs_root=True,
        )
    )
    c.append(
        pipe(
            S,
            "synthesize onto a full disk (1 MB tmpfs)",
            SYN[:3] + ["-o", "full/s.amc", "-n", "20000"],
            setup=full_mount,
            needs_root=True,
            check=lambda d, r: "left a partial file" if any((d / "full").iterdir()) else None,
        )
    )
    c.append(
        pipe(
            S,
            "convert onto a full disk (64 KB tmpfs)",
            conv + ["full/c.h5"],
            setup=lambda d: full_mount(d, "64k"),
            needs_root=True,
            check=lambda d, r: "left a partial file" if any((d / "full").iterdir()) else None,
        )
    )
    c.append(
        pipe(
            S,
            "synthesize a 10**9-frame request onto a 1 MB disk",
            SYN[:3] + ["-o", "full/s.amc", "-n", str(10**9)],
            setup=full_mount,
            needs_root=True,
            timeout=60,
        )
    )
    return c


MOUNTS: list[Path] = []


def ro_mount(d: Path) -> None:
    (d / "ro").mkdir()
    subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=1m", "tmpfs", str(d / "ro")], check=True)
    MOUNTS.append(d / "ro")


def full_mount(d: Path, size: str = "1m") -> None:
    (d / "full").mkdir()
    subprocess.run(
        ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(d / "full")], check=True
    )
    MOUNTS.append(d / "full")


# ------------------------------------------------------------------------------------------
# running


def judge(case: Case, d: Path, r: subprocess.CompletedProcess, before: dict) -> list[str]:
    bad: list[str] = []
    err = r.stderr
    if "Traceback" in err or "Exception ignored" in err:
        last = [ln for ln in err.strip().splitlines() if ln.strip()][-1:]
        bad.append(f"traceback ({last[0][:90] if last else ''})")
    lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("WARNING")]
    if case.expect == "error":
        if r.returncode != 2:
            bad.append(f"exit {r.returncode}, expected 2")
        if r.returncode != 0 and "Traceback" not in err:
            if len(lines) != 1:
                bad.append(f"{len(lines)} stderr lines, expected one")
            elif not any(f.match(lines[0]) for f in ERROR_FORMS) or "<input>" in lines[0]:
                bad.append(f"format: {lines[0][:100]}")
    elif case.expect == "ok":
        if r.returncode != 0:
            bad.append(f"exit {r.returncode}, expected 0 ({lines[-1][:90] if lines else ''})")
    elif case.expect == "safe":  # either done (exit 0) or one clean refusal (exit 2)
        if r.returncode not in (0, 2) or (r.returncode == 2 and len(lines) != 1):
            bad.append(f"exit {r.returncode} with {len(lines)} stderr lines")
    elif case.expect == "quiet":
        if r.returncode not in (0, 141) or lines:
            bad.append(f"exit {r.returncode} with {len(lines)} stderr lines")
    for rel in case.inputs:
        if before.get(rel) != sha(d / rel):
            bad.append(f"input {rel} changed")
    tmps = [p.name for p in d.rglob(".*.tmp")]
    if tmps:
        bad.append(f"temp files left: {tmps[:2]}")
    if case.check:
        try:
            msg = case.check(d, r)
        except Exception as e:  # noqa: BLE001 (an audit reports, it does not stop)
            msg = f"check failed: {e!r}"
        if msg:
            bad.append(msg)
    return bad


def run_case(case: Case, base: Path, work: Path, k: int) -> list[str] | None:
    if case.needs_root and os.geteuid() != 0:
        return None
    d = work / f"case{k:03d}"
    shutil.copytree(base, d, symlinks=True)
    try:
        if case.setup:
            case.setup(d)
        argv = [a.replace("ABS/", str(d) + "/") for a in case.argv]
        before = {rel: sha(d / rel) for rel in case.inputs}
        env = {**os.environ, **case.env}
        try:
            if case.shell:
                r = subprocess.run(
                    case.shell,
                    shell=True,
                    cwd=d,
                    capture_output=True,
                    env=env,
                    timeout=case.timeout,
                    text=True,
                    errors="replace",
                )
            else:
                r = subprocess.run(
                    case.prefix + [*MGPIPE.split(), *argv],
                    cwd=d,
                    capture_output=True,
                    env=env,
                    timeout=case.timeout,
                    text=True,
                    errors="replace",
                    input=None,
                )
        except subprocess.TimeoutExpired:
            return [f"no answer within {case.timeout:g} s"]
        return judge(case, d, r, before)
    finally:
        while MOUNTS:
            subprocess.run(["umount", str(MOUNTS.pop())], check=False)
        shutil.rmtree(d, ignore_errors=True)


# ------------------------------------------------------------------------------------------
# fuzz (in-process)


def fuzz(n: int, verbose: bool) -> dict[str, int]:
    from mgpipe.core.errors import InputError
    from mgpipe.io.amc import parse_amc
    from mgpipe.io.asf import parse_asf, parse_asf_text

    rng = random.Random(20260611)
    tiny = parse_asf(FIXTURES / "tiny.asf")
    seeds = [("tiny.amc", TINY_AMC, tiny)]
    if WALK.exists():
        s16 = parse_asf(WALK / "16.asf")
        body = (WALK / "16_11.amc").read_text().split("\n")
        stride = len(s16.amc_bones) + 1
        k = next(i for i, ln in enumerate(body) if ln.strip().isdigit())
        seeds.append(("16_11 head", "\n".join(body[: k + 20 * stride]) + "\n", s16))
    asfs = [TINY_ASF] + ([(WALK / "16.asf").read_text()] if WALK.exists() else [])
    crashes: dict[str, int] = {}
    disagree = 0
    examples: list[str] = []
    tmp = Path(tempfile.mkdtemp())
    try:
        for i in range(n):
            if i % 3 == 0:  # ASF
                text = mutate(rng.choice(asfs), rng)
                try:
                    parse_asf_text(text, "f.asf")
                except InputError:
                    pass
                except Exception as e:  # noqa: BLE001
                    key = f"ASF {type(e).__name__}"
                    crashes[key] = crashes.get(key, 0) + 1
                    if verbose and len(examples) < 12:
                        examples.append(f"{key}: {e}")
                continue
            name, base, skel = seeds[i % len(seeds)]
            text = mutate(base, rng)
            p = tmp / "f.amc"
            p.write_text(text, encoding="utf-8", errors="surrogatepass")
            res = []
            for careful in (False, True):
                try:
                    m = parse_amc(p, skel, careful=careful)
                    res.append(
                        ("ok", m.channels.tobytes(), m.frame_numbers.tobytes(), m.bone_order)
                    )
                except InputError as e:
                    res.append(("error", e.file, e.line))
                except Exception as e:  # noqa: BLE001
                    key = f"AMC {'careful' if careful else 'fast'} {type(e).__name__}"
                    crashes[key] = crashes.get(key, 0) + 1
                    res.append(("crash", type(e).__name__))
                    if verbose and len(examples) < 12:
                        examples.append(f"{key}: {e}")
            if res[0] != res[1] and "crash" not in (res[0][0], res[1][0]):
                disagree += 1
                if verbose and len(examples) < 12:
                    examples.append(f"disagree {name}: fast {res[0][:1]} vs careful {res[1][:1]}")
    finally:
        shutil.rmtree(tmp)
    for e in examples:
        print("   ", e)
    return {"cases": n, "crashes": sum(crashes.values()), "fast≠careful": disagree, **crashes}


# ------------------------------------------------------------------------------------------


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--only", choices=["malformed", "fuzz", "downstream", "security"])
    ap.add_argument("--fuzz", type=int, default=15600, help="mutated files (default 15600)")
    ap.add_argument("--match", default="", help="only cases whose name contains this")
    ap.add_argument("-v", "--verbose", action="store_true")
    ap.add_argument("--src", help="audit the mgpipe package in this src folder (e.g. a base)")
    args = ap.parse_args()
    if args.src:
        global MGPIPE
        src = str(Path(args.src).resolve())
        os.environ["PYTHONPATH"] = src
        sys.path.insert(0, src)
        MGPIPE = f"{sys.executable} -m mgpipe.cli.main"
    if not WALK.exists():
        print(f"needs {WALK}", file=sys.stderr)
        return 2
    work = Path(tempfile.mkdtemp(prefix="mgpipe-audit-"))
    try:
        base = work / "base"
        build_pipeline(base)
        cats = {
            "malformed": malformed_cases,
            "downstream": downstream_cases,
            "security": security_cases,
        }
        totals = {}
        for cat, make in cats.items():
            if args.only and args.only != cat:
                continue
            cases = [c for c in make() if args.match in c.name]
            failed = skipped = 0
            for k, case in enumerate(cases):
                bad = run_case(case, base, work, k)
                if bad is None:
                    skipped += 1
                    continue
                if bad:
                    failed += 1
                    print(f"FAIL {cat}: {case.name}: " + "; ".join(bad))
                elif args.verbose:
                    print(f"ok   {cat}: {case.name}")
            totals[cat] = (len(cases) - skipped, failed, skipped)
        if not args.only or args.only == "fuzz":
            f = fuzz(args.fuzz, args.verbose)
            totals["fuzz"] = f
        print()
        for cat, t in totals.items():
            if cat == "fuzz":
                extra = ", ".join(f"{k} {v}" for k, v in t.items() if k not in ("cases", "crashes"))
                print(f"{cat:>11}: {t['cases']} cases, {t['crashes']} crashes ({extra})")
            else:
                print(
                    f"{cat:>11}: {t[0]} cases, {t[1]} failed"
                    + (f", {t[2]} skipped (not root)" if t[2] else "")
                )
    finally:
        while MOUNTS:
            subprocess.run(["umount", str(MOUNTS.pop())], check=False)
        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
