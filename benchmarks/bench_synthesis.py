"""Synthesis figures on walker_fwd3 (L=30, Nb=10, graph at its defaults).

Run: python benchmarks/bench_synthesis.py [--frames 100000] [--seed 0]   (needs ../shared/data)

(a) loading: segments.h5 + graph.graphml                                  [reported separately]
(b) 100 000 output frames: walk + blend + AMC channels + write            [target < 3 s]
(c) per-transition cost: align + transform + blend of one Nb window, in isolation, and the
    assembly time per transition of the real walk
(d) for scale: the same AMC written by ``amc.write_amc`` (``%.10g`` per number), and BVH.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

from mgpipe.graph.build import build_graph
from mgpipe.graph.distance import compute_distances
from mgpipe.graph.graph_file import write_graph
from mgpipe.graph.segments import read_segments, write_segments
from mgpipe.io.amc import write_amc
from mgpipe.io.bvhwrite import write_bvh
from mgpipe.io.store import convert
from mgpipe.motion.blend import align, blend, blend_weights
from mgpipe.synth.assembly import assemble
from mgpipe.synth.walk import plan_walk
from mgpipe.synth.walkgraph import load_graph
from mgpipe.synth.writer import AMC_DECIMALS, to_motion

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"


def timed(fn, repeat: int = 3):
    best, out = float("inf"), None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def prepare(tmp: Path) -> tuple[Path, Path]:
    root = DATA / "walker_fwd3"
    clips = []
    for amc in sorted(root.glob("*.AMC")):
        convert(root / "walker.ASF", amc, tmp / f"{amc.stem}.h5")
        clips.append(tmp / f"{amc.stem}.h5")
    seg = write_segments(tmp / "segments.h5", clips, 30, 10)
    r = build_graph(compute_distances(seg).distances, seg, threshold="auto")
    write_graph(tmp / "graph.graphml", r, seg, segments_fingerprint=seg.fingerprint)
    return tmp / "segments.h5", tmp / "graph.graphml"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=100_000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    if not (DATA / "walker_fwd3").exists():
        print(f"skipped: {DATA / 'walker_fwd3'} not present", file=sys.stderr)
        return 0
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        t0 = time.perf_counter()
        seg_path, graph_path = prepare(tmp)
        print(f"prepare (convert, segment, distances, graph): {time.perf_counter() - t0:.2f} s")

        t_load, (seg, graph) = timed(
            lambda: (lambda s: (s, load_graph(graph_path, s)))(read_segments(seg_path))
        )
        rig = seg.rig
        n = args.frames
        cpu0 = time.process_time()
        t_walk, walk = timed(lambda: plan_walk(graph, seg, n, args.seed))
        t_asm, synth = timed(lambda: assemble(seg, walk, rig=rig))
        t_ch, motion = timed(lambda: to_motion(seg, synth, rig))
        out = tmp / "out.amc"
        t_wr, _ = timed(lambda: write_amc(out, motion, decimals=AMC_DECIMALS))
        cpu = (time.process_time() - cpu0) / 3  # 3 repeats of each stage
        total = t_walk + t_asm + t_ch + t_wr
        trans = int(walk.transition[walk.output_start < n].sum())
        steps = int((walk.output_start < n).sum())
        mb = out.stat().st_size / 1e6
        print(
            f"(a) load segments + graph:     {t_load:6.3f} s  "
            f"({seg.n} segments, {graph.nodes.size} nodes)"
        )
        print(f"(b) {n} frames ({n / seg.fps / 60:.1f} min), {steps} segments, {trans} transitions")
        print(f"    walk (plan)                {t_walk:6.3f} s")
        print(f"    assemble (align + blend)   {t_asm:6.3f} s")
        print(f"    pose → AMC channels        {t_ch:6.3f} s")
        print(f"    format + write AMC         {t_wr:6.3f} s  ({mb:.1f} MB)")
        print(
            f"    total walk+blend+write     {total:6.3f} s   "
            f"[target < 3 s: {'ok' if total < 3 else 'MISSED'}]"
            f"  (process CPU time per run {cpu:.3f} s; load average {os.getloadavg()[0]:.1f})"
        )
        print(f"    throughput                 {n / total:,.0f} frames/s")

        # (c) one transition's work alone: align, transform the incoming run head, blend Nb frames
        nb = seg.blend
        w = blend_weights(nb)
        c = rig.axes[0]
        a_rows = seg.seg_row_stop[:200] - nb
        b_rows = seg.seg_row_start[1:201]
        rt, lq = seg.root_translation, seg.local_rotations

        def transitions() -> None:
            for a, b in zip(a_rows.tolist(), b_rows.tolist()):
                tf = align(rt[b], lq[b, 0], rt[a], lq[a, 0], c)
                t, q0 = tf.apply(rt[b : b + nb], lq[b : b + nb, 0], c)
                q = lq[b : b + nb].copy()
                q[:, 0] = q0
                blend(rt[a : a + nb], lq[a : a + nb], t, q, w)

        t_one, _ = timed(transitions)
        print(
            f"(c) one transition (align + transform + blend {nb}×{lq.shape[1]} joints): "
            f"{t_one / a_rows.size * 1e6:.0f} µs;  assembly per transition of the walk: "
            f"{t_asm / max(trans, 1) * 1e6:.0f} µs"
        )

        t_slow, _ = timed(lambda: write_amc(tmp / "slow.amc", motion), repeat=1)
        t_bvh, _ = timed(
            lambda: write_bvh(
                tmp / "out.bvh",
                seg.skeleton,
                synth.root_translation,
                synth.local_rotations,
                fps=seg.fps,
            ),
            repeat=1,
        )
        print(
            f"(d) amc.write_amc (%.10g): {t_slow:6.3f} s  vs fixed-point writer {t_wr:.3f} s "
            f"({t_slow / t_wr:.1f}×);  BVH write: {t_bvh:.3f} s"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
