"""Sparse against dense distances: scaling table, the bounds' candidate ratios, the 1M database.

Run: python benchmarks/bench_sparse.py DB_DIR [--sizes 30000,150000,600000,1000000] [--dense-rows R]
     [--keep Q]  (the sparse stage's --keep-quantile; default none: the radius auto needs)
     python benchmarks/bench_sparse.py DB_DIR --bounds          (candidate ratios only)
     python benchmarks/bench_sparse.py DB_DIR --crossover --sizes 30000,75000,150000,300000
         (method auto's crossover: dense and sparse, distances + graph, in one process, ratios)
     python benchmarks/bench_sparse.py DB_DIR --scaling --sizes 250000,1000000 [--metrics M,…]
         (the sparse stage alone, each in a fresh process: wall, CPU, peak, pairs, exponents)

DB_DIR holds databases made by ``benchmarks/make_database.py DB_DIR/f{frames} --frames F``
(made here when missing): real walker clips resampled at 0.8–1.2×, L = 30, Nb = 10, so 30 000,
150 000, 600 000 and 1 000 000 frames give N ≈ 1k, 5k, 20k and 33k segments.

Every stage runs in a fresh child process (peak RSS = its ru_maxrss; CPU = its user + system
time; wall clock beside it, with the load average: the machine is shared). The dense stage runs
in full up to ``--dense-rows`` rows (default 2000) and beyond that on its first R rows, streamed
to HDF5 like a full run (memory does not grow with the rows done), its time scaled by N/R. The
sparse stage and the graph from its file always run in full.

``--crossover``: for each size and metric, in this one process (same load, same warm caches),
the dense stage in full and its graph, then the sparse stage and its graph (the sparse stage's own
radius: what the graph's auto threshold needs), wall and CPU (process time, all threads) of each
and the ratio sparse / dense; the two graphs' thresholds and transitions must agree.

``--bounds``: on a sample of rows (exact dense rows as truth), how many candidates each lower
bound lets through per true pair at the radius (the 0.3 % and 1 % quantiles): whole-window
pivots in Chebyshev and in Euclidean/√m, the per-bone pivot bound (joint_angle), and the direct
features (joint_angle: concatenated rotation matrices, ‖R1 − R2‖_F ≤ √2·θ; pointcloud: per point
(√w·y, √w·r), r = ground distance from the centroid).
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def _usage() -> dict:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return {"cpu_s": r.ru_utime + r.ru_stime, "peak_gb": r.ru_maxrss / 1024**2}


def child(args: list[str]) -> None:
    """One stage in this fresh process; prints one JSON line."""
    from mgpipe.graph.build import build_graph
    from mgpipe.graph.distance import write_distances
    from mgpipe.graph.segments import read_segments
    from mgpipe.graph.sparse import write_sparse

    mode, seg_path, metric, out, rows, keep = args
    t = time.perf_counter()
    if mode == "graph":
        from mgpipe.graph.distances_file import open_distances

        seg = read_segments(seg_path, frames=False)
        with open_distances(out) as df:
            r = build_graph(df.distances, seg)
        info = {k: r.summary[k] for k in ("nodes", "transitions", "scc_fraction", "threshold")}
        info["threshold_quantile"] = r.summary["threshold_quantile"]
    else:
        seg = read_segments(seg_path)
        n = seg.n
        if mode == "dense":
            rows = min(int(rows), n)
            shards = -(-n // rows)  # the first shard of ceil(N/R): the first ~R rows
            info = write_distances(out, seg, metric, shard=(1, shards), progress=False)
            info["rows_done"] = info["rows"][1] - info["rows"][0]
        else:
            kq = float(keep) if float(keep) > 0 else None
            info = write_sparse(out, seg, metric, keep_quantile=kq, progress=False)
        info["segments"] = n
    info["wall_s"] = time.perf_counter() - t
    info.update(_usage())
    print(json.dumps(info, default=str))


def run(*args: str) -> dict:
    res = subprocess.run(
        [sys.executable, __file__, "--child", *args], capture_output=True, text=True
    )
    if res.returncode:
        raise RuntimeError(res.stderr[-2000:])
    return json.loads(res.stdout.strip().splitlines()[-1])


def database(db: Path, frames: int) -> Path:
    seg = db / f"f{frames}" / "segments.h5"
    if not seg.exists():
        subprocess.run(
            [sys.executable, HERE / "make_database.py", db / f"f{frames}", "--frames", str(frames)],
            check=True,
        )
    return seg


def table(db: Path, sizes: list[int], dense_rows: int, keep: float) -> None:
    print(
        "| N | metric | dense s (CPU s) | dense peak GB | sparse s (CPU s) | sparse peak GB | "
        "graph s | graph peak GB | nnz | candidates/nnz | bound/nnz | cells/nnz | load |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    tmp = db / "bench_tmp"
    tmp.mkdir(exist_ok=True)
    for frames in sizes:
        seg = database(db, frames)
        for metric in ("joint_angle", "pointcloud"):
            de = run("dense", str(seg), metric, str(tmp / "d.h5"), str(dense_rows), "0")
            (tmp / "d.h5").unlink()
            scale = de["segments"] / de["rows_done"]
            sp = run("sparse", str(seg), metric, str(tmp / "s.h5"), "0", str(keep))
            gr = run("graph", str(seg), metric, str(tmp / "s.h5"), "0", "0")
            nnz = max(sp["nnz"], 1)
            load = os.getloadavg()[0]
            ext = "" if scale == 1 else f" (×{scale:.1f} extrapolated)"
            print(
                f"| {de['segments']} | {metric} | {de['wall_s'] * scale:.0f} "
                f"({de['cpu_s'] * scale:.0f}){ext} | {de['peak_gb']:.2f} | {sp['wall_s']:.0f} "
                f"({sp['cpu_s']:.0f}) | {sp['peak_gb']:.2f} | {gr['wall_s']:.0f} | "
                f"{gr['peak_gb']:.2f} | {sp['nnz']} | {sp['candidates'] / nnz:.1f} | "
                f"{sp['bound_passed'] / nnz:.1f} | {sp['cells_evaluated'] / nnz:.1f} | "
                f"{load:.1f} |",
                flush=True,
            )
            print(f"    sparse phases (s): {sp['seconds']}; graph: {gr}", flush=True)


def crossover(db: Path, sizes: list[int], dense_rows: int) -> None:
    """Dense against sparse (distances + graph), in this process: where sparse starts to win.
    Above ``dense_rows`` segments the dense stage runs its first ~``dense_rows`` rows (a shard,
    streamed like a full run) and its time is scaled by N / rows, without its graph."""
    from mgpipe.graph.build import build_graph
    from mgpipe.graph.distance import write_distances
    from mgpipe.graph.distances_file import open_distances
    from mgpipe.graph.segments import read_segments
    from mgpipe.graph.sparse import write_sparse

    print(
        "| N | metric | dense s (CPU s) | sparse s (CPU s) | sparse/dense wall | sparse/dense CPU "
        "| stored pairs/segment | candidates/segment | threshold | transitions | load |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    tmp = db / "bench_tmp"
    tmp.mkdir(exist_ok=True)
    for frames in sizes:
        seg = read_segments(database(db, frames))
        shards = -(-seg.n // dense_rows)
        for metric in ("joint_angle", "pointcloud"):
            got, info, scale = {}, {}, 1.0
            for method in ("dense", "sparse"):
                out = tmp / f"{method}.h5"
                t, c = time.perf_counter(), time.process_time()
                g = None
                if method == "dense":
                    d = write_distances(out, seg, metric, progress=False, shard=(1, shards))
                    scale = seg.n / (d["rows"][1] - d["rows"][0])
                else:
                    info = write_sparse(out, seg, metric, progress=False)
                if scale == 1.0 or method == "sparse":
                    with open_distances(out) as df:
                        g = build_graph(df.distances, seg)
                f = scale if method == "dense" else 1.0
                got[method] = (f * (time.perf_counter() - t), f * (time.process_time() - c), g)
                out.unlink()
            (dw, dc, dg), (sw, sc, sg) = got["dense"], got["sparse"]
            note = ""
            if dg is not None:
                same = dg.summary["transitions"] == sg.summary["transitions"]
                same = same and abs(dg.threshold - sg.threshold) <= 1e-9 * dg.threshold
                note = "" if same else " (DIFFERS from dense)"
            ext = "" if scale == 1.0 else f" ×{scale:.1f} extrapolated"
            print(
                f"| {seg.n} | {metric} | {dw:.1f} ({dc:.1f}){ext} | {sw:.1f} ({sc:.1f}) | "
                f"{sw / dw:.2f} | {sc / dc:.2f} | {info['nnz'] / seg.n:.1f} | "
                f"{info['candidates'] / seg.n:.1f} | {sg.threshold:.4g}{note} | "
                f"{sg.summary['transitions']} | {os.getloadavg()[0]:.1f} |",
                flush=True,
            )


def scaling(db: Path, sizes: list[int], metrics: list[str]) -> None:
    """The sparse stage and its graph alone, fresh processes: how the search grows with N."""
    print(
        "| N | metric | sparse s (CPU s) | peak GB | search s | stored pairs/segment | "
        "candidates/segment | graph s | exponent (wall, CPU) vs the row above | load |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    tmp = db / "bench_tmp"
    tmp.mkdir(exist_ok=True)
    prev: dict[str, tuple[int, float, float]] = {}
    for frames in sizes:
        seg = database(db, frames)
        for metric in metrics:
            sp = run("sparse", str(seg), metric, str(tmp / "s.h5"), "0", "0")
            gr = run("graph", str(seg), metric, str(tmp / "s.h5"), "0", "0")
            n = sp["segments"]
            ex = ""
            if metric in prev:
                n0, w0, c0 = prev[metric]
                k = np.log(n / n0)
                ex = f"{np.log(sp['wall_s'] / w0) / k:.2f}, {np.log(sp['cpu_s'] / c0) / k:.2f}"
            prev[metric] = (n, sp["wall_s"], sp["cpu_s"])
            print(
                f"| {n} | {metric} | {sp['wall_s']:.0f} ({sp['cpu_s']:.0f}) | "
                f"{sp['peak_gb']:.2f} | {sp['seconds']['search']:.0f} | {sp['nnz'] / n:.1f} | "
                f"{sp['candidates'] / n:.1f} | {gr['wall_s']:.0f} | {ex} | "
                f"{os.getloadavg()[0]:.1f} |",
                flush=True,
            )


def bounds(seg_path: Path, rows: int = 300) -> None:
    """Candidates per true pair of each lower bound, on ``rows`` evenly spaced rows."""
    from mgpipe.graph.distances_file import sample_rows
    from mgpipe.graph.plan import DistancePlan
    from mgpipe.graph.segments import read_segments
    from mgpipe.graph.sparse import pivot_features

    seg = read_segments(seg_path)
    n = seg.n
    sel = np.linspace(0, n - 1, min(rows, n)).astype(np.int64)
    print(f"{seg_path}: N = {n}, {sel.size} rows")
    for metric in ("joint_angle", "pointcloud"):
        plan = DistancePlan(seg, metric, {})
        exact = plan.cross(sel, slice(0, n))[0]  # (R, N) the truth
        srows = sample_rows(n)
        samp = plan.cross(srows, slice(0, n))[0]
        off = np.ones(samp.shape, bool)
        off[np.arange(srows.size), srows] = False
        tr = (lambda x: np.sqrt(x)) if metric == "pointcloud" else (lambda x: x)
        lbs: dict[str, np.ndarray] = {}
        piv, end, start = pivot_features(plan, 32)
        for m in (16, 32):
            diff = np.abs(end[sel, None, :m] - start[None, :, :m])
            lbs[f"pivots m={m}, Chebyshev"] = diff.max(axis=2)
            lbs[f"pivots m={m}, Euclidean/√m"] = np.sqrt((diff**2).sum(axis=2) / m)
        if metric == "joint_angle":
            be, bs = plan.kernel.pivot_shares(piv[:8])
            acc = np.zeros((sel.size, n, be.shape[2]))
            for k in range(be.shape[0]):
                np.maximum(acc, np.abs(be[k][sel][:, None, :] - bs[k][None]), out=acc)
            lbs["per-bone pivots (8), Σ_b max_k"] = acc.sum(axis=2)
            from scipy.spatial.transform import Rotation

            ja = plan.kernel
            kw = ja.k_weight * ja.scale * (180 / np.pi) / np.sqrt(2)

            def feat(q, kw=kw):  # (K, N, 4) → (N, 9K) weighted rotation matrices
                m = Rotation.from_quat(q.reshape(-1, 4)).as_matrix().reshape(q.shape[0], n, 9)
                return (m * kw[:, None, None]).transpose(1, 0, 2).reshape(n, -1)

            fe, fs = feat(ja.left), feat(ja.right)
            g = fe[sel] @ fs.T
            sq = (fe[sel] ** 2).sum(1)[:, None] + (fs**2).sum(1)[None] - 2 * g
            lbs["direct: rotation matrices, Euclidean"] = np.sqrt(np.maximum(sq, 0))
        else:
            pc = plan.kernel
            p = pc.left_y.shape[1]

            def feat(xz, y, p=p):
                return np.concatenate([y, np.hypot(xz[:, :p], xz[:, p:])], axis=1)

            fe = feat(pc.left_xz, pc.left_y)
            fs = feat(pc.right_c, pc.right_y)
            sq = (fe[sel] ** 2).sum(1)[:, None] + (fs**2).sum(1)[None] - 2 * fe[sel] @ fs.T
            lbs["direct: (√w·y, √w·r), Euclidean"] = np.sqrt(np.maximum(sq, 0))
        for q in (0.003, 0.01):
            r = float(np.quantile(samp[off], q))
            true = int((exact <= r).sum())
            cells = ", ".join(
                f"{name}: {int((lb <= tr(r) * (1 + 1e-9)).sum()) / max(true, 1):.1f}×"
                for name, lb in lbs.items()
            )
            print(f"  {metric} q={q}: {true} true pairs; candidates per true pair — {cells}")
            for name, lb in lbs.items():
                assert np.all(lb <= tr(exact) + 1e-6 * (1 + tr(exact))), name  # valid bounds


def main(argv: list[str]) -> int:
    if argv[:1] == ["--child"]:
        child(argv[1:])
        return 0
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("db", type=Path)
    ap.add_argument("--sizes", default="30000,150000,600000,1000000")
    ap.add_argument("--dense-rows", type=int, default=2000)
    ap.add_argument("--keep", type=float, default=0.0, help="--keep-quantile (0: none)")
    ap.add_argument("--bounds", action="store_true")
    ap.add_argument("--crossover", action="store_true")
    ap.add_argument("--scaling", action="store_true")
    ap.add_argument("--metrics", default="joint_angle,pointcloud", help="--scaling: metrics")
    args = ap.parse_args(argv)
    sizes = [int(x) for x in args.sizes.split(",")]
    if args.bounds:
        bounds(database(args.db, sizes[0]))
        return 0
    print(f"load average at start: {os.getloadavg()}")
    if args.crossover:
        crossover(args.db, sizes, args.dense_rows)
        return 0
    if args.scaling:
        scaling(args.db, sizes, args.metrics.split(","))
        return 0
    table(args.db, sizes, args.dense_rows, args.keep)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
