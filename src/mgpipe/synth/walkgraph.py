"""The motion graph as a walk reads it: loaded from GraphML and checked against the segments it
was built from (docs/formats.md, "Motion graph"), then held per node as its successors and their
cumulative probabilities.

Every check names the first offending node in file order and runs on arrays: a graph of millions
of edges is checked in seconds.
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..core.errors import InputError
from ..graph.segments import Segments
from ..io.graphml import GraphArrays, from_networkx, read_graph_arrays

if TYPE_CHECKING:
    import networkx as nx


@dataclass
class WalkGraph:
    """A checked graph in array form: per node its successors and cumulative probabilities."""

    nodes: np.ndarray  # sorted segment indices
    targets: dict[int, np.ndarray]  # node → successor segment indices (sorted)
    cumulative: dict[int, np.ndarray]  # node → cumulative probabilities (last = 1)
    path: str = ""

    def next_node(self, node: int, u: float) -> int:
        """Successor of ``node`` for a uniform draw ``u`` in [0, 1)."""
        cum = self.cumulative[node]
        k = int(np.searchsorted(cum, u, side="right"))
        return int(self.targets[node][min(k, cum.size - 1)])


def load_graph(path: str | os.PathLike, segments: Segments) -> WalkGraph:
    """Read a GraphML motion graph and check it against ``segments`` (clear errors, exit 2)."""
    return check_graph(read_graph_arrays(path), segments, str(path))


def check_graph(
    graph: GraphArrays | nx.DiGraph, segments: Segments, path: str = "<graph>"
) -> WalkGraph:
    """Validate the dataset fingerprint, node ids, node attributes, edges, dead ends and
    probabilities, in that order; the first offending node (in file order) is named."""
    g = graph if isinstance(graph, GraphArrays) else from_networkx(graph)
    _check_whole(g, segments, path)
    g = _integer_ids(g, segments, path)
    _check_nodes(g, segments, path)
    src, dst, w = _sorted_edges(g, path)
    lo = np.searchsorted(src, g.nodes, side="left")
    hi = np.searchsorted(src, g.nodes, side="right")
    _check_out_edges(g.nodes, w, lo, hi, path)
    return _walk_graph(g.nodes, dst, w, lo, hi, path)


def _check_whole(g: GraphArrays, segments: Segments, path: str) -> None:
    """What concerns the graph as a whole: built from these segments, directed, not empty."""
    fp = g.attrs.get("segments_fingerprint")
    if fp != segments.fingerprint:
        raise InputError(
            path,
            None,
            f"expected a graph built from {segments.path or 'the segments'} "
            f"(segments_fingerprint {segments.fingerprint})",
            f"found {fp!r}; rebuild it with 'mgpipe distances' and 'mgpipe graph'",
        )
    if not g.directed:
        raise InputError(path, None, "expected a directed graph", "found an undirected one")
    if g.n_nodes == 0:
        raise InputError(path, None, "expected at least one node", "found an empty graph")


def _integer_ids(g: GraphArrays, segments: Segments, path: str) -> GraphArrays:
    """``g`` with int64 node ids: a networkx graph built by hand may use other keys, each of
    which must spell a segment index exactly."""
    if g.nodes.dtype == np.int64:
        return g
    for key in g.nodes.tolist():
        try:
            i = int(key)
        except (TypeError, ValueError):
            raise InputError(
                path, None, "expected node ids that are segment indices", f"found {key!r}"
            ) from None
        if not 0 <= i < segments.n or str(i) != str(key):
            raise InputError(path, None, f"expected node ids 0…{segments.n - 1}", f"found {key!r}")
    as_int = lambda a: np.array([int(k) for k in a.tolist()], dtype=np.int64)  # noqa: E731
    return dataclasses.replace(g, nodes=as_int(g.nodes), src=as_int(g.src), dst=as_int(g.dst))


def _check_nodes(g: GraphArrays, segments: Segments, path: str) -> None:
    """Every node id is a segment, and the clip/start/stop it carries (if any) are that
    segment's."""
    ids = g.nodes
    bad = (ids < 0) | (ids >= segments.n)
    safe = np.where(bad, 0, ids)
    want = {
        "clip": np.array(segments.clip_names, dtype=object)[segments.seg_clip[safe]],
        "start": segments.seg_start[safe].astype(object),
        "stop": segments.seg_stop[safe].astype(object),
    }
    wrong = {k: np.zeros(ids.size, dtype=bool) for k in want}
    for k, v in want.items():
        got = g.node_data.get(k)
        if got is not None:
            wrong[k] = np.array([x is not None and x != y for x, y in zip(got, v)], dtype=bool)
    first = np.flatnonzero(bad | np.any(list(wrong.values()), axis=0))
    if not first.size:
        return
    f = int(first[0])
    if bad[f]:
        raise InputError(
            path, None, f"expected node ids 0…{segments.n - 1}", f"found {int(ids[f])!r}"
        )
    k = next(k for k in want if wrong[k][f])
    raise InputError(
        path,
        None,
        f"expected node {int(ids[f])} to have {k}={want[k][f]!r} as in the segments",
        f"found {g.node_data[k][f]!r}",
    )


def _sorted_edges(g: GraphArrays, path: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(source, target, weight) sorted by (source, target), so each node's successors are one
    slice; parallel edges refused."""
    src, dst, w = g.src, g.dst, g.weight
    if np.any(np.diff(src) < 0) or np.any((np.diff(src) == 0) & (np.diff(dst) <= 0)):
        order = np.lexsort((dst, src))  # ('mgpipe graph' writes them sorted already)
        src, dst, w = src[order], dst[order], w[order]
    if g.multigraph or np.any((src[1:] == src[:-1]) & (dst[1:] == dst[:-1])):
        raise InputError(
            path, None, "expected at most one edge from a node to another", "found parallel edges"
        )
    return src, dst, w


def _check_out_edges(
    ids: np.ndarray, w: np.ndarray, lo: np.ndarray, hi: np.ndarray, path: str
) -> None:
    """Every node has out-edges ``[lo, hi)`` (no dead end) with finite, non-negative weights,
    at least one positive (a walk can leave it)."""
    dead = np.sort(ids[hi == lo])
    if dead.size:
        raise InputError(
            path,
            None,
            "expected a pruned graph, every node with an out-edge "
            "('mgpipe graph' prunes to the largest strongly connected component)",
            f"found {dead.size} dead end(s), e.g. node {int(dead[0])}",
        )
    ok_w = np.isfinite(w) & (w >= 0)
    n_bad = np.concatenate([[0], np.cumsum(~ok_w)])  # per node: counts over its slice
    n_pos = np.concatenate([[0], np.cumsum(ok_w & (w > 0))])
    node_bad = (n_bad[hi] > n_bad[lo]) | (n_pos[hi] == n_pos[lo])
    if node_bad.any():
        f = int(np.flatnonzero(node_bad)[0])
        raise InputError(
            path,
            None,
            f"expected finite, non-negative edge weights out of node {int(ids[f])}",
            f"found {w[lo[f] : hi[f]].tolist()}",
        )


def _walk_graph(
    ids: np.ndarray, dst: np.ndarray, w: np.ndarray, lo: np.ndarray, hi: np.ndarray, path: str
) -> WalkGraph:
    """Per node its successors and their cumulative probabilities (the last exactly 1)."""
    targets: dict[int, np.ndarray] = {}
    cumulative: dict[int, np.ndarray] = {}
    for i, a, b in zip(ids.tolist(), lo.tolist(), hi.tolist()):  # per node, not per frame
        ww = w[a:b]
        targets[i] = dst[a:b]
        cumulative[i] = np.cumsum(ww) / ww.sum()
        cumulative[i][-1] = 1.0
    return WalkGraph(
        nodes=np.array(sorted(targets), dtype=np.int64),
        targets=targets,
        cumulative=cumulative,
        path=path,
    )
