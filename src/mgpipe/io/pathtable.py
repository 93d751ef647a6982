"""``path.tsv``, the walk a synthesis took (docs/formats.md): one row per visited segment.

Written by ``mgpipe synthesize`` (rows from ``synth.writer.path_rows``) and read back by
``mgpipe metrics``, the render figures and the viewer, so the format lives here, below all three.
"""

from __future__ import annotations

import os
from collections.abc import Mapping

import numpy as np

from ..core.checks import name_problem
from ..core.errors import InputError
from .limits import read_input

PATH_COLUMNS = (
    "step",
    "node",
    "clip",
    "source_start",
    "source_stop",
    "output_start",
    "output_stop",
    "transition",
    "subject",
    "mirrored",
    "blend",
    "cleanup_frames",
    "cleanup_max_deg",
)
# Readers need the first eight (files written before `subject`, `mirrored` existed have only
# those); further columns are kept as text, and missing known ones get PATH_DEFAULTS.
PATH_REQUIRED = PATH_COLUMNS[:8]
PATH_DEFAULTS: dict[str, object] = {
    "subject": "",
    "mirrored": 0,
    "blend": 0,
    "cleanup_frames": 0,
    "cleanup_max_deg": 0.0,
}
_PATH_TEXT = {"clip", "subject"}
_PATH_FLOAT = {"cleanup_max_deg"}


def format_path(rows: list[tuple], header: bool = True) -> str:
    head = "\t".join(PATH_COLUMNS) + "\n" if header else ""
    return head + "".join("\t".join(map(str, r)) + "\n" for r in rows)


def read_path(
    path: str | os.PathLike,
    *,
    n_frames: int | None = None,
    clip_frames: Mapping[str, int] | None = None,
    n_nodes: int | None = None,
) -> list[dict[str, object]]:
    """``path.tsv`` back as dicts (ints where the column is numeric), naming any malformed line,
    and checked as one walk (``check_path_rows``) against what the reader knows: the motion's
    ``n_frames``, the segments' clips (name → frames) and ``n_nodes``. Every reader (metrics,
    render, viewer) reads it here, so all accept and refuse the same files."""
    lines = _lines(path)
    header = tuple(lines[0].split("\t")) if lines else ()
    if header[: len(PATH_REQUIRED)] != PATH_REQUIRED:
        raise InputError(
            path,
            1,
            f"expected the header columns {' '.join(PATH_REQUIRED)} (then any others)",
            f"found {lines[0][:60]!r}" if lines else "found an empty file",
        )
    numeric = [column in PATH_COLUMNS and column not in _PATH_TEXT for column in header]
    out = []
    for no, ln in enumerate(lines[1:], 2):
        vals = ln.split("\t")
        if len(vals) != len(header):
            raise InputError(
                path,
                no,
                f"expected {len(header)} tab-separated columns",
                f"found {len(vals)}",
            )
        row: dict[str, object] = {}
        for column, text, num in zip(header, vals, numeric):
            if not num:
                row[column] = text
            elif column in _PATH_FLOAT:
                row[column] = _degrees(text, path, no, column)
            else:
                row[column] = _count(text, path, no, column)
        for column, value in PATH_DEFAULTS.items():
            row.setdefault(column, value)
        out.append(row)
    if not out:
        raise InputError(path, 2, "expected at least one visited segment", "found only the header")
    check_path_rows(out, path, n_frames=n_frames, clip_frames=clip_frames, n_nodes=n_nodes)
    return out


#: Most output frames a walk has (``synth.walk.MAX_FRAMES``).
MAX_OUTPUT_FRAMES = 10**9


def check_path_rows(
    rows: list[dict[str, object]],
    path: str | os.PathLike,
    *,
    n_frames: int | None = None,
    clip_frames: Mapping[str, int] | None = None,
    n_nodes: int | None = None,
) -> None:
    """The rows are one walk (docs/formats.md, path.tsv): they tile the output frames from 0,
    each gives frames (its source range as long as its output range), flags are 0 or 1, clips
    are names; and, when known, the rows cover ``n_frames``, name clips of ``clip_frames``
    within their frames, and nodes below ``n_nodes``. Errors name the line (row k: line k+2)."""
    at = 0
    for k, r in enumerate(rows):
        no = k + 2
        a, b = int(r["output_start"]), int(r["output_stop"])  # type: ignore[call-overload]
        s0, s1 = int(r["source_start"]), int(r["source_stop"])  # type: ignore[call-overload]
        if a != at or b <= a:
            want = f"output_start {at} (rows tiling the output frames from 0) and output_stop > it"
            raise InputError(path, no, f"expected {want}", f"found {a}…{b}")
        if b > MAX_OUTPUT_FRAMES or s1 - s0 != b - a:
            raise InputError(
                path,
                no,
                f"expected source frames as many as output frames, ≤ {MAX_OUTPUT_FRAMES:,}",
                f"found source {s0}…{s1}, output {a}…{b}",
            )
        for flag in ("transition", "mirrored"):
            if r.get(flag, 0) not in (0, 1):
                raise InputError(path, no, f"expected {flag} 0 or 1", f"found {r[flag]}")
        clip = r["clip"]
        why = name_problem(clip)
        if why is not None:
            raise InputError(path, no, "expected a clip name", f"found {clip!r:.60} ({why})")
        if clip_frames is not None and (clip not in clip_frames or s1 > clip_frames[clip]):
            known = ", ".join(list(clip_frames)[:4])
            found = (
                f"clip {clip!r:.60}"
                if clip not in clip_frames
                else f"source_stop {s1} beyond its {clip_frames[clip]} frames"
            )
            raise InputError(
                path, no, f"expected clips of the segments ({known}, …)", f"found {found}"
            )
        if n_nodes is not None and int(r["node"]) >= n_nodes:  # type: ignore[call-overload]
            raise InputError(path, no, f"expected nodes 0…{n_nodes - 1}", f"found {r['node']}")
        at = b
    if n_frames is not None and at != n_frames:
        raise InputError(
            path,
            None,
            f"expected rows covering the AMC's {n_frames} frames",
            f"found output_stop {at}",
        )


def _lines(path: str | os.PathLike) -> list[str]:
    """The file's lines (no final empty one), or the one-line error of a file that is not text."""
    raw = read_input(path, "a path.tsv from 'mgpipe synthesize'")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        line = raw[: e.start].count(b"\n") + 1
        raise InputError(path, line, "expected a text path.tsv", "found binary data") from None
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    return lines


def _count(text: str, path: str | os.PathLike, no: int, column: str) -> int:
    """A path.tsv integer column: ASCII digits, below 10**18."""
    if not (text.isascii() and text.isdigit() and len(text) <= 18):
        raise InputError(
            path,
            no,
            f"expected a non-negative integer below 10**18 in column {column}",
            f"found {text[:40]!r}",
        )
    return int(text)


def _degrees(text: str, path: str | os.PathLike, no: int, column: str) -> float:
    """A path.tsv angle column: a finite, non-negative decimal (ASCII)."""
    try:
        value = float(text) if text.isascii() and "_" not in text else float("nan")
    except ValueError:
        value = float("nan")
    if not (np.isfinite(value) and value >= 0):
        raise InputError(
            path, no, f"expected a non-negative number in column {column}", f"found {text[:40]!r}"
        )
    return value
