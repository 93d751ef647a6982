"""Motion-graph core figures: distances + graph on real clips, memory at 20 000 segments.

Run: python benchmarks/bench_graph.py [--full]   (real-data parts need ../shared/data)
     python benchmarks/bench_graph.py --read [GRAPHML SEGMENTS_H5]   (part (d) only)

(a) all 14 walker clips (walker_fwd3 + walker_back_side) at L=30, Nb=10   [target < 5 s]
(b) CMU 01_01 alone at L=10, Nb=5 (≥ 235 nodes)                           [target < 0.5 s]
(c) peak memory (ru_maxrss of a child process) for 20 000 synthetic segments, distances streamed
    to HDF5 and the graph built from that file                             [target < 4 GB]
(d) reading a graph back (``--read``): mgpipe.io.graphml's fast path (read + checks into the walk
    graph, ``synthesis.load_graph``) against networkx's ``read_graphml`` and a plain
    ElementTree.iterparse of the edges, in one process: the embedded walk at L=30, a synthetic
    graph of ~300 k edges, and any GRAPHML given (the 1M-frame database's: its networkx
    baseline alone takes ~3 min and ~12 GB)
Each timing is set against a naive per-pair Python loop (same maths) on a subset, extrapolated.
By default (c) runs joint_angle on the first 2 000 of the 20 000 rows (memory does not grow with
the rows done: blocks stream to disk); ``--full`` runs all of it (minutes on 2 cores).
BLAS is held to one thread during distances when threadpoolctl is installed (see distance.py).
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from common import DATA, best  # noqa: E402  (benchmarks/ is on sys.path when run)
from scipy.spatial.transform import Rotation

from mgpipe.graph.build import build_graph
from mgpipe.graph.distance import compute_distances, write_distances
from mgpipe.graph.graph_file import write_graph
from mgpipe.graph.metrics.joint_angle import root_tilt
from mgpipe.graph.plan import DistancePlan
from mgpipe.graph.segments import Segments, write_segments
from mgpipe.io.store import convert
from mgpipe.motion.kinematics import Rig


def naive_joint_angle(seg: Segments, pairs: list[tuple[int, int]]) -> float:
    """Seconds per pair of a straightforward loop: per pair, per frame, per bone (scipy)."""
    rig = seg.rig
    bones = [j for j in range(1, rig.n_joints) if rig.rot_dofs[j]]
    q = seg.local_rotations
    nb = seg.blend
    t = time.perf_counter()
    for i, j in pairs:
        tot = 0.0
        for fa, fb in zip(
            range(seg.seg_row_stop[i] - nb, seg.seg_row_stop[i]),
            range(seg.seg_row_start[j], seg.seg_row_start[j] + nb),
        ):
            ra = Rotation.from_quat(root_tilt(q[fa, 0], rig.axes[0]))
            rb = Rotation.from_quat(root_tilt(q[fb, 0], rig.axes[0]))
            tot += (ra.inv() * rb).magnitude()
            for k in bones:
                dot = abs(float(np.dot(q[fa, k], q[fb, k])))
                tot += 2 * np.arccos(min(dot, 1.0))
    return (time.perf_counter() - t) / len(pairs)


def per_pair_numpy(seg: Segments, pairs: list[tuple[int, int]]) -> float:
    """Seconds per pair of a loop over pairs that vectorises each pair (frames × bones) with the
    same prepared features as the real code: the fair 'no matrix products' baseline."""
    plan = DistancePlan(seg, "joint_angle", {})
    left = plan.kernel.left.transpose(1, 0, 2)  # (N, K, 4)
    right = plan.kernel.right.transpose(1, 0, 2)
    t = time.perf_counter()
    for i, j in pairs:
        np.arccos(np.minimum(np.abs(np.einsum("kc,kc->k", left[i], right[j])), 1.0)).sum()
    return (time.perf_counter() - t) / len(pairs)


def segments_from(folders: list[Path], tmp: Path, length: int, blend: int) -> Segments:
    clips = []
    for folder in folders:
        asf = next(p for p in folder.iterdir() if p.suffix.lower() == ".asf")
        for amc in sorted(p for p in folder.iterdir() if p.suffix.lower() == ".amc"):
            out = tmp / f"{folder.name}_{amc.stem}.h5"
            convert(asf, amc, out)
            clips.append(out)
    return write_segments(tmp / "segments.h5", clips, length, blend)


def real_case(label: str, seg: Segments, target: float, tmp: Path) -> None:
    frames = int(seg.clip_offset[-1])
    d_t = best(lambda: compute_distances(seg, "joint_angle"))
    dist = compute_distances(seg, "joint_angle").distances
    g_t = best(lambda: build_graph(dist, seg))
    r = build_graph(dist, seg)
    w_t = best(lambda: write_graph(tmp / "g.graphml", r, seg, segments_fingerprint=seg.fingerprint))
    p_t = best(lambda: compute_distances(seg, "pointcloud"))
    rng = np.random.default_rng(0)
    pairs = [tuple(x) for x in rng.integers(0, seg.n, (200, 2))]
    per_pair = naive_joint_angle(seg, pairs)
    naive = per_pair * seg.n**2
    pairs_np = [tuple(x) for x in rng.integers(0, seg.n, (5000, 2))]
    loop_np = per_pair_numpy(seg, pairs_np) * seg.n**2
    s = r.summary
    total = d_t + g_t + w_t
    print(
        f"{label}: {len(seg.clip_names)} clips, {frames} frames, L={seg.length} Nb={seg.blend} → "
        f"{seg.n} segments"
    )
    print(
        f"  distances joint_angle {d_t:.3f} s (naive per-pair loop, extrapolated from "
        f"{len(pairs)} pairs: {naive:.0f} s → {naive / d_t:.0f}x; per-pair numpy loop "
        f"{loop_np:.1f} s → {loop_np / d_t:.1f}x), pointcloud {p_t:.3f} s"
    )
    print(
        f"  graph build {g_t:.3f} s + GraphML/JSON write {w_t:.3f} s; distances+graph "
        f"{total:.3f} s  [target < {target} s: {'ok' if total < target else 'MISSED'}]"
    )
    print(
        f"  auto threshold {s['threshold']:.3f} (quantile {s['threshold_quantile']:.3f}): "
        f"{s['nodes']}/{s['segments']} nodes, SCC {s['scc_fraction']:.3f}, "
        f"{s['transitions']} transitions ({s['cross_clip_transitions']} across clips)"
    )


def synthetic_segments(n: int, length: int = 30, blend: int = 10, seed: int = 0) -> Segments:
    """n segments of random (smooth-ish) poses on the walker skeleton (or tiny.asf if absent)."""
    asf = DATA / "walker_fwd3" / "walker.ASF"
    if not asf.exists():
        asf = Path(__file__).resolve().parents[1] / "tests" / "fixtures" / "tiny.asf"
    from mgpipe.io.asf import parse_asf

    skel = parse_asf(asf)
    rig = Rig.from_skeleton(skel)
    j = rig.n_joints
    rng = np.random.default_rng(seed)
    frames = n * length
    clips = max(1, n // 500)
    per = np.full(clips, frames // clips)
    per[-1] += frames - per.sum()
    offset = np.concatenate([[0], np.cumsum(per)])
    rot = np.empty((frames, j, 4))
    for c in range(clips):  # random walk of rotation vectors: plausible, cheap
        rv = np.cumsum(rng.normal(0, 0.02, (per[c], j, 3)), axis=0)
        rot[offset[c] : offset[c + 1]] = (
            Rotation.from_rotvec(rv.reshape(-1, 3)).as_quat().reshape(-1, j, 4)
        )
    no_dofs = [k for k in range(j) if k and not rig.rot_dofs[k]]
    rot[:, no_dofs] = [0, 0, 0, 1]
    seg_clip = np.repeat(np.arange(clips), per // length)
    seg_clip = np.concatenate([seg_clip, np.full(n - seg_clip.size, clips - 1)])
    starts = np.concatenate([np.arange(k) * length for k in np.bincount(seg_clip)])
    stops = starts + length
    pos = rng.normal(0, 10, (frames, j, 3))
    from mgpipe.core.skeleton import Motion

    tmpl = Motion(np.zeros((0, 0)), [], [], [], np.zeros(0, dtype=np.int64))
    return Segments(
        length=length,
        blend=blend,
        fps=120.0,
        clip_names=[f"c{k}" for k in range(clips)],
        clip_files=[""] * clips,
        clip_sha256=[""] * clips,
        clip_offset=offset,
        seg_clip=seg_clip,
        seg_start=starts,
        seg_stop=stops,
        joint_names=rig.names,
        parents=rig.parents,
        root_translation=pos[:, 0],
        local_rotations=rot,
        positions=pos,
        asf_text=skel.text,
        skeleton_sha256=skel.sha256,
        meters_per_unit=skel.meters_per_unit,
        amc_template=tmpl,
        fingerprint=f"synthetic{n}",
        path="<synthetic>",
    )


def _rss_gb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024**2


def child(mode: str, n: int, out: str, rows: int) -> None:
    """Run one stage in this (fresh) process and print JSON with its own peak RSS."""
    t = time.perf_counter()
    seg = synthetic_segments(n)
    base = _rss_gb()
    info: dict = {"input_gb": base}
    if mode.startswith("distances"):
        metric = mode.split(":")[1]
        if rows < n:  # partial run: same blocks, same memory profile, fewer rows
            plan = DistancePlan(seg, metric, {})
            from mgpipe.graph.distance import iter_blocks

            done = 0
            for _a, b, _d, _r in iter_blocks(plan, None, False):
                done = b
                if done >= rows:
                    break
            info["rows"] = done
        else:
            write_distances(out, seg, metric, progress=False)
            info["rows"] = n
    else:
        import h5py

        with h5py.File(out) as h5:
            r = build_graph(h5["distances"], seg)
        write_graph(Path(out).with_suffix(".graphml"), r, seg, segments_fingerprint=seg.fingerprint)
        info.update(
            {k: r.summary[k] for k in ("nodes", "transitions", "scc_fraction", "threshold")}
        )
    info["seconds"] = time.perf_counter() - t
    info["peak_gb"] = _rss_gb()
    print(json.dumps(info))


def run_child(mode: str, n: int, out: Path, rows: int) -> dict:
    res = subprocess.run(
        [sys.executable, __file__, "--child", mode, str(n), str(out), str(rows)],
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(res.stdout.strip().splitlines()[-1])


def memory_case(n: int, full: bool, tmp: Path) -> None:
    out = tmp / "dist20k.h5"
    pc = run_child("distances:pointcloud", n, out, n)
    print(
        f"(c) {n} synthetic segments (walker skeleton, L=30, Nb=10; input arrays "
        f"{pc['input_gb']:.2f} GB resident):"
    )
    print(
        f"  distances pointcloud, full {n}×{n} streamed to HDF5 "
        f"({out.stat().st_size / 1e9:.1f} GB file): {pc['seconds']:.0f} s, "
        f"peak RSS {pc['peak_gb']:.2f} GB  [target < 4 GB]"
    )
    g = run_child("graph", n, out, n)
    print(
        f"  graph from that file (auto threshold {g['threshold']:.3g}): {g['nodes']} nodes, "
        f"{g['transitions']} transitions, SCC {g['scc_fraction']:.3f}: {g['seconds']:.0f} s, "
        f"peak RSS {g['peak_gb']:.2f} GB"
    )
    rows = n if full else 2000
    ja = run_child("distances:joint_angle", n, tmp / "dist20k_ja.h5", rows)
    what = "full" if ja["rows"] >= n else f"first {ja['rows']} rows"
    print(
        f"  distances joint_angle, {what}: {ja['seconds']:.0f} s, peak RSS {ja['peak_gb']:.2f} GB"
    )


def iterparse_edges(path: Path) -> int:
    """Baseline: the edge columns by ElementTree.iterparse (elements cleared as they end)."""
    import xml.etree.ElementTree as ET

    tag = "{http://graphml.graphdrawing.org/xmlns}edge"
    src, dst, cells = [], [], []
    for _, el in ET.iterparse(path, events=("end",)):
        if el.tag == tag:
            src.append(el.get("source"))
            dst.append(el.get("target"))
            cells.append([c.text for c in el])
            el.clear()
    np.array(src, dtype=np.int64), np.array(dst, dtype=np.int64)
    np.array([c[0] for c in cells], dtype=float)
    return len(src)


def synthetic_graph(tmp: Path, n: int = 3000, degree: int = 100) -> tuple[Path, Segments]:
    """A random graph of ~n·degree edges written by write_graph (the read benchmark's mid case)."""
    from mgpipe.graph.build import GraphResult
    from mgpipe.graph.weights import Edges

    seg = synthetic_segments(n, length=4, blend=2)
    rng = np.random.default_rng(0)
    key = np.unique(np.repeat(np.arange(n), degree) * n + rng.integers(0, n, n * degree))
    src, dst = key // n, key % n
    w = rng.random(src.size)
    w /= np.bincount(src, w, n)[src]
    nat = seg.natural_next()[src] == dst
    r = GraphResult(Edges(src, dst, rng.random(src.size), w, nat), np.arange(n), 1.0, {})
    write_graph(tmp / "synthetic.graphml", r, seg, segments_fingerprint=seg.fingerprint)
    return tmp / "synthetic.graphml", seg


def read_case(label: str, path: Path, seg: Segments) -> None:
    import networkx as nx

    from mgpipe.io.graphml import read_graph_arrays
    from mgpipe.synth.walkgraph import load_graph

    rep = 3 if path.stat().st_size < 1e8 else 1
    g = read_graph_arrays(path)
    fast = best(lambda: load_graph(path, seg), repeat=rep)
    arrays = best(lambda: read_graph_arrays(path), repeat=rep)
    it = best(lambda: iterparse_edges(path), repeat=rep)
    base = best(lambda: nx.read_graphml(path, node_type=int), repeat=rep)
    print(
        f"  {label}: {g.n_nodes} nodes, {g.n_edges} edges, {path.stat().st_size / 1e6:.1f} MB "
        f"({g.reader} path): load_graph {fast:.3f} s (arrays {arrays:.3f} s); "
        f"nx.read_graphml alone {base:.3f} s → {base / fast:.1f}x; "
        f"iterparse of the edges {it:.3f} s → {it / arrays:.1f}x the array read"
    )


def read_benchmark(tmp: Path, extra: list[str]) -> None:
    from mgpipe.graph.distance import compute_distances as cd
    from mgpipe.graph.segments import read_segments

    print(f"(d) reading a graph (load {os.getloadavg()[0]:.2f}):")
    walk = Path(__file__).resolve().parents[1] / "data" / "walk"
    (tmp / "w").mkdir()
    seg = segments_from([walk], tmp / "w", 30, 10)
    r = build_graph(cd(seg, "joint_angle").distances, seg)
    write_graph(tmp / "w" / "g.graphml", r, seg, segments_fingerprint=seg.fingerprint)
    read_case("embedded walk, L=30", tmp / "w" / "g.graphml", seg)
    read_case("synthetic", *synthetic_graph(tmp))
    if extra:
        read_case(extra[0], Path(extra[0]), read_segments(extra[1], frames=False))


def main(argv: list[str]) -> int:
    if argv[:1] == ["--child"]:
        child(argv[1], int(argv[2]), argv[3], int(argv[4]))
        return 0
    if argv[:1] == ["--read"]:
        with tempfile.TemporaryDirectory() as d:
            read_benchmark(Path(d), argv[1:])
        return 0
    full = "--full" in argv
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        walkers = [DATA / "walker_fwd3", DATA / "walker_back_side"]
        if all(w.exists() for w in walkers):
            (tmp / "a").mkdir()
            real_case(
                "(a) walker_fwd3 + walker_back_side",
                segments_from(walkers, tmp / "a", 30, 10),
                5.0,
                tmp / "a",
            )
        else:
            print(f"(a) skipped: {walkers[0].parent} not present")
        cmu = DATA / "cmu_multi_subject" / "01"
        if cmu.exists():
            (tmp / "b").mkdir()
            real_case("(b) CMU 01_01", segments_from([cmu], tmp / "b", 10, 5), 0.5, tmp / "b")
        else:
            print(f"(b) skipped: {cmu} not present")
        memory_case(20_000, full, tmp)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
