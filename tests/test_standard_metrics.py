"""The literature's figures (evaluate.feet, evaluate.realism, evaluate.standard) on cases whose
answers are known: synthetic feet, and real clips scored against their own dataset."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import dataset_files

from mgpipe.evaluate import feet, realism
from mgpipe.evaluate.standard import glitch_free, glitches, standard_metrics
from mgpipe.io.amc import parse_amc
from mgpipe.io.asf import parse_asf
from mgpipe.motion.kinematics import Rig, motion_positions

RATE = feet.RATE
FEET = np.array([[0, 1], [2, 3]])  # (ankle, toe base) of each foot in the arrays below


def two_feet(n: int, x_speed: tuple[float, float], toe_height: float, ground: float = 0.0):
    """(n, 4, 3) 20-fps positions: ankles 7 cm over their toe bases, each foot moving along +x
    at its speed (m/s), toe bases ``toe_height`` above ``ground``."""
    p = np.zeros((n, 4, 3))
    t = np.arange(n) / RATE
    for f, v in enumerate(x_speed):
        p[:, 2 * f : 2 * f + 2, 0] = (v * t)[:, None]
        p[:, 2 * f : 2 * f + 2, 2] = 0.2 * f
        p[:, 2 * f + 1, 1] = ground + toe_height
        p[:, 2 * f, 1] = ground + toe_height + 0.07
    return p


def test_resample_120_to_20_is_every_sixth_frame_and_other_rates_interpolate():
    p = np.random.default_rng(0).normal(size=(121, 3, 3))
    np.testing.assert_array_equal(feet.resample(p, 120.0, 2.0), p[::6] * 2.0)
    ramp = np.arange(31, dtype=float)[:, None, None] * np.ones((1, 2, 3))  # 1 unit/frame at 30 fps
    out = feet.resample(ramp, 30.0, 1.0)
    np.testing.assert_allclose(out[:, 0, 0], np.arange(21) * 1.5)  # 20 fps: every 1.5 frames


def test_a_foot_sliding_at_1_m_s_on_the_ground_skates():
    c = feet.foot_counts(two_feet(100, (1.0, 0.0), 0.02), FEET, 0.0).figures()
    assert c["skating_ratio"] == 1.0  # every pair: one foot skates (the ends' zero padding too)
    assert c["skate_mm"] == pytest.approx(25.0)  # 50 mm/frame for one foot, 0 for the planted
    planted = feet.foot_counts(two_feet(100, (0.0, 0.0), 0.02), FEET, 0.0).figures()
    assert planted["skating_ratio"] == 0.0 and planted["skate_mm"] == 0.0


@pytest.mark.parametrize(
    "speed, height, why",
    [(0.4, 0.02, "slower than 0.5 m/s"), (1.0, 0.06, "over 5 cm: a swing, not a contact")],
)
def test_a_foot_that_does_not_skate(speed, height, why):
    c = feet.foot_counts(two_feet(100, (speed, speed), height), FEET, 0.0).figures()
    assert c["skating_ratio"] == 0.0, why


def test_one_fast_pair_is_not_skating_the_five_frame_mean_must_be_fast_too():
    p = two_feet(40, (0.0, 0.0), 0.02)
    p[20:, 1, 0] += 0.1  # the left toe base pops 10 cm once: 2 m/s for one pair
    c = feet.foot_counts(p, FEET, 0.0)
    assert c.skating_pairs == 0  # 5-pair mean 0.4 m/s
    p[20:, 1, 0] += 0.1  # twice as far: mean 0.8 m/s, and the pair itself fast
    assert feet.foot_counts(p, FEET, 0.0).skating_pairs == 1


def test_penetrate_and_float_of_the_lowest_foot_joint():
    p = two_feet(40, (0.0, 0.0), 0.0, ground=1.0)
    p[:20, :, 1] -= 0.01  # half the frames 1 cm under the ground
    p[20:, :, 1] += 0.02  # half 2 cm over it
    c = feet.foot_counts(p, FEET, 1.0).figures()
    assert c["penetrate_mm"] == pytest.approx(5.0) and c["float_mm"] == pytest.approx(10.0)
    p[20:, :, 1] -= 0.017  # 3 mm over it: within the 5 mm tolerance
    assert feet.foot_counts(p, FEET, 1.0).figures()["float_mm"] == pytest.approx(0.0)


def test_ground_is_a_low_percentile_and_a_glitch_does_not_move_it():
    a = two_feet(200, (0.0, 0.0), 0.03, ground=0.5)
    g = feet.ground_height([a], FEET)
    assert g == pytest.approx(0.53)
    a[:3] = 0.0  # three frames at the origin (CMU 09_10)
    assert feet.ground_height([a], FEET) == pytest.approx(g)


def test_counts_pool_exactly():
    a = feet.foot_counts(two_feet(50, (1.0, 0.0), 0.02), FEET, 0.0)
    b = feet.foot_counts(two_feet(30, (0.0, 0.0), 0.02), FEET, 0.0)
    pooled = (a + b).figures()
    assert pooled["skating_ratio"] == pytest.approx(49 / 78)
    assert pooled["skate_mm"] == pytest.approx(49 * 50.0 / (2 * 78))


def test_frechet_distance_of_a_shifted_copy_is_the_squared_shift():
    x = np.random.default_rng(1).normal(size=(500, 4))
    assert realism.frechet(x, x) == pytest.approx(0.0, abs=1e-8)
    shift = np.array([1.0, 2.0, 0.0, 0.5])
    assert realism.frechet(x + shift, x) == pytest.approx(shift @ shift, rel=1e-6)


def test_precision_recall_of_a_set_and_a_far_one():
    x = np.random.default_rng(2).normal(size=(300, 3))
    assert realism.precision_recall(x, x) == (1.0, 1.0)
    assert realism.precision_recall(x, x + 100.0) == (0.0, 0.0)
    p, r = realism.precision_recall(x, x[x[:, 0] < 0])  # one side: all inside, the rest missed
    assert p == 1.0 and 0.5 < r < 0.75


def test_halves_balance_frames_deterministically():
    h = realism.halves([1000, 100, 600, 500])
    assert h.tolist() == realism.halves([1000, 100, 600, 500]).tolist()
    sizes = [sum(n for n, x in zip([1000, 100, 600, 500], h) if x == s) for s in (0, 1)]
    assert sizes == [1100, 1100]  # longest first, each to the smaller half


@pytest.fixture(scope="module")
def walk():
    asf, amcs = dataset_files("walk")
    skel = parse_asf(asf)
    rig = Rig.from_skeleton(skel)
    clips = [(a.name, motion_positions(skel, parse_amc(a, skel), rig)) for a in amcs]
    return rig, skel.meters_per_unit, clips


def score(walk, output, sources):
    rig, mpu, _ = walk
    return standard_metrics(output, sources, rig.names, rig.parents, 120.0, mpu)


def test_features_ignore_where_the_motion_is_and_where_it_heads(walk):
    rig, mpu, clips = walk
    p = feet.resample(clips[0][1], 120.0, mpu)
    body = realism.body_joints(rig.names, rig.parents)
    c, s = np.cos(1.0), np.sin(1.0)
    moved = p @ np.array([[c, 0, -s], [0, 1, 0], [s, 0, c]]).T + np.array([3.0, 0.0, -2.0])
    a, b = realism.frame_features(p, body, 0.0), realism.frame_features(moved, body, 0.0)
    for g in realism.GROUPS:
        np.testing.assert_allclose(a[g], b[g], atol=1e-9)


def test_the_sources_scored_as_output_are_exactly_real(walk):
    _, _, clips = walk
    rep = score(walk, [p for _, p in clips], clips)
    o = rep["output"]
    assert (o["precision"], o["recall"]) == (1.0, 1.0)
    assert o["frechet_ratio"] == pytest.approx(0.0, abs=1e-6)
    assert o["skating_ratio"] == pytest.approx(rep["sources_pooled"]["skating_ratio"])


def test_a_held_out_clip_scores_high_precision_and_a_jittered_copy_scores_worse(walk):
    _, mpu, clips = walk
    name, held = clips[4]  # 16_15, a straight walk
    rest = clips[:4] + clips[5:]
    clean = score(walk, held, rest)["output"]
    assert clean["precision"] >= 0.8, name
    noisy = held + np.random.default_rng(0).normal(0.0, 0.01 / mpu, held.shape)  # 1 cm
    jit = score(walk, noisy, rest)["output"]
    assert jit["precision"] < 0.5 * clean["precision"]
    assert jit["frechet_ratio"] > clean["frechet_ratio"]
    assert jit["skating_ratio"] > clean["skating_ratio"]
    # the whole set jittered against itself: far from the exact 0 / 1 / 1 of the clean set
    every = score(
        walk, [p + np.random.default_rng(1).normal(0, 0.01 / mpu, p.shape) for _, p in clips], clips
    )["output"]
    assert every["frechet_ratio"] > 1.0 and every["precision"] < 0.2


def test_real_clips_held_out_score_like_the_sources(walk):
    """Each clip against the others (the sources' median precision), and half the clips
    against the other half (the pooled figures): real capture is inside its own manifold."""
    _, _, clips = walk
    rep = score(walk, clips[0][1], clips)
    assert rep["sources_median"]["precision"] >= 0.8
    pooled = rep["sources_pooled"]
    assert pooled["precision"] >= 0.7 and pooled["recall"] >= 0.7
    assert pooled["frechet_ratio"] == 1.0 and rep["realism"]["frechet_floor"] > 0
    assert 0.05 < rep["sources_median"]["skating_ratio"] < 0.3  # real walks skate a little
    assert rep["sources_median"]["skate_mm"] < 40


def test_a_skeleton_without_feet_has_no_standard_figures():
    p = np.zeros((10, 2, 3))
    assert standard_metrics(p, [("a", p)], ["root", "hip"], np.array([-1, 0]), 120.0, 1.0) == {}


def test_a_source_is_cut_at_a_capture_glitch():
    p = two_feet(50, (1.0, 1.0), 0.02)
    p[:, :, 0] += 3.0
    p[:2] = 0.0  # CMU 09_10: the first frames at the origin, then a jump
    pieces = glitch_free(p)
    assert [len(q) for q in pieces] == [2, 48] and glitches(p).tolist() == [1]
    assert [len(q) for q in glitch_free(p[1:])] == [48]  # a piece of one frame is dropped
    assert len(glitch_free(two_feet(50, (1.0, 1.0), 0.02))) == 1  # 1 m/s: no glitch
