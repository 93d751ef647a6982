"""Sparse distances: exactly the pairs under the radius, and the dense stage's graph from them."""

from __future__ import annotations

import json
import time

import h5py
import numpy as np
import pytest
from conftest import real_sets
from test_distance import segments_of, smooth_channels

from mgpipe.cli.main import main
from mgpipe.core.errors import InputError
from mgpipe.graph.build import build_graph
from mgpipe.graph.distance import compute_distances, write_distances
from mgpipe.graph.distances_file import open_distances
from mgpipe.graph.merge import merge_distances
from mgpipe.graph.metrics import METRICS as REGISTRY
from mgpipe.graph.sparse import choose_method, write_sparse
from mgpipe.io.graphml import read_graph

METRICS = tuple(REGISTRY)  # every registered metric must give the dense stage's pairs


def same_graph(a, b) -> None:
    """Same nodes, edges, natural flags; weights and distances to 1e-9; same threshold."""
    np.testing.assert_array_equal(a.nodes, b.nodes)
    np.testing.assert_array_equal(a.edges.src, b.edges.src)
    np.testing.assert_array_equal(a.edges.dst, b.edges.dst)
    np.testing.assert_array_equal(a.edges.natural, b.edges.natural)
    np.testing.assert_allclose(a.edges.weight, b.edges.weight, rtol=0, atol=1e-9)
    np.testing.assert_allclose(a.edges.distance, b.edges.distance, rtol=0, atol=1e-9)
    assert a.threshold == pytest.approx(b.threshold, rel=1e-12)
    for k in ("nodes", "edges", "transitions", "threshold_quantile", "threshold_probes"):
        assert a.summary[k] == b.summary[k], k


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("sparse")
    chans = [smooth_channels(400, seed) for seed in (21, 22, 23, 24)]
    return tmp, segments_of(tmp, chans, length=10, blend=4)


def sparse_file(tmp, seg, metric, **kw):
    out = tmp / f"sparse_{metric}_{abs(hash(tuple(sorted(kw.items()))))}.h5"
    write_sparse(out, seg, metric, **kw)
    return out


def dense_cap(dense: np.ndarray, seg, ceiling: float = 0.9) -> float:
    """The largest threshold auto can choose, from the dense matrix itself (every row is the
    sample below 4·10⁶ values): max(q0.003 lowered to 10/(N−1), natural-successor q``ceiling``)."""
    n = seg.n
    nxt = seg.natural_next()
    ok = nxt >= 0
    t_q = np.quantile(dense[~np.eye(n, dtype=bool)], min(0.003, 10 / (n - 1)))
    return max(float(t_q), float(np.quantile(dense[ok, nxt[ok]], ceiling)))


@pytest.mark.parametrize("metric", METRICS)
@pytest.mark.parametrize("keep", [0.05, None])
def test_stores_every_pair_under_the_radius(synthetic, metric, keep):
    tmp, seg = synthetic
    dense = compute_distances(seg, metric).distances
    with open_distances(sparse_file(tmp, seg, metric, keep_quantile=keep, pivots=6)) as df:
        sp = df.distances
        assert df.layout == "csr" and sp.shape == dense.shape
        off = ~np.eye(seg.n, dtype=bool)
        cap = dense_cap(dense, seg)
        assert sp.attrs["cap"] == pytest.approx(cap, rel=1e-12)
        want_r = cap if keep is None else max(cap, np.quantile(dense[off], keep))
        assert sp.radius == pytest.approx(want_r, rel=1e-12)
        assert sp.attrs["rounds"] == 1 and sp.attrs["keep_quantile"] == (keep or 0)
        want = np.argwhere(dense <= sp.radius)
        got = np.stack([sp.rows(), sp.indices], axis=1)
        np.testing.assert_array_equal(got, want)  # the same pairs, none missed, none extra
        np.testing.assert_allclose(sp.data, dense[sp.rows(), sp.indices], rtol=1e-12, atol=1e-12)
        nxt = seg.natural_next()
        ok = nxt >= 0
        np.testing.assert_allclose(sp.natural[ok], dense[ok, nxt[ok]], rtol=1e-12)
        assert np.isnan(sp.natural[~ok]).all()
        np.testing.assert_allclose(sp.sample, dense[sp.sample_rows], rtol=1e-12, atol=1e-12)
        assert sp.attrs["candidates"] >= sp.nnz and sp.attrs["bound_passed"] >= sp.nnz


@pytest.mark.parametrize("metric", METRICS)
@pytest.mark.parametrize("keep", [0.2, None])
@pytest.mark.parametrize(
    "opts",
    [
        {"threshold": "auto"},
        {"threshold": "auto", "local_minima": True},
        {"threshold": "auto", "self_edges": True},
        {"threshold": "auto", "prune": False},
        {"threshold": "q0.02"},
        {"threshold": "q0.02", "local_minima": True, "self_edges": True},
    ],
)
def test_graph_from_sparse_equals_graph_from_dense(synthetic, metric, keep, opts):
    """With a wide radius, and with the default one (what auto needs): the dense graph, or
    (local minima, which may need pairs above the cap) the error naming the radius."""
    tmp, seg = synthetic
    dense = compute_distances(seg, metric).distances
    opts = dict(opts)
    if str(opts["threshold"]).startswith("q"):
        if keep is None:
            pytest.skip("a fixed threshold needs --keep-quantile or --keep-radius")
        off = ~np.eye(seg.n, dtype=bool)
        opts["threshold"] = float(np.quantile(dense[off], float(opts["threshold"][1:])))
    want = build_graph(dense, seg, **opts)
    with open_distances(sparse_file(tmp, seg, metric, keep_quantile=keep)) as df:
        if keep is None and opts.get("local_minima"):
            try:
                got = build_graph(df.distances, seg, **opts)
            except InputError as err:
                assert "radius" in str(err)
                return
        else:
            got = build_graph(df.distances, seg, **opts)
    same_graph(got, want)
    assert want.summary["transitions"] > 0


@pytest.mark.parametrize("metric", METRICS)
def test_no_ceiling_widens_until_the_graph_covers(synthetic, tmp_path, metric):
    """auto_ceiling 0: the unsharded stage widens along the graph's levels until covered and
    gives the dense graph; a sharded run keeps the 0.01 quantile (the graph then asks)."""
    tmp, seg = synthetic
    dense = compute_distances(seg, metric).distances
    want = build_graph(dense, seg, auto_ceiling=0)
    out = tmp_path / "wide.h5"
    info = write_sparse(out, seg, metric, auto_ceiling=0)
    assert info["rounds"] > 1  # these random walks need ~7 % for 90 % coverage
    with open_distances(out) as df:
        sp = df.distances
        assert sp.radius >= want.threshold and np.isnan(sp.attrs["cap"])
        np.testing.assert_array_equal(
            np.stack([sp.rows(), sp.indices], 1), np.argwhere(dense <= sp.radius)
        )
        same_graph(build_graph(sp, seg, auto_ceiling=0), want)
    part = tmp_path / "part.h5"
    write_sparse(part, seg, metric, auto_ceiling=0, shard=(1, 2))
    with h5py.File(part) as h5:
        off = ~np.eye(seg.n, dtype=bool)
        assert h5.attrs["radius"] == pytest.approx(np.quantile(dense[off], 0.01), rel=1e-12)


def test_radius_too_small_is_an_error(synthetic):
    tmp, seg = synthetic
    # a file for a graph whose auto never passes natural-successor q0.01, read by a graph that
    # asks more (a threshold above the radius; no ceiling and full coverage)
    with open_distances(sparse_file(tmp, seg, "pointcloud", auto_ceiling=0.01)) as df:
        r = df.distances.radius
        with pytest.raises(InputError, match="radius"):
            build_graph(df.distances, seg, threshold=2 * r)
        with pytest.raises(InputError, match="auto-coverage"):  # no ceiling: above the radius
            build_graph(df.distances, seg, threshold="auto", auto_coverage=1.0, auto_ceiling=0)
        build_graph(df.distances, seg, threshold=r)  # at the radius itself: every pair is there


def test_keep_radius_widens_the_radius(synthetic):
    tmp, seg = synthetic
    dense = compute_distances(seg, "joint_angle").distances
    t = float(np.quantile(dense, 0.1))
    with open_distances(sparse_file(tmp, seg, "joint_angle", keep_radius=t)) as df:
        assert df.distances.radius == t
        same_graph(
            build_graph(df.distances, seg, threshold=t), build_graph(dense, seg, threshold=t)
        )


def test_shards_merge_to_the_single_run(synthetic, tmp_path, capsys):
    tmp, seg = synthetic
    n = seg.n
    for method in ("sparse", "dense"):
        full = tmp_path / f"{method}.h5"
        base = ["distances", str(seg.path), "--method", method, "--metric", "pointcloud"]
        assert main([*base, "-o", str(full)]) == 0
        parts = []
        for k in (1, 2, 3):
            parts.append(tmp_path / f"{method}_{k}.h5")
            assert main([*base, "--shard", f"{k}/3", "-o", str(parts[-1])]) == 0
            assert f"shard {k}/3 of {n}×{n}" in capsys.readouterr().out
        with pytest.raises(InputError, match="shard"):
            open_distances(parts[0])
        merged = tmp_path / f"{method}_merged.h5"
        assert main(["merge-distances", *map(str, parts[::-1]), "-o", str(merged)]) == 0
        with h5py.File(full) as f1, h5py.File(merged) as f2:
            assert dict(f1.attrs) == dict(f2.attrs)
            assert sorted(f1) == sorted(f2)
            for k in f1:
                np.testing.assert_array_equal(f1[k][()], f2[k][()])
        assert merged.read_bytes() == full.read_bytes()  # "the file one job writes" (issue 23)
        assert main(["merge-distances", str(parts[0]), str(parts[2]), "-o", str(merged)]) == 2
        assert "shards 1…3 of 3" in capsys.readouterr().err
        if method == "sparse":  # a shard for another graph's auto parameters is refused
            other = tmp_path / "other.h5"
            assert main([*base, "--shard", "2/3", "--auto-degree", "5", "-o", str(other)]) == 0
            three = [str(parts[0]), str(other), str(parts[2])]
            assert main(["merge-distances", *three, "-o", str(merged)]) == 2
            assert "expected @auto_degree = 10.0" in capsys.readouterr().err


def test_cli_graph_reads_either_form(synthetic, tmp_path):
    tmp, seg = synthetic
    graphs, sums = {}, {}
    for method in ("dense", "sparse"):
        d = tmp_path / f"{method}.h5"
        # the defaults: these random walks need 7 % for 90 % coverage, the radius follows
        assert main(["distances", str(seg.path), "--method", method, "-o", str(d)]) == 0
        g = tmp_path / f"{method}.graphml"
        assert main(["graph", str(d), str(seg.path), "-o", str(g)]) == 0
        graphs[method] = read_graph(g)
        sums[method] = json.loads(g.with_suffix(".json").read_text())
    a, b = graphs["dense"], graphs["sparse"]
    assert sorted(a.nodes) == sorted(b.nodes) and sorted(a.edges) == sorted(b.edges)
    for u, v, attrs in a.edges(data=True):
        assert b.edges[u, v]["weight"] == pytest.approx(attrs["weight"], abs=1e-9)
        assert b.edges[u, v]["natural"] == attrs["natural"]
    for k, v in sums["dense"].items():
        if k == "graph":  # the GraphML file name
            continue
        assert sums["sparse"][k] == (pytest.approx(v, rel=1e-12) if isinstance(v, float) else v)


def test_contact_aware_graph_refuses_sparse_distances(synthetic, tmp_path, capsys):
    tmp, seg = synthetic
    d = sparse_file(tmp, seg, "joint_angle", keep_quantile=0.1)
    g = tmp_path / "g.graphml"
    assert main(["graph", str(d), str(seg.path), "--contact-aware", "-o", str(g)]) == 2
    err = capsys.readouterr().err
    assert f"ERROR {d}: expected dense distances for --contact-aware" in err
    assert "--method dense" in err and not g.exists()


def test_method_choice_and_bad_options(synthetic, tmp_path, capsys):
    tmp, seg = synthetic
    assert choose_method("auto", 100) == "dense" and choose_method("auto", 10**6) == "sparse"
    out = str(tmp_path / "x.h5")
    for bad in (["--shard", "4/3"], ["--shard", "x"], ["--keep-quantile", "0"]):
        assert main(["distances", str(seg.path), "--method", "sparse", "-o", out, *bad]) == 2
        assert "ERROR" in capsys.readouterr().err
    with pytest.raises(InputError, match="at least one shard"):
        merge_distances([], out)


# ---- the embedded walk and every shared dataset small enough for the dense stage ---------------


def check_sparse_is_dense(seg, tmp, metric: str, root_motion=None) -> dict:
    """The default configuration (sparse radius as the stage chooses it, graph defaults) gives the
    dense stage's graph; --local-minima the same graph or the error naming the radius; no ceiling
    (widened radius) the dense graph too. Returns figures for the report."""
    dense_file = tmp / f"dense_{metric}.h5"
    t0 = time.perf_counter()
    write_distances(dense_file, seg, metric, root_motion=root_motion)
    with open_distances(dense_file) as df:
        dense = df.distances[()]
    want = build_graph(dense, seg)
    t_dense = time.perf_counter() - t0
    sp_file = tmp / f"sparse_{metric}.h5"
    t0 = time.perf_counter()
    info = write_sparse(sp_file, seg, metric, root_motion=root_motion)
    with open_distances(sp_file) as df:
        sp = df.distances
        got = build_graph(sp, seg)
        t_sparse = time.perf_counter() - t0
        same_graph(got, want)
        assert sp.radius == pytest.approx(dense_cap(dense, seg), rel=1e-12)
        np.testing.assert_array_equal(
            np.stack([sp.rows(), sp.indices], 1), np.argwhere(dense <= sp.radius)
        )
        # the dense kernel's values, rounded per block shape (joint_angle's arccos near 1: up to
        # 2·10⁻¹¹ relative on the CMU subjects)
        np.testing.assert_allclose(sp.data, dense[sp.rows(), sp.indices], rtol=1e-10, atol=1e-12)
        want_lm = build_graph(dense, seg, local_minima=True)
        try:
            lm = build_graph(sp, seg, local_minima=True)
        except InputError as err:  # pairs above the cap decide: the dense stage's alone know
            assert "radius" in str(err) and "auto-coverage" in str(err), err
            lm = "error"
        else:
            same_graph(lm, want_lm)
        t = sp.radius / 2  # a fixed threshold under the radius
        try:
            fixed = build_graph(dense, seg, threshold=t)
        except InputError as err:  # too low for a cycle: the same error from both
            assert "cycle" in str(err)
            with pytest.raises(InputError, match="cycle"):
                build_graph(sp, seg, threshold=t)
        else:
            same_graph(build_graph(sp, seg, threshold=t), fixed)
    wide = tmp / f"wide_{metric}.h5"
    rounds = write_sparse(wide, seg, metric, root_motion=root_motion, auto_ceiling=0)["rounds"]
    with open_distances(wide) as df:
        same_graph(
            build_graph(df.distances, seg, auto_ceiling=0), build_graph(dense, seg, auto_ceiling=0)
        )
    return {
        "n": seg.n,
        "nnz": info["nnz"],
        "candidates_per_segment": info["candidates"] / seg.n,
        "dense_s": t_dense,
        "sparse_s": t_sparse,
        "local_minima": "same" if lm != "error" else "error",
        "no_ceiling_rounds": rounds,
    }


@pytest.mark.slow
@pytest.mark.parametrize("metric", METRICS)
@pytest.mark.parametrize("name", real_sets())
def test_real_datasets_same_graph_sparse_and_dense(name, metric, real_segments, tmp_path):
    """Every real set, both metrics, the default configuration (root motion on): the dense
    graph from the sparse stage's own radius."""
    fig = check_sparse_is_dense(real_segments(name), tmp_path, metric)
    print(f"\nSPARSE-VS-DENSE {name} {metric} {json.dumps(fig)}")
