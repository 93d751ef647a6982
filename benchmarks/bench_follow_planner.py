"""Issue 25's path-following figures: the new planner against the old one, in one process.

Run: python benchmarks/bench_follow_planner.py [--datasets walk walker_fwd3 walker_back_side]
     [--paths figure8:3 circle:2 zigzag:3] [--repeat 2] [--old/--no-old]

Per dataset (L=30, Nb=10, auto threshold) and path — one figure eight of two 3 m loops (37.7 m),
one lap of a 2 m circle (12.6 m), a zigzag of eight 3 m legs with 90° corners (24 m) — for the
old planner (main before issue 25, ``legacy_follow``) and the new one (``mgpipe.synth.follow``):

- deviation (mean, p95, max, m) of the *assembled* root from the *drawn polyline* (the shape's
  own vertices, nearest point of any of its segments; nothing of the planner's bookkeeping — at
  the figure eight's crossing this is the nearer branch, a lower bound there);
- pace = path length / seconds to its end / the sources' median speed (not finished: progress);
- planning time (``plan_follow``, segment tables included; best of --repeat, the two planners
  interleaved so a load that comes and goes hits both): wall and process CPU; CPU per second of
  motion [target ≤ 0.01; CPU because the shared machine's wall clock is 2–5× its CPU], and the
  old / new CPU ratio. ``--set horizon=3 max_frontier=64`` tries other settings of the new one.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

import numpy as np
from common import DATA, interleaved  # noqa: E402  (benchmarks/ is on sys.path when run)

from mgpipe.graph.build import build_graph
from mgpipe.graph.distance import compute_distances
from mgpipe.graph.graph_file import write_graph
from mgpipe.graph.segments import write_segments
from mgpipe.io.store import convert
from mgpipe.synth.assembly import assemble
from mgpipe.synth.corners import corner_metrics
from mgpipe.synth.follow import FollowParams, auto_horizon, plan_follow
from mgpipe.synth.ground_path import load_path, median_speed, shape_vertices
from mgpipe.synth.tracks import segment_tracks
from mgpipe.synth.walkgraph import load_graph

REPO = Path(__file__).resolve().parents[1]
SOURCES = {
    "walk": (REPO / "data" / "walk", "16.asf", "*.amc"),
    "walker_fwd3": (DATA / "walker_fwd3", "walker.ASF", "*.AMC"),
    "walker_back_side": (DATA / "walker_back_side", "walker.ASF", "*.AMC"),
}


def prepare(ds: str, tmp: Path):
    root, asf, pattern = SOURCES[ds]
    clips = []
    for amc in sorted(root.glob(pattern)):
        convert(root / asf, amc, tmp / f"{amc.stem}.h5")
        clips.append(tmp / f"{amc.stem}.h5")
    seg = write_segments(tmp / "segments.h5", clips, 30, 10)
    r = build_graph(compute_distances(seg).distances, seg, threshold="auto")
    write_graph(tmp / "graph.graphml", r, seg, segments_fingerprint=seg.fingerprint)
    return seg, load_graph(tmp / "graph.graphml", seg)


def polyline_distance(vertices: np.ndarray, xz: np.ndarray) -> np.ndarray:
    """Distance of each point (F, 2) from the nearest of the polyline's segments (V, 2)."""
    a, ab = vertices[:-1], np.diff(vertices, axis=0)
    ab2 = np.maximum(np.einsum("wk,wk->w", ab, ab), 1e-18)
    out = np.empty(xz.shape[0])
    for i in range(0, xz.shape[0], 256):  # chunks of frames × all segments (memory)
        rel = xz[i : i + 256, None, :] - a[None]
        t = np.clip(np.einsum("fwk,wk->fw", rel, ab) / ab2, 0.0, 1.0)
        out[i : i + 256] = np.sqrt(np.min(np.sum((rel - t[..., None] * ab) ** 2, -1), axis=1))
    return out


def score(seg, walk, path, spec: str, v_src: float, table=None) -> dict[str, float]:
    synth = assemble(seg, walk)
    xz = synth.root_translation[:, [0, 2]] * seg.meters_per_unit
    shape, size = spec.split(":")[:2]
    verts, loop, _ = shape_vertices(shape, float(size), path.length)
    if loop:
        verts = np.vstack([verts, verts[:1]])
    d = polyline_distance(verts, xz)
    secs = xz.shape[0] / seg.fps
    end = np.linalg.norm(xz[-1] - path.points[-1])
    corners = corner_metrics(path, xz, seg.fps, v_src, table)
    return {
        "corners": corners,
        "mean": float(d.mean()),
        "p95": float(np.percentile(d, 95)),
        "max": float(d.max()),
        "secs": secs,
        "pace": path.length / secs / v_src,
        "end": float(end),
    }


def _pairs(items: list[str]) -> list[tuple[str, str]]:
    return [tuple(kv.split("=", 1)) for kv in items]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--datasets", nargs="+", default=list(SOURCES))
    ap.add_argument("--paths", nargs="+", default=["figure8:3", "circle:2", "zigzag:3"])
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--no-old", action="store_true", help="only the new planner")
    ap.add_argument("--set", nargs="*", default=[], help="FollowParams of the new planner: k=v")
    args = ap.parse_args()
    import legacy_follow  # noqa: PLC0415  (benchmarks/ is on sys.path when run)

    p = FollowParams(**{k: type(getattr(FollowParams(), k))(v) for k, v in _pairs(args.set)})
    print(
        f"new: horizon {p.horizon or 'auto'} s, max_frontier {p.max_frontier}, sample {p.sample}; "
        "old: its defaults (3 s, 128, 5); "
        f"load average {os.getloadavg()[0]:.1f} ({os.cpu_count()} CPUs)"
    )
    print(
        f"{'dataset':16} {'path':10} {'who':3} {'mean':>6} {'p95':>6} {'max':>6} {'end m':>6} "
        f"{'sec':>6} {'pace':>5} {'wall s':>7} {'cpu s':>7} {'cpu×rt':>7} {'old/new':>7}"
    )
    for ds in args.datasets:
        if not SOURCES[ds][0].exists():
            print(f"{ds}: skipped, {SOURCES[ds][0]} not present")
            continue
        with tempfile.TemporaryDirectory() as d:
            seg, graph = prepare(ds, Path(d))
            mpu = seg.meters_per_unit
            xz = seg.root_translation[:, [0, 2]] * mpu
            off = seg.clip_offset.tolist()
            v_src = median_speed([xz[a:b] for a, b in zip(off[:-1], off[1:])], seg.fps)
            table = segment_tracks(seg, graph, 5).turning
            used = auto_horizon(p, graph).horizon
            deg = np.mean([graph.targets[int(i)].size for i in graph.nodes])
            print(
                f"{ds}: {graph.nodes.size} nodes, {deg:.1f} successors per node, horizon "
                f"{used:g} s; sources' median speed {v_src:.3f} m/s; turning table (deg/s, 95th "
                "pct):"
            )
            for r in table.rows():
                if r["seconds"] >= 0.25:
                    print(
                        f"  {r['speed_lo_mps']:.1f}–{r['speed_hi_mps']:.1f} m/s "
                        f"{r['seconds']:7.1f} s  left {r['left_deg_s']:6.1f}  right "
                        f"{r['right_deg_s']:6.1f}  facing {r['facing_deg_s']:6.1f}"
                    )
            for spec in args.paths:
                path = load_path(spec)
                res: dict[str, object] = {}

                def new(res=res, graph=graph, seg=seg, path=path):
                    res["new"] = plan_follow(graph, seg, path, p)

                def old(res=res, graph=graph, seg=seg, path=path):
                    res["old"] = legacy_follow.plan_follow(graph, seg, path)

                fns = {"new": new} if args.no_old else {"new": new, "old": old}
                times = interleaved(fns, repeat=args.repeat)
                for who in fns:
                    walk, _ = res[who]
                    m = score(seg, walk, path, spec, v_src, table)
                    wall, cpu = times[who]
                    ratio = times["old"][1] / times["new"][1] if "old" in times else float("nan")
                    print(
                        f"{ds:16} {spec:10} {who:3} {m['mean']:6.3f} {m['p95']:6.3f} "
                        f"{m['max']:6.3f} {m['end']:6.2f} {m['secs']:6.1f} {m['pace']:5.2f} "
                        f"{wall:7.3f} {cpu:7.3f} {cpu / m['secs']:7.4f} "
                        f"{ratio if who == 'new' else float('nan'):7.1f}",
                        flush=True,
                    )
                    for c in m["corners"]:
                        if c.get("reached"):
                            print(
                                f"    corner {c['arc_m']:5.1f} m {c['angle_deg']:+4.0f}°: "
                                f"{c['outcome']:14} max {c['deviation_max_m']:.2f} m, "
                                f"pace {c['pace']:.2f}; limit: {c.get('limit', '-')}"
                            )
    print(
        "mean/p95/max: assembled root vs the drawn polyline (m); end m: last root frame to the "
        "path's end; pace: length / seconds / sources' median speed; cpu×rt: planning CPU / motion "
        "seconds [≤ 0.01]; old/new: CPU ratio (best of --repeat, interleaved); "
        f"load average now {os.getloadavg()[0]:.1f}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
