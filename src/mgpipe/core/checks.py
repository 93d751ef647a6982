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
