"""Before/after footskate cleanup, per dataset and seed, measured with ``mgpipe metrics``.

Run: python benchmarks/footskate_table.py [--datasets walk,walker_fwd3,…] [--seeds 0,1,2,3,4]
     [--frames 7200] [--variants off,seams,all] [--contact-aware off,on]
     [--transitions blend,inertialize] [--asf-limits] [--work DIR]

For each dataset the pipeline's stages run through the library (convert, segment, distances,
graph; cached in ``--work``), then per seed and variant a walk of ``--frames`` frames is
synthesised, cleaned (``off``: no cleanup; ``seams``/``all``: the cleanup's scope), written as AMC +
path.tsv, and judged by ``metrics.evaluate`` (what ``mgpipe metrics`` prints) against all the
dataset's clips. Columns (ratios: output / sources):

  skate/med     old contact rule (metrics ``skating``), output / median source clip
  planted/med   shared contact labels (metrics ``skating_planted``), output / median source clip
  acc999        99.9th-percentile joint acceleration / the largest over the sources
  step          largest root step / the largest over the sources
  knee          largest knee-angle speed (tibia dof) / the largest over the sources
  ground cm     lowest planted point of the output minus the sources' lowest planted point
  changed       share of output frames the cleanup rewrote; time s: the cleanup's (and its bounds')
  blended       share of output frames in a transition window (blend or inertialization)

Targets (issue 12): planted/med ≤ 0.5, acc999 ≤ 1.2, step ≤ 1.2, knee ≤ 1.0, ground ≥ 0.
Needs ../shared/data for all but ``walk`` (the embedded data/walk).
"""

from __future__ import annotations

import argparse
import glob
import os
import sys
import time
from pathlib import Path

import numpy as np

from mgpipe.evaluate.metrics import evaluate, path_contacts
from mgpipe.graph.build import build_graph
from mgpipe.graph.distance import write_distances
from mgpipe.graph.distances_file import open_distances
from mgpipe.graph.graph_file import write_graph
from mgpipe.graph.segments import read_segments, write_segments
from mgpipe.io.amc import parse_amc
from mgpipe.io.asf import parse_asf
from mgpipe.io.pathtable import read_path
from mgpipe.io.store import convert
from mgpipe.motion.contacts import ContactPenalty, window_labels
from mgpipe.motion.ik import dof_limits, find_legs
from mgpipe.motion.kinematics import Rig, motion_positions
from mgpipe.synth.assembly import assemble
from mgpipe.synth.footskate import CleanupParams
from mgpipe.synth.synthesis import clean_synthesis
from mgpipe.synth.walk import plan_walk
from mgpipe.synth.walkgraph import load_graph
from mgpipe.synth.writer import write_outputs

REPO = Path(__file__).resolve().parents[1]
DATA = REPO.parent / "shared" / "data"
CMU = DATA / "cmu_multi_subject"
# the shared locomotion sets: CMU subjects of cmu_multi_subject that walk or run
DATASETS = {
    "walk": (REPO / "data/walk", "16.asf", "*.amc"),
    "walker_fwd3": (DATA / "walker_fwd3", "walker.ASF", "*.AMC"),
    "walker_back_side": (DATA / "walker_back_side", "walker.ASF", "*.AMC"),
    "cmu02": (CMU / "02", "02.asf", "02_0[123].amc"),  # walk, walk, run/jog
    "cmu03": (CMU / "03", "03.asf", "*.amc"),  # walks on uneven terrain
    "cmu07": (CMU / "07", "07-walk.asf", "*.amc"),  # walk
    "cmu09": (CMU / "09", "09.asf", "*.amc"),  # runs
    "cmu35": (CMU / "35", "35.asf", "*.amc"),  # walk
    "cmu127": (CMU / "127", "127.asf", "*.amc"),  # runs and walks with turns
}


def build(name: str, work: Path, contact_aware: bool) -> tuple[Path, Path, Path, list[str]]:
    """(segments.h5, graph.graphml, asf, AMC sources) of one dataset, cached under ``work``."""
    root, asf, pattern = DATASETS[name]
    amcs = sorted(glob.glob(str(root / pattern)))
    out = work / name
    (out / "clips").mkdir(parents=True, exist_ok=True)
    clips = []
    for a in amcs:
        h = out / "clips" / (Path(a).stem + ".h5")
        if not h.exists():
            convert(root / asf, a, h)
        clips.append(h)
    seg_path = out / "segments.h5"
    if not seg_path.exists():
        write_segments(seg_path, clips, 30, 10)
    seg = read_segments(seg_path)
    if not (out / "distances.h5").exists():
        write_distances(out / "distances.h5", seg, "joint_angle", None)
    g_path = out / f"graph{'_contact' if contact_aware else ''}.graphml"
    if not g_path.exists():
        with open_distances(out / "distances.h5") as df:
            dist = df.distances[()]
        if contact_aware:
            from mgpipe.motion.contacts import CONTACT_PENALTY

            first, last = window_labels(seg.contacts, seg.seg_row_start, seg.seg_row_stop, 10)
            dist = ContactPenalty(dist, first, last, CONTACT_PENALTY)
        r = build_graph(dist, seg, threshold="auto")
        write_graph(g_path, r, seg, segments_fingerprint=seg.fingerprint)
    return seg_path, g_path, root / asf, amcs


def knee_and_ground(amc: Path, asf: Path, labels: np.ndarray | None) -> tuple[float, float]:
    """Largest knee-angle speed (deg/s; tibia's first dof) and lowest planted point (m)."""
    skel = parse_asf(asf)
    rig = Rig.from_skeleton(skel)
    m = parse_amc(amc, skel)
    legs = find_legs(rig) or []
    speed = 0.0
    cols = m.column_index
    for leg in legs:
        name = rig.names[leg.tibia]
        c = cols[(name, "r" + rig.rot_dofs[leg.tibia][0])]
        speed = max(speed, float(np.abs(np.diff(m.channels[:, c])).max()) * 120.0)
    if m.angle_unit == "rad":
        speed = float(np.degrees(speed))
    low = float("nan")
    if labels is not None and labels.any() and legs:
        from mgpipe.motion.contacts import contact_points

        pos = motion_positions(skel, m, rig) * skel.meters_per_unit
        idx = contact_points(rig.names, rig.parents).reshape(-1)
        low = float(pos[:, idx, 1][labels.reshape(len(pos), -1)].min())
    return speed, low


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--datasets", default=",".join(DATASETS))
    ap.add_argument("--seeds", default="0,1,2,3,4")
    ap.add_argument("--frames", type=int, default=7200)
    ap.add_argument("--variants", default="off,seams,all")
    ap.add_argument("--contact-aware", default="off")
    ap.add_argument(
        "--asf-limits",
        action="store_true",
        help="hold the legs to the ASF limits (widened per frame) instead of the sources' range",
    )
    ap.add_argument("--transitions", default="blend", help="blend, inertialize or both")
    ap.add_argument("--work", default=str(REPO / "results" / "footskate_table"))
    args = ap.parse_args()
    work = Path(args.work)
    seeds = [int(s) for s in args.seeds.split(",")]
    print(
        f"{'dataset':17s}{'graph':>8s}{'seed':>5s}{'trans':>7s}{'cleanup':>8s}{'skate/med':>10s}"
        f"{'planted/med':>12s}{'acc999':>8s}{'step':>6s}{'knee':>6s}{'ground cm':>10s}"
        f"{'changed':>9s}{'blended':>9s}{'time s':>8s}",
        flush=True,
    )
    for name in args.datasets.split(","):
        root = DATASETS[name][0]
        if not root.exists():
            print(f"{name}: skipped, {root} not present")
            continue
        for ca in args.contact_aware.split(","):
            seg_path, g_path, asf, amcs = build(name, work, ca == "on")
            seg = read_segments(seg_path)
            graph = load_graph(g_path, seg)
            # the ASF limits (widened per frame), or mgpipe synthesize's (the sources' range)
            limits = dof_limits(seg.skeleton, seg.rig) if args.asf_limits else None
            src = None
            runs = [(s, t) for s in seeds for t in args.transitions.split(",")]
            for seed, tr in runs:
                walk = plan_walk(graph, seg, args.frames, seed)
                synth = assemble(seg, walk, transition=tr)
                for variant in args.variants.split(","):
                    t0 = time.perf_counter()
                    s2, frac = synth, 0.0
                    if variant != "off":
                        s2 = clean_synthesis(
                            seg, synth, CleanupParams(scope=variant), limits=limits
                        )
                        frac = s2.cleanup.changed.mean()
                    dt = time.perf_counter() - t0
                    d = work / name / f"out_{ca}_{seed}_{tr}_{variant}"
                    d.mkdir(exist_ok=True)
                    write_outputs(d / "out.amc", seg, s2, path_tsv=d / "path.tsv")
                    r = evaluate(d / "out.amc", asf, amcs, path=d / "path.tsv", fps=seg.fps)
                    if src is None:
                        src = _source_extremes(asf, amcs, r)
                    out_lab = path_contacts(
                        read_path(d / "path.tsv"), src["labels"], args.frames, seg.fps
                    )
                    knee, low = knee_and_ground(d / "out.amc", asf, out_lab)
                    o, med = r["output"], r["ratios_median"]
                    print(
                        f"{name:17s}{'contact' if ca == 'on' else 'plain':>8s}{seed:>5d}"
                        f"{tr[:5]:>7s}{variant:>8s}{med['skating']:>10.2f}{med['skating_planted']:>12.2f}"
                        f"{r['ratios']['accel_p999']:>8.2f}{r['ratios']['root_step_max']:>6.2f}"
                        f"{knee / src['knee']:>6.2f}{(low - src['ground']) * 100:>10.1f}"
                        f"{frac:>9.0%}{synth.blended.mean():>9.1%}{dt:>8.2f}",
                        flush=True,
                    )
                    _ = o
    print(f"load average {os.getloadavg()[0]:.1f}")
    return 0


def _source_extremes(asf: Path, amcs: list[str], report: dict) -> dict:
    """The sources' largest knee speed, lowest planted point and per-clip labels."""
    from mgpipe.motion.contacts import clip_contacts

    skel = parse_asf(asf)
    rig = Rig.from_skeleton(skel)
    labels, knee, ground = {}, 0.0, np.inf
    for a in amcs:
        pos = motion_positions(skel, parse_amc(a, skel), rig)
        lab = clip_contacts(pos, rig.names, rig.parents, 120.0, skel.meters_per_unit)
        labels[Path(a).stem] = lab
        k, g = knee_and_ground(Path(a), asf, lab)
        knee = max(knee, k)
        if np.isfinite(g):
            ground = min(ground, g)
    return {"labels": labels, "knee": knee, "ground": ground}


if __name__ == "__main__":
    sys.exit(main())
