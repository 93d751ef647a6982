"""Our contact labels against the literature's low-and-slow rule, on every set's source clips
(issue 21, investigation a).

Run: nice -n 10 python benchmarks/contact_agreement.py [--datasets walk,cmu09,…]

Ours: ``mgpipe.motion.contacts.clip_contacts`` at the clips' 120 fps, a foot labelled where its
heel or its toe is (``toe``: the toe point alone), read at every 20-fps frame. The rule:
``evaluate.feet.low_and_slow`` — the toe base under the sources' ground + 5 cm with a horizontal
speed under 0.5 m/s (central difference at 20 fps). Per (foot, frame):

  LS          share of (foot, frame)s that are low-and-slow; labelled: share our labels mark
  missed      share of the low-and-slow ones our labels leave unmarked (neither pinned by the
              cleanup nor counted by ``skating_planted``)
  not LS      share of the labelled ones that are not low-and-slow
  frames LS   share of frames with a foot low-and-slow; LS unlabelled: of them, the share with
              no foot labelled
  own …       the same (foot figures) with each clip's own ground instead of the pooled one
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
from quality_table import DATASETS, DEFAULT, amc_files

from mgpipe.evaluate import feet
from mgpipe.evaluate.standard import glitch_free
from mgpipe.io.amc import parse_amc
from mgpipe.io.asf import parse_asf
from mgpipe.motion.contacts import clip_contacts
from mgpipe.motion.kinematics import Rig, motion_positions

FPS = 120.0
# CMU 09 split by what its clips are: eleven 1.1-s runs at 3.5 m/s, and 09_12, a 16-s walk
DATASETS["cmu09_runs"] = (DATASETS["cmu09"][0], "09.asf", ["09_0?.amc", "09_1[01].amc"])
DATASETS["cmu09_walk"] = (DATASETS["cmu09"][0], "09.asf", ["09_12.amc"])


def agreement(name: str) -> dict[str, float] | None:
    asf, amcs = amc_files(name)
    if not asf.exists() or not amcs:
        return None
    skel = parse_asf(asf)
    rig = Rig.from_skeleton(skel)
    mpu = skel.meters_per_unit
    fj = feet.foot_joints(rig.names, rig.parents)
    clips = []
    for a in amcs:
        pos = motion_positions(skel, parse_amc(a, skel), rig)
        lab = clip_contacts(pos, rig.names, rig.parents, FPS, mpu)  # (F, 2, 2)
        p20 = feet.resample(pos, FPS, mpu)
        idx = np.minimum(np.round(np.arange(len(p20)) * FPS / feet.RATE).astype(int), len(pos) - 1)
        clips.append((p20, lab[idx]))
    ground = feet.ground_height([q for p, _ in clips for q in glitch_free(p)], fj)
    ls = np.concatenate([feet.low_and_slow(p, fj, ground) for p, _ in clips])  # (F, 2)
    lab = np.concatenate([lab for _, lab in clips])
    out = {"frames": len(ls), "LS": ls.mean()}
    for kind, ours in (("foot", lab.any(axis=2)), ("toe", lab[..., 1])):
        out[f"{kind} labelled"] = ours.mean()
        out[f"{kind} missed"] = (ls & ~ours).sum() / max(ls.sum(), 1)
        out[f"{kind} not LS"] = (ours & ~ls).sum() / max(ours.sum(), 1)
    own = np.concatenate(  # the rule with each clip's own ground (floors differ by clip)
        [feet.low_and_slow(p, fj, feet.ground_height(glitch_free(p), fj)) for p, _ in clips]
    )
    ours = lab.any(axis=2)
    out["own LS"] = own.mean()
    out["own missed"] = (own & ~ours).sum() / max(own.sum(), 1)
    out["own not LS"] = (ours & ~own).sum() / max(ours.sum(), 1)
    any_ls = ls.any(axis=1)
    out["frames LS"] = any_ls.mean()
    out["LS unlabelled"] = (any_ls & ~lab.any(axis=(1, 2))).sum() / max(any_ls.sum(), 1)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--datasets",
        default=DEFAULT.replace("cmu09", "cmu09,cmu09_runs,cmu09_walk"),
        help=f"any of {','.join(DATASETS)}",
    )
    args = ap.parse_args()
    keys = [
        "LS",
        "foot labelled",
        "foot missed",
        "foot not LS",
        "toe labelled",
        "toe missed",
        "toe not LS",
        "frames LS",
        "LS unlabelled",
        "own LS",
        "own missed",
        "own not LS",
    ]
    print(f"{'dataset':18s}{'frames':>8s}" + "".join(f"{k:>14s}" for k in keys))
    for name in args.datasets.split(","):
        r = agreement(name)
        if r is None:
            print(f"{name:18s}skipped: not present")
            continue
        print(f"{name:18s}{r['frames']:>8d}" + "".join(f"{r[k]:>14.1%}" for k in keys), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
