"""The literature's quality figures of default 60-s walks, per locomotion set and seed (issue 21).

Run: nice -n 10 python benchmarks/quality_table.py [--datasets walk,walker_fwd3,…]
     [--seeds 0-4] [--frames 7200] [--mirror] [--cleanup off,all] [--work /tmp/quality_table]
     [--transition blend|inertialize|foot_blend]

Per dataset the stages run in-process with the defaults (convert, segment L=30 Nb=10,
joint-angle distances, graph with the automatic threshold; cached in ``--work``), then per seed a
walk of ``--frames`` frames is planned and assembled, with the footskate cleanup off and on (the
same walk), and judged by the functions ``mgpipe metrics`` uses (``evaluate.standard``,
``metrics.motion_metrics``) against the dataset's plain clips (never their mirrors). Columns:

  skating      GMD skating ratio of the output | of the median source clip
  skate        PhysDiff skate (mm per 20-fps frame) of the output | median source clip
  pen, float   PhysDiff penetrate and float (mm), output | pooled sources
  FD           Fréchet ratio (output vs sources / half vs half), P, R: precision, recall (k = 3)
  step, acc    largest root step and 99.9th-percentile joint acceleration / the sources' largest
               (over each clip's pieces between capture glitches, ``standard.glitch_free``)
  blend        share of output frames in a blend window; tr/min: transitions per minute
  s            seconds for the walk, its cleanup and its figures

Each dataset's header line gives the graph (segments, threshold, its quantile, SCC share, edges)
and the time to build it; a ``mean`` row per cleanup follows the seeds. Sets not present are
skipped with the reason.
"""

from __future__ import annotations

import argparse
import glob
import os
import sys
import time
from pathlib import Path

import numpy as np

from mgpipe.evaluate.metrics import motion_metrics
from mgpipe.evaluate.standard import glitch_free, standard_metrics
from mgpipe.graph.build import build_graph
from mgpipe.graph.distance import write_distances
from mgpipe.graph.distances_file import open_distances
from mgpipe.graph.graph_file import write_graph
from mgpipe.graph.segments import Segments, read_segments, write_segments
from mgpipe.io.store import convert
from mgpipe.motion.blend import DEFAULT_TRANSITION, TRANSITIONS
from mgpipe.motion.kinematics import forward_kinematics
from mgpipe.synth.footskate import cleanup_params
from mgpipe.synth.synthesis import assemble, clean_synthesis, plan_walk
from mgpipe.synth.walkgraph import load_graph

REPO = Path(__file__).resolve().parents[1]
DATA = REPO.parent / "shared" / "data"
CMU = DATA / "cmu_multi_subject"
# name → (folder, asf, AMC globs). CMU subjects: the clips its SOURCES.md shows walking or running
# (a root path of metres with most of it displacement, or the CMU index's word).
DATASETS = {
    "walk": (REPO / "data/walk", "16.asf", ["*.amc"]),
    "walker_fwd3": (DATA / "walker_fwd3", "walker.ASF", ["*.AMC"]),
    "walker_back_side": (DATA / "walker_back_side", "walker.ASF", ["*.AMC"]),
    "cmu02": (CMU / "02", "02.asf", ["02_0[123].amc"]),  # walk, walk, run/jog; rest in place
    "cmu07": (CMU / "07", "07-walk.asf", ["*.amc"]),  # one walk
    "cmu09": (CMU / "09", "09.asf", ["*.amc"]),  # 11 short straight runs and the long 09_12
    "cmu35": (CMU / "35", "35.asf", ["*.amc"]),  # one walk
    "cmu127": (CMU / "127", "127.asf", ["127_0[3-9].amc", "127_[1-3]?.amc"]),  # runs, walks
}
DEFAULT = "walk,walker_fwd3,walker_back_side,cmu02,cmu07,cmu09,cmu35,cmu127"
EXTRA = {"cmu03": (CMU / "03", "03.asf", ["*.amc"])}  # uneven terrain: one ground is wrong there
DATASETS.update(EXTRA)
LENGTH, BLEND = 30, 10


def amc_files(name: str) -> tuple[Path, list[str]]:
    root, asf, patterns = DATASETS[name]
    return root / asf, sorted({f for p in patterns for f in glob.glob(str(root / p))})


def build(name: str, work: Path, mirror: bool) -> tuple[Segments, object, dict, float]:
    """(segments, graph, graph summary, seconds to build) of one dataset, cached in ``work``."""
    t0 = time.perf_counter()
    asf, amcs = amc_files(name)
    out = work / (name + ("_mirror" if mirror else ""))
    (out / "clips").mkdir(parents=True, exist_ok=True)
    clips = []
    for a in amcs:
        h = out / "clips" / (Path(a).stem + ".h5")
        if not h.exists():
            convert(asf, a, h)
        clips.append(h)
    seg_path = out / "segments.h5"
    if not seg_path.exists():
        write_segments(seg_path, clips, LENGTH, BLEND, mirror=mirror)
    seg = read_segments(seg_path)
    if not (out / "distances.h5").exists():
        write_distances(out / "distances.h5", seg, "joint_angle", None, progress=False)
    g_path = out / "graph.graphml"
    with open_distances(out / "distances.h5") as df:
        dist = df.distances[()]
    r = build_graph(dist, seg, threshold="auto")
    if not g_path.exists():
        write_graph(g_path, r, seg, segments_fingerprint=seg.fingerprint)
    return seg, load_graph(g_path, seg), r.summary, time.perf_counter() - t0


def plain_sources(seg: Segments) -> list[tuple[str, np.ndarray]]:
    """(name, positions) of every plain (not mirrored) clip in the segments file."""
    off = seg.clip_offset
    mirrored = seg.clip_mirrored if seg.clip_mirrored.size else np.zeros(len(seg.clip_names), bool)
    return [
        (n, seg.positions[off[c] : off[c + 1]])
        for c, n in enumerate(seg.clip_names)
        if not mirrored[c]
    ]


def seam_reference(seg: Segments, sources: list[tuple[str, np.ndarray]]) -> dict[str, float]:
    """The sources' largest root step and acc p99.9, over the glitch-free pieces of each clip
    (``standard.glitch_free``: CMU 09_10's jump from the origin is no motion to compare with)."""
    mpu = seg.meters_per_unit
    pieces = [q / mpu for _, p in sources for q in glitch_free(p * mpu, seg.fps) if len(q) > 2]
    per = [motion_metrics(q, seg.rig.names, seg.fps, mpu) for q in pieces]
    return {k: max(m[k] for m in per) for k in ("root_step_max", "accel_p999")}


def parse_seeds(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        out += list(range(int(a), int(b or a) + 1))
    return out


HEAD = (
    f"{'seed':>5}{'cleanup':>8}{'skating':>13}{'skate mm':>13}{'pen mm':>11}{'float mm':>12}"
    f"{'FD':>6}{'P':>6}{'R':>6}{'step':>6}{'acc':>6}{'blend':>7}{'tr/min':>7}{'s':>6}"
)


def row(label: str, cleanup: str, f: dict) -> str:
    return (
        f"{label:>5}{cleanup:>8}{f['sk']:>7.3f}|{f['sk_src']:<5.3f}{f['skate']:>7.1f}|"
        f"{f['skate_src']:<5.1f}{f['pen']:>5.1f}|{f['pen_src']:<5.1f}{f['float']:>6.1f}|"
        f"{f['float_src']:<5.1f}{f['fd']:>6.2f}{f['p']:>6.2f}{f['r']:>6.2f}{f['step']:>6.2f}"
        f"{f['acc']:>6.2f}{f['blend']:>7.1%}{f['trpm']:>7.1f}{f['time']:>6.1f}"
    )


def figures(seg: Segments, synth, sources, src_max: dict) -> dict:
    """One walk's row: the standard figures and the seam ratios."""
    t, q = synth.root_translation, synth.local_rotations
    pos = forward_kinematics(seg.rig, t, q, rotations=False)[0]
    m = motion_metrics(pos, seg.rig.names, seg.fps, seg.meters_per_unit)
    s = standard_metrics(pos, sources, seg.rig.names, seg.rig.parents, seg.fps, seg.meters_per_unit)
    o, med, pool = s["output"], s["sources_median"], s["sources_pooled"]
    w = synth.walk
    used = w.output_start < w.n_frames
    minutes = w.n_frames / seg.fps / 60
    return {
        "sk": o["skating_ratio"],
        "sk_src": med["skating_ratio"],
        "skate": o["skate_mm"],
        "skate_src": med["skate_mm"],
        "pen": o["penetrate_mm"],
        "pen_src": pool["penetrate_mm"],
        "float": o["float_mm"],
        "float_src": pool["float_mm"],
        "fd": o["frechet_ratio"],
        "p": o["precision"],
        "r": o["recall"],
        "step": m["root_step_max"] / src_max["root_step_max"],
        "acc": m["accel_p999"] / src_max["accel_p999"],
        "blend": float(synth.blended.mean()),
        "trpm": float(w.transition[used].sum()) / minutes,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--datasets", default=DEFAULT, help=f"any of {','.join(DATASETS)}")
    ap.add_argument("--seeds", default="0-4", help="e.g. 0-4 or 0,3")
    ap.add_argument("--frames", type=int, default=7200, help="frames per walk (7200: 60 s)")
    ap.add_argument("--cleanup", default="off,all", help="footskate cleanup scopes (off, all)")
    ap.add_argument("--mirror", action="store_true", help="segments with segment.mirror")
    ap.add_argument("--work", default="/tmp/quality_table", help="cache of the built stages")
    ap.add_argument(
        "--transition", default=DEFAULT_TRANSITION, help=f"any of {', '.join(TRANSITIONS)}"
    )
    args = ap.parse_args()
    seeds = parse_seeds(args.seeds)
    work = Path(args.work)
    for name in args.datasets.split(","):
        if name not in DATASETS:
            print(f"{name}: skipped, not a known set ({', '.join(DATASETS)})")
            continue
        asf, amcs = amc_files(name)
        if not asf.exists() or not amcs:
            print(f"{name}: skipped, {asf.parent} is not present (../shared/data is needed)")
            continue
        try:
            seg, graph, g, took = build(name, work, args.mirror)
        except Exception as err:  # a set too small for a graph: say so, go on
            print(f"{name}: skipped, no graph: {err}")
            continue
        sources = plain_sources(seg)
        src_max = seam_reference(seg, sources)
        print(
            f"\n{name}{' (mirror)' if args.mirror else ''}: {len(sources)} clips, {g['segments']} "
            f"segments, threshold {g['threshold']:.2f} (quantile {g['threshold_quantile']:.2%}, "
            f"{g['threshold_rule']}), SCC {g['scc_fraction']:.0%}, {g['transitions']} "
            f"transitions ({g['transitions'] / max(g['nodes'], 1):.1f}/segment), "
            f"built in {took:.0f} s",
            flush=True,
        )
        print(HEAD, flush=True)
        rows: dict[str, list[dict]] = {c: [] for c in args.cleanup.split(",")}
        for seed in seeds:
            walk = plan_walk(graph, seg, args.frames, seed)
            base = assemble(seg, walk, transition=args.transition)
            for c in rows:
                t0 = time.perf_counter()
                synth = base if c == "off" else clean_synthesis(seg, base, cleanup_params(c))
                f = figures(seg, synth, sources, src_max)
                f["time"] = time.perf_counter() - t0
                rows[c].append(f)
                print(row(str(seed), c, f), flush=True)
        for c, fs in rows.items():
            mean = {k: float(np.mean([f[k] for f in fs])) for k in fs[0]}
            print(row("mean", c, mean), flush=True)
    print(f"\nload average {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
