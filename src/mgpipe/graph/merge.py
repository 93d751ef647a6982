"""Joining the S shards of one distances run (``--shard K/S``) into the file a single run writes
(``mgpipe merge-distances``), for either layout: the same attributes, arrays and bytes."""

from __future__ import annotations

import os
from typing import Any

import h5py
import numpy as np

from ..core.errors import InputError
from ..io.atomic import atomic_path
from ..io.h5 import H5Input, open_h5
from ..io.h5layout import INT, array
from .distances_file import (
    DISTANCES_FORMAT,
    DenseWriter,
    dense_rows,
    open_dense,
    read_header,
    write_attrs,
)
from .sparse_layout import read_entries, write_arrays

# Attributes every shard of one run shares (and the sparse stage's parameters, when sparse).
_SAME = ("format", "layout", "metric", "units", "blend", "length", "segments")
_SAME += ("segments_fingerprint", "weights", "root_motion")
_SAME_SPARSE = ("radius", "cap", "keep_quantile", "keep_radius", "pivots", "rounds")
_SAME_SPARSE += ("auto_quantile", "auto_degree", "auto_ceiling", "auto_coverage")
# Attributes of one shard's run only: summed (csr) or rewritten for the whole.
_PER_SHARD = ("candidates", "bound_passed", "row_start", "row_stop")


def merge_distances(parts: list[str | os.PathLike], out: str | os.PathLike) -> dict[str, Any]:
    """Join the S shards of one run (``--shard K/S``, any order) into the file a single run
    writes (same attributes and arrays, byte for byte)."""
    if not parts:
        raise InputError(None, None, "expected at least one shard", "found none")
    files: list[H5Input] = []
    try:
        for p in parts:
            files.append(open_h5(p, DISTANCES_FORMAT, "distances", "mgpipe distances"))
        heads = [read_header(f) for f in files]
        first = files[0].attrs  # the attributes copied: those of the first file named
        names, files, heads = _in_shard_order(parts, files, heads)
        n, layout = heads[0]["segments"], heads[0]["layout"]
        attrs = {k: v for k, v in first.items() if k not in _PER_SHARD}
        attrs["shard"], attrs["shards"] = 1, 1
        with atomic_path(out) as tmp:
            if layout == "csr":
                with h5py.File(tmp, "w") as h5:
                    _merge_csr(h5, attrs, files, names, n)
            else:
                with open_dense(tmp) as h5:
                    _merge_dense(h5, attrs, files, names, n)
        return {"segments": n, "layout": layout, "shards": len(parts)}
    finally:
        for f in files:
            f.close()


def _shown(value: Any) -> str:
    """An attribute as a message shows it: numpy scalars as their Python value."""
    return repr(value.item() if isinstance(value, np.generic) else value)


def _in_shard_order(parts: list, files: list[H5Input], heads: list[dict]) -> tuple[list, ...]:
    """The files checked to be shards 1…S of one run, each once, and sorted by shard."""
    first = files[0].attrs
    same = _SAME + (_SAME_SPARSE if "radius" in first else ())
    for p, f in zip(parts, files):
        for k in same + ("shards",):
            if k not in f.attrs or str(f.attrs[k]) != str(first[k]):
                raise InputError(
                    p,
                    None,
                    f"expected @{k} = {_shown(first.get(k))} like {parts[0]} (shards of one run)",
                    f"found {_shown(f.attrs.get(k))}",
                )
    s = heads[0]["shards"]
    got = sorted(h["shard"] for h in heads)
    if got != list(range(1, s + 1)):
        raise InputError(
            None,
            None,
            f"expected shards 1…{s} of {s}, each once",
            f"found shards {', '.join(map(str, got))}",
        )
    order = sorted(range(len(files)), key=lambda k: heads[k]["shard"])
    return [parts[k] for k in order], [files[k] for k in order], [heads[k] for k in order]


def _merge_csr(h5: h5py.File, attrs: dict, files: list[H5Input], names: list, n: int) -> None:
    rows, ind, dat = [], [], []
    cand = passed = 0
    natural = sample = srows = None
    for p, f in zip(names, files):
        i = array(f, "rows", INT, (None,), lo=0, hi=n - 1).astype(np.int64)
        j, d, nat, sr, sam = read_entries(f, n, i.size)
        if natural is None:
            natural, sample, srows = nat, sam, sr
        elif not (
            np.array_equal(sam, sample)
            and np.array_equal(sr, srows)
            and np.array_equal(nat, natural, equal_nan=True)
        ):
            raise InputError(
                p,
                None,
                "expected the same sample and natural distances in every shard",
                "found others",
            )
        rows.append(i)
        ind.append(j)
        dat.append(d)
        cand += int(f.attrs["candidates"])
        passed += int(f.attrs["bound_passed"])
    i, j, d = np.concatenate(rows), np.concatenate(ind), np.concatenate(dat)
    o = np.lexsort((j, i))
    ptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(i, minlength=n), out=ptr[1:])
    write_attrs(h5, {**attrs, "candidates": cand, "bound_passed": passed})
    write_arrays(h5, ptr, j[o], d[o], natural, srows, sample)


def _merge_dense(h5: h5py.File, attrs: dict, files: list[H5Input], names: list, n: int) -> None:
    at = 0
    spans = []
    for p, f in zip(names, files):
        a, b = dense_rows(f, n, complete=False)
        if a != at:
            raise InputError(p, None, f"expected rows from {at}", f"found {a}")
        spans.append((a, b))
        at = b
    if at != n:
        raise InputError(names[-1], None, f"expected rows up to {n}", f"found {at}")
    write_attrs(h5, {**attrs, "row_start": 0, "row_stop": n})
    names = ("distances", "raw") if "raw" in files[0] else ("distances",)
    out = DenseWriter(h5, n, 0, n, raw=len(names) == 2)
    for f, (a, b) in zip(files, spans):
        sets = [f[k] for k in names]
        for r0 in range(0, b - a, 1024):
            blocks = [ds[r0 : min(r0 + 1024, b - a)] for ds in sets]
            out.add(a + r0, a + r0 + blocks[0].shape[0], *blocks)
    out.close()
