"""The array GraphML reader (mgpipe.io.graphml): the fast path for 'mgpipe graph's own layout reads
exactly what networkx reads, anything else goes to networkx, and the walk graph built from the
arrays is bit for bit the one the per-node networkx reading built."""

from __future__ import annotations

import re

import networkx as nx
import numpy as np
import pytest
from test_distance import segments_of, smooth_channels

from mgpipe.core.errors import InputError
from mgpipe.graph.build import build_graph
from mgpipe.graph.distance import compute_distances
from mgpipe.graph.graph_file import to_networkx, write_graph
from mgpipe.io import graphml
from mgpipe.io.graphml import from_networkx, read_graph, read_graph_arrays
from mgpipe.synth.walkgraph import check_graph, load_graph


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A real graph written by 'mgpipe graph' (ours) and by networkx (foreign), and segments."""
    tmp = tmp_path_factory.mktemp("graphml")
    chans = [smooth_channels(300, 31), smooth_channels(260, 32), smooth_channels(200, 33)]
    seg = segments_of(tmp, chans, 10, 4)
    # random smooth channels sit far apart: no ceiling, so the graph has edges to read
    r = build_graph(compute_distances(seg).distances, seg, threshold="auto", auto_ceiling=0)
    assert len(r.edges) > 100
    write_graph(tmp / "ours.graphml", r, seg, segments_fingerprint=seg.fingerprint)
    ref = to_networkx(r, seg, segments_fingerprint=seg.fingerprint)
    nx.write_graphml(ref, tmp / "nx.graphml")
    return tmp, seg


def same_arrays(a: graphml.GraphArrays, b: graphml.GraphArrays) -> None:
    assert a.attrs == b.attrs
    assert a.nodes.tolist() == b.nodes.tolist()
    assert a.node_data.keys() == b.node_data.keys()
    for k in a.node_data:
        assert a.node_data[k].tolist() == b.node_data[k].tolist(), k
    for f in ("src", "dst", "natural"):
        assert getattr(a, f).tolist() == getattr(b, f).tolist(), f
    for f in ("weight", "distance"):
        assert np.array_equal(getattr(a, f), getattr(b, f), equal_nan=True), f
    assert (a.directed, a.multigraph) == (b.directed, b.multigraph)


def reference_walk_graph(path, seg):
    """The walk graph as the networkx reading built it before the arrays: per node, its
    successors sorted, cumsum(w) / sum(w), the last set to 1."""
    g = nx.read_graphml(path, node_type=int)
    out = {}
    for i in g.nodes:
        succ = sorted((t, float(a["weight"])) for t, a in g[i].items())
        w = np.array([x for _, x in succ])
        cum = np.cumsum(w) / w.sum()
        cum[-1] = 1.0
        out[i] = (np.array([t for t, _ in succ], dtype=np.int64), cum)
    return out


def test_own_layout_reads_fast_and_as_networkx_does(files):
    tmp, _ = files
    a = read_graph_arrays(tmp / "ours.graphml")
    assert a.reader == "fast"
    same_arrays(a, from_networkx(read_graph(tmp / "ours.graphml")))


def test_networkx_files_fall_back_and_give_the_same_arrays(files):
    tmp, _ = files
    a, b = read_graph_arrays(tmp / "nx.graphml"), read_graph_arrays(tmp / "ours.graphml")
    assert a.reader == "networkx"
    b.attrs.pop("node_default"), b.attrs.pop("edge_default")
    a.attrs.pop("node_default"), a.attrs.pop("edge_default")
    same_arrays(a, b)


@pytest.mark.parametrize("name", ["ours.graphml", "nx.graphml"])
def test_walk_graph_bit_for_bit_as_before(files, name):
    tmp, seg = files
    got = load_graph(tmp / name, seg)
    ref = reference_walk_graph(tmp / name, seg)
    assert list(got.targets) == list(ref)
    for i, (t, cum) in ref.items():
        assert got.targets[i].dtype == t.dtype and got.targets[i].tolist() == t.tolist()
        assert got.cumulative[i].tobytes() == cum.tobytes()


def test_blocks_of_any_size(files, monkeypatch):
    tmp, _ = files
    whole = read_graph_arrays(tmp / "ours.graphml")
    for block in (64, 999, 4096):  # edges and the head cut across block boundaries
        monkeypatch.setattr(graphml, "_BLOCK", block)
        a = read_graph_arrays(tmp / "ours.graphml")
        assert a.reader == "fast"
        same_arrays(a, whole)


def edited(tmp, out, fn):
    text = (tmp / "ours.graphml").read_text(encoding="utf-8")
    new = fn(text)
    assert new != text
    out.write_text(new, encoding="utf-8")
    return out


def edge_blocks(text):
    head, _, rest = text.partition('    <edge source="')
    blocks = ('    <edge source="' + rest).split("    </edge>\n")
    return head, [b + "    </edge>\n" for b in blocks[:-1]], blocks[-1]


def test_unsorted_edges_stay_fast_in_networkx_order(files, tmp_path):
    tmp, _ = files

    def shuffle(text):
        head, blocks, tail = edge_blocks(text)
        order = np.random.default_rng(1).permutation(len(blocks))
        return head + "".join(blocks[k] for k in order) + tail

    p = edited(tmp, tmp_path / "shuffled.graphml", shuffle)
    a = read_graph_arrays(p)
    assert a.reader == "fast"
    same_arrays(a, from_networkx(read_graph(p)))


@pytest.mark.parametrize(
    "case",
    ["entity", "parallel", "undeclared", "truncated", "tail", "comment", "big id"],
)
def test_anything_else_goes_to_networkx(files, tmp_path, case):
    """Files near the layout but not in it: networkx reads them (or refuses them) as before."""
    tmp, seg = files

    def edit(text):
        head, blocks, tail = edge_blocks(text)
        if case == "entity":  # a character reference in a weight: valid XML, same number
            blocks[0] = blocks[0].replace('<data key="e0">', '<data key="e0">&#32;', 1)
        elif case == "parallel":
            blocks.insert(1, blocks[0])
        elif case == "undeclared":  # networkx adds the node (a dead end)
            blocks[0] = blocks[0].replace('target="', 'target="9999', 1)
        elif case == "truncated":
            return text[: len(text) // 2]
        elif case == "tail":
            tail = tail + "<!-- written by hand -->\n"
        elif case == "comment":
            blocks[3] = "    <!-- an edge -->\n" + blocks[3]
        elif case == "big id":
            blocks[0] = blocks[0].replace('source="', 'source="1234567890123456789012', 1)
        return head + "".join(blocks) + tail

    p = edited(tmp, tmp_path / "x.graphml", edit)
    try:
        ref = from_networkx(read_graph(p))
    except InputError as err:
        with pytest.raises(InputError) as got:
            read_graph_arrays(p)
        assert str(got.value) == str(err)
        return
    a = read_graph_arrays(p)
    assert a.reader == "networkx"
    same_arrays(a, ref)
    if case in ("parallel", "undeclared"):
        with pytest.raises(InputError, match="parallel" if case == "parallel" else "node ids"):
            check_graph(a, seg, str(p))


def first_node(text: str) -> str:
    """The first node id in the file (which segments survive the graph's pruning depends on it)."""
    return re.search(r'<node id="(\d+)"', text).group(1)


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda t: t.replace('<data key="n2">0</data>', '<data key="n2">7</data>', 1), "start=0"),
        (lambda t: t.replace('<data key="e0">', '<data key="e0">-', 1), "non-negative"),
        (lambda t: re.sub(r'(key="e0">)[^<]*', r"\1nan", t, count=1), "non-negative"),
        (
            lambda t: re.sub(rf'(id|source|target)="{first_node(t)}"', r'\1="100000"', t),
            "node ids 0…",
        ),
        (lambda t: t.replace('<data key="g0">', '<data key="g0">x', 1), "segments_fingerprint"),
    ],
)
def test_fast_path_checks_name_the_file(files, tmp_path, edit, message):
    tmp, seg = files
    p = edited(tmp, tmp_path / "bad.graphml", edit)
    assert read_graph_arrays(p).reader == "fast"
    with pytest.raises(InputError, match=message) as err:
        load_graph(p, seg)
    assert str(p) in str(err.value)
    # the same error as the networkx reading of the same file
    with pytest.raises(InputError) as ref:
        check_graph(from_networkx(read_graph(p)), seg, str(p))
    assert str(ref.value) == str(err.value)


def test_check_graph_still_takes_a_networkx_graph(files):
    """A graph built in memory (string ids as networkx keeps them unless told): accepted when the
    ids are segment indices written plainly, refused naming the first that is not."""
    tmp, seg = files
    g = nx.read_graphml(tmp / "ours.graphml")  # str ids
    got, ref = check_graph(g, seg, "g"), load_graph(tmp / "ours.graphml", seg)
    assert list(got.targets) == list(ref.targets)
    assert all(got.cumulative[i].tobytes() == ref.cumulative[i].tobytes() for i in ref.targets)
    g = nx.relabel_nodes(g, {"3": "03"})
    with pytest.raises(InputError, match="found '03'"):
        check_graph(g, seg, "g")
