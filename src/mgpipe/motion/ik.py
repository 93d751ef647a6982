"""Analytic two-bone leg IK written back as the skeleton's own dofs (docs/formats.md, cleanup).

A leg is hip → knee → ankle → ball: the femur (3 dofs in CMU), the tibia (the knee hinge, 1 dof)
and the foot (2 dofs). Given, per frame, a target for the ankle and a direction for the foot
(ankle → ball), the solve is closed form and vectorised over frames:

1. knee: the hinge angle that makes the hip–ankle distance equal the target distance (law of
   cosines about the tibia's own dof axis, the solution nearer the current angle). Near full
   extension the distance is eased (never straighter than the source frame or ``MIN_BEND``), so
   the knee cannot pop; the ankle then falls short along the hip → target line ("the foot gives")
   — a bone is never stretched;
2. femur: the smallest rotation that swings the hip → ankle vector onto the target (the knee stays
   in its plane as far as the target allows);
3. foot: its two dofs turned so the foot points along the wanted direction (2 dofs fix a
   direction exactly; its roll is what they leave).

Every value is clamped to the bone's ASF ``limits`` widened to the source frame's own value (a dof
is never pushed further outside its limits than the capture already was). Results are local
rotation matrices ``M`` whose Euler decomposition in the bone's dof order gives the AMC values
exactly (the femur has all three axes; the tibia's ``M`` is a pure rotation about its dof axis;
the foot's is built from its two dof angles).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..core.skeleton import Skeleton
from .kinematics import Rig
from .rotations import (
    AXIS_INDEX,
    euler_angles,
    euler_matrices,
    in_rest_axes,
    post_turn,
    quat_to_matrix,
    rotate,
    rotation_between,
    turn,
    unit,
    wrap_angle,
)

MIN_BEND = np.radians(2.0)  # the knee is never straighter than this (or the source frame)
SOFT_BAND = np.radians(10.0)  # extension is eased over this band above MIN_BEND
LIMIT_BAND = np.radians(5.0)  # dofs saturate softly over this band inside their limits
MAX_HOLD_BEND = np.radians(10.0)  # largest extra knee bend that holds an ankle up to its target


@dataclass(frozen=True)
class Leg:
    """Joint indices of one leg; ``chain`` runs from the root to ``hip`` (whose position is the
    hip joint centre: positions are bone ends)."""

    chain: tuple[int, ...]
    hip: int
    femur: int
    tibia: int
    foot: int


def find_legs(rig: Rig, feet: tuple[str, str] | None = None) -> list[Leg] | None:
    """Both legs (of ``feet``, default the rig's), or None if a skeleton lacks the feet or their
    bones do not have the dofs the solve needs (femur 3 rotation dofs, tibia ≥ 1, foot ≥ 2)."""
    names = rig.names
    feet = feet or rig.feet
    if feet is None:
        return None
    legs = []
    for f in feet:
        if f not in names:
            return None
        foot = names.index(f)
        tibia = int(rig.parents[foot])
        femur = int(rig.parents[tibia]) if tibia > 0 else -1
        hip = int(rig.parents[femur]) if femur > 0 else -1
        if hip < 0:
            return None
        if len(rig.rot_dofs[femur]) != 3 or not rig.rot_dofs[tibia] or len(rig.rot_dofs[foot]) < 2:
            return None
        chain = [hip]
        while rig.parents[chain[-1]] >= 0:
            chain.append(int(rig.parents[chain[-1]]))
        legs.append(Leg(tuple(reversed(chain)), hip, femur, tibia, foot))
    return legs


def dof_limits(skel: Skeleton, rig: Rig) -> list[np.ndarray]:
    """Per joint, (dofs, 2) rotation limits in radians in the joint's dof order (±inf if none)."""
    scale = 1.0 if skel.angle_unit == "rad" else np.pi / 180.0
    out = []
    for j, name in enumerate(rig.names):
        seq = rig.rot_dofs[j]
        lim = np.full((len(seq), 2), [-np.inf, np.inf])
        b = skel.bones.get(name)
        if b is not None and b.limits:
            rot = [k for k, d in enumerate(b.dof) if d.startswith("r")]
            lim[:] = np.array([b.limits[k] for k in rot], dtype=float) * scale
        out.append(lim)
    return out


def chain_pose(
    rig: Rig, leg: Leg, root_t: np.ndarray, m: dict[int, np.ndarray]
) -> dict[str, np.ndarray]:
    """World rotations and positions along one leg (FK of its chain only, K frames).

    ``m``: joint → (K,3,3) local rotations for every joint of the chain and the leg (a joint
    missing from ``m`` has no rotation dofs: identity). Returns ``g_hip`` (the femur's parent
    rotation), ``p_hip``, ``g_femur``, ``p_knee``, ``g_tibia``, ``p_ankle``, ``g_foot``,
    ``p_ball``, and ``r_tibia``: the knee's local rotation in the femur's rest frame.
    """
    g = p = None
    for j in leg.chain:
        if g is None:
            g, p = in_rest_axes(rig.axes[j], m[j]), np.asarray(root_t, dtype=float)
            continue
        if j in m:
            g = g @ in_rest_axes(rig.axes[j], m[j])
        p = p + rotate(g, rig.offsets[j])
    out = {"g_hip": g, "p_hip": p}
    for j, gk, pk in ((leg.femur, "g_femur", "p_knee"), (leg.tibia, "g_tibia", "p_ankle")):
        r = in_rest_axes(rig.axes[j], m[j])
        g = g @ r
        p = p + rotate(g, rig.offsets[j])
        out[gk], out[pk] = g, p
    out["r_tibia"] = r
    g = g @ in_rest_axes(rig.axes[leg.foot], m[leg.foot])
    out["g_foot"], out["p_ball"] = g, p + rotate(g, rig.offsets[leg.foot])
    return out


def leg_matrices(rig: Rig, leg: Leg, local_rotations) -> dict[int, np.ndarray]:
    """``chain_pose``'s ``m`` from local rotations (``local_rotations[j]``: (K,4) quaternions of
    joint j): joints without rotation dofs whose rotations are all identity are left out."""
    out = {}
    for j in sorted(set(leg.chain) | {leg.femur, leg.tibia, leg.foot}):
        q = local_rotations[j]
        if j != leg.chain[0] and not rig.rot_dofs[j] and not np.any(q[:, :3]):
            continue
        out[j] = quat_to_matrix(q)
    return out


def _axis(name: str) -> np.ndarray:
    e = np.zeros(3)
    e[AXIS_INDEX[name]] = 1.0
    return e


def _clamp(angles: np.ndarray, src: np.ndarray, lim: np.ndarray) -> np.ndarray:
    """Keep angles (K, dofs) inside the limits widened to the source values (on the source's
    branch). Soft: within ``LIMIT_BAND`` of a bound values saturate along a tanh (slope 1 at the
    join), so a solution that runs into a limit bends away smoothly instead of with a kink.
    (Only the values past a soft zone's start are computed: most are inside.)"""
    angles = src + wrap_angle(angles - src)
    lo = np.minimum(lim[:, 0], src)
    hi = np.maximum(lim[:, 1], src)
    # the soft zones never reach past the source value (the source pose maps to itself)
    mid = 0.5 * (lo + hi)
    top = np.maximum(src, np.maximum(hi - LIMIT_BAND, mid))
    bot = np.minimum(src, np.minimum(lo + LIMIT_BAND, mid))
    out = angles.copy()
    for above, edge, bound, sign in ((angles > top, top, hi, 1.0), (angles < bot, bot, lo, -1.0)):
        if not above.any():
            continue
        e, a = edge[above], angles[above]
        band = sign * (bound[above] - e)
        soft = e + sign * band * np.tanh(sign * (a - e) / np.where(band > 0, band, 1.0))
        v = np.where(band > 0, soft, e)
        out[above] = np.where(np.isfinite(v), v, a)
    return out


def _knee_distance(x: np.ndarray, x_src: np.ndarray, x_min_bend: float, x_soft: float):
    """Ease the knee's extension: ``x`` = cos of the angle from straight that the target needs.

    Identity up to ``max(x_src, x_soft)``; above, it approaches ``max(x_src, x_min_bend)`` along a
    tanh (slope 1 at the join), so the knee never straightens past the source frame or
    ``MIN_BEND`` and its angle changes smoothly as the target moves out of reach.
    """
    top = np.maximum(x_src, x_min_bend)
    start = np.minimum(np.maximum(x_src, x_soft), top)
    band = top - start
    safe = np.where(band > 1e-12, band, 1.0)
    soft = start + band * np.tanh((x - start) / safe)
    return np.where(x <= start, x, np.where(band > 1e-12, soft, top))


def _bend_side(phi: np.ndarray, ang_tibia: np.ndarray, seq: str, lim: np.ndarray) -> np.ndarray:
    """±1: which of the two knee solutions bends the knee the natural way.

    The straight knee is at Δ = φ; a knee is bent to one side of it, and at (or near) straight
    the "current side" is ambiguous — choosing it per frame would flip the knee backwards. For a
    1-dof knee the natural side is towards the middle of its ASF limits (CMU: flexion, rx > 0);
    without limits, the side most frames are on. ``ang_tibia``: the knee's dof angles (K, dofs).
    """
    side = np.where(phi > 0, -1.0, 1.0)  # the current side
    if len(seq) == 1 and np.all(np.isfinite(lim[0])):
        straight = ang_tibia[:, 0] + phi
        return np.where(0.5 * (lim[0, 0] + lim[0, 1]) >= straight, 1.0, -1.0)
    return np.full(phi.shape, 1.0 if side.sum() >= 0 else -1.0)


def leg_reach(
    rig: Rig,
    leg: Leg,
    m_tibia: np.ndarray,
    bend: float = MIN_BEND + SOFT_BAND,
    r_rel: np.ndarray | None = None,
) -> np.ndarray:
    """(K,) hip–ankle distance with the knee bent ``bend`` radians short of straight, for the
    tibia poses ``m_tibia`` (K,3,3): how far the ankle reaches before the knee eases.
    ``r_rel``: ``chain_pose``'s ``r_tibia`` of these frames, when the caller has it."""
    f, t = rig.offsets[leg.femur], rig.offsets[leg.tibia]
    c0, rho, _ = _knee_terms(rig, leg, m_tibia, r_rel)
    return np.sqrt(np.maximum(f @ f + t @ t + 2.0 * (c0 + rho * np.cos(bend)), 0.0))


def _knee_terms(rig: Rig, leg: Leg, m_tibia: np.ndarray, r_rel: np.ndarray | None = None):
    """``c0, ρ, φ`` with hip–ankle distance² = |f|² + |t|² + 2(c0 + ρ cos(Δ − φ)) for a knee
    change Δ about the tibia's first dof axis (Rodrigues). ``r_rel``: ``m_tibia`` in the femur's
    rest frame, when the caller has it."""
    f, t = rig.offsets[leg.femur], rig.offsets[leg.tibia]
    c_t = rig.axes[leg.tibia]
    e = np.zeros(3)
    e[AXIS_INDEX[rig.rot_dofs[leg.tibia][0]]] = 1.0
    a = c_t @ e  # the hinge axis in the femur's frame (rest coordinates)
    if r_rel is None:
        r_rel = in_rest_axes(c_t, m_tibia)
    fp = rotate(np.swapaxes(r_rel, -1, -2), f)  # R_relᵀ f
    t_par = a * (a @ t)
    c0 = fp @ t_par
    alpha = fp @ (t - t_par)
    beta = fp @ np.cross(a, t)
    return c0, np.maximum(np.hypot(alpha, beta), 1e-12), np.arctan2(beta, alpha)


def solve_leg(
    rig: Rig,
    leg: Leg,
    root_t: np.ndarray,
    m: dict[int, np.ndarray],
    ankle_target: np.ndarray,
    ball_target: np.ndarray,
    limits: list[np.ndarray],
    knee_filter: Callable[[np.ndarray], np.ndarray] | None = None,
    sink: float = np.inf,
    toe_floor: np.ndarray | None = None,
    pose: dict[str, np.ndarray] | None = None,
) -> tuple[dict[int, np.ndarray], dict[str, np.ndarray]]:
    """New dof angles (K, dofs; radians, the joint's dof order) of femur, tibia and foot, and
    where the foot ended up:
    ``{"ankle": (K,3), "ball": (K,3), "miss": (K,) ankle distance from its target}`` (units).

    ``m`` holds the current local rotations of the chain and the leg (see ``chain_pose``);
    ``ankle_target``, ``ball_target`` (K,3) world positions; the foot is turned to point along
    ``ball_target − ankle_target`` (where the ankle falls short, the foot keeps that direction).
    ``knee_filter`` maps the K knee changes (radians) to the ones applied (a temporal smoothing:
    near full extension a millimetre of target moves the knee by degrees, so single-frame noise in
    the capture would otherwise become a knee pop). ``sink`` (units): how far below its target
    the ankle may end before the knee is bent to hold it there (default: no hold).
    ``toe_floor`` (K,): the lowest the ball may go (−inf: no limit); where the ankle falls short of
    a lifting heel the planned foot direction would push a planted toe into the floor, so the
    foot is pitched up to hold the toe there. ``pose``: ``chain_pose`` of these frames when the
    caller has it (``g_hip``, ``p_hip``, ``g_femur`` are used), saving its FK.
    """
    if pose is None:
        pose = chain_pose(rig, leg, root_t, m)
    g_hip, p_hip = pose["g_hip"], pose["p_hip"]
    f = rig.offsets[leg.femur]
    t = rig.offsets[leg.tibia]
    c_t = rig.axes[leg.tibia]
    seq_t = rig.rot_dofs[leg.tibia]
    c0, rho, phi = _knee_terms(rig, leg, m[leg.tibia], pose.get("r_tibia"))
    ff, tt = f @ f, t @ t
    w = ankle_target - p_hip
    d = np.linalg.norm(w, axis=-1)
    x = ((d * d - ff - tt) / 2.0 - c0) / rho  # cos(Δ − φ) wanted; straight leg at x = 1
    x_src = np.cos(phi)  # Δ = 0: the current knee
    x = _knee_distance(x, x_src, float(np.cos(MIN_BEND)), float(np.cos(MIN_BEND + SOFT_BAND)))
    psi = np.arccos(np.clip(x, -1.0, 1.0))
    ang_src = euler_angles(m[leg.tibia], seq_t)
    side = _bend_side(phi, ang_src, seq_t, limits[leg.tibia])
    delta = phi + side * psi
    delta = wrap_angle(delta)
    if knee_filter is not None:
        delta = knee_filter(delta)
    # tibia: M' = M · R_e(Δ), clamped (1-dof: the angle itself)
    m_t = post_turn(m[leg.tibia], AXIS_INDEX[seq_t[0]], delta)
    ang = _clamp(euler_angles(m_t, seq_t), ang_src, limits[leg.tibia])
    m_t = euler_matrices(seq_t, ang)
    ang_t = ang
    r_rel = in_rest_axes(c_t, m_t)
    # femur: swing the hip → ankle vector onto the target
    g_f = pose["g_femur"]
    u = np.einsum("kij,kj->ki", g_f, f + rotate(r_rel, t))
    g_f = rotation_between(unit(u), unit(w)) @ g_f
    c_f = rig.axes[leg.femur]
    m_f = in_rest_axes(c_f.T, np.swapaxes(g_hip, -1, -2) @ g_f)
    seq_f = rig.rot_dofs[leg.femur]
    ang_f = _clamp(euler_angles(m_f, seq_f), euler_angles(m[leg.femur], seq_f), limits[leg.femur])
    m_f = euler_matrices(seq_f, ang_f)
    g_f = g_hip @ in_rest_axes(c_f, m_f)
    g_t = g_f @ r_rel
    knee = p_hip + rotate(g_f, f)
    ankle = knee + rotate(g_t, t)
    # where a limit kept the femur from swinging the leg onto the target the ankle can end up
    # below it (into the floor): bend the knee until the ankle is at most ``sink`` below it
    floor = ankle_target[:, 1] - sink
    low = ankle[:, 1] < floor
    if low.any():
        hold = np.zeros(low.size)
        hold[low] = _knee_for_height(
            g_t[low], knee[low, 1], floor[low], c_t @ _axis(seq_t[0]), t, side[low]
        )
        if knee_filter is not None:  # smooth in time like the knee itself (no single-frame bend)
            hold = knee_filter(hold)
        bent = np.abs(hold) > 1e-12
        m_new = post_turn(m_t[bent], AXIS_INDEX[seq_t[0]], hold[bent])
        ang_t[bent] = _clamp(euler_angles(m_new, seq_t), ang_t[bent], limits[leg.tibia])
        m_t = euler_matrices(seq_t, ang_t)
        r_rel = in_rest_axes(c_t, m_t)
        g_t = g_f @ r_rel
        ankle = knee + rotate(g_t, t)
    miss = np.linalg.norm(ankle - ankle_target, axis=-1)
    direction = unit(ball_target - ankle_target)
    if toe_floor is not None:  # pitch the foot up where it would put a planted toe underground
        ell = float(np.linalg.norm(rig.offsets[leg.foot]))
        low = ankle[:, 1] + ell * direction[:, 1] < toe_floor
        if low.any():
            dy = np.clip((toe_floor[low] - ankle[low, 1]) / ell, -1.0, 1.0)
            flat = direction[low][:, [0, 2]]
            norm = np.linalg.norm(flat, axis=1, keepdims=True)
            flat = flat / np.where(norm > 0, norm, 1.0) * np.sqrt(1.0 - dy**2)[:, None]
            direction[low] = np.stack([flat[:, 0], dy, flat[:, 1]], axis=1)
    ang_o = _foot(rig, leg, m[leg.foot], g_t, direction, limits[leg.foot])
    m_foot = euler_matrices(rig.rot_dofs[leg.foot], ang_o)
    c_o = rig.axes[leg.foot]
    ball = ankle + rotate(g_t @ in_rest_axes(c_o, m_foot), rig.offsets[leg.foot])
    where = {"ankle": ankle, "ball": ball, "miss": miss}
    return {leg.femur: ang_f, leg.tibia: ang_t, leg.foot: ang_o}, where


def _knee_for_height(
    g_knee: np.ndarray,
    knee_y: np.ndarray,
    target_y: np.ndarray,
    a: np.ndarray,
    t: np.ndarray,
    side: np.ndarray,
) -> np.ndarray:
    """(K,) extra knee bend (radians about the tibia's dof axis, towards ``side``, at most
    ``MAX_HOLD_BEND``) that lifts the ankle to height ``target_y`` with the femur fixed.
    ``g_knee`` = G_femur · R_rel (K,3,3): the ankle is ``knee + g_knee · R_a(Δ) t``, whose height
    is ``knee_y + c + α cos Δ + β sin Δ`` (Rodrigues). Where no bend reaches it, the nearest."""
    gy = g_knee[:, 1, :]
    t_par = a * (a @ t)
    c = gy @ t_par
    alpha = gy @ (t - t_par)
    beta = gy @ np.cross(a, t)
    rho = np.maximum(np.hypot(alpha, beta), 1e-12)
    phi = np.arctan2(beta, alpha)
    acs = np.arccos(np.clip((target_y - knee_y - c) / rho, -1.0, 1.0))
    cand = wrap_angle(np.stack([phi + acs, phi - acs], axis=1))
    bends = cand * side[:, None] >= 0
    cost = np.where(bends, np.abs(cand), np.abs(cand) + 10.0)
    delta = cand[np.arange(cand.shape[0]), np.argmin(cost, axis=1)]
    return np.clip(delta, -MAX_HOLD_BEND, MAX_HOLD_BEND)


def _foot(
    rig: Rig,
    leg: Leg,
    m_src: np.ndarray,
    g_tibia: np.ndarray,
    direction: np.ndarray,
    lim: np.ndarray,
) -> np.ndarray:
    """Foot dof angles (K, dofs) pointing the foot bone along ``direction`` (world, K×3)."""
    c = rig.axes[leg.foot]
    seq = rig.rot_dofs[leg.foot]
    u = unit(c.T @ rig.offsets[leg.foot])  # the bone in its axis frame
    v = unit(np.einsum("klj,kl->kj", g_tibia, direction) @ c)  # Cᵀ G_tibiaᵀ d
    src = euler_angles(m_src, seq)
    if len(seq) == 3:  # smallest swing of the current foot onto the direction
        cur = np.einsum("kij,j->ki", m_src, u)
        m = rotation_between(unit(cur), v) @ m_src
        return _clamp(euler_angles(m, seq), src, lim)
    ea, eb = np.zeros(3), np.zeros(3)
    ea[AXIS_INDEX[seq[0]]], eb[AXIS_INDEX[seq[1]]] = 1.0, 1.0
    # M = R_b(β) R_a(α), M u = v. R_a keeps the a-component, so (R_b(−β) v)·a = u·a:
    # P cos β + Q sin β = u_a with P = a·v, Q = −a·(b × v) (a ⟂ b).
    p = v @ ea
    q = -(np.cross(eb, v) @ ea)
    r = np.maximum(np.hypot(p, q), 1e-12)
    gam = np.arctan2(q, p)
    acs = np.arccos(np.clip((u @ ea) / r, -1.0, 1.0))
    b1, b2 = gam + acs, gam - acs
    beta = np.where(
        np.abs(wrap_angle(b1 - src[:, 1])) <= np.abs(wrap_angle(b2 - src[:, 1])), b1, b2
    )
    wv = turn(v, AXIS_INDEX[seq[1]], -beta)
    u_perp = u - ea * (u @ ea)
    w_perp = wv - ea[None] * (wv @ ea)[:, None]
    alpha = np.arctan2(np.cross(u_perp[None], w_perp) @ ea, w_perp @ u_perp)
    return _clamp(np.stack([alpha, beta], axis=1), src, lim)
