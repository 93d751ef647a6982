"""Reading a text input file in the one language the Acclaim readers accept (``asf``, ``amc``).

A property test (tests/test_parser_language.py) holds both readers to it: lines end at ``\n`` (or
``\r\n``, ``\r``), so a line number is what an editor or ``sed -n Np`` shows; numbers are ASCII
decimal literals (``[+-]digits[.digits][e[+-]digits]``: no ``_`` separators, no other scripts'
digits), finite. Here are the parts both need: the file as checked text, its lines, its numbers,
the error for a file too large for memory, and a file's digest (which clips record).
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numpy as np

from ..core.errors import InputError, shorten
from .limits import read_input


def _an(kind: str) -> str:
    """The article: 'an AMC', 'an ASF', 'a BVH'."""
    return ("an " if kind[:1].upper() in "AEIOU" else "a ") + kind


def read_text(path: str | os.PathLike, kind: str) -> str:
    """The file's text (a UTF-8 BOM dropped), or one InputError: missing, a folder, not a regular
    file (a device or a pipe may never end: ``limits.read_input``), unreadable, or binary (not
    UTF-8, or a NUL byte), the latter naming the line where it starts."""
    p = Path(path)
    raw = read_input(p, f"{_an(kind)} file")
    if raw.startswith(b"\xef\xbb\xbf"):
        raw = raw[3:]
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        line = raw[: e.start].count(b"\n") + 1
        raise InputError(p, line, f"expected a text {kind} file", "found binary data") from None
    if "\x00" in text:
        line = text[: text.index("\x00")].count("\n") + 1
        raise InputError(p, line, f"expected a text {kind} file", "found binary data (NUL byte)")
    return text


def split_lines(text: str) -> list[str]:
    """Lines ending at ``\n``, ``\r\n`` or ``\r`` only (``str.splitlines`` also breaks at form
    feeds, ``\x1c``…``\x1e``, ``\x85`` and U+2028, which editors do not count)."""
    if "\r" in text:
        text = text.replace("\r\n", "\n").replace("\r", "\n")
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    return lines


def _float(tok: str, path: str, line: int, what: str) -> float:
    v = None
    if tok.isascii() and "_" not in tok:
        try:
            v = float(tok)
        except ValueError:
            pass
    if v is None:
        raise InputError(path, line, f"expected a number for {what}", f"found {shorten(tok)}")
    return v


def finite_number(tok: str, path: str, line: int, what: str) -> float:
    """An ASCII decimal that is finite (``float()`` alone also takes ``1_0``, other scripts'
    digits, ``nan`` and ``inf``), else an InputError naming ``path:line`` and ``what``."""
    v = _float(tok, path, line, what)
    if not np.isfinite(v):
        raise InputError(
            path, line, f"expected a finite number for {what}", f"found {shorten(tok)}"
        )
    return v


def too_large(path: str | os.PathLike, kind: str) -> InputError:
    """The error for an input that does not fit in memory (``MemoryError`` while reading it)."""
    try:
        size = f"{os.path.getsize(path) / 1e6:.0f} MB"
    except OSError:
        size = "a size"
    return InputError(
        path,
        None,
        f"expected {_an(kind)} file that fits in memory",
        f"found {size}, more than this machine (or its memory limit) can hold",
    )


def file_sha256(path: str | os.PathLike) -> str:
    """Hex SHA-256 of a file, read in 1 MB chunks (an AMC may not fit in memory twice)."""
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()
