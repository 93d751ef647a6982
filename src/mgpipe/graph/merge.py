"""Joining the S shards of one distances run (``--shard K/S``) into the file a single run writes
(``mgpipe merge-distances``), for either layout."""

from __future__ import annotations

import os
from typing import Any

import h5py
import numpy as np

from ..core.errors import InputError
from ..io.atomic import atomic_path
from ..io.h5 import open_h5
from .distances_file import DISTANCES_FORMAT, chunk_rows
from .sparse_layout import write_arrays

# Attributes every shard of one run shares (and the sparse stage's parameters, when sparse).
_SAME = ("format", "layout", "metric", "units", "blend", "length", "segments")
_SAME += ("segments_fingerprint", "weights", "root_motion")
_SAME_SPARSE = ("radius", "keep_quantile", "keep_radius", "pivots")
# Attributes of one shard's run only: summed (csr) or rewritten for the whole.
_PER_SHARD = ("candidates", "bound_passed", "row_start", "row_stop")


def merge_distances(parts: list[str | os.PathLike], out: str | os.PathLike) -> dict[str, Any]:
    """Join the S shards of one run (``--shard K/S``, any order) into the file a single run
    writes (same attributes and arrays)."""
    if not parts:
        raise InputError(None, None, "expected at least one shard", "found none")
    files: list[h5py.File] = []
    try:
        for p in parts:
            files.append(open_h5(p, DISTANCES_FORMAT, "distances", "mgpipe distances"))
        first = files[0].attrs  # the attributes copied: those of the first file named
        names, files = _in_shard_order(parts, files)
        n = int(first["segments"])
        layout = str(first["layout"])
        with atomic_path(out) as tmp:
            with h5py.File(tmp, "w") as h5:
                for k, v in first.items():
                    if k not in _PER_SHARD:
                        h5.attrs[k] = v
                h5.attrs["shard"], h5.attrs["shards"] = 1, 1
                if layout == "csr":
                    _merge_csr(h5, files, names, n)
                else:
                    _merge_dense(h5, files, names, n)
        return {"segments": n, "layout": layout, "shards": len(parts)}
    finally:
        for f in files:
            f.close()


def _in_shard_order(parts: list, files: list[h5py.File]) -> tuple[list, list[h5py.File]]:
    """The files checked to be shards 1…S of one run, each once, and sorted by shard."""
    first = files[0].attrs
    same = _SAME + (_SAME_SPARSE if "radius" in first else ())
    for p, f in zip(parts, files):
        for k in same + ("shards",):
            if k not in f.attrs or str(f.attrs[k]) != str(first[k]):
                raise InputError(
                    p,
                    None,
                    f"expected @{k} = {first.get(k)!r} like {parts[0]} (shards of one run)",
                    f"found {f.attrs.get(k)!r}",
                )
    s = int(first["shards"])
    got = sorted(int(f.attrs["shard"]) for f in files)
    if got != list(range(1, s + 1)):
        raise InputError(
            None,
            None,
            f"expected shards 1…{s} of {s}, each once",
            f"found shards {', '.join(map(str, got))}",
        )
    order = sorted(range(len(files)), key=lambda k: int(files[k].attrs["shard"]))
    return [parts[k] for k in order], [files[k] for k in order]


def _merge_csr(h5: h5py.File, files: list[h5py.File], names: list, n: int) -> None:
    sample, natural = files[0]["sample"][()], files[0]["natural"][()]
    rows, ind, dat = [], [], []
    cand = passed = 0
    for p, f in zip(names, files):
        if not (
            np.array_equal(f["sample"][()], sample)
            and np.array_equal(f["natural"][()], natural, equal_nan=True)
        ):
            raise InputError(
                p,
                None,
                "expected the same sample and natural distances in every shard",
                "found others",
            )
        rows.append(f["rows"][()])
        ind.append(f["indices"][()])
        dat.append(f["data"][()])
        cand += int(f.attrs["candidates"])
        passed += int(f.attrs["bound_passed"])
    i, j, d = np.concatenate(rows), np.concatenate(ind), np.concatenate(dat)
    o = np.lexsort((j, i))
    ptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(i, minlength=n), out=ptr[1:])
    h5.attrs["candidates"], h5.attrs["bound_passed"] = cand, passed
    write_arrays(h5, ptr, j[o], d[o], natural, files[0]["sample_rows"][()], sample)


def _merge_dense(h5: h5py.File, files: list[h5py.File], names: list, n: int) -> None:
    at = 0
    for p, f in zip(names, files):
        if int(f.attrs["row_start"]) != at:
            raise InputError(
                p, None, f"expected rows from {at}", f"found {int(f.attrs['row_start'])}"
            )
        at = int(f.attrs["row_stop"])
    h5.attrs["row_start"], h5.attrs["row_stop"] = 0, n
    for name in ("distances", "raw"):
        if name not in files[0]:
            continue
        ds = h5.create_dataset(
            name,
            shape=(n, n),
            dtype="f8",
            track_times=False,
            fletcher32=True,
            chunks=(chunk_rows(n), max(n, 1)),
        )
        for f in files:
            a = int(f.attrs["row_start"])
            src = f[name]
            for r0 in range(0, src.shape[0], 1024):
                blk = src[r0 : r0 + 1024]
                ds[a + r0 : a + r0 + blk.shape[0]] = blk
