"""Root motion across transitions: how different the two sides' root velocities are, and whether
that is what makes a blend's root step overshoot (issue 21, investigation d).

Run: nice -n 10 python benchmarks/transition_root.py [--datasets walk,walker_back_side,cmu09]
     [--seeds 0-4] [--frames 7200] [--work /tmp/quality_table]

Uses the graphs ``quality_table.py`` builds (defaults; cached in ``--work``). Velocities are the
root's horizontal displacement per frame over a blend window (i's last Nb frames, j's first Nb),
rotated into the root's facing frame at the window's first frame (the alignment matches facings
there, so these are the vectors the blend mixes), in m/s.

- edges: over every transition edge of the graph, |Δ speed| and |Δ velocity| between the sides;
- walks: per transition taken, the largest output root step over the blend window (and the
  step into it) against the largest source step of the two sides: the overshoot, its rank
  correlation with |Δ velocity|, and the share of blends stepping past the sources' largest step.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from quality_table import build, parse_seeds, plain_sources, seam_reference
from scipy.stats import spearmanr

from mgpipe.motion.blend import root_global
from mgpipe.motion.rotations import root_facing
from mgpipe.synth.synthesis import assemble, plan_walk


def window_velocity(seg, rows: np.ndarray) -> np.ndarray:
    """(n, 2) mean horizontal root velocity (m/s) over each row window (n, Nb) in the facing
    frame of its first row (forward = +z, left = +x)."""
    p = seg.positions[:, 0, :] * seg.meters_per_unit
    v = (p[rows[:, -1]] - p[rows[:, 0]])[:, [0, 2]] * seg.fps / (rows.shape[1] - 1)
    th = root_facing(root_global(seg.local_rotations[rows[:, 0], 0], seg.rig.axes[0]))
    c, s = np.cos(th), np.sin(th)
    return np.stack([c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1]], axis=1)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--datasets", default="walk,walker_back_side,cmu09")
    ap.add_argument("--seeds", default="0-4")
    ap.add_argument("--frames", type=int, default=7200)
    ap.add_argument("--work", default="/tmp/quality_table")
    ap.add_argument("--mirror", action="store_true", help="graphs with segment.mirror")
    args = ap.parse_args()
    for name in args.datasets.split(","):
        seg, graph, summary, _ = build(name, Path(args.work), args.mirror)
        nb, mpu = seg.blend, seg.meters_per_unit
        k = np.arange(nb)
        last = (seg.seg_row_stop - nb)[:, None] + k
        first = seg.seg_row_start[:, None] + k
        v_end, v_start = window_velocity(seg, last), window_velocity(seg, first)
        nat = seg.natural_next()
        src = np.concatenate([np.full(graph.targets[n].size, n) for n in graph.nodes])
        dst = np.concatenate([graph.targets[n] for n in graph.nodes])
        tr = dst != nat[src]
        dv = np.linalg.norm(v_end[src[tr]] - v_start[dst[tr]], axis=1)
        ds = np.abs(
            np.linalg.norm(v_end[src[tr]], axis=1) - np.linalg.norm(v_start[dst[tr]], axis=1)
        )
        speeds = np.linalg.norm(np.concatenate([v_end, v_start]), axis=1)
        print(
            f"\n{name}{' (mirror)' if args.mirror else ''}: {tr.sum()} transition edges; "
            "source root speed median "
            f"{np.median(speeds):.2f} m/s; |Δ speed| median {np.median(ds):.2f}, p90 "
            f"{np.percentile(ds, 90):.2f}, max {ds.max():.2f} m/s; |Δ velocity| median "
            f"{np.median(dv):.2f}, p90 {np.percentile(dv, 90):.2f}, max {dv.max():.2f} m/s"
        )
        ref = seam_reference(seg, plain_sources(seg))["root_step_max"]
        rows = []
        for seed in parse_seeds(args.seeds):
            walk = plan_walk(graph, seg, args.frames, seed)
            synth = assemble(seg, walk)
            step = np.linalg.norm(np.diff(synth.root_translation[:, [0, 2]], axis=0), axis=1) * mpu
            for s in np.flatnonzero(walk.transition):
                o = int(walk.output_start[s])
                if s == 0 or o < 1 or o + nb >= args.frames:
                    continue
                i, j = int(walk.nodes[s - 1]), int(walk.nodes[s])
                blend_step = step[o - 1 : o + nb].max()
                p = seg.positions[:, 0, :][:, [0, 2]] * mpu
                side = max(
                    np.linalg.norm(np.diff(p[last[i]], axis=0), axis=1).max(),
                    np.linalg.norm(np.diff(p[first[j]], axis=0), axis=1).max(),
                )
                rows.append(
                    (
                        np.linalg.norm(v_end[i] - v_start[j]),
                        abs(np.linalg.norm(v_end[i]) - np.linalg.norm(v_start[j])),
                        blend_step,
                        side,
                    )
                )
        r = np.array(rows)
        over = r[:, 2] - r[:, 3]
        rho_v = spearmanr(r[:, 0], over).statistic
        rho_s = spearmanr(r[:, 1], over).statistic
        past = r[:, 2] > ref
        hi = r[:, 0] > np.percentile(r[:, 0], 90)
        # the blend mixes two root paths that drift apart at Δv: the extra step is about
        # max(Δw) · |Δv| · (Nb − 1) / 2 / fps, max(Δw) = π / (2 (Nb − 1)) for the report's weights
        theory = np.pi / (2 * (nb - 1)) * (nb - 1) / 2 / seg.fps * 1000  # mm per m/s
        slope = float(np.sum(r[:, 0] * over) / np.sum(r[:, 0] ** 2)) * 1000
        print(f"  overshoot per m/s of |Δv|: fit {slope:.2f} mm/frame, blend theory {theory:.2f}")
        print(
            f"  walks: {len(r)} blends; overshoot (blend max step − sides' max) median "
            f"{np.median(over) * 1000:.2f} mm/frame, p90 {np.percentile(over, 90) * 1000:.2f}, "
            f"max {over.max() * 1000:.2f}; Spearman with |Δv| {rho_v:.2f}, with |Δ speed| "
            f"{rho_s:.2f}; blends past the sources' largest step ({ref * 1000:.1f} mm): "
            f"{past.sum()} ({past.mean():.1%}), their |Δv| median "
            f"{np.median(r[past, 0]) if past.any() else float('nan'):.2f} vs "
            f"{np.median(r[~past, 0]):.2f} m/s for the rest; top-decile |Δv| (> "
            f"{np.percentile(r[:, 0], 90):.2f} m/s) blends: overshoot median "
            f"{np.median(over[hi]) * 1000:.2f} vs {np.median(over[~hi]) * 1000:.2f} mm/frame"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
