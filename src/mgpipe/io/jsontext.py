"""JSON inputs (a ``--follow`` path, ``graph.json``) read in bounded memory, with one
``file:line`` error for whatever is not JSON mgpipe can use: a file that is not a regular one
(``limits``), too large, not UTF-8, malformed, nested too deep for the parser, holding an integer
beyond Python's digit limit, or ``NaN``/``Infinity`` (which Python's ``json`` takes, but are not
JSON and are no value a path or a summary can hold)."""

from __future__ import annotations

import json
import os
import re
from typing import Any

from ..core.errors import InputError
from .limits import read_input

#: Largest JSON input read (a path of a million points is ~30 MB).
MAX_JSON_BYTES = 64 << 20
_CONSTANT = re.compile(r"-?\b(?:NaN|Infinity)\b")


def _no_constant(name: str) -> Any:
    raise ValueError(name)


def parse_json(text: str, source: str | os.PathLike) -> Any:
    """``text`` as JSON, or one InputError naming ``source`` and the line."""
    source = str(source)
    try:
        return json.loads(text, parse_constant=_no_constant)
    except json.JSONDecodeError as err:
        raise InputError(source, err.lineno, "expected JSON", f"found {err.msg}") from None
    except RecursionError:
        raise InputError(
            source, None, "expected JSON nested less deep", "found nesting too deep to read"
        ) from None
    except ValueError as err:  # a NaN or Infinity constant, or an integer of > 4300 digits
        word = str(err)
        m = _CONSTANT.search(text) if word in ("NaN", "Infinity", "-Infinity") else None
        line = text[: m.start()].count("\n") + 1 if m else None
        found = f"{word} (not a JSON number)" if m else "an integer too long to read"
        raise InputError(
            source, line, "expected JSON with finite numbers", f"found {found}"
        ) from None


def read_json(path: str | os.PathLike, what: str) -> Any:
    """The JSON file at ``path`` (``what`` it should be, for errors) as Python values."""
    raw = read_input(path, what, MAX_JSON_BYTES)
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        line = raw[: e.start].count(b"\n") + 1
        raise InputError(path, line, f"expected {what} in UTF-8", "found binary data") from None
    return parse_json(text, path)
