"""Where the planted skating left after footskate cleanup comes from, per frame class.

Run: python benchmarks/footskate_residual.py [--datasets cmu02,cmu07,…] [--seeds 0,1]
     [--frames 7200] [--limits sources|asf|none] [--knee-sigma 2] [--max-lower 0.06] [--work DIR]

Per dataset and seed the walk is synthesised and cleaned (scope "all") as ``footskate_table.py``
does, written as AMC + path.tsv and judged by ``metrics.evaluate`` (``ratio`` = its
skating_planted / median source clip; ``check`` = the same recomputed here). The numerator of
``skating_planted`` (the heel and toe points' horizontal speeds summed over the frames the metric
labels planted) is split by cause; each column gives the class's share of it and its part of the
ratio (the parts add up to the ratio):

  unpinned/foot   the metric's label is planted but the cleanup's (tidied) label is not, and the
                  foot is in no contact interval of the cleanup (label mismatch)
  unpinned/other  … the cleanup pins the foot's other point (a phase boundary differs)
  edge/interval   the point is pinned, but a neighbour frame of the central difference is not and
                  the foot's contact starts or ends there (ease-in / ease-out)
  edge/phase      … the foot's contact goes on (heel ↔ toe hand-over: the point is released or
                  caught mid-interval)
  miss/reach      pinned at t−1…t+1, the point ended > 1 mm from its pin, and the ankle needed
                  more root lowering than it got (the cap, ``--max-lower``)
  miss/ankle      … the lowering covered it and the ankle missed (hip limits, knee easing and
                  its smoothing)
  miss/foot       … the ankle is within 1 mm and the toe missed (the foot's dofs and limits)
  held            pinned at t−1…t+1 and within 1 mm of its pin (what is left is sub-millimetre)

What-ifs: ``--limits asf`` holds the legs to the ASF limits (widened per frame only),
``--limits none`` removes them, ``--knee-sigma 0`` turns the knee smoothing off, a large
``--max-lower`` lets the root drop as far as needed.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from footskate_table import REPO, build  # noqa: E402

from mgpipe.evaluate.metrics import evaluate, path_contacts  # noqa: E402
from mgpipe.graph.segments import read_segments  # noqa: E402
from mgpipe.io.amc import parse_amc  # noqa: E402
from mgpipe.io.asf import parse_asf  # noqa: E402
from mgpipe.io.pathtable import read_path
from mgpipe.motion.contacts import contact_points  # noqa: E402
from mgpipe.motion.ik import chain_pose, dof_limits, find_legs, leg_reach  # noqa: E402
from mgpipe.motion.kinematics import motion_positions  # noqa: E402
from mgpipe.motion.rotations import quat_to_matrix  # noqa: E402
from mgpipe.synth.assembly import assemble
from mgpipe.synth.footskate import (
    KNEE_SIGMA,
    MAX_LOWER_M,
    CleanupParams,
    cleanup_bounds,
    in_scope,
    plan_contacts,
    walk_labels,
)
from mgpipe.synth.synthesis import clean_synthesis
from mgpipe.synth.walk import plan_walk
from mgpipe.synth.walkgraph import load_graph
from mgpipe.synth.writer import write_outputs

CLASSES = (
    "unpinned/foot",
    "unpinned/other",
    "edge/interval",
    "edge/phase",
    "miss/reach",
    "miss/ankle",
    "miss/foot",
    "held",
)
MISS_M = 0.001


def plans_and_need(rig, seg, synth, labels, floor):
    """Per leg the cleanup's FootPlan (as ``footskate.cleanup`` makes it) and the root lowering
    each frame needs (ASF units, before the cap)."""
    legs = find_legs(rig)
    ease = int(round(0.1 * seg.fps))
    n = synth.local_rotations.shape[0]
    need = np.zeros(n)
    plans = []
    for f, leg in enumerate(legs):
        heel, toe = in_scope(labels[:, f, 0], labels[:, f, 1], None, ease)
        joints = sorted(set(leg.chain) | {leg.femur, leg.tibia, leg.foot})
        m = {j: quat_to_matrix(synth.local_rotations[:, j]) for j in joints}
        pose = chain_pose(rig, leg, synth.root_translation, m)
        plan = plan_contacts(pose["p_ankle"], pose["p_ball"], heel, toe, ease, np.inf, floor)
        k = np.flatnonzero(plan.contact)
        w = plan.ankle[k] - pose["p_hip"][k]
        reach = leg_reach(rig, leg, m[leg.tibia][k])
        flat = np.hypot(w[:, 0], w[:, 2])
        drop = -w[:, 1] - np.sqrt(np.maximum(reach**2 - flat**2, 0.0))
        drop = np.where(flat < reach, drop, np.inf)  # out of reach even straight below the hip
        need[k] = np.maximum(need[k], drop)
        plans.append(plan)
    return plans, need


def decompose(name: str, seed: int, frames: int, work: Path, opts: argparse.Namespace) -> dict:
    seg_path, g_path, asf, amcs = build(name, work, False)
    seg = read_segments(seg_path)
    graph = load_graph(g_path, seg)
    rig = seg.rig
    limits, floor = cleanup_bounds(seg)  # as mgpipe synthesize does ("sources")
    if opts.limits == "asf":
        limits = dof_limits(seg.skeleton, rig)
    elif opts.limits == "none":
        limits = [np.tile([-np.inf, np.inf], (len(lim), 1)) for lim in limits]
    idx = contact_points(rig.names, rig.parents)
    walk = plan_walk(graph, seg, frames, seed)
    synth = assemble(seg, walk)
    labels = walk_labels(seg, walk)
    params = CleanupParams(scope="all", max_lower=opts.max_lower, knee_sigma=opts.knee_sigma)
    s2 = clean_synthesis(seg, synth, params, limits=limits)
    rep = s2.cleanup
    d = work / name / f"resid_{seed}"
    d.mkdir(parents=True, exist_ok=True)
    write_outputs(d / "out.amc", seg, s2, path_tsv=d / "path.tsv")
    r = evaluate(d / "out.amc", asf, amcs, path=d / "path.tsv", fps=seg.fps)
    skel = parse_asf(asf)
    mpu = skel.meters_per_unit
    from mgpipe.motion.contacts import clip_contacts

    src_lab = {}
    for a in amcs:
        pos = motion_positions(skel, parse_amc(a, skel), rig)
        src_lab[Path(a).stem] = clip_contacts(pos, rig.names, rig.parents, seg.fps, mpu)
    n = s2.local_rotations.shape[0]
    met = path_contacts(read_path(d / "path.tsv"), src_lab, n, seg.fps)  # (N,2,2)
    pos = motion_positions(skel, parse_amc(d / "out.amc", skel), rig)
    pts = pos[:, idx.reshape(-1)].reshape(n, 2, 2, 3)  # ASF units
    v = (pts[2:] - pts[:-2]) * (0.5 * seg.fps) * mpu
    speed = np.zeros((n, 2, 2))
    speed[1:-1] = np.hypot(v[..., 0], v[..., 2])
    plans, need = plans_and_need(rig, seg, synth, labels, floor)
    lowered = rep.root_lowered if rep.root_lowered is not None else np.zeros(n)
    short = need - lowered > 1e-3 / mpu  # the lowering fell short of what the ankle needed
    cls = np.full((n, 2, 2), -1)
    interior = np.zeros(n, dtype=bool)
    interior[1:-1] = True
    for f, plan in enumerate(plans):
        contact = plan.contact
        for p, tgt in ((0, plan.ankle), (1, plan.ball)):
            on = met[:, f, p] & interior
            pin = plan.pinned[:, p]  # (N,) this point pinned
            miss = np.linalg.norm(pts[:, f, p] - tgt, axis=-1) * mpu
            miss_a = np.linalg.norm(pts[:, f, 0] - plan.ankle, axis=-1) * mpu
            ankle_off = np.maximum(np.roll(miss_a, 1), np.roll(miss_a, -1)) > MISS_M
            prev = np.roll(pin, 1)
            nxt = np.roll(pin, -1)
            three = pin & prev & nxt
            cprev, cnext = np.roll(contact, 1), np.roll(contact, -1)
            missed = three & (np.maximum(np.roll(miss, 1), np.roll(miss, -1)) > MISS_M)
            c = np.select(
                [
                    ~pin & ~contact,
                    ~pin,
                    pin & ~three & ~(cprev & cnext),
                    pin & ~three,
                    missed & (short | np.roll(short, 1) | np.roll(short, -1)),
                    missed & ankle_off,
                    missed,
                ],
                [0, 1, 2, 3, 4, 5, 6],
                7,
            )
            cls[:, f, p] = np.where(on, c, -1)
    total = speed[cls >= 0].sum()
    count = int((cls >= 0).sum())
    mean = total / max(count, 1)
    srcs = [s["skating_planted"] for s in r["sources"] if np.isfinite(s["skating_planted"])]
    med = float(np.median(srcs))
    out = {
        "name": name,
        "seed": seed,
        "ratio": r["ratios_median"]["skating_planted"],
        "ratio_check": mean / med,
        "frames": count,
        "median": med,
        "lowered_max_cm": float(lowered.max() * mpu * 100),
        "cap_hit_frames": int((short & (need < np.inf)).sum()),
        "beyond_frames": int(np.isinf(need).sum()),
    }
    for k, label in enumerate(CLASSES):
        sel = cls == k
        part = speed[sel].sum() / count / med
        mean_speed = float(speed[sel].mean()) if sel.any() else 0.0
        out[label] = (float(speed[sel].sum() / total), int(sel.sum()), part, mean_speed)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--datasets", default="cmu02,cmu07,cmu35,cmu09")
    ap.add_argument("--seeds", default="0,1")
    ap.add_argument("--frames", type=int, default=7200)
    ap.add_argument("--limits", choices=("sources", "asf", "none"), default="sources")
    ap.add_argument("--knee-sigma", type=float, default=KNEE_SIGMA)
    ap.add_argument("--max-lower", type=float, default=MAX_LOWER_M, help="metres")
    ap.add_argument("--work", default=str(REPO / "results" / "footskate_table"))
    args = ap.parse_args()
    head = f"{'dataset':9s}{'seed':>5s}{'ratio':>7s}{'check':>7s}"
    print(head + "".join(f"{c:>16s}" for c in CLASSES), flush=True)
    for name in args.datasets.split(","):
        for seed in (int(s) for s in args.seeds.split(",")):
            o = decompose(name, seed, args.frames, Path(args.work), args)
            row = f"{name:9s}{seed:>5d}{o['ratio']:>7.2f}{o['ratio_check']:>7.2f}"
            row += "".join(f"{o[c][0]:>7.0%} {o[c][2]:>4.2f} " + " " * 3 for c in CLASSES)
            print(row, flush=True)
            print(
                f"{'':14s}planted frames {o['frames']}, shares/ratio parts; lowered max "
                f"{o['lowered_max_cm']:.1f} cm (cap {args.max_lower * 100:.0f}), frames short of "
                f"the need {o['cap_hit_frames']}, beyond reach {o['beyond_frames']}; counts "
                + ", ".join(f"{c} {o[c][1]} ({o[c][3]:.2f} m/s)" for c in CLASSES)
                + f"; median source {o['median']:.3f} m/s",
                flush=True,
            )
    print(f"load average {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
