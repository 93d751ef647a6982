"""The documented layout of an mgpipe HDF5 file (docs/formats.md), checked as it is read: typed
readers of datasets and attributes that refuse a dtype, a shape or a value outside the layout
with the one error (naming the file, the name and the rule that rebuilds it), so no reader meets
a string where it expects numbers, a 4-D array, a scalar, or an out-of-range index.

Each file kind's reader (``store.read_clip``, ``graph.segments.read_segments``,
``graph.distances_file.open_distances``) checks its whole layout once, through these.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..core.checks import name_problem
from ..core.errors import InputError
from .h5 import CheckedDataset, H5Input

FLOAT = frozenset("f")
INT = frozenset("iu")
BOOL = frozenset("biu")
TEXT = frozenset("SO")
_KIND_WORDS = {FLOAT: "floats", INT: "integers", BOOL: "booleans", TEXT: "UTF-8 strings"}
_MISSING = object()
#: Shape entries: an int is that size, None any size.
Shape = Sequence[int | None]


def bad(h5: H5Input, expected: str, found: str) -> InputError:
    """The layout error: ``<file>: expected …, found …; rebuild it (…)``."""
    return InputError(h5.path, None, f"expected {expected}", f"found {found}; {h5.rebuild()}")


def _shape_text(shape: Shape) -> str:
    return "(" + ", ".join("any" if k is None else str(k) for k in shape) + ")"


def declared(h5: H5Input, name: str, kinds: frozenset, shape: Shape) -> CheckedDataset:
    """The dataset ``name`` once its dtype kind is among ``kinds`` and its shape is ``shape``
    (nothing read yet)."""
    ds = h5[name]
    if ds.dtype.kind not in kinds or ds.ndim != len(shape):
        raise bad(
            h5,
            f"dataset '{name}' of {_KIND_WORDS.get(kinds, 'values')}, shape {_shape_text(shape)}",
            f"{ds.dtype} {ds.shape}",
        )
    wrong = [k for k, (have, want) in enumerate(zip(ds.shape, shape)) if want not in (None, have)]
    if wrong:
        raise bad(h5, f"dataset '{name}' of shape {_shape_text(shape)}", f"shape {ds.shape}")
    return ds


def array(
    h5: H5Input,
    name: str,
    kinds: frozenset,
    shape: Shape,
    *,
    finite: bool = False,
    lo: float | None = None,
    hi: float | None = None,
) -> np.ndarray:
    """The dataset ``name`` read whole, checked as ``declared`` and then its values: finite
    (``finite``; integers always are) and within ``lo`` … ``hi`` (either optional)."""
    a = declared(h5, name, kinds, shape)[()]
    if a.dtype.kind == "b" and kinds is not BOOL:
        raise bad(h5, f"dataset '{name}' of {_KIND_WORDS.get(kinds, 'values')}", f"{a.dtype}")
    if not a.size:
        return a
    ok = np.ones(a.shape, dtype=bool)
    with np.errstate(invalid="ignore"):
        if finite:
            ok &= np.isfinite(a)
        if lo is not None:
            ok &= a >= lo
        if hi is not None:
            ok &= a <= hi
    if not ok.all():
        at = tuple(int(k) for k in np.argwhere(~ok)[0])
        rule = ("finite numbers" if finite else "numbers") + _span(lo, hi)
        raise bad(
            h5,
            f"{rule} in dataset '{name}'",
            f"{a[at]} at row {at[0]}" + (f" (index {at})" if len(at) > 1 else ""),
        )
    return a


def _span(lo: float | None, hi: float | None) -> str:
    """`` in 0…9``, `` ≥ 0``, `` ≤ 9`` or nothing."""
    if lo is not None and hi is not None:
        return f" in {lo:g}…{hi:g}"
    if lo is not None:
        return f" ≥ {lo:g}"
    return "" if hi is None else f" ≤ {hi:g}"


def _decode(v: object, where: str, h5: H5Input) -> str:
    if isinstance(v, str):
        return v
    if isinstance(v, bytes | np.bytes_):
        try:
            return bytes(v).decode("utf-8")
        except UnicodeDecodeError:
            raise bad(h5, f"UTF-8 text in {where}", "bytes that are not UTF-8") from None
    raise bad(h5, f"text in {where}", f"{type(v).__name__} {v!r:.40}")


def texts(h5: H5Input, name: str, count: int | None = None, names: bool = False) -> list[str]:
    """A 1-D string dataset as ``list[str]`` (``count`` entries when given); ``names``: each a
    valid clip or subject name (``core.checks.name_problem``)."""
    ds = declared(h5, name, TEXT, (count,))
    out = [_decode(v, f"dataset '{name}'", h5) for v in ds[()].tolist()]
    if names:
        for k, v in enumerate(out):
            why = name_problem(v)
            if why is not None and not (why == "empty" and name == "clip_subjects"):
                raise bad(h5, f"names in dataset '{name}'", f"{v!r:.60} at {k} ({why})")
    return out


def text(h5: H5Input, name: str) -> str:
    """A text dataset (one string: shape (1,), or a scalar) as ``str``."""
    ds = h5[name]
    if ds.dtype.kind not in TEXT or ds.ndim > 1 or ds.size != 1:
        raise bad(h5, f"dataset '{name}' holding one UTF-8 string", f"{ds.dtype} {ds.shape}")
    value = ds[()]
    return _decode(value.reshape(-1)[0] if isinstance(value, np.ndarray) else value, name, h5)


def _attr(h5: H5Input, key: str, default: object):
    if default is not _MISSING and key not in h5.attrs:
        return default
    v = h5.attrs[key]  # missing: the typed error with the rebuild hint
    if isinstance(v, np.ndarray):
        if v.size != 1:
            raise bad(h5, f"@{key} one value", f"an array of shape {v.shape}")
        v = v.reshape(-1)[0]
    if isinstance(v, np.generic) and not isinstance(v, np.bytes_):
        v = v.item()  # a Python value: messages show 0.0, not np.float64(0.0)
    return v


def attr_text(h5: H5Input, key: str, default: object = _MISSING, name: bool = False) -> str:
    """A string attribute (``name``: a valid clip or subject name)."""
    if default is not _MISSING and key not in h5.attrs:
        return default  # type: ignore[return-value]
    v = _attr(h5, key, default)
    out = _decode(v, f"@{key}", h5)
    if name and (why := name_problem(out)) is not None:
        raise bad(h5, f"@{key} a name", f"{out!r:.60} ({why})")
    return out


def attr_int(
    h5: H5Input, key: str, lo: int | None = None, hi: int | None = None, default: object = _MISSING
) -> int:
    """An integer attribute within ``lo`` … ``hi``."""
    if default is not _MISSING and key not in h5.attrs:
        return default  # type: ignore[return-value]
    v = _attr(h5, key, default)
    ok = isinstance(v, int | np.integer) and not isinstance(v, bool | np.bool_)
    if ok and (lo is None or v >= lo) and (hi is None or v <= hi):
        return int(v)
    raise bad(h5, f"@{key} an integer{_span(lo, hi)}", f"{v!r:.40}")


def attr_float(
    h5: H5Input, key: str, positive: bool = False, default: object = _MISSING, lo: float = -math.inf
) -> float:
    """A finite number attribute (``positive``: > 0; else ≥ ``lo``)."""
    if default is not _MISSING and key not in h5.attrs:
        return default  # type: ignore[return-value]
    v = _attr(h5, key, default)
    ok = isinstance(v, float | int | np.floating | np.integer) and not isinstance(
        v, bool | np.bool_
    )
    x = float(v) if ok else math.nan
    if math.isfinite(x) and (x > 0 if positive else x >= lo):
        return x
    want = "finite and > 0" if positive else "finite" + (f" and ≥ {lo:g}" if lo > -math.inf else "")
    raise bad(h5, f"@{key} {want}", f"{v!r:.40}")


def attr_bool(h5: H5Input, key: str, default: object = _MISSING) -> bool:
    """A boolean attribute (stored as bool, or 0/1)."""
    if default is not _MISSING and key not in h5.attrs:
        return default  # type: ignore[return-value]
    v = _attr(h5, key, default)
    if isinstance(v, bool | np.bool_) or (isinstance(v, int | np.integer) and v in (0, 1)):
        return bool(v)
    raise bad(h5, f"@{key} true or false", f"{v!r:.40}")


def attr_choice(h5: H5Input, key: str, choices: Sequence[str], default: object = _MISSING) -> str:
    """A string attribute that is one of ``choices``."""
    v = attr_text(h5, key, default)
    if v not in choices:
        raise bad(h5, f"@{key} one of {', '.join(choices)}", f"{v!r:.40}")
    return v
