"""The motion graph: the report's rules on a hand-made matrix, properties, pruning, files and
errors."""

from __future__ import annotations

import json

import h5py
import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_distance import segments_of, smooth_channels

from mgpipe.cli.main import main
from mgpipe.core.errors import InputError
from mgpipe.graph.build import build_graph, format_summary
from mgpipe.graph.distance import write_distances
from mgpipe.graph.edges import candidate_edges
from mgpipe.graph.segments import write_segments
from mgpipe.graph.threshold import AUTO_DEGREE, AUTO_QUANTILE, auto_threshold
from mgpipe.graph.weights import ZERO_FLOOR, report_weights
from mgpipe.io.graphml import read_graph

# Clip A = segments 0, 1, 2; clip B = segments 3, 4.
NEXT = np.array([1, 2, -1, 4, -1])
CLIP = np.array([0, 0, 0, 1, 1])
BIG = 9.0
HAND = np.array(
    [
        [BIG, 5.0, 1.0, 2.0, BIG],  # 0: natural 0→1 fails rule 1 → 7·max; 0→2, 0→3 pass
        [BIG, 1.0, BIG, BIG, BIG],  # 1: only its natural successor (1→1 only with self edges)
        [2.0, BIG, BIG, 0.0, BIG],  # 2: last of clip A; 2→3 is an exact match (d = 0)
        [1.0, BIG, BIG, BIG, 2.0],  # 3: natural 3→4 passes rule 1 and keeps w = 1/d²
        [BIG, BIG, BIG, BIG, BIG],  # 4: last of clip B, no edge: a dead end
    ]
)
T = 3.0


def edge_map(result) -> dict[tuple[int, int], tuple[float, bool]]:
    e = result.edges
    return {
        (s, t): (w, n)
        for s, t, w, n in zip(e.src.tolist(), e.dst.tolist(), e.weight.tolist(), e.natural.tolist())
    }


def test_seed_rules_by_hand_before_pruning():
    r = build_graph(HAND, natural_next=NEXT, seg_clip=CLIP, threshold=T, prune=False)
    got = edge_map(r)
    eps = ZERO_FLOOR * T
    w2 = {0: 1 / 2.0**2, 3: 1 / eps**2}
    want = {
        (0, 1): (7.0 / 8.25, True),
        (0, 2): (1.0 / 8.25, False),
        (0, 3): (0.25 / 8.25, False),
        (1, 2): (1.0, True),
        (2, 0): (w2[0] / (w2[0] + w2[3]), False),
        (2, 3): (w2[3] / (w2[0] + w2[3]), False),
        (3, 0): (1.0 / 1.25, False),
        (3, 4): (0.25 / 1.25, True),
    }
    assert set(got) == set(want)
    for k, (w, nat) in want.items():
        assert got[k][0] == pytest.approx(w, rel=1e-12), k
        assert got[k][1] == nat, k
    d = dict(zip(zip(r.edges.src.tolist(), r.edges.dst.tolist()), r.edges.distance.tolist()))
    assert d[(0, 1)] == 5.0 and d[(2, 3)] == 0.0
    s = r.summary
    assert s["dead_ends_before_pruning"] == 1 and s["nodes"] == 5
    assert s["natural_edges"] == 3 and s["transitions"] == 5
    assert s["cross_clip_transitions"] == 3  # 0→3, 2→3, 3→0


def test_seed_rules_by_hand_after_pruning():
    r = build_graph(HAND, natural_next=NEXT, seg_clip=CLIP, threshold=T)
    got = edge_map(r)
    assert r.nodes.tolist() == [0, 1, 2, 3]
    assert r.removed == {"dead_end": [4], "not_in_largest_scc": []}
    assert r.summary["removed_nodes"] == "4"
    assert got[(3, 0)] == (1.0, False)  # 3→4 went with node 4: renormalised
    assert got[(0, 1)][0] == pytest.approx(7.0 / 8.25)
    assert r.summary["scc_fraction"] == pytest.approx(0.8)


def test_self_edges_only_when_asked():
    r = build_graph(
        HAND, natural_next=NEXT, seg_clip=CLIP, threshold=T, self_edges=True, prune=False
    )
    got = edge_map(r)
    assert got[(1, 1)][0] == pytest.approx(1 / 8) and got[(1, 2)][0] == pytest.approx(7 / 8)
    assert (1, 1) not in edge_map(build_graph(HAND, natural_next=NEXT, threshold=T, prune=False))


def test_successor_factor_is_a_parameter():
    r = build_graph(HAND, natural_next=NEXT, threshold=T, successor_factor=3.0, prune=False)
    assert edge_map(r)[(0, 1)][0] == pytest.approx(3.0 / 4.25)


def test_local_minima_keep_only_minima_of_the_map():
    # One clip of 4 segments and one of 2; d is low around (1, 2) with its minimum at (1, 2).
    nxt = np.array([1, 2, 3, -1, 5, -1])
    d = np.full((6, 6), 5.0)
    d[0:3, 1:4] = [[2.0, 1.5, 2.5], [1.8, 1.0, 1.9], [2.2, 1.6, 2.4]]
    d[3, 4] = 1.2  # rows 2 and 3 are neighbours (same clip) …
    d[2, 4] = 0.5  # … so (3, 4) sees the lower (2, 4); columns 3 and 4 are not neighbours
    s, t, _ = candidate_edges(d, 3.0, local_minima=True, natural_next=nxt)
    pairs = set(zip(s.tolist(), t.tolist()))
    assert (1, 2) in pairs and (2, 4) in pairs
    assert (3, 4) not in pairs  # its neighbour (2, 4) is lower
    assert (0, 1) not in pairs and (1, 1) not in pairs and (0, 2) not in pairs
    # A low value in another clip's column is not a neighbour: (2, 3) vs (2, 4).
    d2 = d.copy()
    d2[2, 3] = 0.7
    d2[2, 4] = 0.1
    s, t, _ = candidate_edges(d2, 3.0, local_minima=True, natural_next=nxt)
    assert (2, 3) in set(zip(s.tolist(), t.tolist()))


@st.composite
def graphs(draw):
    sizes = draw(st.lists(st.integers(1, 5), min_size=1, max_size=4))
    n = sum(sizes)
    clip = np.repeat(np.arange(len(sizes)), sizes)
    nxt = np.where(np.append(clip[1:] == clip[:-1], False), np.arange(1, n + 1), -1)
    vals = draw(
        st.lists(
            st.sampled_from([0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0]), min_size=n * n, max_size=n * n
        )
    )
    d = np.array(vals).reshape(n, n)
    t = draw(st.sampled_from([0.75, 1.25, 2.5, 5.0]))
    return d, nxt, clip, t


@settings(max_examples=150, deadline=None)
@given(graphs(), st.booleans(), st.booleans())
def test_properties_unpruned(g, self_edges, local_minima):
    d, nxt, clip, t = g
    r = build_graph(
        d,
        natural_next=nxt,
        seg_clip=clip,
        threshold=t,
        self_edges=self_edges,
        local_minima=local_minima,
        prune=False,
    )
    e = r.edges
    n = nxt.size
    sums = np.bincount(e.src, weights=e.weight, minlength=n)
    has_out = np.bincount(e.src, minlength=n) > 0
    np.testing.assert_allclose(sums[has_out], 1.0, rtol=1e-12)
    assert (e.weight > 0).all() and np.isfinite(e.weight).all()
    pairs = set(zip(e.src.tolist(), e.dst.tolist()))
    for i in range(n):
        if nxt[i] >= 0:
            assert (i, int(nxt[i])) in pairs  # natural edges always there
        if not self_edges:
            assert (i, i) not in pairs
    # Rule 1 edges are exactly the sub-threshold pairs (local minima only remove)
    rule1 = {(i, j) for i, j in zip(*np.nonzero(d < t)) if self_edges or i != j}
    trans = {(s, u) for s, u, nat in zip(e.src.tolist(), e.dst.tolist(), e.natural) if not nat}
    assert trans <= rule1
    if not local_minima:
        assert trans == {p for p in rule1 if nxt[p[0]] != p[1]}
    # Rule 2's factor: a natural edge not passing rule 1 weighs 7 × the heaviest other edge.
    for i in range(n):
        j = int(nxt[i])
        out = e.src == i
        if j < 0 or d[i, j] < t or out.sum() < 2:
            continue
        w_nat = e.weight[out & (e.dst == j)][0]
        w_other = e.weight[out & (e.dst != j)].max()
        assert w_nat == pytest.approx(7.0 * w_other, rel=1e-9)


@settings(max_examples=150, deadline=None)
@given(graphs(), st.booleans())
def test_properties_pruned(g, local_minima):
    d, nxt, clip, t = g
    try:
        r = build_graph(d, natural_next=nxt, seg_clip=clip, threshold=t, local_minima=local_minima)
    except InputError as err:
        assert "cycle" in str(err)
        return
    e = r.edges
    kept = set(r.nodes.tolist())
    assert set(e.src.tolist()) == kept  # no dead end after pruning
    assert set(e.dst.tolist()) <= kept
    g_ = nx.DiGraph(list(zip(e.src.tolist(), e.dst.tolist())))
    assert nx.is_strongly_connected(g_)
    sums = np.bincount(e.src, weights=e.weight)
    np.testing.assert_allclose(sums[r.nodes], 1.0, rtol=1e-12)
    removed = set(r.removed["dead_end"]) | set(r.removed["not_in_largest_scc"])
    assert removed == set(range(nxt.size)) - kept


@settings(max_examples=60, deadline=None)
@given(graphs())
def test_auto_threshold_reaches_coverage_when_possible(g):
    d, nxt, clip, _ = g
    if nxt.size < 2:
        return
    t, info = auto_threshold(d, nxt, ceiling=0)  # coverage at any cost: no ceiling
    best = build_graph(d, natural_next=nxt, threshold=float(d.max()) + 1, prune=False)
    s, u = best.edges.src, best.edges.dst
    reach = (
        len(
            max(
                nx.strongly_connected_components(nx.DiGraph(list(zip(s.tolist(), u.tolist())))),
                key=len,
            )
        )
        / nxt.size
        if s.size
        else 0
    )
    r = build_graph(d, natural_next=nxt, threshold=t, prune=False)
    s, u = r.edges.src, r.edges.dst
    comps = nx.strongly_connected_components(nx.DiGraph(list(zip(s.tolist(), u.tolist()))))
    got = len(max(comps, key=len)) / nxt.size if s.size else 0
    assert got >= min(0.9, reach) - 1e-12
    q = min(AUTO_QUANTILE, AUTO_DEGREE / max(nxt.size - 1, 1))  # the degree cap (inert here)
    assert t >= np.quantile(d[~np.eye(nxt.size, dtype=bool)], q) - 1e-12


def test_auto_ceiling_caps_the_threshold_and_warns():
    """Three clips whose natural successors cost ~1 and whose cross-clip pairs cost ≥ 5: covering
    them needs a transition dearer than 90 % of the continuations, so auto stops at the ceiling,
    keeps one clip and says why; an explicit threshold still joins them."""
    rng = np.random.default_rng(3)
    n, clip = 30, np.repeat([0, 1, 2], 10)
    d = 5.0 + rng.uniform(0, 1, (n, n))
    same = clip[:, None] == clip[None, :]
    d[same] = rng.uniform(0.5, 1.5, int(same.sum()))
    nxt = np.where(np.append(clip[1:] == clip[:-1], False), np.arange(n) + 1, -1)
    nat = d[np.flatnonzero(nxt >= 0), nxt[nxt >= 0]]
    t, info = auto_threshold(d, nxt)
    t_q = np.quantile(d[~np.eye(n, dtype=bool)], AUTO_QUANTILE)
    assert t == pytest.approx(max(t_q, np.quantile(nat, 0.9)), rel=1e-12)
    assert info["ceiling_bound"] and not info["coverage_reached"]
    r = build_graph(d, natural_next=nxt, seg_clip=clip, threshold="auto")
    assert r.summary["scc_fraction"] < 0.9 and r.summary["ceiling_bound"]
    assert any("ceiling" in w and "--threshold" in w for w in r.summary["warnings"])
    assert "warning: the graph keeps" in format_summary(r.summary, r.removed)
    free = build_graph(d, natural_next=nxt, seg_clip=clip, threshold="auto", auto_ceiling=0)
    assert free.summary["scc_fraction"] == 1.0 and not free.summary["warnings"]
    given = build_graph(d, natural_next=nxt, seg_clip=clip, threshold=float(d.max()) + 1)
    assert given.summary["scc_fraction"] == 1.0 and "ceiling_bound" not in given.summary


def test_auto_degree_caps_the_transitions_per_segment():
    """A fixed quantile gives q·(N − 1) transitions per segment, growing with the database; the
    cap lowers the quantile to degree / (N − 1) (here 0.6 per segment against 0.003·299 ≈ 0.9)."""
    rng = np.random.default_rng(5)
    n = 300
    x = rng.normal(size=(n, 4))
    d = np.linalg.norm(x[:, None] - x[None], axis=-1)
    nxt = np.append(np.arange(1, n), -1)
    off = d[~np.eye(n, dtype=bool)]
    t0, info0 = auto_threshold(d, nxt, coverage=0.0, degree=0)
    assert info0["quantile"] == AUTO_QUANTILE and t0 == np.quantile(np.sort(off), AUTO_QUANTILE)
    t1, info1 = auto_threshold(d, nxt, coverage=0.0, degree=0.6)
    assert info1["quantile"] == pytest.approx(0.6 / (n - 1)) and t1 < t0
    r = build_graph(
        d, natural_next=nxt, threshold="auto", auto_coverage=0.0, auto_degree=0.6, prune=False
    )
    jumps = int((r.edges.dst != nxt[r.edges.src]).sum())
    assert jumps / n <= 0.6 + 1e-9 < 0.003 * (n - 1)
    # with the default cap (10 per segment) this small set keeps the plain quantile
    assert auto_threshold(d, nxt, coverage=0.0)[0] == t0


def test_errors():
    with pytest.raises(InputError, match="at least one segment"):
        build_graph(np.zeros((0, 0)), natural_next=np.zeros(0, dtype=np.int64), threshold=1.0)
    with pytest.raises(InputError, match="finite"):
        bad = HAND.copy()
        bad[2, 1] = np.nan
        build_graph(bad, natural_next=NEXT, threshold=T)
    with pytest.raises(InputError, match="5×5"):
        build_graph(np.zeros((4, 4)), natural_next=NEXT, threshold=T)
    # parameters are named as the library's (the CLI shows them as flags: test_cli_auto_options)
    with pytest.raises(InputError, match="^threshold: expected a graph with a cycle"):
        build_graph(np.full((3, 3), 9.0), natural_next=np.array([1, 2, -1]), threshold=1.0)
    with pytest.raises(InputError, match="^threshold: expected --threshold ≥ 0"):
        build_graph(HAND, natural_next=NEXT, threshold=-1.0)
    with pytest.raises(InputError, match="^threshold: expected --threshold a number or 'auto'"):
        build_graph(HAND, natural_next=NEXT, threshold="high")
    with pytest.raises(InputError, match="^successor_factor: "):
        build_graph(HAND, natural_next=NEXT, threshold=T, successor_factor=0)
    for name, value in (("auto_quantile", 0.0), ("auto_coverage", 1.5), ("auto_degree", np.nan)):
        with pytest.raises(InputError, match=f"^{name}: expected .*, found {value}$"):
            build_graph(HAND, natural_next=NEXT, **{name: value})


def test_seed_weights_zero_distance_is_finite():
    e = report_weights(
        np.array([0, 0]),
        np.array([1, 2]),
        np.array([0.0, 1.0]),
        np.array([-1, -1, -1]),
        threshold=2.0,
    )
    assert np.isfinite(e.weight).all()
    assert e.weight[0] / e.weight[1] == pytest.approx(1.0 / (ZERO_FLOOR * 2.0) ** 2)


# ---- files and the CLI ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def tiny_files(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("tinygraph")
    seg = segments_of(tmp, [smooth_channels(240, 21), smooth_channels(180, 22)], 20, 5)
    write_distances(tmp / "d.h5", seg)
    return tmp, seg


def test_cli_graph_files_and_determinism(tiny_files, tmp_path, capsys):
    tmp, seg = tiny_files
    out = tmp_path / "g.graphml"
    args = ["graph", str(tmp / "d.h5"), str(seg.path), "-o", str(out)]
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert "nodes kept" in printed and "transitions" in printed
    first = out.read_bytes()
    summary = json.loads((tmp_path / "g.json").read_text())
    assert main(args) == 0
    assert out.read_bytes() == first  # byte-identical
    g = read_graph(out)
    assert g.graph["segments_fingerprint"] == seg.fingerprint == summary["segments_fingerprint"]
    assert g.number_of_nodes() == summary["nodes"]
    assert list(g.nodes) == sorted(g.nodes)
    for node, a in g.nodes(data=True):
        assert a["clip"] == seg.clip_names[a["clip_index"]]
        assert (a["start"], a["stop"]) == (seg.seg_start[node], seg.seg_stop[node])
        out_w = [d["weight"] for _, _, d in g.out_edges(node, data=True)]
        assert out_w and sum(out_w) == pytest.approx(1.0)
    for u, v, a in g.edges(data=True):
        assert a["natural"] == (v == u + 1 and seg.seg_clip[u] == seg.seg_clip[v])
    for key in (
        "nodes",
        "natural_edges",
        "transitions",
        "cross_clip_transitions",
        "scc_fraction",
        "dead_ends_before_pruning",
        "removed_nodes",
        "threshold",
        "successor_factor",
    ):
        assert key in g.graph and key in summary
    assert summary["removed_nodes"] == g.graph["removed_nodes"]


def test_cli_options(tiny_files, tmp_path):
    tmp, seg = tiny_files
    out = tmp_path / "g.graphml"
    base = ["graph", str(tmp / "d.h5"), str(seg.path), "-o", str(out)]
    assert main(base + ["--threshold", "1e9", "--no-prune", "--self-edges"]) == 0
    g = read_graph(out)
    assert g.number_of_nodes() == seg.n and g.number_of_edges() == seg.n * seg.n
    assert main(base + ["--local-minima", "--successor-factor", "3"]) == 0
    s = json.loads((tmp_path / "g.json").read_text())
    assert s["local_minima"] is True and s["successor_factor"] == 3.0


@pytest.mark.parametrize(
    "flag, value", [("--auto-degree", "nan"), ("--auto-degree", "-1"), ("--auto-quantile", "0")]
)
def test_cli_auto_options_name_their_flag(tiny_files, tmp_path, capsys, flag, value):
    tmp, seg = tiny_files
    out = tmp_path / "g.graphml"
    assert main(["graph", str(tmp / "d.h5"), str(seg.path), "-o", str(out), flag, value]) == 2
    assert capsys.readouterr().err.startswith(f"ERROR {flag}: expected ")
    assert not out.exists()


def test_cli_fingerprint_mismatch(tiny_files, tmp_path, capsys):
    tmp, seg = tiny_files
    other = segments_of(tmp_path, [smooth_channels(120, 23)], 20, 5, name="other")
    out = tmp_path / "g.graphml"
    assert main(["graph", str(tmp / "d.h5"), str(other.path), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("ERROR") and "fingerprint" in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_cli_non_finite_and_bad_files(tiny_files, tmp_path, capsys):
    tmp, seg = tiny_files
    bad = tmp_path / "bad.h5"
    with h5py.File(tmp / "d.h5") as src, h5py.File(bad, "w") as dst:
        for k, v in src.attrs.items():
            dst.attrs[k] = v
        m = src["distances"][()]
        m[3, 4] = np.inf
        dst["distances"] = m
    out = tmp_path / "g.graphml"
    assert main(["graph", str(bad), str(seg.path), "-o", str(out)]) == 2
    assert "finite" in capsys.readouterr().err and not out.exists()
    assert main(["graph", str(seg.path), str(seg.path), "-o", str(out)]) == 2
    assert "mgpipe-distances" in capsys.readouterr().err
    assert main(["graph", str(tmp / "d.h5"), str(seg.path), "-o", str(out), "-t", "x"]) == 2
    assert capsys.readouterr().err.startswith("ERROR --threshold: expected a finite number ≥ 0")


# ---- real data ----------------------------------------------------------------------------------


#: Segments (L = 30: floor(frames / 30) per clip) and clips of each real dataset.
REAL = {"walk": (232, 16), "walker_fwd3": (504, 3)}


@pytest.mark.slow
@pytest.mark.parametrize("dataset", sorted(REAL))
def test_real_graph_at_defaults(dataset, converted, tmp_path):
    seg = write_segments(tmp_path / "segments.h5", converted(dataset), 30, 10)  # the CLI defaults
    n_segments, n_clips = REAL[dataset]
    assert seg.n == n_segments
    d = tmp_path / "d.h5"
    out = tmp_path / "g.graphml"
    assert main(["distances", str(seg.path), "-o", str(d)]) == 0
    assert main(["graph", str(d), str(seg.path), "-o", str(out)]) == 0
    s = json.loads(out.with_suffix(".json").read_text())
    assert s["scc_fraction"] >= 0.9
    assert s["cross_clip_transitions"] > 0
    assert s["clips"] == n_clips
    g = read_graph(out)
    assert all(g.out_degree(v) > 0 for v in g)
    assert nx.is_strongly_connected(g)
    clips = {v: a["clip_index"] for v, a in g.nodes(data=True)}
    assert sum(clips[u] != clips[v] for u, v in g.edges) == s["cross_clip_transitions"]


def test_graphml_reads_back_like_networkx_writes_it(tiny_files, tmp_path):
    tmp, seg = tiny_files
    from mgpipe.graph.distances_file import open_distances
    from mgpipe.graph.graph_file import to_networkx, write_graph

    with open_distances(tmp / "d.h5") as df:
        r = build_graph(df.distances[()], seg, threshold="auto")
    write_graph(tmp_path / "ours.graphml", r, seg, segments_fingerprint=seg.fingerprint)
    ref = to_networkx(r, seg, segments_fingerprint=seg.fingerprint)
    nx.write_graphml(ref, tmp_path / "nx.graphml")
    a, b = read_graph(tmp_path / "ours.graphml"), read_graph(tmp_path / "nx.graphml")
    assert list(a.nodes(data=True)) == list(b.nodes(data=True))
    assert list(a.edges(data=True)) == list(b.edges(data=True))
    assert a.graph == b.graph


@settings(max_examples=100, deadline=None)
@given(st.integers(1, 25), st.lists(st.tuples(st.integers(0, 24), st.integers(0, 24)), max_size=80))
def test_largest_scc_matches_networkx(n, pairs):
    from mgpipe.graph.weights import largest_scc

    pairs = [(a % n, b % n) for a, b in pairs]
    src = np.array([p[0] for p in pairs], dtype=np.int64)
    dst = np.array([p[1] for p in pairs], dtype=np.int64)
    g = nx.DiGraph()
    g.add_nodes_from(range(n))
    g.add_edges_from(pairs)
    comps = [sorted(c) for c in nx.strongly_connected_components(g)]
    want = max(comps, key=lambda c: (len(c), -c[0]))
    assert largest_scc(n, src, dst).tolist() == want
