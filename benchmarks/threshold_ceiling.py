"""What the automatic threshold buys, and what a ceiling from the data would give (issue 21,
investigation c; CMU 09 is the case in point).

Run: nice -n 10 python benchmarks/threshold_ceiling.py [--datasets cmu09,walk,…] [--seeds 0-1]
     [--frames 7200] [--work /tmp/quality_table]

Per dataset (graphs as ``quality_table.py`` builds them): the auto threshold, the share of all
off-diagonal pairs under it, its quantile part ``t_q`` alone (``auto_coverage`` 0), and per
segment the distance to its nearest segment of *another* clip (``d_ij`` from i's end into j's
start), and of each natural successor ``d(i, i+1)`` (the cost of the real continuation).
Ceilings ``c``: the natural successors' 90th percentile, twice it, and the median nearest
other-clip distance; each graph is built at ``t = max(t_q, min(auto, c))`` (the ceiling caps
only what the coverage search adds). For each graph: SCC share, transitions per segment, and
default walks (cleanup off): transitions per step, blended share, GMD skating ratio, precision
and recall, clips visited.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from quality_table import build, parse_seeds, plain_sources

from mgpipe.core.errors import InputError
from mgpipe.evaluate.standard import standard_metrics
from mgpipe.graph.build import build_graph, offdiagonal_sample
from mgpipe.graph.distances_file import open_distances
from mgpipe.graph.graph_file import write_graph
from mgpipe.motion.kinematics import forward_kinematics
from mgpipe.synth.synthesis import assemble, plan_walk
from mgpipe.synth.walkgraph import load_graph


def walks(seg, result, seeds, frames, sources, tmp: Path) -> str:
    """Mean walk figures over the seeds on a graph (written to ``tmp`` and read back)."""
    write_graph(tmp, result, seg, segments_fingerprint=seg.fingerprint)
    graph = load_graph(tmp, seg)
    rows = []
    for seed in seeds:
        w = plan_walk(graph, seg, frames, seed)
        s = assemble(seg, w)
        used = w.output_start < w.n_frames
        pos = forward_kinematics(seg.rig, s.root_translation, s.local_rotations, rotations=False)[0]
        m = standard_metrics(
            pos, sources, seg.rig.names, seg.rig.parents, seg.fps, seg.meters_per_unit
        )["output"]
        rows.append(
            (
                w.transition[used].sum() / used.sum(),
                s.blended.mean(),
                m["skating_ratio"],
                m["precision"],
                m["recall"],
                len({int(seg.seg_clip[n]) for n in w.nodes[used]}),
            )
        )
    r = np.mean(rows, axis=0)
    return (
        f"transitions/step {r[0]:.2f}, blended {r[1]:.0%}, skating {r[2]:.3f}, "
        f"P {r[3]:.2f}, R {r[4]:.2f}, clips visited {r[5]:.1f}"
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--datasets", default="cmu09,cmu02,walk,walker_back_side,cmu127")
    ap.add_argument("--seeds", default="0-1")
    ap.add_argument("--frames", type=int, default=7200)
    ap.add_argument("--work", default="/tmp/quality_table")
    args = ap.parse_args()
    seeds = parse_seeds(args.seeds)
    for name in args.datasets.split(","):
        seg, _, g, _ = build(name, Path(args.work), False)
        with open_distances(Path(args.work) / name / "distances.h5") as df:
            d = df.distances[()]
        sources = plain_sources(seg)
        tmp = Path(args.work) / name / "ceiling.graphml"
        vals = offdiagonal_sample(d)
        t_auto = g["threshold"]
        n = seg.n
        t_q = float(np.quantile(vals, min(0.003, 10 / max(n - 1, 1))))
        other = seg.seg_clip[:, None] != seg.seg_clip[None, :]
        near = np.where(other, d, np.inf).min(axis=1)
        nat = seg.natural_next()
        natural = d[np.flatnonzero(nat >= 0), nat[nat >= 0]]
        sizes = np.bincount(seg.seg_clip)
        long = sizes[seg.seg_clip] > 2 * np.median(sizes)  # segments of the long clips
        finite = np.isfinite(near)
        print(
            f"\n{name}: {n} segments in {len(seg.clip_names)} clips (median "
            f"{np.median(sizes):.0f} segments a clip); auto threshold {t_auto:.2f} "
            f"({g['threshold_rule']}), {np.searchsorted(vals, t_auto) / vals.size:.1%} of all "
            f"pairs under it; t_q {t_q:.2f}; natural successor d(i, i+1): median "
            f"{np.median(natural):.2f}, p90 {np.percentile(natural, 90):.2f}; nearest segment of "
            f"another clip: median {np.median(near[finite]):.2f}, p75 "
            f"{np.percentile(near[finite], 75):.2f}"
            + (
                f" (segments of long clips {np.median(near[finite & long]):.2f}, of the others "
                f"{np.median(near[finite & ~long]):.2f})"
                if long.any() and (~long).any()
                else ""
            )
        )
        for label, c in (
            ("auto", np.inf),
            ("natural p90", np.percentile(natural, 90)),
            ("2x nat p90", 2 * np.percentile(natural, 90)),
            ("other p50", np.median(near[finite])),
        ):
            t = max(t_q, min(t_auto, c))
            head = (
                f"  {label:12s} t {t:5.2f} ({np.searchsorted(vals, t) / vals.size:6.2%} of pairs): "
            )
            try:
                r = build_graph(d, seg, threshold=float(t))
            except InputError as err:
                print(head + f"no graph ({err})", flush=True)
                continue
            s = r.summary
            print(
                head + f"SCC {s['scc_fraction']:.0%}, {s['transitions'] / max(s['nodes'], 1):.1f} "
                f"transitions/segment; walks: {walks(seg, r, seeds, args.frames, sources, tmp)}",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
