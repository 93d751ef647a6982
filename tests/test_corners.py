"""What the data can turn, where a path has corners and what the motion did there (docs/follow.md,
*Corners*): synthetic tracks with known radii and speeds, so every figure has an exact answer."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mgpipe.synth.corners import corner_lines, corner_metrics, find_corners
from mgpipe.synth.ground_path import load_path
from mgpipe.synth.reference import path_reference
from mgpipe.synth.turning import feasible_speed, turning_table

FPS = 120.0


def _circle(speed: float, radius: float, seconds: float, sign: float) -> np.ndarray:
    """Centre (sign·radius, 0): sign +1 turns towards +x — heading atan2(dx, dz) grows, a left
    turn by the yaw about +Y (the turning table's + side) — and −1 the other way."""
    t = np.arange(int(seconds * FPS)) / FPS
    phi = speed * t / radius
    return np.stack([sign * radius * (1 - np.cos(phi)), radius * np.sin(phi)], 1)


def test_turning_table_measures_the_rate_of_a_known_circle_on_its_side():
    # 1 m/s on a 2 m circle to the left: 0.5 rad/s left, nothing right
    xz = _circle(1.0, 2.0, 20.0, +1.0)
    face = np.zeros(xz.shape[0])
    tab = turning_table([xz], [face], FPS)
    k = int(np.argmax(tab.seconds))
    assert tab.lo[k] <= 1.0 < tab.lo[k] + 0.1 + 1e-9
    assert math.degrees(tab.left[k]) == pytest.approx(math.degrees(0.5), rel=0.02)
    assert np.isnan(tab.right[k])
    # over one-second windows: the chord of 1 m of arc on a 2 m circle
    assert tab.median_speed == pytest.approx(4.0 * math.sin(0.25), rel=1e-3)
    # the other way round is the mirror
    tab_r = turning_table([_circle(1.0, 2.0, 20.0, -1.0)], None, FPS)
    assert tab_r.right[k] == pytest.approx(tab.left[k], rel=1e-6) and np.isnan(tab_r.left[k])
    assert np.isnan(tab_r.facing).all()  # no facings given: the column says nothing


def test_feasible_speed_slows_for_a_turn_tighter_than_the_data_at_pace():
    # data: 1.0 m/s turning on radius 2 m, and 0.5 m/s turning on radius 0.5 m (both left)
    fast, slow = _circle(1.0, 2.0, 20.0, +1.0), _circle(0.5, 0.5, 20.0, +1.0)
    tab = turning_table([fast, slow], None, FPS)
    curv = np.array([0.0, 0.4, 1.5, 5.0])  # straight, r 2.5 m, r 0.67 m, r 0.2 m (left)
    v = feasible_speed(tab, curv, cap=1.0)
    assert v[0] == 1.0 and 0.9 <= v[1] <= 1.0  # at pace (the bin centre below it)
    assert 0.4 <= v[2] <= 0.6  # only the slow clips turn that tightly
    assert v[3] <= 0.6  # tighter than any clip: the tightest turn's speed, not a dawdle


def test_reference_pace_slows_only_around_a_corner():
    clips = [_circle(v, r, 20.0, side) for v, r in ((1.0, 2.0), (0.5, 0.5)) for side in (1, -1)]
    tab = turning_table(clips, None, FPS)
    ref = path_reference(load_path("zigzag:3"), tab, cap=1.0)
    s = np.arange(ref.p.size) * ref.step
    corners = [c[0] for c in find_corners(ref.path)]
    near = np.min(np.abs(s[:, None] - np.array(corners)[None]), axis=1)
    assert ref.pace[near < 0.1].max() < 0.75  # slowed at the corners
    assert ref.pace[near > 1.2].min() >= 0.95  # at pace mid-leg (0.95: the bin below 1 m/s)
    assert np.all(np.diff(ref.clock) > 0)


def test_corners_are_found_on_a_zigzag_and_not_on_a_2m_circle():
    z = find_corners(load_path("zigzag:3"))
    assert len(z) == 7  # eight legs
    assert [round(a) for _, a in z] == [-90, 90, -90, 90, -90, 90, -90]
    assert [s for s, _ in z] == pytest.approx([3.0 * k for k in range(1, 8)], abs=0.01)
    assert find_corners(load_path("circle:2")) == []
    assert find_corners(load_path("figure8:3")) == []


def _zigzag_walker(path, cut: float, speed: float) -> np.ndarray:
    """A root along ``path`` at ``speed`` that takes every corner by a straight chord starting
    ``cut`` metres before it: at 90° its middle is cut/2 from either leg."""
    s = np.arange(0.0, path.length, speed / FPS)
    x, z = path.at(s)
    xz = np.stack([x, z], 1)
    for c, _ in find_corners(path):
        cx, cz = path.at(np.array([c - cut, c + cut]))
        k = np.flatnonzero(np.abs(s - c) < cut)
        f = (s[k] - (c - cut)) / (2 * cut)
        xz[k] = np.stack([cx[0] + f * (cx[1] - cx[0]), cz[0] + f * (cz[1] - cz[0])], 1)
    return xz


def test_corner_metrics_tell_kept_from_cut_and_name_the_limit():
    path = load_path("zigzag:3")
    tab = turning_table([_circle(1.0, 2.0, 20.0, s) for s in (+1.0, -1.0)], None, FPS)
    kept = corner_metrics(path, _zigzag_walker(path, 0.1, 1.0), FPS, 1.0, tab)
    assert [r["outcome"] for r in kept] == ["kept"] * 7
    assert all(r["deviation_max_m"] == pytest.approx(0.05, abs=0.002) for r in kept)
    assert all(r["pace"] == pytest.approx(1.0, abs=0.1) for r in kept)
    assert corner_lines(kept) == []
    cut = corner_metrics(path, _zigzag_walker(path, 1.0, 1.0), FPS, 1.0, tab)
    assert [r["outcome"] for r in cut] == ["cut"] * 7
    assert all(r["deviation_max_m"] == pytest.approx(0.5, abs=0.005) for r in cut)
    # the data turns on a ~2 m radius at most; a 90° corner within 0.25 m needs r ≤ 0.25/(1 − √½)
    assert "never turn tighter than 1.9" in cut[0]["limit"] and "0.85 m needed" in cut[0]["limit"]
    lines = corner_lines(cut)
    assert len(lines) == 7 and lines[0].startswith("corner at 3.0 m (-90°): cut, 0.50 m off")
    slow = corner_metrics(path, _zigzag_walker(path, 0.1, 0.5), FPS, 1.0, tab)
    assert [r["outcome"] for r in slow] == ["slowed"] * 7
    assert all(r["pace"] == pytest.approx(0.5, abs=0.05) for r in slow)
