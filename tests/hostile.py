"""Shared by the hostile-input tests: a small real pipeline on the tiny skeleton, built once.

``build_tiny_pipeline(folder)`` writes, through the ``mgpipe`` command itself:
``tiny.asf``, ``w1.amc``, ``w2.amc`` (synthetic walks), ``c1.h5``, ``c2.h5`` (convert),
``segments.h5`` (L=30, Nb=10), ``distances.h5``, ``graph.graphml`` + ``graph.json``,
``out.amc`` and ``path.tsv`` (600 frames, seed 0).
"""

from __future__ import annotations

import random
import re
import shutil
from pathlib import Path

import numpy as np

FIXTURES = Path(__file__).resolve().parent / "fixtures"
ERROR_LINE = re.compile(
    r"ERROR (?:(?P<file>[^\s:][^:]*):(?P<line>[0-9]+)|(?P<where>[^\s:][^:]*)): \S.*"
)


def walk_amc(n: int, phase: float, turn: float) -> str:
    """A smooth synthetic walk on tests/fixtures/tiny.asf, as AMC text (``n`` frames)."""
    t = np.arange(n) / 120.0
    heading = turn * t + phase
    x = np.cumsum(10 * np.sin(heading)) / 120.0
    z = np.cumsum(10 * np.cos(heading)) / 120.0
    w = 2 * np.pi * 1.5 * t + phase
    root = np.stack(
        [x, 17 + 0.3 * np.sin(2 * w), z, 3 * np.sin(w), np.degrees(heading), 2 * np.cos(w)], 1
    )
    thigh = np.stack([30 * np.sin(w), 5 * np.sin(w + 1), 3 * np.cos(w)], 1)
    shin = np.stack([20 + 20 * np.sin(w + 1), 4 * np.sin(w)], 1)
    out = [":FULLY-SPECIFIED", ":DEGREES"]
    for k in range(n):
        out.append(str(k + 1))
        out.append("root " + " ".join(f"{v:.6f}" for v in root[k]))
        out.append("thigh " + " ".join(f"{v:.6f}" for v in thigh[k]))
        out.append("shin " + " ".join(f"{v:.6f}" for v in shin[k]))
    return "\n".join(out) + "\n"


def run(argv: list[str]) -> int:
    """``mgpipe ARGV`` in this process; returns the exit status."""
    from mgpipe.cli.main import main

    return main([str(a) for a in argv])


def build_tiny_pipeline(d: Path) -> Path:
    d.mkdir(parents=True, exist_ok=True)
    shutil.copy(FIXTURES / "tiny.asf", d / "tiny.asf")
    (d / "w1.amc").write_text(walk_amc(240, 0.0, 0.3))
    (d / "w2.amc").write_text(walk_amc(300, 1.0, -0.2))
    p = {k: str(d / k) for k in ("tiny.asf", "w1.amc", "w2.amc", "c1.h5", "c2.h5")}
    steps = [
        ["convert", p["tiny.asf"], p["w1.amc"], "-o", p["c1.h5"]],
        ["convert", p["tiny.asf"], p["w2.amc"], "-o", p["c2.h5"]],
        ["segment", p["c1.h5"], p["c2.h5"], "-o", d / "segments.h5"],
        ["distances", d / "segments.h5", "-o", d / "distances.h5"],
        ["graph", d / "distances.h5", d / "segments.h5", "-o", d / "graph.graphml"],
        ["synthesize", d / "graph.graphml", d / "segments.h5", "-o", d / "out.amc"]
        + ["-n", "600", "--path", d / "path.tsv"],
    ]
    for argv in steps:
        if run(argv) != 0:
            raise RuntimeError(f"pipeline step failed: {argv}")
    return d


# ---- seeded mutations (the fuzz test and tests/hostile_audit.py)

#: Tokens a mutation may put into a file: numbers the parsers must reject (beyond int64, other
#: scripts' digits, ``_`` separators, non-finite), structure characters, odd whitespace.
TOKENS = [
    "99999999999999999999",
    "-99999999999999999999",
    "9223372036854775808",
    "\u00b2",
    "\u0663",
    "\uff17",
    "1_0",
    "1_000",
    "nan",
    "inf",
    "-inf",
    "1e400",
    "1e-400",
    "0x10",
    "+",
    "-",
    "--1",
    ":",
    "#",
    "\x00",
    "\r",
    "\t",
    "",
    " ",
    "root",
    "begin",
    "end",
    "(",
    ")",
    "1e308",
    "-0",
    "\u00a0",
    "\u2009",
    "\u2028",
    "\x85",
    "\x0b",
    "\x0c",
    "\x1c",
]


def mutate(text: str, rng: random.Random) -> str:
    lines = text.split("\n")
    for _ in range(rng.randint(1, 3)):
        op = rng.randrange(7)
        i = rng.randrange(len(lines))
        toks = lines[i].split(" ")
        if op == 0:  # replace a token
            toks[rng.randrange(len(toks))] = rng.choice(TOKENS)
        elif op == 1:  # insert a token
            toks.insert(rng.randrange(len(toks) + 1), rng.choice(TOKENS))
        elif op == 2:  # delete a line
            del lines[i]
            lines = lines or [""]
            continue
        elif op == 3:  # duplicate a line
            lines.insert(i, lines[i])
            continue
        elif op == 4:  # swap two lines
            j = rng.randrange(len(lines))
            lines[i], lines[j] = lines[j], lines[i]
            continue
        elif op == 5:  # a character of a token
            t = rng.randrange(len(toks))
            s = toks[t]
            if s:
                p = rng.randrange(len(s))
                toks[t] = s[:p] + rng.choice(TOKENS + list("0123456789.e-+_")) + s[p + 1 :]
        else:  # truncate
            lines = lines[: i + 1]
            toks = toks[: rng.randrange(len(toks) + 1)]
        lines[i] = " ".join(toks)
    return "\n".join(lines)
