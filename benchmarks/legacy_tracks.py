"""The planner as it was before issue 25 (main at 316672d), kept for the benchmarks to time and
score the new one against in the same process. Not part of the package.

Every segment's root track, tabled once for path following (docs/follow.md): a candidate
walk's cost then needs no pose, only these tables composed with the report's alignment rule."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import uniform_filter1d

from mgpipe.graph.segments import Segments
from mgpipe.motion.blend import root_global
from mgpipe.motion.rotations import root_facing
from mgpipe.synth.ground_path import median_speed
from mgpipe.synth.walkgraph import WalkGraph

TRAVEL_SMOOTH_S = 1.0  # travel is measured on the root smoothed over a stride (no sway)


@dataclass
class SegmentTracks:
    """Per segment, in metres and relative to its first frame: what a candidate's cost needs.

    ``rel`` (N, K, 2) root (x, z) at the sampled frames ``ks`` (K,); ``travel`` (N, K) arc length
    of the smoothed root from frame 0. ``*_b``: the same at frame len − Nb, where a transition out
    of the segment starts blending; ``nat_*``: at frame len (the natural successor's first frame).
    ``facing0``/``facing_b``: root facing at frame 0 and at len − Nb. ``full`` (N, Lmax, 2): every
    frame, for the planned track.
    """

    length: np.ndarray
    ks: np.ndarray
    rel: np.ndarray
    travel: np.ndarray
    full: np.ndarray
    facing0: np.ndarray
    facing_b: np.ndarray
    rel_b: np.ndarray
    travel_b: np.ndarray
    nat: np.ndarray
    nat_rel: np.ndarray
    nat_travel: np.ndarray
    rel_end: np.ndarray  # (N, 2) last frame
    travel_end: np.ndarray  # (N,)
    facing_end: np.ndarray  # (N,)
    origin: np.ndarray  # (N, 2) first frame's (x, z) in metres
    offsets: np.ndarray  # (N+1,) CSR of successors
    succ: np.ndarray  # (E,)
    nb: int
    fps: float
    speed: float  # median source speed, m/s


def segment_tracks(segments: Segments, graph: WalkGraph, sample: int) -> SegmentTracks:
    """Tabulate every segment's root track (vectorised over segments and frames)."""
    mpu = segments.meters_per_unit
    fps = segments.fps
    xz = segments.root_translation[:, [0, 2]] * mpu  # (T, 2)
    face = root_facing(root_global(segments.local_rotations[:, 0], segments.rig.axes[0]))
    off = segments.clip_offset
    w = max(int(round(TRAVEL_SMOOTH_S * fps)), 1)
    travel = np.zeros(xz.shape[0])
    clips = []
    for c in range(len(off) - 1):  # one smoothing per clip (a handful)
        a, b = int(off[c]), int(off[c + 1])
        clips.append(xz[a:b])
        sm = uniform_filter1d(xz[a:b], size=min(w, b - a), axis=0, mode="nearest")
        travel[a:b] = np.concatenate(
            [[0.0], np.cumsum(np.linalg.norm(np.diff(sm, axis=0), axis=1))]
        )
    length = (segments.seg_stop - segments.seg_start).astype(np.int64)
    row0 = segments.seg_row_start
    nb = segments.blend
    lmax = int(length.max())
    t_last = xz.shape[0] - 1
    fidx = np.minimum(row0[:, None] + np.arange(lmax)[None], t_last)  # (N, Lmax)
    full = xz[fidx] - xz[row0][:, None]
    ks = np.arange(0, lmax, sample)
    b_row = row0 + np.maximum(length - nb, 0)
    nat = segments.natural_next()
    e_row = np.minimum(row0 + length, t_last)  # frame len = the natural successor's first
    n = segments.n
    deg = np.zeros(n, dtype=np.int64)
    for i, t in graph.targets.items():
        deg[i] = t.size
    offsets = np.concatenate([[0], np.cumsum(deg)])
    succ = np.zeros(int(offsets[-1]), dtype=np.int64)
    for i, t in graph.targets.items():
        succ[offsets[i] : offsets[i + 1]] = t
    return SegmentTracks(
        length=length,
        ks=ks,
        rel=full[:, ks],
        travel=travel[fidx[:, ks]] - travel[row0][:, None],
        full=full,
        facing0=face[row0],
        facing_b=face[b_row],
        rel_b=xz[b_row] - xz[row0],
        travel_b=travel[b_row] - travel[row0],
        nat=nat,
        nat_rel=xz[e_row] - xz[row0],
        nat_travel=travel[e_row] - travel[row0],
        rel_end=xz[row0 + length - 1] - xz[row0],
        travel_end=travel[row0 + length - 1] - travel[row0],
        facing_end=face[row0 + length - 1],
        origin=xz[row0],
        offsets=offsets,
        succ=succ,
        nb=nb,
        fps=fps,
        speed=median_speed(clips, fps),
    )
