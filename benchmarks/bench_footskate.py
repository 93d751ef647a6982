"""Footskate cleanup cost against synthesis, for 100 000 output frames (walker_fwd3 and walk).

Run: python benchmarks/bench_footskate.py [--frames 100000] [--seed 0]

(a) ``mgpipe synthesize`` end to end (``synthesis.write_synthesis``: walk, assemble, AMC, path.tsv,
    streamed in chunks) with ``foot_cleanup=None`` against ``"all"`` (the default): the cost the
    cleanup adds; the two alternate over 5 rounds, fastest of each  [target ≤ 50 %]
(b) in memory: synthesis (walk + assemble + AMC channels + write) against the batch
    ``footskate.cleanup`` (labels + pins + lowering + leg IK) alone.
(b) timed best-of-3; all in the same process, so the ratios hold on a busy machine.
"""

from __future__ import annotations

import argparse
import glob
import os
import sys
import tempfile
import time
from pathlib import Path

from common import DATA, best, interleaved  # noqa: E402  (benchmarks/ is on sys.path when run)

from mgpipe.graph.build import build_graph
from mgpipe.graph.distance import compute_distances
from mgpipe.graph.graph_file import write_graph
from mgpipe.graph.segments import read_segments, write_segments
from mgpipe.io.amc import write_amc
from mgpipe.io.store import convert
from mgpipe.motion.ik import dof_limits
from mgpipe.synth.assembly import assemble
from mgpipe.synth.footskate import CleanupParams, cleanup, walk_labels
from mgpipe.synth.synthesis import write_synthesis
from mgpipe.synth.walk import plan_walk
from mgpipe.synth.walkgraph import load_graph
from mgpipe.synth.writer import AMC_DECIMALS, to_motion

REPO = Path(__file__).resolve().parents[1]
SETS = {
    "walker_fwd3": (DATA / "walker_fwd3", "walker.ASF", "*.AMC"),
    "walk": (REPO / "data" / "walk", "16.asf", "*.amc"),
}


def prepare(tmp: Path, root: Path, asf: str, pattern: str) -> tuple[Path, Path]:
    clips = []
    for amc in sorted(glob.glob(str(root / pattern))):
        out = tmp / f"{Path(amc).stem}.h5"
        convert(root / asf, amc, out)
        clips.append(out)
    seg = write_segments(tmp / "segments.h5", clips, 30, 10)
    r = build_graph(compute_distances(seg).distances, seg, threshold="auto")
    write_graph(tmp / "graph.graphml", r, seg, segments_fingerprint=seg.fingerprint)
    return tmp / "segments.h5", tmp / "graph.graphml"


def measure(name: str, root: Path, asf: str, pattern: str, n: int, seed: int) -> None:
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        seg_path, graph_path = prepare(tmp, root, asf, pattern)
        seg = read_segments(seg_path)
        graph = load_graph(graph_path, seg)
        rig = seg.rig
        limits = dof_limits(seg.skeleton, rig)
        walk = plan_walk(graph, seg, n, seed)
        synth = assemble(seg, walk, rig=rig)

        def synthesize() -> None:
            s = assemble(seg, plan_walk(graph, seg, n, seed), rig=rig)
            write_amc(tmp / "out.amc", to_motion(seg, s, rig), decimals=AMC_DECIMALS)

        def clean():
            return cleanup(
                rig,
                limits,
                synth.root_translation,
                synth.local_rotations,
                walk_labels(seg, walk),
                seg.fps,
                blended=synth.blended,
                meters_per_unit=seg.meters_per_unit,
                params=CleanupParams(scope="seams"),
            )[2]

        runs = interleaved(
            {
                "raw": lambda: write_synthesis(
                    tmp / "raw.amc", graph, seg, n, seed, path_tsv=tmp / "r.tsv", foot_cleanup="off"
                ),
                "all": lambda: write_synthesis(
                    tmp / "all.amc", graph, seg, n, seed, path_tsv=tmp / "a.tsv", foot_cleanup="all"
                ),
            }
        )
        (t_raw, cpu_raw), (t_all, cpu_all) = runs["raw"], runs["all"]
        print(
            f"{name}: (a) mgpipe synthesize {n} frames: wall {t_raw:.2f} s raw, {t_all:.2f} s with "
            f"the cleanup: +{t_all / t_raw - 1:.0%}; CPU {cpu_raw:.2f} s vs {cpu_all:.2f} s: "
            f"+{cpu_all / cpu_raw - 1:.0%} [target <= 50 %: "
            f"{'ok' if cpu_all <= 1.5 * cpu_raw else 'MISSED'} (CPU)]; "
            f"load average {os.getloadavg()[0]:.1f}"
        )
        cpu = time.process_time()
        t_syn = best(synthesize)
        cpu_syn = (time.process_time() - cpu) / 3
        cpu = time.process_time()
        t_clean = best(clean)
        cpu_clean = (time.process_time() - cpu) / 3
        report = clean()
        print(
            f"{name}: (b) {n} frames, {int(walk.transition.sum())} transitions, {report.frames} "
            f"rewritten; wall (best of 3) synthesis {t_syn:.2f} s, cleanup {t_clean:.2f} s = "
            f"{t_clean / t_syn:.0%}; CPU (mean) {cpu_syn:.2f} s vs {cpu_clean:.2f} s = "
            f"{cpu_clean / cpu_syn:.0%} [target <= 50 %: "
            f"{'ok' if t_clean <= 0.5 * t_syn else 'MISSED'}]; "
            f"load average {os.getloadavg()[0]:.1f}"
        )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=100_000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    for name, (root, asf, pattern) in SETS.items():
        if not root.exists():
            print(f"{name}: skipped, {root} not present", file=sys.stderr)
            continue
        measure(name, root, asf, pattern, args.frames, args.seed)
    return 0


if __name__ == "__main__":
    sys.exit(main())
