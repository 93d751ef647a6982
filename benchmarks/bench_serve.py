"""Live steering (docs/serve.md): replan time on the embedded walk under a scripted steering.

Run: python benchmarks/bench_serve.py [--ticks 600] [--graph G --segments S] [--runs 1]

Drives ``synth.live.LiveSession`` as the server does, without HTTP or a browser: one tick per
0.1 s of motion (the client is taken to play 12 frames per tick at 120 fps), the command
changing every 5 s through the eight directions with two speed changes and a clicked target.
Prints the replan-time distribution (p50/p90/p99/max, ms; target p99 ≤ 10 ms), the whole tick
(replan + commits + assembly + foot cleanup + FK for the page; it must stay under the 0.1 s
period for the stream not to stall), the lead of the cleaned frames over the client (min, s),
stalls, and how well the root went where it was told: per 5 s command, the direction of the
root's displacement over its last 1.5 s (from the cleaned frames, not the planner) against the
commanded heading.
Without --graph/--segments the walk's segments (L=30, Nb=10) and graph are built in a temp dir.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from mgpipe.graph.build import build_graph
from mgpipe.graph.distance import compute_distances
from mgpipe.graph.graph_file import write_graph
from mgpipe.graph.segments import read_segments, write_segments
from mgpipe.io.store import convert
from mgpipe.synth.follow import FollowParams
from mgpipe.synth.live import LiveSession
from mgpipe.synth.steer import STEER_PARAMS, Command
from mgpipe.synth.walkgraph import load_graph

REPO = Path(__file__).resolve().parents[1]
WALK = REPO / "data" / "walk"
TICK_FRAMES = 12  # 0.1 s at 120 fps
HOLD_TICKS = 50  # a command lasts 5 s


def build(tmp: Path) -> tuple[Path, Path]:
    clips = []
    for amc in sorted(WALK.glob("*.amc")):
        convert(WALK / "16.asf", amc, tmp / f"{amc.stem}.h5")
        clips.append(tmp / f"{amc.stem}.h5")
    seg = write_segments(tmp / "segments.h5", clips, 30, 10)
    r = build_graph(compute_distances(seg, "joint_angle").distances, seg, threshold="auto")
    write_graph(tmp / "graph.graphml", r, seg, segments_fingerprint=seg.fingerprint)
    return tmp / "graph.graphml", tmp / "segments.h5"


def script(k: int, pace: float) -> Command | None:
    """The command set at tick ``k`` (None: unchanged): eight headings, 45° apart in a
    scrambled order, a faster and a slower pace, and one target 4 m off."""
    if k % HOLD_TICKS:
        return None
    i = k // HOLD_TICKS
    order = [0, 2, 5, 1, 6, 3, 7, 4]
    heading = order[i % 8] * math.pi / 4
    speed = pace * (1.3 if i % 5 == 3 else 0.7 if i % 5 == 4 else 1.0)
    if i % 8 == 6:
        return Command(heading=heading, speed=pace, target=None), ("target", heading)
    return Command(heading=heading, speed=speed), ("heading", heading)


def run(graph: Path, segments: Path, ticks: int, params: FollowParams, cleanup: str) -> dict:
    seg = read_segments(segments)
    g = load_graph(graph, seg)
    t0 = time.perf_counter()
    s = LiveSession(g, seg, params=params, foot_cleanup=cleanup)
    setup = time.perf_counter() - t0
    pace = s.steer.speed
    played, windows = 0, []
    for k in range(ticks):
        new = script(k, pace)
        if new is not None:
            cmd, (kind, heading) = new
            if kind == "target":  # 4 m ahead in that direction from where the root is now
                xz = s.root_track()[-1]
                cmd = Command(
                    heading=cmd.heading,
                    speed=cmd.speed,
                    target=(xz[0] + 4 * math.sin(heading), xz[1] + 4 * math.cos(heading)),
                )
            s.steer_to(cmd)
            windows.append((played, heading))
        s.tick(played)
        played += TICK_FRAMES
    xz = s.root_track()
    errs, late = [], []
    half, w = int(1.5 * seg.fps), int(0.5 * seg.fps)
    for a, heading in windows:
        b = a + HOLD_TICKS * TICK_FRAMES
        if b > xz.shape[0]:
            break
        errs.append(_off(xz[b - 1] - xz[b - 1 - half], heading))
        # response: the first frame after the command whose last 0.5 s moved within 30° of it
        d = xz[a + w : b] - xz[a : b - w]
        ok = np.flatnonzero(_off(d.T, heading) <= math.radians(30))
        late.append((ok[0] + w) / seg.fps if ok.size else math.inf)
    return {
        "setup_s": setup,
        "replan_ms": np.asarray(s.stats.replan_s) * 1e3,
        "tick_ms": np.asarray(s.stats.tick_s) * 1e3,
        "lead_s": np.asarray(s.stats.lead_frames[1:]) / seg.fps,
        "stalls": s.stats.stalls,
        "replans": s.steer.replans,
        "reused": s.stats.reused,
        "heading_err_deg": np.degrees(errs),
        "response_s": np.asarray(late),
        "seconds": xz.shape[0] / seg.fps,
        "candidates": s.steer.search.stats.candidates,
    }


def _off(d: np.ndarray, heading: float) -> np.ndarray:
    """Angle (rad) between the direction of displacement ``d`` (x, z) and ``heading``."""
    got = np.arctan2(d[0], d[1])
    return np.abs((got - heading + math.pi) % (2 * math.pi) - math.pi)


def dist(v: np.ndarray) -> str:
    p = np.percentile(v, [50, 90, 99, 100])
    return "p50 {:.2f}  p90 {:.2f}  p99 {:.2f}  max {:.2f}".format(*p)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--ticks", type=int, default=600)
    ap.add_argument("--graph", type=Path)
    ap.add_argument("--segments", type=Path)
    ap.add_argument("--runs", type=int, default=1)
    ap.add_argument("--horizon", type=float, default=STEER_PARAMS.horizon)
    ap.add_argument("--max-frontier", type=int, default=STEER_PARAMS.max_frontier)
    ap.add_argument("--foot-cleanup", default="all")
    args = ap.parse_args()
    params = dataclasses.replace(STEER_PARAMS, horizon=args.horizon, max_frontier=args.max_frontier)
    with tempfile.TemporaryDirectory() as tmp:
        if args.graph is None:
            graph, segments = build(Path(tmp))
        else:
            graph, segments = args.graph, args.segments
        print(
            f"cores: {os.cpu_count()}, load {os.getloadavg()[0]:.2f}; {args.ticks} ticks; "
            f"horizon {params.horizon:g} s, max frontier {params.max_frontier}, "
            f"foot cleanup {args.foot_cleanup}"
        )
        for r in range(args.runs):
            m = run(graph, segments, args.ticks, params, args.foot_cleanup)
            print(f"run {r + 1}: {m['seconds']:.1f} s of motion, setup {m['setup_s']:.2f} s")
            print(
                f"  replan ms  ({m['replans']} searches; {m['reused']} ticks reused an unchanged "
                f"plan): {dist(m['replan_ms'])}   [target p99 ≤ 10]"
            )
            print(
                f"  tick ms    (replan + commits + assembly + cleanup + FK): {dist(m['tick_ms'])}"
            )
            over = int((m["tick_ms"] > 100).sum())
            print(
                f"  ticks over the 0.1 s period: {over}; stalls: {m['stalls']}; "
                f"lead of cleaned frames min {m['lead_s'].min():.2f} s, "
                f"median {np.median(m['lead_s']):.2f} s"
            )
            e = m["heading_err_deg"]
            print(
                f"  heading error over each command's last 1.5 s (root track, {e.size} commands):"
                f" median {np.median(e):.1f}°, max {e.max():.1f}°"
            )
            r = m["response_s"]
            print(
                "  response (command → the root's last 0.5 s within 30° of it, root track): "
                f"median {np.median(r):.2f} s, max {r.max():.2f} s"
            )


if __name__ == "__main__":
    main()
