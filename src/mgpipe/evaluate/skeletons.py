"""The skeleton of any file a stage is given as its "ASF": an .asf, or a clip or segments HDF5
(which hold the skeleton, and are a BVH dataset's only ASF)."""

from __future__ import annotations

import os
from pathlib import Path

import h5py

from ..core.errors import InputError
from ..core.skeleton import Skeleton
from ..io.asf import parse_asf


def load_skeleton(path: str | os.PathLike) -> Skeleton:
    """An .asf, or the skeleton a clip or segments HDF5 holds (a BVH dataset's rig: the ASF
    equivalent of its hierarchy, docs/formats.md "BVH rigs")."""
    if Path(path).suffix.lower() not in (".h5", ".hdf5"):
        return parse_asf(path)
    from ..graph.segments import SEGMENTS_FORMAT, read_segments
    from ..io.store import read_clip

    try:
        with h5py.File(path, "r") as h5:
            fmt = h5.attrs.get("format")
    except (FileNotFoundError, OSError):
        raise InputError(
            path, None, "expected an ASF, or a clip or segments HDF5 file", "found none"
        ) from None
    if fmt == SEGMENTS_FORMAT:
        return read_segments(path, frames=False).skeleton
    return read_clip(path).skeleton
