"""Footskate cleanup: planted feet stay where they landed (docs/formats.md, "Footskate cleanup").

Input: a synthesised pose (root translation (N,3), local rotations (N,J,4)) and its contact labels
(N, 2 feet, 2 points: heel, toe; ``mgpipe.motion.contacts``). Per foot, every *contact interval*
(a run of frames where its heel or toe is planted) is pinned:

- the pinned point stays at one world position: where its contact started, moved with the rest
  of the interval's pins onto the mean of the synthesised foot over the interval (a blend inside
  the contact drags the synthesised foot; centred pins leave each end of the stance half of it);
  while heel and toe are both planted both stay (the foot lies still); while only one is, the
  other follows the captured foot direction, turned in smoothly (``ease`` frames) after a
  both-planted phase;
- before an interval the foot is drawn onto its pins, and after it the remaining offset decays,
  so nothing pops;
- the legs are solved with ``mgpipe.motion.ik`` (analytic two-bone IK written back as the femur,
  tibia and foot dofs).

``scope="seams"`` (default) pins only the intervals that come within ``ease`` frames of a blended
frame — the foot sliding that blending adds — so every other frame stays bit-identical to the
source; ``scope="all"`` also pins the capture's own small slides. Everything is vectorised over
frames; Python loops run over the two legs and over the phases of one interval (heel, both, toe:
a handful), never over frames.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import gaussian_filter1d

from ..core.blas import blas_one_thread
from ..motion.contacts import clip_contacts, paint, runs, tidy, walk_contacts
from ..motion.ik import Leg, chain_pose, find_legs, leg_matrices, leg_reach, solve_leg
from ..motion.kinematics import Rig
from ..motion.rotations import euler_angles, euler_quats, quat_to_matrix

SCOPES = ("seams", "all")
EASE_SECONDS = 0.1  # ease in before and out after a contact …
EASE_OFFSET_M = 0.02  # … longer for an offset above this (0.1 s per 2 cm, at most 0.3 s)
LEASH_M = np.inf  # optional leash: a pin kept within this of the synthesised point (none:
# where a pin is out of reach the leg gives instead, measured better: docs/formats.md)
MAX_LOWER_M = 0.06  # the root may be lowered this much where a pin is out of easy reach
KNEE_SIGMA = 2.0  # frames: Gaussian smoothing of the knee changes
TIDY_MARGIN = 16  # frames a streamed window reaches before a contact (label gaps, bridges)
SINK_M = 0.005  # an ankle held up by a hip limit may end this far below its target, no further


def source_floor(positions: np.ndarray, labels: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """(2,) lowest height of a planted heel and of a planted toe over the sources (positions
    (T,J,3), labels (T,2,2), ``contacts.contact_points`` indices); −inf where never planted."""
    out = np.full(2, -np.inf)
    for p in range(2):
        h = positions[:, idx[:, p], 1][labels[:, :, p]]
        if h.size:
            out[p] = h.min()
    return out


def source_limits(
    rig: Rig, limits: list[np.ndarray], local_rotations: np.ndarray
) -> list[np.ndarray]:
    """``limits`` (``ik.dof_limits``) of the joints the cleanup writes (femur, tibia, foot)
    widened to the range the sources' own values take (``local_rotations`` (T,J,4)): a solve may
    then go as far as some captured frame went, never further. Captured CMU clips stretch the hip
    past its ASF limit (femur ``rx`` to 25–31° against 20°) in up to 10 % of their frames, and
    held to the limit a pin behind the body cannot be reached (the foot slides)."""
    out = [lim.copy() for lim in limits]
    for leg in find_legs(rig) or []:
        for j in (leg.femur, leg.tibia, leg.foot):
            ang = euler_angles(quat_to_matrix(local_rotations[:, j]), rig.rot_dofs[j])
            if ang.size:
                out[j][:, 0] = np.minimum(out[j][:, 0], ang.min(axis=0))
                out[j][:, 1] = np.maximum(out[j][:, 1], ang.max(axis=0))
    return out


def cleanup_bounds(segments) -> tuple[list[np.ndarray], np.ndarray | None]:
    """The limits and floor a synthesis from ``segments`` is cleaned with: the ASF limits widened
    to the sources' range (``source_limits``) and the sources' lowest planted heel and toe
    (``source_floor``; None for a skeleton without contact points)."""
    from ..motion.contacts import contact_points
    from ..motion.ik import dof_limits

    rig = segments.rig
    limits = source_limits(rig, dof_limits(segments.skeleton, rig), segments.local_rotations)
    idx = contact_points(rig.names, rig.parents)
    floor = None if idx is None else source_floor(segments.positions, segment_labels(segments), idx)
    return limits, floor


def segment_labels(segments) -> np.ndarray:
    """(T, 2, 2) the segments' contact labels; for an older segments file without them, made now
    clip by clip by the same rule (``contacts.clip_contacts``)."""
    if segments.contacts is not None:
        return segments.contacts
    off = segments.clip_offset.tolist()
    return np.concatenate(
        [
            clip_contacts(
                segments.positions[a:b],
                segments.joint_names,
                segments.parents,
                segments.fps,
                segments.meters_per_unit,
            )
            for a, b in zip(off[:-1], off[1:])
        ]
    )


def walk_labels(segments, walk) -> np.ndarray:
    """(N, 2, 2) contact labels of a walk's output from the segments' labels
    (``contacts.walk_contacts``)."""
    nodes = walk.nodes
    return walk_contacts(
        segment_labels(segments),
        segments.seg_row_start[nodes],
        segments.seg_row_stop[nodes],
        walk.output_start,
        walk.n_frames,
        segments.fps,
    )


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


def _smooth(x: np.ndarray) -> np.ndarray:
    """Smoothstep on [0, 1] (zero slope at both ends)."""
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0, n, 1.0)


def in_scope(
    heel: np.ndarray, toe: np.ndarray, near: np.ndarray | None, ease: int
) -> tuple[np.ndarray, np.ndarray]:
    """Labels restricted to the contact intervals within ``ease`` frames of a ``near`` frame
    (e.g. a blended frame); ``near=None`` keeps every interval."""
    if near is None:
        return heel, toe
    s, e = runs(heel | toe)
    hits = np.concatenate([[0], np.cumsum(near)])
    lo = np.clip(s - ease, 0, near.size)
    hi = np.clip(e + ease, 0, near.size)
    keep = paint(near.size, s[hits[hi] > hits[lo]], e[hits[hi] > hits[lo]])
    return heel & keep, toe & keep


@dataclass
class FootPlan:
    """Targets of one foot over its contact frames (elsewhere: the synthesised points)."""

    ankle: np.ndarray  # (N, 3)
    ball: np.ndarray  # (N, 3)
    contact: np.ndarray  # (N,) bool: a frame of some contact interval
    starts: np.ndarray  # (I,) first frame of each contact interval
    stops: np.ndarray  # (I,) one past its last frame
    pinned: np.ndarray  # (N, 2) bool: heel, toe pinned


def leash(offset: np.ndarray, radius: float) -> np.ndarray:
    """Soft clamp of offsets (…,3) to ``radius``: ≈ the offset while small, never longer than
    ``radius`` (``r·tanh(|v|/r)`` along v)."""
    if not np.isfinite(radius):
        return offset
    n = np.linalg.norm(offset, axis=-1, keepdims=True)
    scale = np.where(n > 1e-12, radius * np.tanh(n / radius) / np.maximum(n, 1e-12), 1.0)
    return offset * scale


def plan_contacts(
    ankle: np.ndarray,
    ball: np.ndarray,
    heel: np.ndarray,
    toe: np.ndarray,
    ease: int,
    radius: float = np.inf,
    floor: np.ndarray | None = None,
    centre: bool = True,
) -> FootPlan:
    """Pins of one foot's contact intervals. ``ankle``/``ball``: its points as synthesised (N,3);
    ``heel``/``toe``: its labels (N,).

    An interval is a run of phases (heel only, both, toe only, …). Its first phase pins what it
    labels where it starts; each later phase starts where the previous phase's rule put the foot,
    so the pins hand over without a jump. Single-point phases turn the foot from its entering
    direction to the captured one over ``ease`` frames. With ``centre`` the whole interval's pins
    are then moved, rigidly and in the ground plane, by the mean offset of the synthesised foot
    from them over the interval: a blend inside a contact drags the synthesised foot by up to
    decimetres, and a pin at the contact's start would leave all of that for the end of the stance,
    where the leg is stretched back against its hip limit (the foot then slides); centred, each
    end gets about half (``ease_targets`` draws the foot onto the pin before the contact).
    """
    n = ankle.shape[0]
    a_t, b_t = ankle.copy(), ball.copy()
    contact = np.zeros(n, dtype=bool)
    code = heel.astype(np.int8) + 2 * toe.astype(np.int8)  # 1 heel, 2 toe, 3 both
    if n == 0 or not code.any():
        empty = np.zeros(0, np.int64)
        return FootPlan(a_t, b_t, contact, empty, empty, np.stack([heel, toe], axis=1))
    change = np.flatnonzero(np.diff(code) != 0) + 1
    starts = np.concatenate([[0], change])
    stops = np.concatenate([change, [n]])
    keep = code[starts] > 0
    s, e = starts[keep], stops[keep]
    c = code[s]
    r = s.size
    pred = np.zeros(r, dtype=bool)
    pred[1:] = s[1:] == e[:-1]  # this phase continues the previous one (same interval)
    first = np.flatnonzero(~pred)
    rank = np.arange(r) - first[np.cumsum(~pred) - 1]
    length = np.linalg.norm(ball - ankle, axis=-1)
    src_dir = _unit(ball - ankle)
    pin_a = np.zeros((r, 3))
    pin_b = np.zeros((r, 3))
    d_in = np.zeros((r, 3))

    def direction(k: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Foot direction of phase k at frames t (both-planted phases: fixed by the pins)."""
        w = np.where(rank[k] > 0, _smooth((t - s[k]) / max(ease, 1)), 1.0)[:, None]
        free = _unit((1.0 - w) * d_in[k] + w * src_dir[t])
        return np.where((c[k] == 3)[:, None], _unit(pin_b[k] - pin_a[k]), free)

    def place(k: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(ankle, ball) of phase k at frames t."""
        dk = direction(k, t)
        ell = length[t][:, None]
        heel_pinned = (c[k] & 1).astype(bool)[:, None]
        a = np.where(heel_pinned, pin_a[k], pin_b[k] - ell * dk)
        b = np.where((c[k] & 2).astype(bool)[:, None], pin_b[k], a + ell * dk)
        # the leash: each point keeps within ``radius`` of the synthesised one
        return ankle[t] + leash(a - ankle[t], radius), ball[t] + leash(b - ball[t], radius)

    for k in range(int(rank.max()) + 1):  # a handful of phases per interval
        rows = np.flatnonzero(rank == k)
        if k == 0:
            pin_a[rows], pin_b[rows] = ankle[s[rows]], ball[s[rows]]
            d_in[rows] = src_dir[s[rows]]
        else:
            pin_a[rows], pin_b[rows] = place(rows - 1, s[rows])
            d_in[rows] = direction(rows - 1, s[rows])
    phase = np.repeat(np.arange(r), e - s)
    frames = s[phase] + np.arange(phase.size) - np.repeat(np.cumsum(e - s) - (e - s), e - s)
    a_t[frames], b_t[frames] = place(phase, frames)
    contact[frames] = True
    if centre:  # each interval's pins moved rigidly, in the ground plane, onto the foot's mean
        group = (np.cumsum(~pred) - 1)[phase]  # interval of each contact frame
        off = 0.5 * ((ankle[frames] - a_t[frames]) + (ball[frames] - b_t[frames]))
        size = np.bincount(group, minlength=first.size)
        for axis in (0, 2):
            shift = np.bincount(group, off[:, axis], minlength=first.size) / size
            a_t[frames, axis] += shift[group]
            b_t[frames, axis] += shift[group]
    if floor is not None:  # a planted point never below the sources' lowest planted height
        a_t[heel, 1] = np.maximum(a_t[heel, 1], floor[0])
        b_t[toe, 1] = np.maximum(b_t[toe, 1], floor[1])
    last = np.append(first[1:] - 1, r - 1)
    return FootPlan(a_t, b_t, contact, s[first], e[last], np.stack([heel, toe], axis=1))


def ease_targets(
    ankle: np.ndarray,
    ball: np.ndarray,
    plan: FootPlan,
    end_ankle: np.ndarray,
    end_ball: np.ndarray,
    ease: int,
    offset_ref: float = np.inf,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Targets of the ease frames around each interval: (ankle, ball, mask), (N,3)/(N,).

    Ease-out: the offset the foot actually had at the interval's last frame
    (``end_ankle``/``end_ball`` (I,3), where the legs got it, which may fall short of the pins)
    decays by a smoothstep over ``ease`` frames, or longer for an offset above ``offset_ref`` (ASF
    units): ``ease·offset/offset_ref``, at most ``3·ease``, and always over before the next
    contact. Ease-in, alike backwards in time: the offset of the first frame's pins from the
    synthesised foot (a centred pin, or one raised to the floor) sets in over the frames before,
    never before the previous contact's end.
    """
    n = ankle.shape[0]
    mask = np.zeros(n, dtype=bool)
    if ease <= 0 or plan.starts.size == 0:
        return ankle.copy(), ball.copy(), mask
    u0, u1 = plan.starts, plan.stops
    big = np.iinfo(np.int64).max
    gap = u0[1:] - u1[:-1]
    k = np.arange(1, 3 * ease + 1)
    da, db = np.zeros((n, 3)), np.zeros((n, 3))
    ends = (
        (u1 - 1, end_ankle - ankle[u1 - 1], end_ball - ball[u1 - 1], np.append(gap, big), 1),
        (u0, plan.ankle[u0] - ankle[u0], plan.ball[u0] - ball[u0], np.insert(gap, 0, big), -1),
    )
    for edge, off_a, off_b, room, sign in ends:  # ease-out, ease-in
        # a larger offset eases over longer (up to 3 eases): the leg moves at a bounded pace
        size = np.maximum(np.linalg.norm(off_a, axis=1), np.linalg.norm(off_b, axis=1))
        length = np.clip(np.round(ease * size / offset_ref), ease, 3 * ease).astype(np.int64)
        # … and within the gap to the neighbouring contact
        length = np.minimum(length, room)
        w = (1.0 - _smooth(k[None] / (length[:, None] + 1.0))).ravel()[:, None]
        idx = np.repeat(np.arange(u0.size), k.size)
        t_ease = (edge[:, None] + sign * k[None]).ravel()
        ok = (t_ease >= 0) & (t_ease < n) & (w[:, 0] > 0)
        ok &= ~plan.contact[np.clip(t_ease, 0, n - 1)]
        t, i = t_ease[ok], idx[ok]
        np.add.at(da, t, w[ok] * off_a[i])
        np.add.at(db, t, w[ok] * off_b[i])
        mask[t] = True
    return ankle + da, ball + db, mask


def cleanup(
    rig: Rig,
    limits: list[np.ndarray],
    root_translation: np.ndarray,
    local_rotations: np.ndarray,
    contacts: np.ndarray,
    fps: float,
    *,
    blended: np.ndarray | None = None,
    scope: str = "seams",
    ease_seconds: float = EASE_SECONDS,
    meters_per_unit: float,
    radius: float = LEASH_M,
    max_lower: float = MAX_LOWER_M,
    knee_sigma: float = KNEE_SIGMA,
    floor: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, CleanupReport]:
    """Pin the planted feet; returns new local rotations (N,J,4) and root translation (N,3)
    (copies where changed) and the report. ``radius`` (the leash) and ``max_lower`` (how far the
    root may be lowered) in metres; ``knee_sigma`` in frames; ``floor`` (2,): the lowest height
    a planted heel and toe may have (ASF units; ``source_floor``), None for no limit.

    ``contacts`` (N,2,2) labels; ``blended`` (N,) marks the blended frames (``scope="seams"``);
    ``limits`` from ``ik.dof_limits``. Only femur, tibia and foot rotations change.
    """
    if scope not in SCOPES:
        raise ValueError(f"scope must be one of {SCOPES}, got {scope!r}")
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
        blended=blended,
        scope=scope,
        ease_seconds=ease_seconds,
        meters_per_unit=meters_per_unit,
        radius=radius,
        max_lower=max_lower,
        knee_sigma=knee_sigma,
        floor=floor,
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
    **options,
) -> tuple[dict[int, np.ndarray], np.ndarray, CleanupReport]:
    """``cleanup`` on the joints it reads only (``cols``: joint → (N,4) local rotations, the
    ``leg_joints``), without copying the rest of the pose: the new (N,4) rotations of the joints
    it rewrites (femur, tibia, foot), the root translation and the report."""
    scope = options.get("scope", "seams")
    if scope not in SCOPES:
        raise ValueError(f"scope must be one of {SCOPES}, got {scope!r}")
    with blas_one_thread():
        return _cleanup(rig, limits, root_translation, cols, n, contacts, fps, **options)


def _cleanup(
    rig,
    limits,
    root_translation,
    cols,
    n,
    contacts,
    fps,
    *,
    blended=None,
    scope="seams",
    ease_seconds=EASE_SECONDS,
    meters_per_unit,
    radius=LEASH_M,
    max_lower=MAX_LOWER_M,
    knee_sigma=KNEE_SIGMA,
    floor=None,
):
    new: dict[int, np.ndarray] = {}
    report = CleanupReport(
        changed=np.zeros(n, dtype=bool),
        max_change_deg=np.zeros(n),
        miss=np.zeros((n, 2)),
        pinned=np.zeros((n, 2, 2), dtype=bool),
    )
    legs = find_legs(rig)
    if legs is None or n == 0:
        return new, root_translation, report
    ease = int(round(ease_seconds * fps))
    radius, max_lower = radius / meters_per_unit, max_lower / meters_per_unit
    sink = SINK_M / meters_per_unit
    near = None
    if scope == "seams":
        near = np.zeros(n, dtype=bool) if blended is None else np.asarray(blended, dtype=bool)
    plans, poses, mats = [], [], []
    for f, leg in enumerate(legs):
        heel, toe = in_scope(contacts[:, f, 0], contacts[:, f, 1], near, ease)
        report.pinned[:, f, 0], report.pinned[:, f, 1] = heel, toe
        m = leg_matrices(rig, leg, cols)
        pose = chain_pose(rig, leg, root_translation, m)
        plans.append(plan_contacts(pose["p_ankle"], pose["p_ball"], heel, toe, ease, radius, floor))
        poses.append(pose)
        mats.append(m)
    # lower the root where a pinned ankle is out of easy reach (shared by both legs)
    need = np.zeros(n)
    for leg, plan, pose, m in zip(legs, plans, poses, mats):
        k = np.flatnonzero(plan.contact)
        if k.size:
            w = plan.ankle[k] - pose["p_hip"][k]
            reach = leg_reach(rig, leg, m[leg.tibia][k], r_rel=pose["r_tibia"][k])
            flat = np.hypot(w[:, 0], w[:, 2])
            drop = -w[:, 1] - np.sqrt(np.maximum(reach**2 - flat**2, 0.0))
            # a pin out of reach even straight below the hip is let go (the foot gives): lowering
            # the body towards it would only push the straight leg's foot into the floor
            drop = np.where(flat < reach, drop, 0.0)
            need[k] = np.maximum(need[k], drop)  # k: distinct frames (ufunc.at is slow)
    lower = _lowering(need, max_lower, ease)

    def solve_all(lower: np.ndarray):
        """Both legs' final solves with the root lowered by ``lower``, and how far a planted
        point ended below its pin (N,): lowering must not push a foot into the floor (it can,
        where a limit stops the hip swinging the leg back)."""
        root = root_translation
        if lower.any():
            root = root_translation.copy()
            root[:, 1] -= lower
        lowered = lower > 0
        dip = np.zeros(n)
        results = []
        for leg, plan, pose, m in zip(legs, plans, poses, mats):
            if not (plan.contact.any() or lowered.any()):
                results.append(None)
                continue
            ankle, ball = pose["p_ankle"], pose["p_ball"]
            ends = plan.stops - 1  # pass 1: where each contact leaves the foot (IK is per frame)
            _, got = _solve(
                rig, leg, limits, root, m, ends, plan.ankle, plan.ball, pose=pose, drop=lower
            )
            a2, b2, eased = ease_targets(
                ankle, ball, plan, got["ankle"], got["ball"], ease, EASE_OFFSET_M / meters_per_unit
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

    root, results, dip = solve_all(lower)
    if lower.any():
        report.root_lowered = lower
        report.changed |= lower > 0
    for f, res in enumerate(results):
        if res is not None:
            rows, angles, got = res
            _write(rig, cols, new, report, rows, angles)
            report.miss[rows, f] = got["miss"]
    return new, root, report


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


@dataclass
class CleanChunk:
    """Cleaned output frames ``[start, start + n)`` from ``StreamCleanup``."""

    start: int
    root_translation: np.ndarray  # (n, 3)
    local_rotations: np.ndarray  # (n, J, 4)
    changed: np.ndarray  # (n,) bool
    max_change_deg: np.ndarray  # (n,)
    blended: np.ndarray  # (n,) bool, as pushed


class StreamCleanup:
    """``cleanup`` over a motion that arrives in chunks, with memory bounded by the longest
    contact: the same frames as one ``cleanup`` of the whole motion (tested bit for bit).

    ``push`` synthesised frames with their raw labels (``contacts.walk_contacts`` without
    tidying; a blend's two sides already combined) and get back the frames that are final;
    ``finish`` returns the rest. A frame is final once everything it depends on has arrived:
    ``reach`` frames beyond it (eases, root-lowering filters, knee smoothing, label tidying) and
    the end of any contact it depends on (a contact's pins depend on all of it; with
    ``scope="seams"`` a later blend could also bring it into scope). Every solve runs on a window
    reaching back to the start of any contact interval open in it and ``reach`` frames before
    that: no contact is split.
    """

    def __init__(
        self,
        rig: Rig,
        limits: list[np.ndarray],
        fps: float,
        *,
        meters_per_unit: float,
        scope: str = "seams",
        floor: np.ndarray | None = None,
        **options,
    ) -> None:
        self.args = (rig, limits)
        self.fps = fps
        self.kw = dict(scope=scope, meters_per_unit=meters_per_unit, floor=floor, **options)
        ease = int(round(options.get("ease_seconds", EASE_SECONDS) * fps))
        self.ease = ease
        sigma = options.get("knee_sigma", KNEE_SIGMA)
        # eases + lowering (running max ± ease, Gaussian σ ease/2 to 4σ) + knee smoothing (4σ)
        # + label tidying (gaps, minimum duration, bridges) + the seams scope (± ease)
        self.reach = 5 * ease + int(np.ceil(4 * sigma)) + int(round(0.1 * fps)) + 8
        self.lowering_reach = 3 * ease + int(np.ceil(4 * sigma)) + 2
        self.base = 0  # output frame held at buffer row 0
        self.emitted = 0
        self.parts: list[tuple[np.ndarray, ...]] = []  # root, the leg joints' rotations, …
        legs = find_legs(rig)
        self.joints = [] if legs is None else leg_joints(legs)
        self.poses: list[np.ndarray] = []  # whole poses not yet emitted (copied only on output)
        self.pose_base = 0  # output frame of poses[0][0]

    def _buffer(self) -> tuple[np.ndarray, ...]:
        if len(self.parts) > 1:
            self.parts = [tuple(np.concatenate(x) for x in zip(*self.parts))]
        return self.parts[0]

    def push(self, root_translation, local_rotations, blended, labels) -> list[CleanChunk]:
        local_rotations = np.asarray(local_rotations, dtype=float)
        self.poses.append(local_rotations)
        self.parts.append(
            (
                np.asarray(root_translation, dtype=float),
                local_rotations[:, self.joints],
                np.asarray(blended, dtype=bool),
                np.asarray(labels, dtype=bool),
            )
        )
        n = sum(p[0].shape[0] for p in self.parts)
        return self._emit(self.base + n - self.reach)

    def finish(self) -> list[CleanChunk]:
        if not self.parts:
            return []
        return self._emit(self.base + self._buffer()[0].shape[0], final=True)

    def _emit(self, upto: int, final: bool = False) -> list[CleanChunk]:
        if not self.parts:
            return []
        rt, lq, bl, lab = self._buffer()
        end = self.base + rt.shape[0]
        lab_t = tidy(lab, self.fps)
        if not final:
            # a contact's pins depend on all of it (centred) and, with "seams", a blend still to
            # come (within the ease of its end) may bring it into scope: hold back a contact
            # that is open or ended less than ``ease`` frames ago, whole
            union = lab_t.any(axis=2)
            tail = max(len(union) - self.ease - 1, 0)
            for f in range(union.shape[1]):
                on = np.flatnonzero(union[tail:, f])
                if on.size:  # … and what its ease-in and root lowering reach before it
                    row = tail + int(on[-1])
                    hold = self.base + _run_start(union[:, f], row) - self.lowering_reach
                    upto = min(upto, hold)
        if upto <= self.emitted:
            return []
        start = self._window_start(lab_t, self.emitted)
        a = start - self.base
        new, r, rep = clean_columns(
            *self.args,
            rt[a:],
            {jj: lq[a:, k] for k, jj in enumerate(self.joints)},
            rt.shape[0] - a,
            tidy(lab[a:], self.fps),
            self.fps,
            blended=bl[a:],
            **self.kw,
        )
        i, j = self.emitted - start, min(upto, end) - start
        q = self._poses(self.emitted, self.emitted + j - i)
        for jj, col in new.items():
            q[:, jj] = col[i:j]
        out = CleanChunk(
            self.emitted, r[i:j], q, rep.changed[i:j], rep.max_change_deg[i:j], bl[a:][i:j]
        )
        self.emitted += j - i
        keep = self._window_start(lab_t, self.emitted) - self.base  # the next window's start
        self.parts = [tuple(x[keep:] for x in (rt, lq, bl, lab))]
        self.base += keep
        return [out]

    def _poses(self, lo: int, hi: int) -> np.ndarray:
        """A copy of the whole poses of output frames [lo, hi) (lo: the first not emitted); the
        ones before ``hi`` are dropped."""
        out, at, keep = [], self.pose_base, []
        empty = np.zeros((0,) + self.poses[0].shape[1:])
        for part in self.poses:
            a, b = max(lo - at, 0), min(hi - at, part.shape[0])
            if b > a:
                out.append(part[a:b])
            if at + part.shape[0] > hi:
                keep.append(part[max(hi - at, 0) :])
            at += part.shape[0]
        self.poses, self.pose_base = keep, hi
        return np.concatenate(out) if out else empty

    def _window_start(self, lab: np.ndarray, frame: int) -> int:
        """Earliest buffered frame a solve of ``frame`` onwards depends on: ``reach`` before it,
        and further back to the start of a contact open there (its pins), less a margin for the
        label tidying."""
        at = max(frame - self.reach, self.base)
        row = at - self.base
        start = at
        union = lab.any(axis=2)  # (F, feet), buffer rows
        for f in range(union.shape[1]):
            if row < len(union) and union[row, f]:
                start = min(start, self.base + _run_start(union[:, f], row))
        return max(start - TIDY_MARGIN, self.base)


def _run_start(mask: np.ndarray, row: int) -> int:
    """First row of the run of True that contains ``row`` (mask[row] is True)."""
    off = np.flatnonzero(~mask[:row])
    return int(off[-1] + 1) if off.size else 0
