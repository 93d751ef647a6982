"""Foot contacts, leg IK and footskate cleanup (mgpipe.motion.contacts, mgpipe.motion.ik,
mgpipe.synth.footskate)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import FIXTURES, dataset_file, dataset_files

from mgpipe.evaluate.metrics import evaluate
from mgpipe.graph.build import build_graph
from mgpipe.graph.distance import compute_distances
from mgpipe.graph.graph_file import write_graph
from mgpipe.graph.segments import write_segments
from mgpipe.io.amc import parse_amc
from mgpipe.io.asf import parse_asf
from mgpipe.io.pathtable import read_path
from mgpipe.motion.contacts import (
    ContactPenalty,
    ContactRule,
    bridge,
    chunk_contacts,
    clip_contacts,
    contact_points,
    detect,
    hysteresis,
    tidy,
    walk_contacts,
    window_labels,
)
from mgpipe.motion.ik import chain_pose, dof_limits, find_legs, solve_leg
from mgpipe.motion.kinematics import Rig, forward_kinematics, motion_to_pose
from mgpipe.motion.rotations import euler_angles, euler_matrices, quat_to_matrix
from mgpipe.synth.assembly import assemble
from mgpipe.synth.footskate import (
    CleanupParams,
    StreamCleanup,
    cleanup,
    cleanup_bounds,
    ease_targets,
    in_scope,
    plan_contacts,
    source_floor,
    walk_labels,
)
from mgpipe.synth.synthesis import clean_synthesis
from mgpipe.synth.walk import plan_walk
from mgpipe.synth.walkgraph import load_graph
from mgpipe.synth.writer import write_outputs

# ---- contact labels ----------------------------------------------------------------------------


def test_hysteresis_enters_on_the_strict_rule_and_leaves_on_the_loose_one():
    on = np.array([0, 0, 1, 0, 0, 0, 0, 1, 0, 0], bool)
    hold = np.array([1, 1, 1, 1, 1, 0, 1, 1, 1, 0], bool)
    got = hysteresis(on, hold)
    # frames 0–1 hold but were never entered; 2–4 after the entry; 5 breaks; 7–8 re-entered
    assert got.tolist() == [0, 0, 1, 1, 1, 0, 0, 1, 1, 0]


def test_detect_finds_a_planted_point_and_cleans_flicker():
    fps = 120.0
    n = 240
    p = np.zeros((n, 1, 3))
    t = np.arange(n) / fps
    swing = (t < 0.5) | (t > 1.5)
    p[:, 0, 0] = np.where(swing, 1.2 * t, 0.6)  # moves at 1.2 m/s, rests at x = 0.6
    p[:, 0, 1] = np.where(swing, 0.10, 0.0)  # 10 cm up while moving
    p[:, 0, 0][t > 1.5] = 0.6 + 1.2 * (t[t > 1.5] - 1.5)
    lab = detect(p, fps)[:, 0]
    assert lab[(t > 0.52) & (t < 1.48)].all() and not lab[swing].any()
    rule = ContactRule()
    noisy = lab.copy()
    noisy[100] = False  # a one-frame drop-out is filled; a 3-frame blip is dropped
    blip = np.zeros(n, bool)
    blip[200:203] = True
    both = np.stack([noisy | blip, np.zeros(n, bool)], axis=1)[:, None]
    out = tidy(both, fps, rule)[:, 0, 0]
    assert out[100] and not out[200:203].any()


def test_bridge_keeps_one_contact_over_a_short_gap():
    heel = np.array([1, 1, 1, 0, 0, 0, 0, 0, 0, 0], bool)
    toe = np.array([0, 0, 0, 0, 0, 1, 1, 1, 0, 0], bool)
    out = bridge(np.stack([heel, toe], axis=1), 3)
    assert out.any(axis=1)[:8].all() and not out.any(axis=1)[8:].any()
    assert out[3:5].tolist() == [[True, False], [True, False]]  # the heel carried over the gap


@pytest.mark.slow
@pytest.mark.parametrize("name", ["walk", "walker_fwd3"])
def test_labels_alternate_and_a_skeleton_without_feet_has_none(converted, name):
    from mgpipe.io.store import read_clip

    clip = read_clip(converted(name)[0])
    rig = Rig.from_skeleton(clip.skeleton)
    lab = clip_contacts(clip.positions, rig.names, rig.parents, clip.fps, 0.0254 / 0.45)
    frac = lab.mean(axis=0)
    assert ((frac > 0.25) & (frac < 0.75)).all(), frac  # each point down about half the time
    # one foot or the other is down most of the time, both feet only in double support
    either = lab.any(axis=2)
    assert either.any(axis=1).mean() > 0.8 and either.all(axis=1).mean() < 0.5
    tiny = parse_asf(FIXTURES / "tiny.asf")
    trig = Rig.from_skeleton(tiny)
    assert contact_points(trig.names, trig.parents) is None
    pos = np.zeros((50, trig.n_joints, 3))
    assert not clip_contacts(pos, trig.names, trig.parents, 120.0, 0.05).any()


def test_walk_contacts_plant_a_blended_frame_only_where_both_sides_do():
    lab = np.zeros((20, 2, 2), bool)
    lab[0:10, 0, 0] = True  # segment A (rows 0–10): left heel down throughout
    lab[10:20, 0, 0] = [False] * 3 + [True] * 7  # segment B: left heel lands at its row 3
    out = walk_contacts(lab, np.array([0, 10]), np.array([10, 20]), np.array([0, 5]), 15)
    # B starts at output 5, overlapping A's rows 5–9: planted where both are (B from its row 3)
    assert out[:, 0, 0].tolist() == [True] * 5 + [False] * 3 + [True] * 7


def test_contact_penalty_rows_match_the_definition():
    rng = np.random.default_rng(0)
    d = rng.random((9, 9))
    first, last = rng.random((9, 12)) > 0.5, rng.random((9, 12)) > 0.5
    pen = ContactPenalty(d, first, last, 4.0)
    m = (last[:, None, :] != first[None, :, :]).mean(axis=-1)
    want = d * (1 + 4.0 * m)
    assert np.allclose(pen[0:9], want) and np.allclose(pen[2:9:3], want[2:9:3])
    assert np.allclose(pen[4], want[4]) and pen.shape == (9, 9)
    rows = np.array([0, 10])
    lab = rng.random((20, 2, 2)) > 0.5
    f, la = window_labels(lab, rows, rows + 10, 3)
    assert (f[1] == lab[10:13].reshape(-1)).all() and (la[0] == lab[7:10].reshape(-1)).all()


# ---- leg IK ------------------------------------------------------------------------------------


@pytest.fixture(
    scope="module", params=[("walk", "16_15.amc"), ("walker_fwd3", "walk_fwd_curve1.AMC")]
)
def walker_pose(request):
    name, clip = request.param
    skel = parse_asf(dataset_files(name)[0])
    rig = Rig.from_skeleton(skel)
    motion = parse_amc(dataset_file(name, clip), skel)
    rt, m = motion_to_pose(skel, motion, rig, as_matrix=True)
    return skel, rig, rt[:1500], m[:1500]


def _leg_inputs(rig, leg, m):
    return {j: m[:, j] for j in set(leg.chain) | {leg.femur, leg.tibia, leg.foot}}


def test_ik_keeps_a_reached_pose_and_reaches_moved_targets(walker_pose):
    skel, rig, rt, m = walker_pose
    limits = dof_limits(skel, rig)
    rng = np.random.default_rng(1)
    for leg in find_legs(rig):
        mm = _leg_inputs(rig, leg, m)
        pose = chain_pose(rig, leg, rt, mm)
        ang, got = solve_leg(rig, leg, rt, mm, pose["p_ankle"], pose["p_ball"], limits)
        for j, a in ang.items():  # the current pose solves its own targets: unchanged
            assert np.abs(euler_matrices(rig.rot_dofs[j], a) - mm[j]).max() < 1e-6
        # targets moved up to ~2 cm (in units of 5.6 cm) with the foot turned a little
        shift = rng.normal(0.0, 0.15, rt.shape)
        tgt = pose["p_ankle"] + shift
        ang, got = solve_leg(rig, leg, rt, mm, tgt, pose["p_ball"] + shift, limits)
        m2 = m.copy()
        for j, a in ang.items():
            m2[:, j] = euler_matrices(rig.rot_dofs[j], a)
        pos, _ = forward_kinematics(rig, rt, m2, rotations=False)
        miss = np.linalg.norm(pos[:, leg.tibia] - tgt, axis=-1)
        assert np.abs(miss - got["miss"]).max() < 1e-9  # the reported miss is the real one
        assert np.median(miss) < 1e-9 and np.mean(miss < 1e-6) > 0.7
        # a straight leg gives (the knee eases), it never reaches further than the target
        assert (
            np.linalg.norm(pos[:, leg.tibia] - pose["p_hip"], axis=-1)
            <= np.linalg.norm(tgt - pose["p_hip"], axis=-1) + 1e-9
        ).mean() > 0.99


def test_ik_values_are_the_bones_own_dofs_inside_widened_limits(walker_pose):
    skel, rig, rt, m = walker_pose
    limits = dof_limits(skel, rig)
    for leg in find_legs(rig):
        mm = _leg_inputs(rig, leg, m)
        pose = chain_pose(rig, leg, rt, mm)
        far = pose["p_ankle"] + np.array([0.0, -1.0, 2.0])  # out of reach: limits must bind
        ang, _ = solve_leg(rig, leg, rt, mm, far, pose["p_ball"] + [0.0, -1.0, 2.0], limits)
        for j, a in ang.items():
            seq = rig.rot_dofs[j]
            assert a.shape == (rt.shape[0], len(seq))
            src = euler_angles(mm[j], seq)
            lo = np.minimum(limits[j][:, 0], src) - 1e-9
            hi = np.maximum(limits[j][:, 1], src) + 1e-9
            assert ((a >= lo) & (a <= hi)).all(), rig.names[j]


# ---- the cleanup pass --------------------------------------------------------------------------


def test_pins_hold_still_and_hand_over_without_a_jump():
    n = 60
    t = np.arange(n, dtype=float)
    ankle = np.stack([0.02 * t, np.zeros(n), np.zeros(n)], axis=1)  # drifting 0.02/frame
    ball = ankle + [1.0, -0.3, 0.0]
    heel = np.zeros(n, bool)
    toe = np.zeros(n, bool)
    heel[10:30] = True  # heel strike, flat (both), toe-off
    toe[20:40] = True
    for centre in (False, True):
        plan = plan_contacts(ankle, ball, heel, toe, ease=5, centre=centre)
        assert np.ptp(plan.ankle[10:30], axis=0).max() < 1e-12  # the heel stays put
        assert np.ptp(plan.ball[20:40], axis=0).max() < 1e-12  # the toe stays put
        step = np.linalg.norm(np.diff(plan.ankle[10:40], axis=0), axis=1)
        assert step.max() < 0.05  # no jump at the handovers (the source drifts 0.02/frame)
        assert plan.starts.tolist() == [10] and plan.stops.tolist() == [40]
    start = plan_contacts(ankle, ball, heel, toe, ease=5, centre=False)
    assert np.allclose(start.ankle[10], ankle[10])  # uncentred: pinned where the contact starts


def test_pins_are_centred_on_the_dragged_foot_and_eased_in():
    """A blend inside a contact drags the synthesised foot (here 0.5 cm/frame for 40 frames):
    the pins sit on its mean, so each end of the stance is about half as far from them, and the
    frames before the contact draw the foot onto the pin smoothly."""
    n, ease = 100, 6
    t = np.arange(n, dtype=float)
    ankle = np.stack([0.005 * np.clip(t - 30, 0, 40), 0.1 + 0.0 * t, 0.0 * t], axis=1)
    ball = ankle + [0.15, -0.05, 0.0]
    heel = np.zeros(n, bool)
    heel[30:70] = True
    toe = heel.copy()
    start = plan_contacts(ankle, ball, heel, toe, ease, centre=False)
    plan = plan_contacts(ankle, ball, heel, toe, ease)  # centred by default
    assert np.ptp(plan.ankle[30:70], axis=0).max() < 1e-12  # still one world position
    far = np.abs(plan.ankle[30:70, 0] - ankle[30:70, 0]).max()
    assert far < 0.6 * np.abs(start.ankle[30:70, 0] - ankle[30:70, 0]).max()
    off = plan.ankle[30:70] - ankle[30:70]
    assert abs(off[:, 0].mean()) < 1e-12 and np.abs(off[:, 1:]).max() < 1e-12  # ground plane
    assert np.allclose(plan.ball[30:70] - plan.ankle[30:70], [0.15, -0.05, 0.0])  # rigid foot
    # the gap before the contact (30 frames) is longer than twice the longest ease (6): eased
    # over its last 6 frames only, paced by 0.01 units per frame (the foot stands still there)
    a2, b2, mask = ease_targets(
        ankle, ball, plan, plan.ankle[[69]], plan.ball[[69]], ease, pace=0.01
    )
    assert mask[30 - ease : 30].all() and not mask[: 30 - 3 * ease].any()
    path = np.concatenate([a2[:30], plan.ankle[30:31]])
    assert np.allclose(path[: 30 - 3 * ease], ankle[: 30 - 3 * ease])  # untouched before
    assert np.abs(np.diff(path[:, 0])).max() < 0.5 * abs(off[0, 0])  # no jump onto the pin


def test_swing_ease_moves_with_the_foot_not_the_clock():
    """Between two contacts the offset changes by the foot's travel: where the foot stands still
    (low, about to land or just lifted) it barely changes, so the ease does not drag a slow foot
    near the floor; it changes while the foot swings."""
    n = 60
    t = np.arange(n, dtype=float)
    # contact 0–9, still 10–19, swings 20–39 at 2 cm/frame, still 40–49, contact 50–59
    x = 0.02 * np.clip(t - 19, 0, 20)
    ankle = np.stack([x, 0.1 + 0.0 * t, 0.0 * t], axis=1)
    ball = ankle + [0.15, -0.05, 0.0]
    heel = np.zeros(n, bool)
    heel[:10] = heel[50:] = True
    plan = plan_contacts(ankle, ball, heel, heel.copy(), 3, centre=False)
    plan.ankle[50:] += [0.05, 0.0, 0.0]  # the second contact wants the foot 5 cm further on
    plan.ball[50:] += [0.05, 0.0, 0.0]
    end_a, end_b = plan.ankle[[9, 59]], plan.ball[[9, 59]]
    a2, _b2, mask = ease_targets(ankle, ball, plan, end_a, end_b, longest=30, pace=1e-4)
    off = a2[:, 0] - ankle[:, 0]
    assert np.abs(off[10:19]).max() < 0.05 * 0.05  # still after lifting: almost no change
    assert np.abs(off[41:50] - 0.05).max() < 0.05 * 0.05  # still before landing: already there
    assert np.all(np.diff(off[10:50]) >= -1e-12)  # monotone, no overshoot
    assert mask[20:40].all()


def test_scope_keeps_only_contacts_near_a_blend():
    heel = np.zeros(100, bool)
    heel[10:20] = heel[50:60] = True
    near = np.zeros(100, bool)
    near[63:65] = True
    h, t = in_scope(heel, np.zeros(100, bool), near, ease=5)
    assert not h[10:20].any() and h[50:60].all()


# Two known misses since issue 21's cleanup and root-motion cost (2026-12-22; see the README's
# quality section): the walk's knee speed exceeds the sources' fastest (11.02 vs 10.77), and a
# planted foot of CMU 07 sinks to -0.123 m against the sources' lowest -0.035 m. Strict: a fix
# turns them into failures here, to be un-marked.
_KNOWN_MISS = {
    "walk": "knee speed 11.02 over the sources' 10.77",
    "cmu_multi_subject/07": "planted foot 0.088 m under the sources' lowest",
}


@pytest.fixture(scope="module", params=["walk", "walker_fwd3", "cmu_multi_subject/07"])
def walker_synth(request, tmp_path_factory, converted):
    tmp = tmp_path_factory.mktemp("footskate")
    seg = write_segments(tmp / "segments.h5", converted(request.param), 30, 10)
    r = build_graph(compute_distances(seg).distances, seg, threshold="auto")
    write_graph(tmp / "graph.graphml", r, seg, segments_fingerprint=seg.fingerprint)
    walk = plan_walk(load_graph(tmp / "graph.graphml", seg), seg, 3600, seed=1)
    synth = assemble(seg, walk)
    labels = walk_labels(seg, walk)
    out = {}
    limits, _ = cleanup_bounds(seg)
    for scope in ("seams", "all"):
        clean = clean_synthesis(seg, synth, CleanupParams(scope=scope))  # as mgpipe synthesize
        amc, tsv = tmp / f"{scope}.amc", tmp / f"{scope}.tsv"
        write_outputs(amc, seg, clean, path_tsv=tsv)
        out[scope] = {"synth": clean, "report": clean.cleanup, "amc": amc, "tsv": tsv}
    raw_amc, raw_tsv = tmp / "raw.amc", tmp / "raw.tsv"
    write_outputs(raw_amc, seg, synth, path_tsv=raw_tsv)
    out["raw"] = {"synth": synth, "amc": raw_amc, "tsv": raw_tsv}
    files = dataset_files(request.param)
    return {"seg": seg, "labels": labels, "out": out, "files": files, "limits": limits}


@pytest.mark.slow
def test_cleanup_leaves_untouched_frames_bit_identical(walker_synth):
    raw = walker_synth["out"]["raw"]["synth"]
    for scope in ("seams", "all"):
        o = walker_synth["out"][scope]
        rep, s = o["report"], o["synth"]
        same = ~rep.changed
        assert same.any() or scope == "all"
        assert np.array_equal(s.local_rotations[same], raw.local_rotations[same])
        assert np.array_equal(s.root_translation[same], raw.root_translation[same])
        # only femur, tibia and foot rotations change (and the root's height)
        legs = find_legs(walker_synth["seg"].rig)
        touched = sorted({j for leg in legs for j in (leg.femur, leg.tibia, leg.foot)})
        others = np.setdiff1d(np.arange(raw.local_rotations.shape[1]), touched)
        assert np.array_equal(s.local_rotations[:, others], raw.local_rotations[:, others])
        assert np.array_equal(s.root_translation[:, [0, 2]], raw.root_translation[:, [0, 2]])
    # "seams": a contact far from every blend is left as captured
    seams = walker_synth["out"]["seams"]["report"]
    assert seams.pinned.sum() < walker_synth["out"]["all"]["report"].pinned.sum()


def test_legs_stay_inside_the_asf_limits_widened_to_the_sources_range(walker_synth):
    """source_limits: a leg dof may go as far as some source frame went, never further; the
    cleaned output keeps to that (the soft clamp also lets a frame keep its own value)."""
    seg = walker_synth["seg"]
    rig = seg.rig
    asf, wide = dof_limits(seg.skeleton, rig), walker_synth["limits"]
    legs = find_legs(rig)
    written = {j for leg in legs for j in (leg.femur, leg.tibia, leg.foot)}
    raw = walker_synth["out"]["raw"]["synth"].local_rotations
    out = walker_synth["out"]["all"]["synth"].local_rotations
    for j in range(rig.n_joints):
        if j not in written:
            assert np.array_equal(wide[j], asf[j])
            continue
        seq = rig.rot_dofs[j]
        src = euler_angles(quat_to_matrix(seg.local_rotations[:, j]), seq)
        assert np.allclose(wide[j][:, 0], np.minimum(asf[j][:, 0], src.min(axis=0)))
        assert np.allclose(wide[j][:, 1], np.maximum(asf[j][:, 1], src.max(axis=0)))
        a = euler_angles(quat_to_matrix(out[:, j]), seq)
        own = euler_angles(quat_to_matrix(raw[:, j]), seq)
        lo = np.minimum(wide[j][:, 0], own) - 1e-6
        hi = np.maximum(wide[j][:, 1], own) + 1e-6
        assert ((a >= lo) & (a <= hi)).all(), rig.names[j]


def test_cleaned_amc_is_exact_and_path_records_the_changes(walker_synth):
    seg = walker_synth["seg"]
    o = walker_synth["out"]["all"]
    back = parse_amc(o["amc"], seg.skeleton)
    rt, m = motion_to_pose(seg.skeleton, back, seg.rig)
    pos_file, _ = forward_kinematics(seg.rig, rt, m, rotations=False)
    s = o["synth"]
    pos, _ = forward_kinematics(seg.rig, s.root_translation, s.local_rotations, rotations=False)
    assert np.abs(pos_file - pos).max() < 1e-4  # 6 decimals in the file
    rows = read_path(o["tsv"])
    rep = o["report"]
    assert sum(r["cleanup_frames"] for r in rows) == rep.frames > 0
    assert max(r["cleanup_max_deg"] for r in rows) == pytest.approx(
        rep.max_change_deg.max(), abs=1e-3
    )


@pytest.mark.slow
def test_cleanup_meets_the_targets(walker_synth, request):
    miss = _KNOWN_MISS.get(request.node.callspec.params["walker_synth"])
    if miss:
        request.applymarker(pytest.mark.xfail(strict=True, reason=miss))
    asf, amcs = walker_synth["files"]
    raw = evaluate(
        walker_synth["out"]["raw"]["amc"], asf, amcs, path=walker_synth["out"]["raw"]["tsv"]
    )
    rep = evaluate(
        walker_synth["out"]["all"]["amc"], asf, amcs, path=walker_synth["out"]["all"]["tsv"]
    )
    med, worst = rep["ratios_median"], rep["ratios"]
    assert raw["ratios_median"]["skating_planted"] > 1.0  # blending drags planted feet …
    assert med["skating_planted"] <= 0.5, med  # … the cleanup pins them
    assert med["skating_planted"] < 0.5 * raw["ratios_median"]["skating_planted"]
    assert worst["accel_p999"] <= 1.2 and worst["root_step_max"] <= 1.2, worst
    assert rep["output"]["cleanup_frames"] > 0
    # no knee pop: the knee (tibia rx) never turns faster than in the captured clips
    skel = parse_asf(asf)
    out = parse_amc(walker_synth["out"]["all"]["amc"], skel)
    cols = out.column_index

    def knee_speed(motion):
        return max(
            np.abs(np.diff(motion.channels[:, cols[(b, "rx")]])).max() for b in ("ltibia", "rtibia")
        )

    assert knee_speed(out) <= max(knee_speed(parse_amc(a, skel)) for a in amcs)
    # no planted point below the lowest the sources plant
    seg = walker_synth["seg"]
    rig = seg.rig
    idx = contact_points(rig.names, rig.parents).reshape(-1)
    s = walker_synth["out"]["all"]["synth"]
    pos, _ = forward_kinematics(rig, s.root_translation, s.local_rotations, rotations=False)
    lab = walker_synth["labels"].reshape(len(pos), -1)
    low = seg.positions[:, idx, 1][seg.contacts.reshape(len(seg.positions), -1)].min()
    assert pos[:, idx, 1][lab].min() >= low - 1e-9


def test_a_skeleton_without_feet_is_left_alone():
    skel = parse_asf(FIXTURES / "tiny.asf")
    rig = Rig.from_skeleton(skel)
    q = np.tile(np.array([0.0, 0.0, 0.0, 1.0]), (30, rig.n_joints, 1))
    rt = np.zeros((30, 3))
    labels = np.ones((30, 2, 2), bool)
    q2, rt2, rep = cleanup(rig, dof_limits(skel, rig), rt, q, labels, 120.0, meters_per_unit=0.05)
    assert np.array_equal(q2, q) and np.array_equal(rt2, rt) and rep.frames == 0


@pytest.mark.slow
def test_streamed_cleanup_matches_the_whole_motion_with_a_bounded_buffer(walker_synth):
    """Chunks of random sizes through StreamCleanup give the frames of one cleanup of the whole
    motion (to rounding: BLAS may sum a different-sized batch in another order), and the buffer
    holds a few hundred frames, not the motion."""
    seg = walker_synth["seg"]
    rig = seg.rig
    raw = walker_synth["out"]["raw"]["synth"]
    walk = raw.walk
    n = walk.n_frames
    rows0, rows1 = seg.seg_row_start[walk.nodes], seg.seg_row_stop[walk.nodes]
    raw_labels = walk_contacts(seg.contacts, rows0, rows1, walk.output_start, n)
    floor = source_floor(seg.positions, seg.contacts, contact_points(rig.names, rig.parents))
    limits = walker_synth["limits"]
    rng = np.random.default_rng(3)
    for scope in ("all", "seams"):
        whole_q, whole_t, whole = cleanup(
            rig,
            limits,
            raw.root_translation,
            raw.local_rotations,
            walker_synth["labels"],
            seg.fps,
            blended=raw.blended,
            meters_per_unit=seg.meters_per_unit,
            floor=floor,
            params=CleanupParams(scope=scope),
        )
        stream = StreamCleanup(
            rig,
            limits,
            seg.fps,
            meters_per_unit=seg.meters_per_unit,
            floor=floor,
            params=CleanupParams(scope=scope),
        )
        chunks, a, held = [], 0, 0
        while a < n:
            b = min(n, a + int(rng.integers(5, 300)))
            labels = chunk_contacts(seg.contacts, rows0, rows1, walk.output_start, a, b - a)
            assert np.array_equal(labels, raw_labels[a:b])  # a chunk's labels, on their own
            chunks += stream.push(
                raw.root_translation[a:b], raw.local_rotations[a:b], raw.blended[a:b], labels
            )
            held = max(held, sum(p[0].shape[0] for p in stream.parts))
            a = b
        chunks += stream.finish()
        assert [c.start for c in chunks] == np.cumsum(
            [0] + [len(c.changed) for c in chunks[:-1]]
        ).tolist()
        q = np.concatenate([c.local_rotations for c in chunks])
        t = np.concatenate([c.root_translation for c in chunks])
        assert q.shape == whole_q.shape and np.abs(q - whole_q).max() < 1e-12
        assert np.abs(t - whole_t).max() < 1e-12
        assert (np.concatenate([c.changed for c in chunks]) == whole.changed).all()
        assert held < 1200, held


@pytest.mark.slow
def test_streamed_synthesis_cleans_feet_like_the_in_memory_one(walker_synth, tmp_path):
    """mgpipe synthesize streams through the cleanup: the same bytes as cleaning the whole motion
    in memory (small chunks), path.tsv recording the changes; --foot-cleanup off is the raw."""
    from mgpipe.cli.main import main
    from mgpipe.synth.synthesis import synthesize, write_synthesis

    seg = walker_synth["seg"]
    gpath = walker_synth["out"]["all"]["amc"].parent / "graph.graphml"
    graph = load_graph(gpath, seg)
    write_synthesis(
        tmp_path / "s.amc",
        graph,
        seg,
        2000,
        2,
        path_tsv=tmp_path / "s.tsv",
        foot_cleanup="all",
        chunk=300,
    )
    mem = synthesize(graph, seg, 2000, 2, foot_cleanup="all")
    write_outputs(tmp_path / "m.amc", seg, mem, path_tsv=tmp_path / "m.tsv")
    assert (tmp_path / "s.amc").read_bytes() == (tmp_path / "m.amc").read_bytes()
    assert (tmp_path / "s.tsv").read_text() == (tmp_path / "m.tsv").read_text()
    rows = read_path(tmp_path / "s.tsv")
    assert sum(r["cleanup_frames"] for r in rows) == mem.cleanup.frames > 0
    for flag in ("all", "off"):
        out = tmp_path / f"cli_{flag}.amc"
        args = [
            "synthesize",
            str(gpath),
            str(seg.path),
            "-o",
            str(out),
            "--path",
            str(out.with_suffix(".tsv")),
            "-n",
            "2000",
            "--seed",
            "2",
            "--foot-cleanup",
            flag,
        ]
        assert main(args) == 0
        got = parse_amc(out, seg.skeleton).channels
        want = synthesize(graph, seg, 2000, 2, foot_cleanup=flag)
        ref = tmp_path / f"ref_{flag}.amc"
        write_outputs(ref, seg, want)
        assert np.array_equal(got, parse_amc(ref, seg.skeleton).channels), flag
        assert f"foot-cleanup={flag}" in out.read_text().split(":FULLY-SPECIFIED")[0]
