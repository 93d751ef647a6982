"""The sparse (``csr``) layout of a distances file: its arrays in memory, and how they are
written and read (docs/formats.md, "Distances, sparse layout"). How the pairs are found is
``mgpipe.graph.sparse``."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any

import h5py
import numpy as np

from ..io.h5 import H5Input, write_dataset
from ..io.h5layout import FLOAT, INT, array, attr_float, bad

_CHUNK = 1 << 18  # entries per stored chunk of the CSR arrays (1–2 MB)
_ARRAYS = ("indptr", "indices", "data", "natural", "sample_rows", "sample")


@dataclass
class SparseDistances:
    """Every entry ``d_ij ≤ radius`` of the N×N matrix (CSR), plus what the graph needs beyond
    them: ``natural[i] = d_{i,i+1}`` and the full rows ``sample_rows`` of the quantile sample."""

    n: int
    indptr: np.ndarray  # (N+1,) int64
    indices: np.ndarray  # (nnz,) int32, ascending within each row
    data: np.ndarray  # (nnz,) float64
    radius: float
    natural: np.ndarray  # (N,) float64, NaN for a clip's last segment
    sample_rows: np.ndarray  # (S,) int64
    sample: np.ndarray  # (S, N) float64
    path: str = ""
    attrs: dict[str, Any] = field(default_factory=dict)

    @property
    def shape(self) -> tuple[int, int]:
        return (self.n, self.n)

    @property
    def nnz(self) -> int:
        return int(self.data.size)

    def rows(self) -> np.ndarray:
        """(nnz,) row index of every stored entry."""
        return np.repeat(np.arange(self.n, dtype=np.int64), np.diff(self.indptr))

    def to_dense(self, fill: float = np.inf) -> np.ndarray:
        """(N, N) with ``fill`` where nothing is stored (tests and small figures only)."""
        out = np.full((self.n, self.n), fill)
        out[self.rows(), self.indices] = self.data
        return out


def write_vector(h5: h5py.Group, name: str, data: np.ndarray) -> None:
    """A 1-D array as mgpipe stores it (fletcher32), in chunks of at most ``_CHUNK`` entries."""
    write_dataset(h5, name, data, chunks=(max(1, min(data.size, _CHUNK)),))


def write_arrays(h5, indptr, indices, data, natural, srows, sample) -> None:
    """The layout's arrays (``indptr`` None: a shard, whose rows are stored as ``rows``)."""
    if indptr is not None:
        write_vector(h5, "indptr", indptr.astype(np.int64))
    write_vector(h5, "indices", indices.astype(np.int32))
    write_vector(h5, "data", data.astype(np.float64))
    write_vector(h5, "natural", natural.astype(np.float64))
    write_vector(h5, "sample_rows", srows.astype(np.int64))
    rows = max(1, min(sample.shape[0], max(1, _CHUNK // max(sample.shape[1], 1))))
    write_dataset(h5, "sample", sample.astype(np.float64), chunks=(rows, max(sample.shape[1], 1)))


def read_sparse(h5: H5Input, path: str | os.PathLike, n: int) -> SparseDistances:
    """A complete csr-layout file of ``n`` segments (checked: docs/formats.md) in memory."""
    a = h5.attrs
    missing = [k for k in _ARRAYS if k not in h5]
    if missing:
        raise h5.missing(f"datasets {', '.join(missing)}")
    indptr = array(h5, "indptr", INT, (n + 1,), lo=0)
    nnz = int(indptr[-1])
    if indptr[0] != 0 or np.any(np.diff(indptr) < 0):
        raise bad(h5, "indptr rising from 0", f"{indptr[:6].tolist()}…")
    indices, data, natural, srows, sample = read_entries(h5, n, nnz)
    return SparseDistances(
        n=n,
        indptr=indptr.astype(np.int64),
        indices=indices,
        data=data,
        radius=attr_float(h5, "radius", lo=0.0),
        natural=natural,
        sample_rows=srows,
        sample=sample,
        path=str(path),
        attrs={k: a[k] for k in a},
    )


def read_entries(h5: H5Input, n: int, nnz: int | None) -> tuple[np.ndarray, ...]:
    """``indices``, ``data`` (``nnz`` of them; None: as stored), ``natural``, ``sample_rows`` and
    ``sample`` of a csr file or shard, each checked: columns in range, distances finite ≥ 0."""
    indices = array(h5, "indices", INT, (nnz,), lo=0, hi=n - 1).astype(np.int32)
    data = array(h5, "data", FLOAT, (indices.size,), finite=True, lo=0.0)
    natural = array(h5, "natural", FLOAT, (n,))
    srows = array(h5, "sample_rows", INT, (None,), lo=0, hi=n - 1).astype(np.int64)
    sample = array(h5, "sample", FLOAT, (srows.size, n))
    return indices, data, natural, srows, sample
