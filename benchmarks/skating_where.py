"""Where the GMD skating of a default walk happens, relative to our contact labels, with the
cleanup off and on; and how far the cleanup lowers the root (evidence for issue 21, phase 2).

Run: nice -n 10 python benchmarks/skating_where.py [--datasets walk,walker_fwd3,cmu09]
     [--seed 0] [--frames 7200] [--work /tmp/quality_table]

Per (foot, 20-fps frame pair) that skates by GMD's rule (``evaluate.feet``): inside the frames
the walk's labels mark planted (what the cleanup pins), within one pair of a label's start or
end, or unlabelled; the number of fast pairs (toe base over 0.5 m/s); the share of output frames
whose root the cleanup lowered, and by how much.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from quality_table import build, plain_sources
from scipy.ndimage import uniform_filter1d

from mgpipe.evaluate import feet
from mgpipe.evaluate.standard import standard_metrics
from mgpipe.motion.kinematics import forward_kinematics
from mgpipe.synth.footskate import walk_labels
from mgpipe.synth.synthesis import assemble, clean_synthesis, plan_walk


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--datasets", default="walk,walker_fwd3,cmu09")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--frames", type=int, default=7200)
    ap.add_argument("--work", default="/tmp/quality_table")
    args = ap.parse_args()
    for name in args.datasets.split(","):
        seg, graph, _, _ = build(name, Path(args.work), False)
        rig, mpu, fps = seg.rig, seg.meters_per_unit, seg.fps
        src = plain_sources(seg)
        w = plan_walk(graph, seg, args.frames, args.seed)
        off = assemble(seg, w)
        on = clean_synthesis(seg, off)
        step = int(round(fps / feet.RATE))
        lab = walk_labels(seg, w).any(axis=2)[::step]  # a foot planted, at 20 fps
        fj = feet.foot_joints(rig.names, rig.parents)
        for tag, s in (("off", off), ("all", on)):
            pos = forward_kinematics(rig, s.root_translation, s.local_rotations, rotations=False)[0]
            ground = standard_metrics(pos, src, rig.names, rig.parents, fps, mpu)["ground_m"]
            toe = feet.resample(pos, fps, mpu)[:, fj[:, 1]]
            n = len(toe)
            speed = np.linalg.norm(np.diff(toe[..., [0, 2]], axis=0), axis=-1) * feet.RATE
            mean = uniform_filter1d(speed, feet.SKATE_WINDOW, axis=0, mode="constant")
            low = toe[..., 1] - ground < feet.CONTACT_HEIGHT_M
            skate = low[:-1] & low[1:] & (speed > 0.5) & (mean > 0.5)
            la = lab[:n]
            planted = la[:-1] | la[1:]
            switch = np.diff(la.astype(np.int8), axis=0) != 0
            edge = switch | np.roll(switch, 1, axis=0) | np.roll(switch, -1, axis=0)
            print(
                f"{name:12s} cleanup {tag}: {int(skate.sum())} skating (foot, pair)s: "
                f"{int((skate & planted).sum())} labelled, {int((skate & edge).sum())} within one "
                f"pair of a label edge, {int((skate & ~planted).sum())} unlabelled; "
                f"{int((speed > 0.5).sum())} fast pairs",
                flush=True,
            )
        dy = (on.root_translation[:, 1] - off.root_translation[:, 1]) * mpu
        print(
            f"{name:12s} the cleanup lowers the root in {np.mean(dy < -1e-4):.0%} of frames: "
            f"median {np.median(dy) * 1000:.1f} mm, 5th percentile "
            f"{np.percentile(dy, 5) * 1000:.1f} mm"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
