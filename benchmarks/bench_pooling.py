"""More data per graph: each CMU subject alone, all subjects pooled on one skeleton, and each of
those mirrored — diversity of a 60 s walk, largest-SCC share, and seam/skating figures.

Run: python benchmarks/bench_pooling.py [--work DIR] [--seeds 0 1 2] [--frames 7200]
         [--target 01] [--only 09,pooled]        (needs ../shared/data/cmu_multi_subject)

Per variant: convert (pooled: ``--retarget`` onto the target subject's ASF), segment (L=30, Nb=10,
``--mirror`` for the mirrored variants), joint_angle distances, the default graph (auto
threshold), then one 7200-frame walk per seed. Figures: nodes, SCC fraction, distinct clips,
source clips (a clip and its mirror once), subjects visited (mean over seeds), the output's joint
acceleration p99.9, root step and skating as ratios to the worst source clip (``mgpipe metrics``'
ratios) and to the worst clip the walk visited (stricter), and the turn balance. Intermediate
files are kept in --work, so a rerun only redoes what is missing.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np
from common import DATA  # noqa: E402  (benchmarks/ is on sys.path when run)

from mgpipe.evaluate.metrics import evaluate
from mgpipe.graph.build import build_graph
from mgpipe.graph.distance import write_distances
from mgpipe.graph.distances_file import open_distances
from mgpipe.graph.graph_file import write_graph
from mgpipe.graph.segments import read_segments, write_segments
from mgpipe.io.asf import parse_asf
from mgpipe.io.pathtable import read_path
from mgpipe.io.store import convert
from mgpipe.motion.mirror import MIRROR_SUFFIX
from mgpipe.motion.retarget import fit_report
from mgpipe.synth.synthesis import synthesize
from mgpipe.synth.walkgraph import load_graph
from mgpipe.synth.writer import write_outputs

L, NB = 30, 10


def subjects(root: Path) -> dict[str, tuple[Path, list[Path]]]:
    out = {}
    for folder in sorted(p for p in root.iterdir() if p.is_dir()):
        asf = [p for p in folder.iterdir() if p.suffix.lower() == ".asf"]
        amc = sorted(p for p in folder.iterdir() if p.suffix.lower() == ".amc")
        if len(asf) == 1 and amc:
            out[folder.name] = (asf[0], amc)
    return out


def clip_files(work: Path, asf: Path, amcs: list[Path], target: Path | None) -> list[Path]:
    sub = work / "clips" / ("onto_" + target.stem if target else "own")
    out = []
    for amc in amcs:
        h5 = sub / f"{amc.stem}.h5"
        if not h5.exists():
            convert(asf, amc, h5, retarget=target)
        out.append(h5)
    return out


def run_variant(work: Path, name: str, clips: list[Path], asf: Path, mirror: bool, args) -> dict:
    d = work / name
    d.mkdir(parents=True, exist_ok=True)
    res: dict = {"variant": name}
    t0 = time.perf_counter()
    seg_path = d / "segments.h5"
    if not seg_path.exists():
        write_segments(seg_path, clips, L, NB, mirror=mirror)
    seg = read_segments(seg_path)
    res["segment_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    dist_path = d / "distances.h5"
    if not dist_path.exists():
        write_distances(dist_path, seg, "joint_angle")
    res["distances_s"] = time.perf_counter() - t0
    graph_path = d / "graph.graphml"
    if not graph_path.exists():
        with open_distances(dist_path) as df:
            result = build_graph(df.distances[()], seg)
        write_graph(graph_path, result, seg, segments_fingerprint=seg.fingerprint)
    summary = json.loads(graph_path.with_suffix(".json").read_text())
    res.update(
        segments=seg.n,
        clips=len(seg.clip_names),
        subjects=len(set(seg.clip_subjects)),
        nodes=summary["nodes"],
        scc_fraction=summary["scc_fraction"],
        threshold=summary["threshold"],
    )
    graph = load_graph(graph_path, seg)
    walks = []
    for s in args.seeds:
        amc, tsv = d / f"walk_{s}.amc", d / f"walk_{s}.tsv"
        if not (amc.exists() and tsv.exists()):
            synth = synthesize(graph, seg, args.frames, s, foot_cleanup="off")
            write_outputs(amc, seg, synth, path_tsv=tsv)
        rep = evaluate(amc, asf, [seg_path], path=tsv)
        rows = read_path(tsv)
        visited = {str(r["clip"]) for r in rows}
        src = [x for x in rep["sources"] if x["name"] in visited]
        out = rep["output"]
        walks.append(
            {
                "clips_visited": out["clips_visited"],
                "source_clips_visited": out["source_clips_visited"],
                "subjects_visited": out["subjects_visited"],
                "mirrored_share": float(np.mean([r["mirrored"] for r in rows])),
                "transitions_per_min": out["transitions"] / (args.frames / 120.0 / 60.0),
                "acc_ratio": rep["ratios"]["accel_p999"],
                "step_ratio": rep["ratios"]["root_step_max"],
                "skate_ratio": rep["ratios"]["skating"],
                "acc_ratio_visited": out["accel_p999"] / max(x["accel_p999"] for x in src),
                "step_ratio_visited": out["root_step_max"] / max(x["root_step_max"] for x in src),
                "turn_out": (out["turn_left_deg"], out["turn_right_deg"]),
                "turn_src": (
                    rep["turn_balance"]["sources_left_deg"],
                    rep["turn_balance"]["sources_right_deg"],
                ),
            }
        )
    for k in walks[0]:
        if isinstance(walks[0][k], tuple):
            res[k] = tuple(float(np.mean([w[k][i] for w in walks])) for i in range(2))
        else:
            res[k] = float(np.mean([w[k] for w in walks]))
        if k in ("acc_ratio", "step_ratio", "skate_ratio", "acc_ratio_visited"):
            res[k + "_max"] = float(max(w[k] for w in walks))
    return res


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--work", default=os.environ.get("TMPDIR", "/tmp") + "/mgpipe_bench_pooling")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--frames", type=int, default=7200)
    ap.add_argument("--target", default="01", help="subject whose ASF the pool plays on")
    ap.add_argument("--only", default="", help="comma-separated variants (subject or 'pooled')")
    args = ap.parse_args()
    root = DATA / "cmu_multi_subject"
    if not root.exists():
        print(f"skipped: {root} not present")
        return
    work = Path(args.work)
    subs = subjects(root)
    target_asf = subs[args.target][0]
    fits = fit_report([parse_asf(a) for a, _ in subs.values()], parse_asf(target_asf))
    misfit = {Path(p).parent.name: why for p, why in fits if why}
    print(f"pool onto {target_asf.name}: {len(subs) - len(misfit)} of {len(subs)} subjects fit")
    for s, why in misfit.items():
        print(f"  {s} does not fit: {why}")
    only = set(filter(None, args.only.split(",")))
    results = []
    t_all = time.perf_counter()
    for s, (asf, amcs) in subs.items():
        if only and s not in only:
            continue
        clips = clip_files(work, asf, amcs, None)
        for mirror in (False, True):
            name = s + (MIRROR_SUFFIX if mirror else "")
            results.append(run_variant(work, name, clips, asf, mirror, args))
            print(_row(results[-1]), flush=True)
    if not only or "pooled" in only:
        clips = []
        for s, (asf, amcs) in subs.items():
            if s not in misfit:
                clips += clip_files(work, asf, amcs, target_asf)
        for mirror in (False, True):
            name = "pooled" + (MIRROR_SUFFIX if mirror else "")
            results.append(run_variant(work, name, clips, target_asf, mirror, args))
            print(_row(results[-1]), flush=True)
    print(f"total {time.perf_counter() - t_all:.0f} s; load {os.getloadavg()[0]:.2f}")
    (work / "results.json").write_text(json.dumps(results, indent=1))
    print(f"wrote {work / 'results.json'}", file=sys.stderr)


HEAD = (
    f"{'variant':16} {'clips':>5} {'segs':>5} {'nodes':>5} {'scc':>5} {'clipsV':>6} {'srcV':>5}"
    f" {'subjV':>5}"
    f" {'tr/min':>6} {'acc':>5} {'accV':>5} {'step':>5} {'skate':>5} {'dist s':>7}"
    f"  turns out L/R (sources L/R)"
)


def _row(r: dict) -> str:
    if not _row.__dict__.get("printed"):
        print(HEAD)
        _row.printed = True  # type: ignore[attr-defined]
    return (
        f"{r['variant']:16} {r['clips']:5d} {r['segments']:5d} {r['nodes']:5d}"
        f" {r['scc_fraction']:5.2f} {r['clips_visited']:6.1f} {r['source_clips_visited']:5.1f}"
        f" {r['subjects_visited']:5.1f}"
        f" {r['transitions_per_min']:6.1f} {r['acc_ratio']:5.2f} {r['acc_ratio_visited']:5.2f}"
        f" {r['step_ratio']:5.2f} {r['skate_ratio']:5.2f} {r['distances_s']:7.1f}"
        f"  {r['turn_out'][0]:.0f}/{r['turn_out'][1]:.0f}"
        f" ({r['turn_src'][0]:.0f}/{r['turn_src'][1]:.0f})"
    )


if __name__ == "__main__":
    main()
