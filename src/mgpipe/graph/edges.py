"""The report's rule 1 (docs/design.md §1.3): the pairs ``d_ij < t`` that become transitions,
from a dense matrix (array or h5py dataset, read in row blocks so large N never needs N² memory
at once) or from sparse distances (every stored pair), optionally only the local minima of the
distance map (Kovar)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..core.errors import InputError
from .sparse_layout import SparseDistances

_BLOCK_CELLS = 1 << 22  # matrix cells per row block


def natural_prev(natural_next: np.ndarray) -> np.ndarray:
    """(N,) the previous segment of the same clip, -1 for a clip's first segment."""
    prev = np.full(natural_next.shape, -1, dtype=np.int64)
    ok = natural_next >= 0
    prev[natural_next[ok]] = np.flatnonzero(ok)
    return prev


def row_spans(n: int) -> list[tuple[int, int]]:
    """Row blocks of about ``_BLOCK_CELLS`` cells of an N×N matrix."""
    rows = max(1, _BLOCK_CELLS // max(n, 1))
    return [(a, min(a + rows, n)) for a in range(0, n, rows)]


def _local_minima(dist: Any, a: int, b: int, nxt: np.ndarray, prev: np.ndarray) -> np.ndarray:
    """Rows [a, b): True where d_ij ≤ its 8 neighbours (i±1, j±1) of the same clips (Kovar)."""
    n = nxt.size
    a0, b0 = max(a - 1, 0), min(b + 1, n)
    blk = np.asarray(dist[a0:b0], dtype=float)
    c = blk[a - a0 : a - a0 + (b - a)]
    rows = np.arange(a, b)
    inf = np.inf
    up = np.full_like(c, inf)
    ok = prev[rows] >= 0
    up[ok] = blk[prev[rows[ok]] - a0]
    down = np.full_like(c, inf)
    ok = nxt[rows] >= 0
    down[ok] = blk[nxt[rows[ok]] - a0]
    left_ok = prev >= 0  # column j has a neighbour j-1 of the same clip
    right_ok = nxt >= 0

    def left(x: np.ndarray) -> np.ndarray:
        out = np.full_like(x, inf)
        out[:, 1:] = x[:, :-1]
        out[:, ~left_ok] = inf
        return out

    def right(x: np.ndarray) -> np.ndarray:
        out = np.full_like(x, inf)
        out[:, :-1] = x[:, 1:]
        out[:, ~right_ok] = inf
        return out

    m = np.minimum(up, down)
    for x in (c, up, down):
        np.minimum(m, left(x), out=m)
        np.minimum(m, right(x), out=m)
    return c <= m


def candidate_edges(
    dist: Any,
    threshold: float,
    *,
    self_edges: bool = False,
    local_minima: bool = False,
    natural_next: np.ndarray | None = None,
    pool: MinimaPool | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rule 1's pairs (i, j, d_ij) with d_ij < t, in row-major order. ``dist``: array or dataset.

    With ``local_minima`` only the cells that are local minima of the map count (``pool`` holds
    them when already computed: they do not depend on t)."""
    if local_minima:
        if pool is None:
            if natural_next is None:
                raise ValueError("local_minima needs natural_next")
            pool = MinimaPool.of(dist, natural_next, self_edges)
        keep = pool.d < threshold
        return pool.i[keep].astype(np.int64), pool.j[keep].astype(np.int64), pool.d[keep]
    return pairs_below(dist, threshold, self_edges, with_distance=True)


def pairs_below(
    dist: Any,
    threshold: float,
    self_edges: bool,
    with_distance: bool,
    minima: tuple[np.ndarray, np.ndarray] | None = None,
):
    """(i, j[, d_ij]) of every d_ij < ``threshold`` in row-major order (``minima``: (next,
    prev), only the local minima); without distances the pairs are int32 (threshold probes)."""
    n = int(dist.shape[0])
    idx = np.int64 if with_distance else np.int32  # probes only need the pairs: keep them small
    if isinstance(dist, SparseDistances):
        return stored_pairs_below(dist, threshold, self_edges, with_distance, minima, idx)
    src, dst, dd = [], [], []
    for a, b in row_spans(n):
        blk = np.asarray(dist[a:b], dtype=float)
        mask = blk < threshold
        if not self_edges:
            mask[np.arange(b - a), np.arange(a, b)] = False
        if minima is not None:
            mask &= _local_minima(dist, a, b, *minima)
        i, j = np.nonzero(mask)
        src.append((i + a).astype(idx))
        dst.append(j.astype(idx))
        if with_distance:
            dd.append(blk[i, j])
    cat = lambda x, t: np.concatenate(x).astype(t, copy=False) if x else np.zeros(0, t)  # noqa: E731
    if with_distance:
        return cat(src, idx), cat(dst, idx), cat(dd, float)
    return cat(src, idx), cat(dst, idx)


def check_radius(dist: SparseDistances, t: float) -> None:
    """Sparse distances hold every pair ≤ their radius: a threshold above it would miss pairs."""
    if t > dist.radius:
        raise InputError(
            dist.path or None,
            None,
            f"expected a threshold ≤ the sparse distances' radius {dist.radius:.6g} (pairs "
            "above it are not stored; rerun 'mgpipe distances' with this graph's --auto-* options, "
            "a larger --keep-quantile or --keep-radius, or --method dense)",
            f"found t={t:.6g}",
        )


def sparse_local_minima(dist: SparseDistances, nxt: np.ndarray, prev: np.ndarray) -> np.ndarray:
    """(nnz,) True where a stored d_ij ≤ its 8 neighbours (i±1, j±1) of the same clips. A
    neighbour not stored is > radius ≥ d_ij, so only stored neighbours can decide."""
    n = dist.n
    i = dist.rows()
    j = dist.indices.astype(np.int64)
    keys = i * n + j  # ascending: CSR rows ascending, columns ascending within a row
    best = np.full(i.size, np.inf)
    for di in (-1, 0, 1):
        ni = i if di == 0 else (prev if di < 0 else nxt)[i]
        for dj in (-1, 0, 1):
            if di == 0 and dj == 0:
                continue
            nj = j if dj == 0 else (prev if dj < 0 else nxt)[j]
            ok = (ni >= 0) & (nj >= 0)
            k = np.where(ok, ni * n + nj, -1)
            pos = np.minimum(np.searchsorted(keys, k), max(keys.size - 1, 0))
            hit = ok & (keys[pos] == k) if keys.size else ok & False
            np.minimum(best, np.where(hit, dist.data[pos], np.inf), out=best)
    return dist.data <= best


def stored_pairs_below(dist, threshold, self_edges, with_distance, minima, idx):
    """``pairs_below`` on stored pairs (row-major like the dense scan)."""
    i = dist.rows()
    j = dist.indices
    if minima is None:
        if np.isfinite(threshold):  # inf: every stored pair (the coverage with all of them)
            check_radius(dist, threshold)
        mask = dist.data < threshold
    else:  # the pool of every stored local minimum (t filters it later)
        mask = sparse_local_minima(dist, *minima)
    if not self_edges:
        mask &= i != j
    if with_distance:
        return i[mask].astype(idx), j[mask].astype(idx), dist.data[mask]
    return i[mask].astype(idx), j[mask].astype(idx)


@dataclass
class MinimaPool:
    """Every local minimum of the distance map (Kovar), with its distance: t only filters it."""

    i: np.ndarray
    j: np.ndarray
    d: np.ndarray

    @classmethod
    def of(cls, dist: Any, natural_next: np.ndarray, self_edges: bool = False) -> MinimaPool:
        nxt_prev = (natural_next, natural_prev(natural_next))
        i, j, d = pairs_below(dist, np.inf, self_edges, True, nxt_prev)
        return cls(i.astype(np.int32), j.astype(np.int32), d)


def natural_distances(dist: Any, natural_next: np.ndarray) -> np.ndarray:
    """d_{i,i+1} for every i with a natural successor (NaN elsewhere)."""
    if isinstance(dist, SparseDistances):
        return np.where(natural_next >= 0, dist.natural, np.nan)
    out = np.full(natural_next.size, np.nan)
    for a, b in row_spans(natural_next.size):
        rows = np.arange(a, b)
        ok = natural_next[rows] >= 0
        if ok.any():
            blk = np.asarray(dist[a:b], dtype=float)
            out[rows[ok]] = blk[np.flatnonzero(ok), natural_next[rows[ok]]]
    return out
