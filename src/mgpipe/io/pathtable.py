"""``path.tsv``, the walk a synthesis took (docs/formats.md): one row per visited segment.

Written by ``mgpipe synthesize`` (rows from ``synth.writer.path_rows``) and read back by
``mgpipe metrics``, the render figures and the viewer, so the format lives here, below all three.
"""

from __future__ import annotations

import os

import numpy as np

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


def read_path(path: str | os.PathLike) -> list[dict[str, object]]:
    """``path.tsv`` back as dicts (ints where the column is numeric), naming any malformed line."""
    lines = _lines(path)
    header = tuple(lines[0].split("\t")) if lines else ()
    if header[: len(PATH_REQUIRED)] != PATH_REQUIRED:
        raise InputError(
            path,
            1,
            f"expected the header columns {' '.join(PATH_REQUIRED)} (then any others)",
            f"found {lines[0][:60]!r}" if lines else "an empty file",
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
    return out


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
