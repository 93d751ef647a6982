"""The report's rules 2–3 (docs/design.md §1.3) on rule 1's pairs — weights ``1/d²``, the
natural successor's weight, probabilities per node — and the pruning to the largest strongly
connected component, so a walk never hits a dead end."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SUCCESSOR_FACTOR = 7.0
ZERO_FLOOR = 1e-3  # d is floored at ZERO_FLOOR·t before w = 1/d²


@dataclass
class Edges:
    """Edge arrays, sorted by (src, dst). ``weight`` are probabilities per source node."""

    src: np.ndarray
    dst: np.ndarray
    distance: np.ndarray
    weight: np.ndarray
    natural: np.ndarray

    def __len__(self) -> int:
        return int(self.src.size)

    def subset(self, keep: np.ndarray) -> Edges:
        return Edges(
            self.src[keep],
            self.dst[keep],
            self.distance[keep],
            self.weight[keep],
            self.natural[keep],
        )


def report_weights(
    src: np.ndarray,
    dst: np.ndarray,
    d: np.ndarray,
    natural_next: np.ndarray,
    threshold: float,
    successor_factor: float = SUCCESSOR_FACTOR,
    natural_distance: np.ndarray | None = None,
) -> Edges:
    """Rules 1–3 on candidate pairs: weights, natural successors, per-node normalisation."""
    n = natural_next.size
    floor = max(ZERO_FLOOR * threshold, 1e-12)
    w = 1.0 / np.maximum(d, floor) ** 2
    wmax = np.zeros(n)
    np.maximum.at(wmax, src, w)
    has_nat = natural_next >= 0
    key = src * n + dst
    nat_key = np.flatnonzero(has_nat) * n + natural_next[has_nat]
    missing = ~np.isin(nat_key, key)
    add_src = np.flatnonzero(has_nat)[missing]
    add_dst = natural_next[add_src]
    add_w = np.where(wmax[add_src] > 0, successor_factor * wmax[add_src], 1.0)
    nd = natural_distance if natural_distance is not None else np.full(n, np.nan)
    all_src = np.concatenate([src, add_src])
    all_dst = np.concatenate([dst, add_dst])
    all_d = np.concatenate([d, nd[add_src]])
    all_w = np.concatenate([w, add_w])
    order = np.lexsort((all_dst, all_src))
    edges = Edges(
        all_src[order],
        all_dst[order],
        all_d[order],
        all_w[order],
        natural_next[all_src[order]] == all_dst[order],
    )
    edges.weight = normalise(edges.src, edges.weight, n)
    return edges


def normalise(src: np.ndarray, w: np.ndarray, n: int) -> np.ndarray:
    """Weights → probabilities per source node."""
    total = np.bincount(src, weights=w, minlength=n)
    return w / total[src]


def _scc_labels(n: int, src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Strongly connected component label of every node (scipy: linear time, arrays only, so a
    20 000-node graph with millions of edges stays small; tests cross-check with networkx)."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import connected_components

    adjacency = csr_matrix((np.ones(src.size, dtype=np.int8), (src, dst)), shape=(n, n))
    return connected_components(adjacency, directed=True, connection="strong")[1]


def largest_scc(n: int, src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Sorted node indices of the largest strongly connected component (ties: lowest node)."""
    lab = _scc_labels(n, src, dst)
    size = np.bincount(lab)
    first = np.full(size.size, n)
    np.minimum.at(first, lab, np.arange(n))
    best = np.lexsort((first, -size))[0]
    return np.flatnonzero(lab == best)


def scc_coverage(n: int, src: np.ndarray, dst: np.ndarray) -> float:
    """Largest SCC fraction, for the threshold search."""
    return float(np.bincount(_scc_labels(n, src, dst)).max() / n)
