"""The graph's files (docs/formats.md, Graph): GraphML with the summary as graph attributes and
the JSON summary beside it, both deterministic; and the same graph as networkx (tests compare
the two GraphML writers)."""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..io.atomic import all_or_nothing, atomic_path, write_text

if TYPE_CHECKING:
    import networkx as nx

    from .build import GraphResult
    from .segments import Segments


def to_networkx(
    result: GraphResult,
    seg: Segments,
    *,
    segments_fingerprint: str,
    extra: dict[str, Any] | None = None,
) -> nx.DiGraph:
    """Sorted nodes and edges with the attributes of docs/formats.md (deterministic GraphML)."""
    import networkx as nx  # here only: the graph stage writes GraphML without it

    graph = nx.DiGraph()
    graph.graph["segments_fingerprint"] = segments_fingerprint
    for key, value in {**result.summary, **(extra or {})}.items():
        graph.graph[key] = _attr(value)
    for node in result.nodes.tolist():
        clip = int(seg.seg_clip[node])
        graph.add_node(
            node,
            clip=seg.clip_names[clip],
            clip_index=clip,
            start=int(seg.seg_start[node]),
            stop=int(seg.seg_stop[node]),
        )
    edges = result.edges
    for src, dst, weight, distance, nat in zip(
        edges.src.tolist(),
        edges.dst.tolist(),
        edges.weight.tolist(),
        edges.distance.tolist(),
        edges.natural.tolist(),
    ):
        graph.add_edge(src, dst, weight=weight, distance=distance, natural=bool(nat))
    return graph


def _attr(v: Any) -> Any:
    if isinstance(v, (bool, int, float, str)):
        return v
    if isinstance(v, np.generic):
        return v.item()
    return json.dumps(v, sort_keys=True)


def json_path(graphml: str | os.PathLike) -> Path:
    """``graph.graphml`` → ``graph.json`` beside it."""
    return Path(graphml).with_suffix(".json")


_GRAPHML_HEAD = (
    "<?xml version='1.0' encoding='utf-8'?>\n"
    '<graphml xmlns="http://graphml.graphdrawing.org/xmlns" '
    'xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" '
    'xsi:schemaLocation="http://graphml.graphdrawing.org/xmlns '
    'http://graphml.graphdrawing.org/xmlns/1.0/graphml.xsd">\n'
)


def _gml_type(v: Any) -> str:
    if isinstance(v, bool):
        return "boolean"
    if isinstance(v, int):
        return "long"
    if isinstance(v, float):
        return "double"
    return "string"


def _escape(text: str) -> str:
    """``xml.sax.saxutils.escape`` (which imports urllib.request and ssl: 0.1 s of start-up)."""
    return text.replace("&", "&amp;").replace(">", "&gt;").replace("<", "&lt;")


def _gml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return _escape(str(v))


def graphml_chunks(
    result: GraphResult,
    seg: Segments,
    *,
    segments_fingerprint: str,
    extra: dict[str, Any] | None = None,
) -> Iterator[str]:
    """GraphML as networkx writes it (same keys, types and layout), but built directly from the
    sorted edge arrays: deterministic and ~20× faster than ``nx.write_graphml`` on big graphs.
    ``mgpipe.io.graphml`` reads this exact layout fast (its ``_EDGE_TEXT``): change both
    together."""
    gattrs = {"segments_fingerprint": segments_fingerprint}
    gattrs.update({k: _attr(v) for k, v in {**result.summary, **(extra or {})}.items()})
    keys = [
        (f"g{k}", "graph", name, _gml_type(v)) for k, (name, v) in enumerate(gattrs.items())
    ] + [
        ("n0", "node", "clip", "string"),
        ("n1", "node", "clip_index", "long"),
        ("n2", "node", "start", "long"),
        ("n3", "node", "stop", "long"),
        ("e0", "edge", "weight", "double"),
        ("e1", "edge", "distance", "double"),
        ("e2", "edge", "natural", "boolean"),
    ]
    out = [_GRAPHML_HEAD]
    out += [
        f'  <key id="{i}" for="{f}" attr.name="{n}" attr.type="{t}" />\n' for i, f, n, t in keys
    ]
    out.append('  <graph edgedefault="directed">\n')
    for k, v in enumerate(gattrs.values()):
        out.append(f'    <data key="g{k}">{_gml_value(v)}</data>\n')
    names = [_gml_value(c) for c in seg.clip_names]
    clip = seg.seg_clip.tolist()
    start = seg.seg_start.tolist()
    stop = seg.seg_stop.tolist()
    yield "".join(out)
    out = []
    for i in result.nodes.tolist():
        out.append(
            f'    <node id="{i}">\n      <data key="n0">{names[clip[i]]}</data>\n'
            f'      <data key="n1">{clip[i]}</data>\n      <data key="n2">{start[i]}</data>\n'
            f'      <data key="n3">{stop[i]}</data>\n    </node>\n'
        )
    yield "".join(out)
    edges = result.edges
    step = 100_000  # edges per chunk: bounded memory for huge graphs
    for a in range(0, len(edges), step):
        b = min(a + step, len(edges))
        yield "".join(
            f'    <edge source="{s_}" target="{t_}">\n      <data key="e0">{w!r}</data>\n'
            f'      <data key="e1">{d!r}</data>\n'
            f'      <data key="e2">{"true" if nat else "false"}</data>\n    </edge>\n'
            for s_, t_, w, d, nat in zip(
                edges.src[a:b].tolist(),
                edges.dst[a:b].tolist(),
                edges.weight[a:b].tolist(),
                edges.distance[a:b].tolist(),
                edges.natural[a:b].tolist(),
            )
        )
    yield "  </graph>\n</graphml>\n"


def write_graph(
    path: str | os.PathLike,
    result: GraphResult,
    seg: Segments,
    *,
    segments_fingerprint: str,
    extra: dict[str, Any] | None = None,
) -> Path:
    """Write GraphML and the JSON summary beside it (both or neither); returns the JSON path."""
    doc = {
        "graph": str(Path(path).name),
        "segments_fingerprint": segments_fingerprint,
        **result.summary,
        **(extra or {}),
        "removed": result.removed,
    }
    jp = json_path(path)
    with all_or_nothing():
        with atomic_path(path) as tmp:
            with open(tmp, "w", encoding="utf-8", newline="\n") as fh:
                for chunk in graphml_chunks(
                    result, seg, segments_fingerprint=segments_fingerprint, extra=extra
                ):
                    fh.write(chunk)
        write_text(jp, json.dumps(doc, indent=2, sort_keys=True) + "\n")
    return jp
