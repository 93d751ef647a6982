"""A foot across a seam, before and after footskate cleanup: one PNG per dataset.

Run: python benchmarks/footskate_seam.py [--dataset walker_fwd3] [--seed 0] [--out DIR]

Synthesises 60 s (the table's cached pipeline, benchmarks/footskate_table.py), picks the blend
window with the longest planted contact running through it (the worst drag of the raw blend), and
plots that foot's toe and heel over ±0.5 s: horizontal path (top view, cm) and horizontal speed
(m/s), raw blend against cleaned, the blend window shaded.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from footskate_table import REPO, build  # noqa: E402  (benchmarks/ is on sys.path when run)
from matplotlib.figure import Figure

from mgpipe.graph.segments import read_segments
from mgpipe.motion.contacts import contact_points
from mgpipe.motion.kinematics import forward_kinematics
from mgpipe.synth.assembly import assemble
from mgpipe.synth.footskate import walk_labels
from mgpipe.synth.synthesis import clean_synthesis
from mgpipe.synth.walk import plan_walk
from mgpipe.synth.walkgraph import load_graph


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dataset", default="walker_fwd3")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--frames", type=int, default=7200)
    ap.add_argument("--out", default=str(REPO / "results" / "footskate_table"))
    args = ap.parse_args()
    work = Path(args.out)
    seg_path, g_path, _, _ = build(args.dataset, work, False)
    seg = read_segments(seg_path)
    rig, mpu, fps = seg.rig, seg.meters_per_unit, seg.fps
    walk = plan_walk(load_graph(g_path, seg), seg, args.frames, args.seed)
    raw = assemble(seg, walk)
    labels = walk_labels(seg, walk)
    idx = contact_points(rig.names, rig.parents)
    clean = clean_synthesis(seg, raw)
    pos = {
        name: forward_kinematics(rig, s.root_translation, s.local_rotations, rotations=False)[0]
        for name, s in (("raw blend", raw), ("cleaned", clean))
    }
    # the seam with the most raw drag of a foot planted all through its blend window
    nb = seg.blend
    starts = walk.output_start[walk.transition & (walk.output_start + nb < args.frames)]
    best, pick = -1.0, None
    for s0 in starts.tolist():
        for f in range(2):
            if labels[s0 : s0 + nb, f, 1].all():
                p = pos["raw blend"][s0 : s0 + nb, idx[f, 1]] * mpu
                drag = float(np.linalg.norm(p[-1, [0, 2]] - p[0, [0, 2]]))
                if drag > best:
                    best, pick = drag, (s0, f)
    if pick is None:
        print(f"{args.dataset}: no seam with a planted foot across it")
        return 0
    s0, f = pick
    lo, hi = max(s0 - int(0.5 * fps), 0), min(s0 + nb + int(0.5 * fps), args.frames)
    t = (np.arange(lo, hi) - s0) / fps
    fig = Figure(figsize=(12, 5), dpi=100, layout="constrained")
    ax_path, ax_speed = fig.subplots(1, 2)
    side = "left" if f == 0 else "right"
    styles = {"raw blend": dict(color="tab:red", lw=1.5), "cleaned": dict(color="tab:green", lw=2)}
    for name, p in pos.items():
        for k, point in enumerate(("heel", "toe")):
            xz = p[lo:hi, idx[f, k]][:, [0, 2]] * mpu * 100
            xz = xz - pos["raw blend"][s0, idx[f, 1]][[0, 2]] * mpu * 100
            ls = "-" if point == "toe" else ":"
            ax_path.plot(xz[:, 0], xz[:, 1], ls, label=f"{name}, {point}", **styles[name])
            v = np.hypot(*np.gradient(p[lo:hi, idx[f, k]][:, [0, 2]] * mpu, axis=0).T) * fps
            ax_speed.plot(t, v, ls, label=f"{name}, {point}", **styles[name])
    ax_path.set_aspect("equal", adjustable="datalim")
    ax_path.invert_yaxis()
    ax_path.set_xlabel("x (cm, from the toe at the seam)")
    ax_path.set_ylabel("z (cm)")
    ax_path.set_title(f"{side} foot, top view, ±0.5 s around the seam", fontsize=10)
    ax_path.legend(fontsize=8)
    ax_speed.axvspan(0, nb / fps, color="0.85", lw=0, label="blend window")
    ax_speed.set_xlabel("time from the seam (s)")
    ax_speed.set_ylabel("horizontal speed (m/s)")
    plant = labels[lo:hi, f, 1]
    ax_speed.fill_between(t, 0, 0.02, where=plant, color="tab:blue", alpha=0.4, label="toe planted")
    ax_speed.set_title("speed of the heel and toe points", fontsize=10)
    ax_speed.legend(fontsize=8)
    # the toe's contact run through the seam: how far each version moves it from where it lands
    run = labels[:, f, 1]
    a, b = s0, s0
    while a > 0 and run[a - 1]:
        a -= 1
    while b < len(run) and run[b]:
        b += 1
    moved = {
        name: np.linalg.norm((p[a:b, idx[f, 1]] - p[a, idx[f, 1]])[:, [0, 2]], axis=1).max()
        * mpu
        * 100
        for name, p in pos.items()
    }
    fig.suptitle(
        f"{args.dataset}, seed {args.seed}: seam at {s0 / fps:.2f} s; over its "
        f"{(b - a) / fps:.2f} s contact the planted toe moves up to "
        f"{moved['raw blend']:.1f} cm raw, {moved['cleaned']:.1f} cm cleaned",
        fontsize=11,
    )
    print(
        f"{args.dataset} seed {args.seed}: contact {(b - a) / fps:.2f} s, toe moved "
        f"{moved['raw blend']:.1f} cm raw, {moved['cleaned']:.1f} cm cleaned"
    )
    out = work / f"seam_{args.dataset}_{args.seed}.png"
    fig.savefig(out, format="png", metadata={"Software": None})
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
