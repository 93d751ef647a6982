"""What the data can turn: the turning rate available at each walking speed (docs/follow.md).

A path's corner can only be taken as tightly as some clip turns at the speed the motion goes;
tighter, the motion must slow down (or turn on the spot, where the data has that) or cut the
corner. The table is measured on every source clip's root: the travel direction of the root
smoothed over one second (a stride, so the pelvis' sway cancels) turns at a rate ω while the root
moves at speed v. Per speed bin it gives the 95th percentile of ω to the left and to the right
(a clip that only turns left offers no right turn) and of the facing's turn rate (what turning on
the spot can do: at walking pace the two agree). The planner derives its reference pace along the
path from it (``reference_pace``), and the metrics name the limit a corner met (``corner_limit``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import gaussian_filter1d, uniform_filter1d

from ..motion.blend import root_global
from ..motion.rotations import root_facing
from .ground_path import median_speed

SMOOTH_S = 1.0  # root and facing smoothed over a stride: the sway is not a turn
RATE_S = 1.0  # turning rate as the heading change over a stride, centred (sustained turns)
BIN_MPS = 0.1  # speed bin width
MIN_FRAMES_S = 0.25  # a bin needs this much motion to say anything (else: no data)
QUANTILE = 95.0  # "available": what the data does 5 % of the time at that speed
IN_PLACE_MPS = 0.15  # slower than this the root turns on the spot (travel has no direction)
MOVING_MPS = 0.3  # the slowest speed that counts as walking (a corner "kept pace" above it)
ACCEL_MPS2 = 0.8  # how fast the reference pace may change (walking starts and stops in ~1 s)
CORNER_SMOOTH_M = 0.35  # path heading smoothed over this (σ of a Gaussian): a 90° corner then
# asks for a radius of ~0.56 m, cut by ~0.23 m — the deviation a corner is allowed


@dataclass(frozen=True)
class TurningTable:
    """Per speed bin ``[lo, lo + BIN_MPS)``: seconds of source motion and the available rates.

    ``left``/``right``: 95th percentile of the travel direction's turning rate (rad/s, ≥ 0), NaN
    where the bin has under ``MIN_FRAMES_S`` of motion turning that way; ``facing``: the same for
    the facing (either side). ``median_speed``: the sources' median speed (m/s)."""

    lo: np.ndarray  # (B,) m/s
    seconds: np.ndarray  # (B,)
    left: np.ndarray  # (B,) rad/s
    right: np.ndarray  # (B,) rad/s
    facing: np.ndarray  # (B,) rad/s
    median_speed: float

    @property
    def centre(self) -> np.ndarray:
        return self.lo + 0.5 * BIN_MPS

    def rate(self, side: np.ndarray) -> np.ndarray:
        """(…, B) available rate for turns to ``side`` (+1 left, −1 right), 0 where no data."""
        left = np.nan_to_num(self.left)
        right = np.nan_to_num(self.right)
        return np.where(np.asarray(side)[..., None] > 0, left, right)

    def in_place(self) -> float:
        """Facing turn rate while (nearly) standing, rad/s (0: the data never turns on the spot)."""
        k = self.lo < IN_PLACE_MPS
        v = self.facing[k]
        v = v[np.isfinite(v)]
        return float(v.max()) if v.size else 0.0

    def rows(self) -> list[dict[str, float]]:
        """The table as rows (degrees per second), for files and logs."""
        out = []
        for i in range(self.lo.size):
            out.append(
                {
                    "speed_lo_mps": round(float(self.lo[i]), 3),
                    "speed_hi_mps": round(float(self.lo[i] + BIN_MPS), 3),
                    "seconds": round(float(self.seconds[i]), 3),
                    "left_deg_s": _deg(self.left[i]),
                    "right_deg_s": _deg(self.right[i]),
                    "facing_deg_s": _deg(self.facing[i]),
                }
            )
        return out


def _deg(v: float) -> float:
    return round(math.degrees(float(v)), 1) if math.isfinite(float(v)) else float("nan")


def clip_turning(xz: np.ndarray, facing: np.ndarray, fps: float) -> tuple[np.ndarray, ...]:
    """Per frame of one clip (root (F, 2) metres, facing (F,) rad): speed, signed travel turning
    rate (+ left) and facing turning rate. Empty arrays for a clip under a second."""
    f = xz.shape[0]
    w = max(int(round(SMOOTH_S * fps)), 1)
    if f <= w + 2:
        return np.zeros(0), np.zeros(0), np.zeros(0)
    sm = uniform_filter1d(xz, size=w, axis=0, mode="nearest")
    vel = np.gradient(sm, axis=0) * fps
    speed = np.linalg.norm(vel, axis=1)
    # heading of travel = atan2(dx, dz) (the facing rule); turning left is +
    heading = np.unwrap(np.arctan2(vel[:, 0], vel[:, 1]))
    face = uniform_filter1d(np.unwrap(facing), size=w, mode="nearest")
    h = max(int(round(0.5 * RATE_S * fps)), 1)
    idx = np.arange(f)
    a, b = np.maximum(idx - h, 0), np.minimum(idx + h, f - 1)
    dt = (b - a) / fps
    turn = (heading[b] - heading[a]) / dt
    turn_face = (face[b] - face[a]) / dt
    # the window of the box filter at the ends is lopsided: leave half a window out each side
    keep = slice(w // 2, f - w // 2)
    return speed[keep], turn[keep], turn_face[keep]


def turning_table(
    tracks: Sequence[np.ndarray], facings: Sequence[np.ndarray] | None, fps: float
) -> TurningTable:
    """The table from source clips: root tracks (F, 2) in metres and facings (F,) in radians
    (None: only the root is known, e.g. to ``mgpipe metrics``; the facing column is then NaN)."""
    faces = facings if facings is not None else [np.zeros(x.shape[0]) for x in tracks]
    parts = [clip_turning(x, f, fps) for x, f in zip(tracks, faces)]
    speed = np.concatenate([p[0] for p in parts]) if parts else np.zeros(0)
    turn = np.concatenate([p[1] for p in parts]) if parts else np.zeros(0)
    face = np.concatenate([p[2] for p in parts]) if parts else np.zeros(0)
    top = float(speed.max()) if speed.size else 0.0
    nbin = max(int(math.floor(top / BIN_MPS)) + 1, 1)
    lo = np.arange(nbin) * BIN_MPS
    k = np.minimum((speed / BIN_MPS).astype(np.int64), nbin - 1)
    need = MIN_FRAMES_S * fps
    left, right, facing = (np.full(nbin, np.nan) for _ in range(3))
    seconds = np.bincount(k, minlength=nbin) / fps
    # in-place turning has no travel direction: its heading is noise, only the facing counts
    travel_ok = speed >= IN_PLACE_MPS
    for i in range(nbin):  # per speed bin (a few dozen), vectorised over frames
        m = k == i
        t = turn[m & travel_ok]
        lt, rt = t[t > 0], -t[t < 0]
        if lt.size >= need:
            left[i] = np.percentile(lt, QUANTILE)
        if rt.size >= need:
            right[i] = np.percentile(rt, QUANTILE)
        if facings is not None and m.sum() >= need:
            facing[i] = np.percentile(np.abs(face[m]), QUANTILE)
    return TurningTable(lo, seconds, left, right, facing, median_speed(list(tracks), fps))


def segments_turning(segments) -> TurningTable:
    """The table of a segments file's clips (every clip the graph was built from)."""
    mpu = segments.meters_per_unit
    xz = segments.root_translation[:, [0, 2]] * mpu
    face = root_facing(root_global(segments.local_rotations[:, 0], segments.rig.axes[0]))
    off = segments.clip_offset.tolist()
    pairs = [(xz[a:b], face[a:b]) for a, b in zip(off[:-1], off[1:])]
    return turning_table([p[0] for p in pairs], [p[1] for p in pairs], segments.fps)


# --------------------------------------------------------------------------------------------
# what a path asks of the data


def path_curvature(heading: np.ndarray, step: float, smooth: float = CORNER_SMOOTH_M) -> np.ndarray:
    """Signed curvature (1/m, + left) of a path from its heading per resampled point (unwrapped),
    the heading smoothed with a Gaussian of ``smooth`` metres: a polyline corner becomes the
    turn of radius ~``smooth``/0.63 that cuts it by ~0.66·``smooth`` (90°)."""
    h = gaussian_filter1d(heading, sigma=max(smooth / step, 1e-6), mode="nearest")
    return np.gradient(h) / step


def feasible_speed(table: TurningTable, curvature: np.ndarray, cap: float) -> np.ndarray:
    """The fastest speed ≤ ``cap`` at which the data turns as tightly as ``curvature`` asks
    (rate ≥ |κ|·v), per point. Where no walking speed does: turning on the spot if the data
    turns on the spot (a crawl), else the speed of the data's tightest turn (it cuts the corner
    by the least it can; slower would only dawdle)."""
    side = np.sign(curvature)
    rate = table.rate(side)  # (P, B)
    v = table.centre[None]
    walking = (v >= MOVING_MPS) & (v <= max(cap, BIN_MPS))
    ok = (rate >= np.abs(curvature)[:, None] * v) & walking
    best = np.where(ok, v, 0.0).max(axis=1)
    straight = np.abs(curvature) < 1e-3
    best = np.where(straight, cap, np.minimum(best, cap))
    if table.in_place() > 0:
        fallback = np.full(curvature.shape, min(IN_PLACE_MPS, cap))
    else:  # the speed whose turn has the smallest radius v/ω, per side
        radius = np.where(walking & (rate > 0), v / np.maximum(rate, 1e-9), np.inf)
        k = np.argmin(radius, axis=1)
        fallback = np.where(np.isfinite(radius.min(axis=1)), table.centre[k], cap)
        fallback = np.minimum(fallback, cap)
    return np.where(best > 0, best, fallback)


def reference_pace(
    table: TurningTable, curvature: np.ndarray, step: float, cap: float
) -> np.ndarray:
    """The reference speed (m/s) at every path point: as fast as ``cap`` where the data turns as
    the path does, slower before and after a tight turn by at most ``ACCEL_MPS2`` (a forward and
    a backward pass, each a running minimum: v² changes by ≤ 2·a per metre)."""
    v2 = feasible_speed(table, curvature, cap) ** 2
    d = 2 * ACCEL_MPS2 * step * np.arange(v2.size)
    # forward: v²[i] ≤ v²[j] + 2a·(i − j)·step for every j ≤ i, i.e. a running minimum
    v2 = np.minimum(v2, d + np.minimum.accumulate(v2 - d))
    r = v2[::-1]
    r = np.minimum(r, d + np.minimum.accumulate(r - d))
    return np.sqrt(r[::-1])
