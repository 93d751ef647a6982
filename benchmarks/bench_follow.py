"""Path following (docs/follow.md): the issue's paths on `walk` and walker_fwd3, at the defaults.

Run: python benchmarks/bench_follow.py [--datasets walk walker_fwd3] [--repeat 2] [--out DIR]

Per dataset (L=30, Nb=10, graph at its defaults) and path — figure eight of two 3 m circles for
60 s, a 40 m line, a zigzag with 90° corners every 5 m (40 m) — it prints: deviation of the
output's root from the path (mean, p95, max, m), progress (m, and as a ratio of the sources'
median speed × time), output frames and seconds, seam figures against the sources (root step,
joint acceleration p99.9, skating: output / worst source clip), and the compute time (plan +
assemble) — wall (best of --repeat) and process CPU — as a fraction of the motion's duration
[target ≤ 0.1].
Baseline in the same process: a random walk of the same length (plan + assemble). With --out the
root tracks are saved as .npy (for plots) beside the AMC files.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from mgpipe.evaluate.metrics import motion_metrics
from mgpipe.graph.build import build_graph
from mgpipe.graph.distance import compute_distances
from mgpipe.graph.graph_file import write_graph
from mgpipe.graph.segments import write_segments
from mgpipe.io.store import convert
from mgpipe.motion.kinematics import forward_kinematics
from mgpipe.synth.assembly import assemble
from mgpipe.synth.follow import FollowParams, plan_follow
from mgpipe.synth.ground_path import follow_metrics, load_path
from mgpipe.synth.walk import plan_walk
from mgpipe.synth.walkgraph import load_graph
from mgpipe.synth.writer import write_outputs

REPO = Path(__file__).resolve().parents[1]
DATA = REPO.parent / "shared" / "data"
SOURCES = {
    "walk": (REPO / "data" / "walk", "16.asf", "*.amc"),
    "walker_fwd3": (DATA / "walker_fwd3", "walker.ASF", "*.AMC"),
}
PATHS = [
    ("figure8", "figure8:3:400", 7200),
    ("line", "line:40", None),
    ("zigzag", "zigzag:5:40", None),
]


def prepare(ds: str, tmp: Path):
    root, asf, pattern = SOURCES[ds]
    clips = []
    for amc in sorted(root.glob(pattern)):
        convert(root / asf, amc, tmp / f"{amc.stem}.h5")
        clips.append(tmp / f"{amc.stem}.h5")
    seg = write_segments(tmp / "segments.h5", clips, 30, 10)
    r = build_graph(compute_distances(seg).distances, seg, threshold="auto")
    write_graph(tmp / "graph.graphml", r, seg, segments_fingerprint=seg.fingerprint)
    return seg, load_graph(tmp / "graph.graphml", seg)


def seam_ratios(seg, synth) -> dict[str, float]:
    """Output / worst source clip, as `mgpipe metrics` reports them."""
    rig = seg.rig
    mpu, fps = seg.meters_per_unit, seg.fps
    pos = forward_kinematics(rig, synth.root_translation, synth.local_rotations)[0]
    out = motion_metrics(pos, rig.names, fps, mpu)
    src = [
        motion_metrics(seg.positions[a:b], rig.names, fps, mpu)
        for a, b in zip(seg.clip_offset[:-1], seg.clip_offset[1:])
    ]
    return {k: out[k] / max(s[k] for s in src) for k in ("root_step_max", "accel_p999", "skating")}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--datasets", nargs="+", default=list(SOURCES))
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--out", default=None, help="keep AMC, path.tsv and root tracks here")
    args = ap.parse_args()
    params = FollowParams()
    print(
        f"defaults: horizon {params.horizon or 'auto'} s, commit {params.commit:g} s, "
        f"max_frontier {params.max_frontier}, transition_cost {params.transition_cost:g}, "
        f"behind_weight {params.behind_weight:g}; load average {os.getloadavg()[0]:.1f} "
        f"({os.cpu_count()} CPUs)"
    )
    head = (
        f"{'dataset':12} {'path':8} {'mean':>6} {'p95':>6} {'max':>6} {'progress':>12} "
        f"{'ratio':>5} {'frames':>6} {'sec':>5} {'step':>5} {'acc':>5} {'skate':>5} "
        f"{'trans':>5} {'wall s':>6} {'cpu s':>6} {'×rt':>5} {'random':>6}"
    )
    out_dir = Path(args.out) if args.out else None
    if out_dir:
        out_dir.mkdir(parents=True, exist_ok=True)
    print(head)
    for ds in args.datasets:
        if not SOURCES[ds][0].exists():
            print(f"{ds}: skipped, {SOURCES[ds][0]} not present")
            continue
        with tempfile.TemporaryDirectory() as d:
            seg, graph = prepare(ds, Path(d))
            for name, spec, frames in PATHS:
                path = load_path(spec)
                walls, cpus = [], []
                for _ in range(args.repeat):
                    t, c = time.perf_counter(), time.process_time()
                    walk, stats = plan_follow(graph, seg, path, params, max_frames=frames)
                    synth = assemble(seg, walk)
                    walls.append(time.perf_counter() - t)
                    cpus.append(time.process_time() - c)
                t = time.perf_counter()
                rnd = plan_walk(graph, seg, walk.n_frames, seed=0)
                assemble(seg, rnd)
                t_rnd = time.perf_counter() - t
                xz = synth.root_translation[:, [0, 2]] * seg.meters_per_unit
                m = follow_metrics(path, xz, seg.fps, stats.source_speed)
                r = seam_ratios(seg, synth)
                used = walk.output_start < walk.n_frames
                wall, cpu = min(walls), min(cpus)
                print(
                    f"{ds:12} {name:8} {m['deviation_mean_m']:6.3f} {m['deviation_p95_m']:6.3f} "
                    f"{m['deviation_max_m']:6.3f} {m['progress_m']:5.1f}/{path.length:<6.1f} "
                    f"{m['progress_ratio']:5.2f} {m['frames']:6d} {m['seconds']:5.1f} "
                    f"{r['root_step_max']:5.2f} {r['accel_p999']:5.2f} {r['skating']:5.2f} "
                    f"{int(walk.transition[used].sum()):5d} {wall:6.2f} {cpu:6.2f} "
                    f"{wall / m['seconds']:5.3f} {t_rnd:6.2f}"
                )
                if out_dir:
                    stem = out_dir / f"{ds}_{name}"
                    write_outputs(f"{stem}.amc", seg, synth, path_tsv=f"{stem}.tsv")
                    np.save(f"{stem}.npy", xz)
    print(
        "mean/p95/max: deviation (m); ratio: progress / (sources' median speed × time) [≥ 0.9]; "
        "step/acc/skate: output / worst source [step, acc ≤ 1.2]; ×rt: plan + assemble wall "
        "time / motion time [≤ 0.1]; random: plan + assemble of a random walk as long, s; "
        f"load average now {os.getloadavg()[0]:.1f}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
