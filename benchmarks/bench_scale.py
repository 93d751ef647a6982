"""Every stage on a big database, one CLI process each: wall, CPU and peak memory, per million
frames — the CMU-sized table of issue 24.

DB is a folder made by ``benchmarks/make_database.py`` (``clips/*.h5`` and ``segments.h5``; e.g.
``--pool --mirror --frames 3900000`` for the size of the CMU database). The segment stage is rerun
through the CLI on its clips (``--mirror`` when the database is mirrored) into WORK; then
distances (or its shards and the merge), graph, a 60 s walk and render run on what it wrote.
Peak memory is the stage's own process (``os.wait4``'s ``ru_maxrss``), so the figures are per
stage, not the benchmark's. The graph's edges and SCC share come from its ``graph.json``.

Run: python benchmarks/bench_scale.py DB WORK [--metric pointcloud|joint_angle]
         [--method sparse] [--threads 2] [--skip segment,render] [--shards S]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import h5py


def run(name: str, argv: list[str], log: Path) -> dict[str, float]:
    """One stage as its own process: wall s, CPU s (user + sys), peak RSS GiB."""
    t = time.perf_counter()
    with open(log, "w") as out:
        proc = subprocess.Popen(
            [sys.executable, "-m", "mgpipe", *argv], stdout=out, stderr=subprocess.STDOUT
        )
        _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t
    code = os.waitstatus_to_exitcode(status)
    if code != 0:
        sys.exit(f"{name} failed ({code}); see {log}:\n{log.read_text()[-3000:]}")
    return {
        "wall_s": wall,
        "cpu_s": usage.ru_utime + usage.ru_stime,
        "peak_gib": usage.ru_maxrss / 2**20,  # KiB on Linux
    }


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("db", type=Path)
    ap.add_argument("work", type=Path)
    ap.add_argument("--metric", default="pointcloud")
    ap.add_argument("--method", default="sparse")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--shards", type=int, default=1)
    ap.add_argument("--skip", default="", help="comma-separated stages not to run")
    args = ap.parse_args(argv)
    skip = set(filter(None, args.skip.split(",")))
    w = args.work
    w.mkdir(parents=True, exist_ok=True)
    with h5py.File(args.db / "segments.h5") as h5:
        mirror = bool(h5.attrs.get("mirror", False))
        frames = int(h5["clip_offset"][-1])
        n_seg = int(h5["segment_clip"].shape[0])
    clips = sorted(str(p) for p in (args.db / "clips").glob("*.h5"))
    seg = w / "segments.h5" if "segment" not in skip else args.db / "segments.h5"
    dist, graph, amc, path = w / "distances.h5", w / "graph.graphml", w / "walk.amc", w / "path.tsv"
    thr = ["--threads", str(args.threads)]
    shard_args = []
    stages: list[tuple[str, list[str]]] = [
        ("segment", ["segment", *clips, "-o", str(seg), *(["--mirror"] if mirror else [])]),
    ]
    if args.shards > 1:
        parts = [w / f"distances.{k}.h5" for k in range(1, args.shards + 1)]
        for k, part in enumerate(parts, 1):
            shard_args.append(
                (
                    f"distances {k}/{args.shards}",
                    ["distances", str(seg), "-o", str(part), "--metric", args.metric]
                    + ["--method", args.method, "--shard", f"{k}/{args.shards}", *thr],
                )
            )
        stages += shard_args
        stages.append(("merge", ["merge-distances", *map(str, parts), "-o", str(dist)]))
    else:
        stages.append(
            (
                "distances",
                ["distances", str(seg), "-o", str(dist), "--metric", args.metric]
                + ["--method", args.method, *thr],
            )
        )
    stages += [
        ("graph", ["graph", str(dist), str(seg), "-o", str(graph)]),
        (
            "synthesize",
            ["synthesize", str(graph), str(seg), "-o", str(amc), "--frames", "7200"]
            + ["--path", str(path)],
        ),
        (
            "render",
            [
                "render",
                "--segments",
                str(seg),
                "--distances",
                str(dist),
                "--graph",
                str(graph),
                "--amc",
                str(amc),
                "--path",
                str(path),
                "--dataset",
                "db",
                "--plots-dir",
                str(w / "plots"),
                "--no-mp4",
            ],
        ),
    ]
    print(
        f"{args.db}: {frames:,} frames, {n_seg:,} segments, mirror {mirror}, "
        f"metric {args.metric}, method {args.method}, {args.threads} threads",
        flush=True,
    )
    print(f"{'stage':<16}{'wall s':>9}{'CPU s':>9}{'peak GiB':>10}{'GiB/Mframe':>12}")
    rows = {}
    for name, cmd in stages:
        base = name.split()[0]
        if base in skip or name in skip:
            continue
        r = rows[name] = run(name, cmd, w / f"{name.replace(' ', '_').replace('/', 'of')}.log")
        print(
            f"{name:<16}{r['wall_s']:>9.1f}{r['cpu_s']:>9.1f}{r['peak_gib']:>10.2f}"
            f"{r['peak_gib'] / (frames / 1e6):>12.2f}",
            flush=True,
        )
    if (w / "graph.json").exists():
        g = json.loads((w / "graph.json").read_text())
        keys = ("nodes", "edges", "transitions", "scc_fraction", "threshold", "ceiling_bound")
        print("graph.json:", {k: g.get(k) for k in keys})
    dg = sum(rows[k]["wall_s"] for k in rows if k.startswith(("distances", "merge", "graph")))
    print(f"distances + graph: {dg:.0f} s wall")
    (w / "bench_scale.json").write_text(
        json.dumps({"frames": frames, "segments": n_seg, "stages": rows}, indent=1)
    )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
