"""Command-line value types, checked at the edge: a bad value is ``ERROR <option>: …`` (exit 2)
before any file is read.

Numbers are read in the same language as the ASF/AMC parsers: ASCII digits only (no ``_``
separators, no other scripts' digits).
"""

from __future__ import annotations

import argparse
import math
import re
from pathlib import Path

from ..core.checks import SEED_LIMIT

SEED_HELP = f"random seed, an integer 0 ≤ seed < 2**63 = {SEED_LIMIT} (same seed ⇒ same bytes)"

_INT = re.compile(r"[+-]?[0-9]+")
_FLOAT = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?|[+-]?(?:nan|inf)", re.I)


def _number(text: str, kind: str) -> float:
    s = text.strip()
    if not _FLOAT.fullmatch(s):
        raise argparse.ArgumentTypeError(f"expected {kind}, found {text!r}")
    return float(s)


def integer(lo: int | None = None, hi: int | None = None, what: str = "an integer"):
    """An argparse type: an ASCII integer with ``lo ≤ n ≤ hi`` (either bound optional)."""
    bounds = []
    if lo is not None:
        bounds.append(f"≥ {lo}")
    if hi is not None:
        bounds.append(f"≤ {hi}")
    kind = what + (f" {' and '.join(bounds)}" if bounds else "")

    def parse(text: str) -> int:
        s = text.strip()
        if not _INT.fullmatch(s):
            raise argparse.ArgumentTypeError(f"expected {kind}, found {text!r}")
        n = int(s)
        if (lo is not None and n < lo) or (hi is not None and n > hi):
            raise argparse.ArgumentTypeError(f"expected {kind}, found {text}")
        return n

    parse.__name__ = what.replace(" ", "_")
    return parse


def positive(text: str) -> float:
    """A finite number > 0 (frame rates, seconds, timeouts, factors)."""
    v = _number(text, "a finite number > 0")
    if not math.isfinite(v) or v <= 0:
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, found {text!r}")
    return v


def non_negative(text: str) -> float:
    """A finite number ≥ 0."""
    v = _number(text, "a finite number ≥ 0")
    if not math.isfinite(v) or v < 0:
        raise argparse.ArgumentTypeError(f"expected a finite number ≥ 0, found {text!r}")
    return v


def fraction(text: str) -> float:
    """A number in [0, 1] (quantiles, node fractions)."""
    v = _number(text, "a number from 0 to 1")
    if not 0.0 <= v <= 1.0:
        raise argparse.ArgumentTypeError(f"expected a number from 0 to 1, found {text!r}")
    return v


def seed(text: str) -> int:
    """A random seed: an ASCII integer 0 ≤ seed < 2**63."""
    s = text.strip()
    if not _INT.fullmatch(s) or not 0 <= int(s) < SEED_LIMIT:
        raise argparse.ArgumentTypeError(
            f"expected an integer 0 ≤ seed < 2**63 ({SEED_LIMIT}), found {text!r}"
        )
    return int(s)


def follow_file(arg: str | None) -> list[str]:
    """The ``--follow`` argument as an input file when it names one (never to be overwritten);
    inline JSON and shapes are not files (and a long inline polyline is no file name to test)."""
    if arg is None or arg.lstrip().startswith("{"):
        return []
    try:
        return [arg] if Path(arg).is_file() else []
    except OSError:  # a name too long for the file system names no file
        return []
