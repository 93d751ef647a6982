"""Every segment's root track, tabled once for path following (docs/follow.md): a candidate
walk's cost then needs no pose, only these tables composed with the report's alignment rule.

Ground points are complex numbers ``w = z + i·x`` (metres): the alignment rule's rotation by θ
about Y, ``(x, z) → (x cos θ + z sin θ, −x sin θ + z cos θ)``, is then ``w → e^{iθ}·w``, and the
direction ``atan2(dx, dz)`` of the facing rule is ``arg w``: one multiplication places a whole
candidate, and a level of the search is a few dozen array operations whatever its size.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import uniform_filter1d

from ..graph.segments import Segments
from ..motion.blend import root_global
from ..motion.rotations import root_facing
from .ground_path import median_speed
from .turning import TurningTable, turning_table
from .walkgraph import WalkGraph

TRAVEL_SMOOTH_S = 1.0  # travel is measured on the root smoothed over a stride (no sway)


def ground(xz: np.ndarray) -> np.ndarray:
    """(…, 2) metres (x, z) → complex ``z + i·x``."""
    return xz[..., 1] + 1j * xz[..., 0]


@dataclass
class SegmentTracks:
    """Per segment, in metres and relative to its first frame: what a candidate's cost needs.

    ``rel`` (N, K) complex root at the sampled frames ``ks`` (K,); ``travel`` (N, K) arc length
    of the smoothed root from frame 0; ``full`` (N, Lmax) every frame, for the planned track.
    Per edge of the graph (CSR ``offsets``/``succ``, successors of node i at
    ``offsets[i]:offsets[i+1]``): where the successor's first frame goes (``e_rel``), the turn
    it takes (``e_rot``, 1 for the natural successor; a transition takes the facing the motion
    has at frame len − Nb), the travel, the output frames it advances and whether it is blended.
    """

    length: np.ndarray  # (N,) frames
    ks: np.ndarray  # (K,) sampled frames
    rel: np.ndarray  # (N, K) complex
    travel: np.ndarray  # (N, K)
    full: np.ndarray  # (N, Lmax) complex
    facing0: np.ndarray  # (N,) facing at frame 0
    rel_b: np.ndarray  # (N,) complex, frame len − Nb (where a transition out starts)
    travel_b: np.ndarray  # (N,)
    rel_end: np.ndarray  # (N,) complex, last frame
    travel_end: np.ndarray  # (N,)
    dir_end: np.ndarray  # (N,) complex unit: direction of travel (smoothed root) at the end
    origin: np.ndarray  # (N, 2) first frame's (x, z) in metres
    nat: np.ndarray  # (N,) natural successor (−1: none)
    offsets: np.ndarray  # (N+1,) CSR of successors
    succ: np.ndarray  # (E,)
    e_trans: np.ndarray  # (E,) bool: a blended transition
    e_rel: np.ndarray  # (E,) complex
    e_rot: np.ndarray  # (E,) complex unit
    e_travel: np.ndarray  # (E,)
    e_frames: np.ndarray  # (E,) output frames the step advances the walk's first frame by
    nb: int
    fps: float
    speed: float  # median source speed, m/s
    turning: TurningTable  # the turning rate the clips have at each speed

    @property
    def sample(self) -> int:
        return int(self.ks[1] - self.ks[0]) if self.ks.size > 1 else 1


def segment_tracks(segments: Segments, graph: WalkGraph, sample: int) -> SegmentTracks:
    """Tabulate every segment's root track (vectorised over segments and frames)."""
    mpu = segments.meters_per_unit
    fps = segments.fps
    xz = segments.root_translation[:, [0, 2]] * mpu  # (T, 2)
    face = root_facing(root_global(segments.local_rotations[:, 0], segments.rig.axes[0]))
    off = segments.clip_offset
    w = max(int(round(TRAVEL_SMOOTH_S * fps)), 1)
    travel = np.zeros(xz.shape[0])
    smooth = np.zeros_like(xz)
    clips, faces = [], []
    for c in range(len(off) - 1):  # one smoothing per clip (a handful)
        a, b = int(off[c]), int(off[c + 1])
        clips.append(xz[a:b])
        faces.append(face[a:b])
        sm = smooth[a:b] = uniform_filter1d(xz[a:b], size=min(w, b - a), axis=0, mode="nearest")
        travel[a:b] = np.concatenate(
            [[0.0], np.cumsum(np.linalg.norm(np.diff(sm, axis=0), axis=1))]
        )
    g = ground(xz)
    length = (segments.seg_stop - segments.seg_start).astype(np.int64)
    row0 = segments.seg_row_start
    nb = segments.blend
    lmax = int(length.max())
    t_last = xz.shape[0] - 1
    fidx = np.minimum(row0[:, None] + np.arange(lmax)[None], t_last)  # (N, Lmax)
    full = g[fidx] - g[row0][:, None]
    ks = np.arange(0, lmax, sample)
    b_row = row0 + np.maximum(length - nb, 0)
    nat = segments.natural_next()
    e_row = np.minimum(row0 + length, t_last)  # frame len = the natural successor's first
    last = row0 + length - 1
    v_end = ground(smooth[last] - smooth[np.maximum(last - 1, row0)])
    n = segments.n
    deg = np.zeros(n, dtype=np.int64)
    for i, t in graph.targets.items():
        deg[i] = t.size
    offsets = np.concatenate([[0], np.cumsum(deg)])
    succ = np.zeros(int(offsets[-1]), dtype=np.int64)
    for i, t in graph.targets.items():  # per node, not per frame
        succ[offsets[i] : offsets[i + 1]] = t
    par = np.repeat(np.arange(n), deg)
    trans = succ != nat[par]
    rel_b = g[b_row] - g[row0]
    nat_rel = g[e_row] - g[row0]
    travel_b = travel[b_row] - travel[row0]
    nat_travel = travel[e_row] - travel[row0]
    return SegmentTracks(
        length=length,
        ks=ks,
        rel=full[:, ks],
        travel=travel[fidx[:, ks]] - travel[row0][:, None],
        full=full,
        facing0=face[row0],
        rel_b=rel_b,
        travel_b=travel_b,
        rel_end=g[last] - g[row0],
        travel_end=travel[last] - travel[row0],
        dir_end=np.where(np.abs(v_end) > 0, v_end / np.maximum(np.abs(v_end), 1e-12), 1.0),
        origin=xz[row0],
        nat=nat,
        offsets=offsets,
        succ=succ,
        e_trans=trans,
        e_rel=np.where(trans, rel_b[par], nat_rel[par]),
        e_rot=np.where(trans, np.exp(1j * (face[b_row][par] - face[row0][succ])), 1.0 + 0j),
        e_travel=np.where(trans, travel_b[par], nat_travel[par]),
        e_frames=length[par] - np.where(trans, nb, 0),
        nb=nb,
        fps=fps,
        speed=median_speed(clips, fps),
        turning=turning_table(clips, faces, fps),
    )
