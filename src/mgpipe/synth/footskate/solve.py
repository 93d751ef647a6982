"""The per-window solve of the footskate cleanup: contact plans for both legs, the root lowered
where a pin is out of easy reach, and the legs solved onto their pins with ``mgpipe.motion.ik``
(analytic two-bone IK written back as the femur, tibia and foot dofs). Vectorised over frames;
Python loops run over the two legs."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import gaussian_filter1d

from ...core.blas import blas_one_thread
from ...motion.ik import Leg, chain_pose, find_legs, leg_matrices, leg_reach, solve_leg
from ...motion.kinematics import Rig
from ...motion.rotations import euler_quats
from .params import PACE_MPS, SINK_M, CleanupParams
from .plan import FootPlan, ease_targets, in_scope, plan_contacts


@dataclass
class CleanupReport:
    """What the cleanup changed, per output frame."""

    changed: np.ndarray  # (N,) bool: some leg joint of this frame was rewritten
    max_change_deg: np.ndarray  # (N,) largest change of a leg joint's local rotation (degrees)
    miss: np.ndarray  # (N, 2) how far each ankle stayed from its target (ASF units; 0 = reached)
    pinned: np.ndarray  # (N, 2, 2) the labels that were pinned (after the scope)
    root_lowered: np.ndarray | None = None  # (N,) how far the root was lowered (ASF units)

    @property
    def frames(self) -> int:
        return int(self.changed.sum())


def cleanup(
    rig: Rig,
    limits: list[np.ndarray],
    root_translation: np.ndarray,
    local_rotations: np.ndarray,
    contacts: np.ndarray,
    fps: float,
    *,
    meters_per_unit: float,
    blended: np.ndarray | None = None,
    floor: np.ndarray | None = None,
    params: CleanupParams | None = None,
) -> tuple[np.ndarray, np.ndarray, CleanupReport]:
    """Pin the planted feet; returns new local rotations (N,J,4) and root translation (N,3)
    (copies where changed) and the report. ``floor`` (2,): the lowest height a planted heel and
    toe may have (ASF units; ``source_floor``), None for no limit; ``params``: the options
    (default ``CleanupParams()``).

    ``contacts`` (N,2,2) labels; ``blended`` (N,) marks the blended frames (scope ``"seams"``);
    ``limits`` from ``ik.dof_limits``. Only femur, tibia and foot rotations change.
    """
    legs = find_legs(rig)
    cols = {} if legs is None else {j: local_rotations[:, j] for j in leg_joints(legs)}
    new, root, report = clean_columns(
        rig,
        limits,
        root_translation,
        cols,
        local_rotations.shape[0],
        contacts,
        fps,
        meters_per_unit=meters_per_unit,
        blended=blended,
        floor=floor,
        params=params,
    )
    out = local_rotations.copy()
    for j, q in new.items():
        out[:, j] = q
    return out, root, report


def leg_joints(legs: list[Leg]) -> list[int]:
    """Every joint whose rotation the cleanup reads: the legs' chains from the root, femur,
    tibia and foot."""
    return sorted({j for leg in legs for j in (*leg.chain, leg.femur, leg.tibia, leg.foot)})


def clean_columns(
    rig: Rig,
    limits: list[np.ndarray],
    root_translation: np.ndarray,
    cols: dict[int, np.ndarray],
    n: int,
    contacts: np.ndarray,
    fps: float,
    *,
    meters_per_unit: float,
    blended: np.ndarray | None = None,
    floor: np.ndarray | None = None,
    params: CleanupParams | None = None,
) -> tuple[dict[int, np.ndarray], np.ndarray, CleanupReport]:
    """``cleanup`` on the joints it reads only (``cols``: joint → (N,4) local rotations, the
    ``leg_joints``), without copying the rest of the pose: the new (N,4) rotations of the joints
    it rewrites (femur, tibia, foot), the root translation and the report."""
    with blas_one_thread():
        return _clean(
            rig,
            limits,
            root_translation,
            cols,
            n,
            contacts,
            fps,
            meters_per_unit,
            blended,
            floor,
            params or CleanupParams(),
        )


def _clean(
    rig: Rig,
    limits: list[np.ndarray],
    root_translation: np.ndarray,
    cols: dict[int, np.ndarray],
    n: int,
    contacts: np.ndarray,
    fps: float,
    meters_per_unit: float,
    blended: np.ndarray | None,
    floor: np.ndarray | None,
    p: CleanupParams,
) -> tuple[dict[int, np.ndarray], np.ndarray, CleanupReport]:
    """``clean_columns`` in named steps: plans, root lowering, solves, the new rotations."""
    report = CleanupReport(
        changed=np.zeros(n, dtype=bool),
        max_change_deg=np.zeros(n),
        miss=np.zeros((n, 2)),
        pinned=np.zeros((n, 2, 2), dtype=bool),
    )
    legs = find_legs(rig)
    if legs is None or n == 0:
        return {}, root_translation, report
    ease = p.ease(fps)
    near = None
    if p.scope == "seams":
        near = np.zeros(n, dtype=bool) if blended is None else np.asarray(blended, dtype=bool)
    feet = _plan_legs(
        rig,
        legs,
        root_translation,
        cols,
        contacts,
        near,
        ease,
        p.leash / meters_per_unit,
        floor,
        report,
    )
    for foot in feet:
        _lift_heel(rig, foot)
    lower = _lowering(_root_need(rig, feet, n), p.max_lower / meters_per_unit, ease)
    root, results, _dip = _solve_legs(
        rig,
        limits,
        root_translation,
        feet,
        lower,
        p.swing(fps),
        PACE_MPS / fps / meters_per_unit,
        p.knee_sigma,
        SINK_M / meters_per_unit,
        n,
    )
    if lower.any():
        report.root_lowered = lower
        report.changed |= lower > 0
    new: dict[int, np.ndarray] = {}
    for f, res in enumerate(results):
        if res is not None:
            rows, angles, got = res
            _write(rig, cols, new, report, rows, angles)
            report.miss[rows, f] = got["miss"]
    return new, root, report


@dataclass
class _Leg:
    """One leg's plan: its chain, contact plan, pose (``ik.chain_pose``) and rotation matrices."""

    leg: Leg
    plan: FootPlan
    pose: dict[str, np.ndarray]
    m: dict[int, np.ndarray]
    quiet: np.ndarray  # (N,) contacts left unpinned (out of scope)


def _plan_legs(
    rig: Rig,
    legs: list[Leg],
    root_translation: np.ndarray,
    cols: dict[int, np.ndarray],
    contacts: np.ndarray,
    near: np.ndarray | None,
    ease: int,
    radius: float,
    floor: np.ndarray | None,
    report: CleanupReport,
) -> list[_Leg]:
    """Per leg the contacts in scope (recorded in ``report.pinned``) and their plan."""
    out = []
    for f, leg in enumerate(legs):
        heel, toe = in_scope(contacts[:, f, 0], contacts[:, f, 1], near, ease)
        report.pinned[:, f, 0], report.pinned[:, f, 1] = heel, toe
        m = leg_matrices(rig, leg, cols)
        pose = chain_pose(rig, leg, root_translation, m)
        plan = plan_contacts(pose["p_ankle"], pose["p_ball"], heel, toe, ease, radius, floor)
        quiet = (contacts[:, f, 0] | contacts[:, f, 1]) & ~(heel | toe)
        out.append(_Leg(leg, plan, pose, m, quiet))
    return out


def _reach(rig: Rig, foot: _Leg, k: np.ndarray) -> np.ndarray:
    """(K,) how far the hip may reach the ankle at frames k before the knee eases: 12° short of
    straight, or as straight as the synthesised frame already is (``ik.solve_leg``)."""
    leg, pose, m = foot.leg, foot.pose, foot.m
    reach = leg_reach(rig, leg, m[leg.tibia][k], r_rel=pose["r_tibia"][k])
    return np.maximum(reach, np.linalg.norm(pose["p_ankle"][k] - pose["p_hip"][k], axis=1))


def _lift_heel(rig: Rig, foot: _Leg) -> None:
    """Where a pinned toe's ankle target is out of reach, raise the heel about the ball just
    enough (in place, ``plan.ankle``): the ankle moves along the circle of the foot's length
    about the pinned ball to the nearest point in reach, as a stance ends with the heel rising.
    The ball stays pinned and the body stays at its height."""
    plan, hip = foot.plan, foot.pose["p_hip"]
    k = np.flatnonzero(plan.contact & plan.pinned[:, 1])
    if k.size == 0:
        return
    b, a0 = plan.ball[k], plan.ankle[k]
    reach = _reach(rig, foot, k)
    far = np.linalg.norm(a0 - hip[k], axis=1) > reach
    k, b, a0, reach, h = k[far], b[far], a0[far], reach[far], hip[k][far]
    if k.size == 0:
        return
    foot_len = np.linalg.norm(a0 - b, axis=1)
    to_hip = h - b
    dist = np.linalg.norm(to_hip, axis=1)
    u = to_hip / dist[:, None]
    # a ball beyond reach itself: the foot points at the hip (the nearest it gets), so the
    # target moves on continuously and the lowering takes the rest
    cos_a = np.clip((dist**2 + foot_len**2 - reach**2) / (2.0 * dist * foot_len), -1.0, 1.0)
    v = a0 - b
    e = v - np.sum(v * u, axis=1, keepdims=True) * u  # towards the wanted ankle, ⟂ u
    e_n = np.linalg.norm(e, axis=1, keepdims=True)
    e = e / np.where(e_n > 1e-12, e_n, 1.0)
    a = b + foot_len[:, None] * (cos_a[:, None] * u + np.sqrt(1.0 - cos_a**2)[:, None] * e)
    plan.ankle[k] = a


def _root_need(rig: Rig, feet: list[_Leg], n: int) -> np.ndarray:
    """(N,) how far the root would have to come down for each pinned ankle to be in reach
    (shared by both legs: the larger)."""
    need = np.zeros(n)
    for foot in feet:
        plan, pose = foot.plan, foot.pose
        k = np.flatnonzero(plan.contact)
        if k.size:
            w = plan.ankle[k] - pose["p_hip"][k]
            reach = _reach(rig, foot, k)
            flat = np.hypot(w[:, 0], w[:, 2])
            drop = -w[:, 1] - np.sqrt(np.maximum(reach**2 - flat**2, 0.0))
            # a pin out of reach even straight below the hip is let go (the foot gives): lowering
            # the body towards it would only push the straight leg's foot into the floor
            drop = np.where(flat < reach, drop, 0.0)
            need[k] = np.maximum(need[k], drop)  # k: distinct frames (ufunc.at is slow)
    return need


def _solve_legs(
    rig: Rig,
    limits: list[np.ndarray],
    root_translation: np.ndarray,
    feet: list[_Leg],
    lower: np.ndarray,
    swing: int,
    pace: float,
    knee_sigma: float,
    sink: float,
    n: int,
):
    """Both legs' final solves with the root lowered by ``lower``: the root, per leg None (left
    alone) or (rows, new dof angles, what the solve reached), and how far a planted point ended
    below its pin (N,): lowering must not push a foot into the floor (it can, where a limit stops
    the hip swinging the leg back)."""
    root = root_translation
    if lower.any():
        root = root_translation.copy()
        root[:, 1] -= lower
    lowered = lower > 0
    dip = np.zeros(n)
    results = []
    for foot in feet:
        leg, plan, pose, m = foot.leg, foot.plan, foot.pose, foot.m
        if not (plan.contact.any() or lowered.any()):
            results.append(None)
            continue
        ankle, ball = pose["p_ankle"], pose["p_ball"]
        ends = plan.stops - 1  # pass 1: where each contact leaves the foot (IK is per frame)
        _, got = _solve(
            rig, leg, limits, root, m, ends, plan.ankle, plan.ball, pose=pose, drop=lower
        )
        a2, b2, eased = ease_targets(
            ankle, ball, plan, got["ankle"], got["ball"], swing, pace, foot.quiet
        )
        # the final solve over contact and ease frames (and where the root was lowered: a
        # free foot keeps its captured path), knee changes smoothed over time
        rows = np.flatnonzero(plan.contact | eased | lowered)
        a2[plan.contact], b2[plan.contact] = plan.ankle[plan.contact], plan.ball[plan.contact]
        smooth = _smoother(rows, n, knee_sigma)
        toe_floor = np.where(plan.pinned[:, 1], plan.ball[:, 1] - sink, -np.inf)
        new, got = _solve(
            rig, leg, limits, root, m, rows, a2, b2, smooth, sink, toe_floor, pose, lower
        )
        for point, key, tgt in ((0, "ankle", plan.ankle), (1, "ball", plan.ball)):
            on = plan.pinned[rows, point]
            r = rows[on]
            dip[r] = np.maximum(dip[r], tgt[r, 1] - got[key][on, 1])
        results.append((rows, new, got))
    return root, results, dip


def _lowering(need: np.ndarray, cap: float, ease: int) -> np.ndarray:
    """(N,) smooth root lowering covering ``need`` (capped at ``cap``): a running max over
    ``ease`` frames each side, then a Gaussian of σ = ease/2, so it sets in and lifts off gently
    (the knee's easing takes what is left)."""
    if cap <= 0 or not need.any():
        return np.zeros_like(need)
    from scipy.ndimage import maximum_filter1d

    wide = maximum_filter1d(np.minimum(need, cap), size=2 * ease + 1, mode="constant")
    out = gaussian_filter1d(wide, max(ease / 2.0, 1.0), mode="constant")
    out[out < 1e-9] = 0.0
    return out


def _solve(
    rig: Rig,
    leg,
    limits: list[np.ndarray],
    root_translation: np.ndarray,
    m: dict[int, np.ndarray],
    rows: np.ndarray,
    ankle_target: np.ndarray,
    ball_target: np.ndarray,
    knee_filter=None,
    sink: float = 0.0,
    toe_floor: np.ndarray | None = None,
    pose: dict[str, np.ndarray] | None = None,
    drop: np.ndarray | None = None,
) -> tuple[dict[int, np.ndarray], dict[str, np.ndarray]]:
    """Leg IK at ``rows`` towards the targets (N,3) there (``toe_floor`` (N,)). ``pose``: the
    leg's ``chain_pose`` over all N frames before the root was lowered by ``drop`` (N,): a lowered
    root only moves the hip down, so its FK is reused."""
    if rows.size == 0:
        return {}, {k: np.zeros((0, 3)) for k in ("ankle", "ball")} | {"miss": np.zeros(0)}
    hip = None
    if pose is not None:
        p_hip = pose["p_hip"][rows].copy()
        if drop is not None:
            p_hip[:, 1] -= drop[rows]
        hip = {"p_hip": p_hip} | {k: pose[k][rows] for k in ("g_hip", "g_femur", "r_tibia")}
    return solve_leg(
        rig,
        leg,
        root_translation[rows],
        {j: v[rows] for j, v in m.items()},
        ankle_target[rows],
        ball_target[rows],
        limits,
        knee_filter,
        sink,
        None if toe_floor is None else toe_floor[rows],
        hip,
    )


def _smoother(rows: np.ndarray, n: int, sigma: float):
    """A knee filter for ``ik.solve_leg``: Gaussian smoothing over output time, the frames left
    alone counting as no change (so changes also fade in and out at the edges)."""
    if sigma <= 0:
        return None

    def smooth(delta: np.ndarray) -> np.ndarray:
        full = np.zeros(n)
        full[rows] = delta
        return gaussian_filter1d(full, sigma, mode="nearest")[rows]

    return smooth


def _write(
    rig: Rig,
    cols: dict[int, np.ndarray],
    new: dict[int, np.ndarray],
    report: CleanupReport,
    rows: np.ndarray,
    angles: dict[int, np.ndarray],
) -> None:
    """Store new dof angles as quaternions (on the old ones' hemisphere) in ``new`` (joint →
    (N,4), a copy of its ``cols`` column) and record the change."""
    for j, ang in angles.items():
        q = euler_quats(rig.rot_dofs[j], ang)
        old = cols[j][rows]
        dot = np.sum(q * old, axis=-1)
        q = np.where((dot < 0)[:, None], -q, q)
        change = 2.0 * np.arccos(np.clip(np.abs(dot), 0.0, 1.0))
        report.max_change_deg[rows] = np.maximum(report.max_change_deg[rows], np.degrees(change))
        col = new[j] = np.array(cols[j], dtype=float)  # each joint is written once (one leg)
        col[rows] = q
    report.changed[rows] = True
