"""Corners of a path and what the motion did at each (docs/follow.md, *Corners*).

A corner is where the path turns by at least ``CORNER_DEG`` within ``WINDOW_M`` of arc (a 90°
polyline vertex; a circle of radius under ~1 m counts too, a 2 m one does not). At each, from the
written root (tracked along the path by ``ground_path.track``, not by the planner): the deviation
within ``NEAR_M`` of the corner, the pace there (arc covered / time / the sources' median speed)
and what the data allows — the turning table says the tightest radius the clips turn at each
walking speed, so whether a corner of that angle can be taken within ``CUT_M`` at pace, only
slower, or not at all. The outcome names which limit bound it, so a user reads *why* a corner was
cut or crawled rather than guessing.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .ground_path import GroundPath, track
from .turning import MOVING_MPS, TurningTable

CORNER_DEG = 60.0  # heading change within WINDOW_M that makes a corner
WINDOW_M = 1.0
NEAR_M = 1.5  # the corner's stretch: this much arc either side of it
CUT_M = 0.25  # a corner is kept when the root stays this close to it (the p95 bar)
PACE_BAR = 0.7  # … at this fraction of the sources' median speed or more


def find_corners(path: GroundPath) -> list[tuple[float, float]]:
    """(arc length m, signed turn in degrees, + left) of every corner, in path order."""
    p = path.points
    d = np.diff(p, axis=0)
    h = np.unwrap(np.arctan2(d[:, 0], d[:, 1]))
    w = max(int(round(0.5 * WINDOW_M / path.step)), 1)
    n = h.size
    if n < 2 * w + 1:
        return []
    idx = np.arange(n)
    turn = h[np.minimum(idx + w, n - 1)] - h[np.maximum(idx - w, 0)]
    hot = np.abs(turn) >= math.radians(CORNER_DEG)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], hot.astype(np.int8), [0]])))
    out = []
    for a, b in zip(edges[::2], edges[1::2]):  # one per run of "turning" steps (a few)
        mag = np.abs(turn[a:b])
        top = np.flatnonzero(mag >= mag.max() - 1e-9)  # a polyline vertex: a plateau 2w wide
        mid = a + 0.5 * (int(top[0]) + int(top[-1]))  # steps mid − w … mid + w straddle it
        i = int(mid)
        lo, hi = max(i - 2 * w, 0), min(i + 2 * w + 1, n - 1)
        out.append(((mid + 0.5) * path.step, math.degrees(float(h[hi] - h[lo]))))
    return out


def radius_at(table: TurningTable, left: bool) -> tuple[np.ndarray, np.ndarray]:
    """Walking speeds (bin centres, m/s) and the tightest radius v/ω the clips turn at each to
    that side (inf where they do not turn that way)."""
    v = table.centre
    rate = np.nan_to_num(table.left if left else table.right)
    r = np.where(rate > 0, v / np.maximum(rate, 1e-9), np.inf)
    return v, np.where(v >= MOVING_MPS, r, np.inf)


def corner_metrics(
    path: GroundPath,
    xz: np.ndarray,
    fps: float,
    source_speed: float,
    table: TurningTable | None = None,
) -> list[dict[str, Any]]:
    """Per corner of ``path``: deviation, pace and the limit that bound it (see the module)."""
    corners = find_corners(path)
    if not corners:
        return []
    s, dist = track(path, xz)
    out = []
    for arc, angle in corners:
        near = np.abs(s - arc) <= NEAR_M
        row: dict[str, Any] = {"arc_m": round(arc, 3), "angle_deg": round(angle, 1)}
        if not near.any():
            row.update(reached=False, outcome="not reached")
            out.append(row)
            continue
        covered = float(min(s[near].max(), arc + NEAR_M) - max(s[near].min(), arc - NEAR_M))
        secs = near.sum() / fps
        pace = covered / secs / source_speed if source_speed > 0 and secs > 0 else float("nan")
        dev_max = float(dist[near].max())
        row.update(
            reached=True,
            deviation_max_m=dev_max,
            deviation_mean_m=float(dist[near].mean()),
            pace=pace,
        )
        half = math.radians(min(abs(angle), 179.0)) / 2
        # an arc of radius r tangent to both legs is at most r·(1 − cos(θ/2)) from them
        need = CUT_M / (1 - math.cos(half))
        row["needs_radius_m"] = need
        if table is not None:
            v, r = radius_at(table, angle > 0)
            pace_v = PACE_BAR * source_speed
            at_pace = (v >= pace_v) & np.isfinite(r)
            ok = np.isfinite(r) & (r <= need)
            row["data_radius_at_pace_m"] = float(r[at_pace].min()) if at_pace.any() else math.inf
            row["data_fastest_mps"] = float(v[ok].max()) if ok.any() else 0.0
            if ok.any() and v[ok].max() >= pace_v:
                row["limit"] = "none in the data (the clips turn that tightly at pace)"
            elif ok.any():
                row["limit"] = (
                    f"turning rate: the clips turn within {need:.2f} m only at "
                    f"≤ {v[ok].max():.2f} m/s ({v[ok].max() / source_speed:.2f}× pace)"
                )
            else:
                tight = float(np.min(r)) if np.isfinite(r).any() else math.inf
                row["limit"] = (
                    f"turning radius: the clips never turn tighter than {tight:.2f} m "
                    f"({'left' if angle > 0 else 'right'}) while walking; {need:.2f} m needed"
                )
        kept = dev_max <= CUT_M
        fast = pace >= PACE_BAR
        row["outcome"] = (
            "kept" if kept and fast else "slowed" if kept else "cut" if fast else "cut and slowed"
        )
        out.append(row)
    return out


def corner_lines(rows: list[dict[str, Any]]) -> list[str]:
    """One line per corner reached and not kept (for the log and the warning)."""
    lines = []
    for r in rows:
        if not r.get("reached") or r.get("outcome") == "kept":
            continue  # a corner not reached is the path's progress, reported as such
        lines.append(
            f"corner at {r['arc_m']:.1f} m ({r['angle_deg']:+.0f}°): {r['outcome']}, "
            f"{r['deviation_max_m']:.2f} m off at {r['pace']:.2f}× pace"
            + (f"; limit: {r['limit']}" if "limit" in r else "")
        )
    return lines
