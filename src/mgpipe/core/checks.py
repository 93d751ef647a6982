"""Value checks for library callers: the same rules as the command line's types, raised as an
InputError naming the parameter (which the CLI shows as its flag: ``seed`` → ``--seed``)."""

from __future__ import annotations

import math

import numpy as np

from .errors import InputError

SEED_LIMIT = 2**63  # seeds are 0 ≤ seed < 2**63 (numpy takes any non-negative int; int64 is kept)


def check_seed(value: int, param: str = "seed") -> int:
    """The command line's seed rule for library callers (an InputError naming ``param``)."""
    ok = isinstance(value, int | np.integer) and not isinstance(value, bool)
    if not ok or not 0 <= int(value) < SEED_LIMIT:
        raise InputError.of_param(
            param, f"expected an integer 0 ≤ seed < 2**63 ({SEED_LIMIT})", f"found {value!r}"
        )
    return int(value)


def check_positive(value: float, param: str) -> float:
    """A finite number > 0 for library callers (an InputError naming ``param``)."""
    try:
        ok = math.isfinite(value) and value > 0
    except TypeError:
        ok = False
    if not ok:
        raise InputError.of_param(param, "expected a finite number > 0", f"found {value!r}")
    return float(value)


#: Characters no name may hold: what breaks a line or a column of a text file (path.tsv is
#: tab-separated; GraphML, AMC headers and figure titles are line-based) and what is not text.
_NAME_BREAKERS = frozenset(
    [chr(c) for c in range(0x20)] + [chr(c) for c in range(0x7F, 0xA0)] + ["\u2028", "\u2029"]
)


def name_problem(name: object) -> str | None:
    """Why ``name`` cannot be a clip (or subject) name, or None. A name is written into every
    format mgpipe writes (HDF5 UTF-8 strings, path.tsv columns, GraphML, figure titles), so it
    must be non-empty Unicode text with no control character (tab, newline, CR, …), no line or
    paragraph separator (U+2028, U+2029) and no undecodable byte (a file name that is not UTF-8
    arrives as surrogates)."""
    if not isinstance(name, str):
        return f"not text ({type(name).__name__})"
    if not name:
        return "empty"
    bad = next((c for c in name if c in _NAME_BREAKERS or "\ud800" <= c <= "\udfff"), None)
    if bad is None:
        return None
    if "\ud800" <= bad <= "\udfff":
        return "a byte that is not UTF-8"
    return f"the control character {bad!r}" if bad not in "\u2028\u2029" else f"{bad!r}"


def parse_name_weights(
    text: str | None, param: str, expected: str, names: tuple[str, ...] | None = None
) -> dict[str, float]:
    """``"a=2,b=0.5"`` → ``{"a": 2.0, "b": 0.5}`` (empty/None → {}): finite weights ≥ 0, names
    from ``names`` when given; one ``InputError`` naming ``param`` otherwise."""
    out: dict[str, float] = {}
    for item in (text or "").split(","):
        item = item.strip()
        if not item:
            continue
        name, sep, value = item.partition("=")
        try:
            w = float(value)
        except ValueError:
            w = float("nan")
        name = name.strip()
        known = name and (names is None or name in names)
        if not sep or not known or not np.isfinite(w) or w < 0:
            raise InputError.of_param(param, expected, f"found {item!r}")
        out[name] = w
    return out
