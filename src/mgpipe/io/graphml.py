"""The motion graph's GraphML read into arrays (docs/formats.md), for synthesis and render.

``read_graph_arrays`` reads the layout ``mgpipe graph`` writes (``graph_file.graphml_chunks``) in
bounded memory: the head (keys, graph attributes, nodes: small) by networkx itself, so attribute
types are exactly networkx's, and the edges — millions at scale — block by block into numpy
arrays. Any other GraphML (another tool's, or networkx's own ``write_graphml``: other key ids,
booleans as ``True``, graph data after the edges, absent edge data, parallel edges, …) is read by
networkx (``graph.read_graph``) and converted to the same arrays, so both paths meet the same
checks and errors.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..core.errors import InputError
from .limits import check_memory, check_regular

if TYPE_CHECKING:  # imported where a graph is read: stages that read none start without it
    import networkx as nx

_NS = "{http://graphml.graphdrawing.org/xmlns}"
#: The edge keys ``graph_file.graphml_chunks`` declares: id → (name, type).
EDGE_KEYS = {"e0": ("weight", "double"), "e1": ("distance", "double"), "e2": ("natural", "boolean")}
# One edge exactly as graph_file.graphml_chunks writes it (source, target, weight, distance,
# natural).
_EDGE_TEXT = (
    '    <edge source="{}" target="{}">\n      <data key="e0">{}</data>\n'
    '      <data key="e1">{}</data>\n      <data key="e2">{}</data>\n    </edge>\n'
)
_GROUPS = (rb"(\d{1,18})", rb"(\d{1,18})", rb"([^<&]*)", rb"([^<&]*)", rb"(true|false)")
# A regular expression over 16 MB blocks, not ElementTree.iterparse: 0.67 s against 2.9 s
# (networkx 7.7 s) for 295 k edges, 8.1 s against 47 s (186 s) for 3.25 M (bench_graph.py --read).
_EDGE = re.compile(
    b"".join(
        re.escape(lit.encode()) + grp for lit, grp in zip(_EDGE_TEXT.split("{}"), (*_GROUPS, b""))
    )
)
_EDGE_FIXED = len(_EDGE_TEXT.format("", "", "", "", ""))  # bytes of an edge outside its groups
_EDGE_END = b"    </edge>\n"
_FIRST_EDGE = b"\n    <edge "
_TAIL = b"  </graph>\n</graphml>\n"
_BLOCK = 1 << 24  # bytes read at a time


class _Foreign(Exception):
    """The file is not in the layout ``mgpipe graph`` writes: networkx reads it instead."""


@dataclass
class GraphArrays:
    """A motion graph as read from GraphML: nodes and edges in file order, edge data as arrays.

    Node ids are int64 (networkx's ``node_type=int``); ``node_data`` holds, per node attribute
    name (``clip``, ``start``, ``stop``, …), an object array of the typed values, ``None`` where
    a node has none. Absent edge data: weight and distance NaN, natural False."""

    attrs: dict[str, Any]  # graph attributes (networkx's ``G.graph``)
    nodes: np.ndarray  # (V,) int64 node ids, declared order (then endpoints not declared)
    node_data: dict[str, np.ndarray]  # name → (V,) object
    src: np.ndarray  # (E,) int64
    dst: np.ndarray  # (E,) int64
    weight: np.ndarray  # (E,) float64
    distance: np.ndarray  # (E,) float64
    natural: np.ndarray  # (E,) bool
    directed: bool = True
    multigraph: bool = False  # networkx found parallel edges
    reader: str = "fast"  # "fast" or "networkx": which path read the file
    path: str = ""

    @property
    def n_nodes(self) -> int:
        return int(self.nodes.size)

    @property
    def n_edges(self) -> int:
        return int(self.src.size)

    @classmethod
    def empty(cls) -> GraphArrays:
        z = np.zeros(0, dtype=np.int64)
        return cls({}, z, {}, z, z, np.zeros(0), np.zeros(0), np.zeros(0, dtype=bool))


def read_graph_arrays(path: str | os.PathLike) -> GraphArrays:
    """The GraphML at ``path`` as arrays: the fast path for ``mgpipe graph``'s own layout, else
    networkx (whose errors, raised as ``InputError`` naming the file, are the ones a user sees)."""
    size = check_regular(path, _WHAT).st_size  # a device or a pipe may never end
    check_memory(path, size, _WHAT)
    try:
        return _read_own_layout(path)
    except (_Foreign, OSError):
        pass  # missing, unreadable, malformed or foreign: networkx decides, as before
    out = from_networkx(read_graph(path))
    out.path = str(path)
    return out


def from_networkx(graph: nx.Graph) -> GraphArrays:
    """Arrays of a networkx graph (node ids as read; edges in networkx's order)."""
    nodes = list(graph.nodes)
    edges = list(graph.edges(data=True))
    ints = all(type(k) is int and -(1 << 63) <= k < 1 << 63 for k in nodes)
    kind = np.int64 if ints else object  # other ids are kept as they are: the checks refuse them
    ids = np.empty(len(nodes), dtype=kind)
    ids[:] = nodes
    src = np.array([u for u, _, _ in edges], dtype=kind)
    dst = np.array([v for _, v, _ in edges], dtype=kind)
    return GraphArrays(
        attrs=dict(graph.graph),
        nodes=ids,
        node_data=_node_data(graph),
        src=src,
        dst=dst,
        weight=np.array([_float(a.get("weight")) for _, _, a in edges], dtype=float),
        distance=np.array([_float(a.get("distance")) for _, _, a in edges], dtype=float),
        natural=np.array([bool(a.get("natural", False)) for _, _, a in edges], dtype=bool),
        directed=graph.is_directed(),
        multigraph=graph.is_multigraph(),
        reader="networkx",
    )


def _node_data(graph: nx.Graph) -> dict[str, np.ndarray]:
    """Per node attribute name, the (V,) object array of its values (None where absent)."""
    data = list(graph.nodes(data=True))
    out = {}
    for k in sorted({k for _, a in data for k in a}):
        col = np.empty(len(data), dtype=object)
        col[:] = [a.get(k) for _, a in data]
        out[k] = col
    return out


def _float(v: Any) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return float("nan")


def _read_own_layout(path: str | os.PathLike) -> GraphArrays:
    from networkx.readwrite.graphml import GraphMLReader

    with open(path, "rb") as fh:
        head, rest = _read_head(fh)
        reader = GraphMLReader(node_type=str)
        try:  # networkx's own reading of the head: whatever it refuses, it refuses below
            graphs = [_int_ids(g) for g in reader(string=head)]
            keys = {
                k.get("id"): (k.get("attr.name"), k.get("attr.type"))
                for k in reader.xml.findall(f"{_NS}key")
                if k.get("for") == "edge"
            }
        except Exception:
            raise _Foreign from None
        if len(graphs) != 1 or not graphs[0].is_directed() or graphs[0].number_of_edges():
            raise _Foreign
        if keys != EDGE_KEYS:
            raise _Foreign
        parts = _read_edges(fh, rest)
    g = graphs[0]
    try:
        ids = np.fromiter(g.nodes, dtype=np.int64, count=g.number_of_nodes())
    except OverflowError:
        raise _Foreign from None
    cols = [np.concatenate(c) if c else np.zeros(0, dtype=t) for c, t in zip(parts, _DTYPES)]
    src, dst = cols[0], cols[1]
    if src.size:
        known = np.sort(ids)
        for ends in (src, dst):  # networkx would add undeclared endpoints as new nodes
            pos = np.minimum(np.searchsorted(known, ends), max(known.size - 1, 0))
            if known.size == 0 or np.any(known[pos] != ends):
                raise _Foreign
        top = int(max(src.max(), dst.max())) + 1
        if top > 1 << 31:
            raise _Foreign  # ids beyond any segment index: networkx reads, the checks refuse
        key = src * top + dst
        if not np.all(key[1:] > key[:-1]):  # not sorted as 'mgpipe graph' writes them
            if np.unique(key).size != key.size:
                raise _Foreign  # parallel edges: networkx's multigraph
            perm = np.argsort(ids)
            rank = perm[np.searchsorted(ids[perm], src)]  # each source's place among the nodes
            order = np.argsort(rank, kind="stable")  # networkx's order: by source node
            cols = [c[order] for c in cols]
            src, dst = cols[0], cols[1]
    return GraphArrays(
        attrs=dict(g.graph),
        nodes=ids,
        node_data=_node_data(g),
        src=src,
        dst=dst,
        weight=cols[2],
        distance=cols[3],
        natural=cols[4],
        path=str(path),
    )


_DTYPES = (np.int64, np.int64, np.float64, np.float64, bool)


def _read_head(fh) -> tuple[bytes, bytes]:
    """(head as a complete GraphML document without edges, bytes read past it)."""
    buf = bytearray()
    while True:
        block = fh.read(_BLOCK)
        seen = max(len(buf) - len(_FIRST_EDGE), 0)  # search only what is new
        buf += block
        cut = buf.find(_FIRST_EDGE, seen)
        if cut >= 0:
            return bytes(buf[: cut + 1]) + _TAIL, bytes(buf[cut + 1 :])
        if not block:  # no edges at all
            if not buf.endswith(_TAIL):
                raise _Foreign
            return bytes(buf), b""


def _read_edges(fh, buf: bytes) -> list[list[np.ndarray]]:
    """Edge columns (src, dst, weight, distance, natural), a list of arrays per block."""
    parts: list[list[np.ndarray]] = [[] for _ in _DTYPES]
    while True:
        block = fh.read(_BLOCK)
        buf += block
        if block:
            cut = buf.rfind(_EDGE_END) + len(_EDGE_END)
            if cut < len(_EDGE_END):
                continue  # no complete edge yet
        elif buf.endswith(_TAIL):
            cut = len(buf) - len(_TAIL)
        else:
            raise _Foreign
        if cut:
            _parse_edges(buf[:cut], parts)
        buf = buf[cut:]
        if not block:
            return parts


def _parse_edges(chunk: bytes, parts: list[list[np.ndarray]]) -> None:
    found = _EDGE.findall(chunk)
    if not found:
        raise _Foreign
    cells = np.array(found, dtype=bytes)  # (k, 5)
    # every byte of the chunk inside a match: the matches tile it, nothing else is there
    if cells.shape[0] * _EDGE_FIXED + int(np.char.str_len(cells).sum()) != len(chunk):
        raise _Foreign
    try:  # the numbers as float() reads them (networkx's "double"), exactly
        cols = [cells[:, k].astype(t) for k, t in enumerate(_DTYPES[:4])]
    except ValueError:
        raise _Foreign from None
    for k, c in enumerate(cols):
        parts[k].append(c)
    parts[4].append(cells[:, 4] == b"true")


_WHAT = "a GraphML file (from 'mgpipe graph')"
_ID = re.compile(r"-?[0-9]{1,19}")


def _int_ids(graph: nx.Graph) -> nx.Graph:
    """The graph with its node ids as ints: ASCII decimal only (``int()`` alone reads ``٣`` as
    3, another script's digit, and ``1_0`` as 10); ValueError naming the first other id."""
    import networkx as nx

    bad = next((k for k in graph.nodes if not _ID.fullmatch(k)), None)
    if bad is not None:
        raise ValueError(bad)
    return nx.relabel_nodes(graph, {k: int(k) for k in graph.nodes}, copy=True)


def read_graph(path: str | os.PathLike) -> nx.DiGraph:
    """GraphML back with integer node ids (one clear error for a missing, malformed or foreign
    file, or one that is not a regular file)."""
    import networkx as nx

    check_regular(path, _WHAT)
    try:
        graph = nx.read_graphml(path, node_type=str)
    except FileNotFoundError:
        raise InputError(path, None, f"expected {_WHAT}", "found no such file") from None
    except Exception as err:  # networkx/lxml raise assorted types for malformed XML
        raise InputError(
            path,
            None,
            "expected a GraphML file (from 'mgpipe graph')",
            f"found unreadable content ({type(err).__name__})",
        ) from None
    try:
        return _int_ids(graph)
    except ValueError as err:
        raise InputError(
            path,
            None,
            "expected node ids that are segment indices (ASCII digits)",
            f"found {str(err)[:40]!r}",
        ) from None
