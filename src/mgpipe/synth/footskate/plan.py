"""Contact plans: where each planted foot is pinned, and how it is drawn onto its pins and let go
(docs/formats.md, "Footskate cleanup").

Per foot, every *contact interval* (a run of frames where its heel or toe is planted) is pinned
in the ground plane: the pinned point keeps one horizontal position — where its contact started,
moved with the rest of the interval's pins onto the mean of the synthesised foot over the
interval — and its captured height (never below the floor): sliding is horizontal, and holding a
lifting heel down would straighten the leg. While heel and toe are both planted both stay (the
foot lies still), while only one is the other follows the captured foot direction, turned in
smoothly after a both-planted phase. Through the swing between two contacts the foot is carried
from the offset it left one with to the offset the next needs, in step with its own horizontal
travel (``ease_targets``), so nothing pops and a slow foot near the floor is not hurried. Loops
run over the phases of one interval (heel, both, toe: a handful), never over frames.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...motion.contacts import paint, runs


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
    labels where it starts (in the ground plane: a pinned point keeps its synthesised height);
    each later phase starts where the previous phase's rule put the foot, so the pins hand over
    without a jump. Single-point phases turn the foot from its entering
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

    def pins(k: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Phase k's pins at frames t: their ground position, the synthesised height."""
        pa, pb = pin_a[k].copy(), pin_b[k].copy()
        pa[:, 1], pb[:, 1] = ankle[t, 1], ball[t, 1]
        return pa, pb

    def direction(k: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Foot direction of phase k at frames t. Both planted: the heading the pins fix, the
        captured pitch (the heel may start to rise about the ball, as captured)."""
        w = np.where(rank[k] > 0, _smooth((t - s[k]) / max(ease, 1)), 1.0)[:, None]
        free = _unit((1.0 - w) * d_in[k] + w * src_dir[t])
        head = pin_b[k] - pin_a[k]
        head[:, 1] = 0.0
        pitch = np.clip(src_dir[t, 1], -1.0, 1.0)
        flat = _unit(head) * np.sqrt(1.0 - pitch**2)[:, None]
        flat[:, 1] = pitch
        return np.where((c[k] == 3)[:, None], flat, free)

    def place(k: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(ankle, ball) of phase k at frames t: a pinned toe holds the ball and the ankle
        follows the foot's direction (both planted too: the foot pivots about its ball); a
        pinned heel alone holds the ankle."""
        dk = direction(k, t)
        ell = length[t][:, None]
        pa, pb = pins(k, t)
        toe_pinned = (c[k] & 2).astype(bool)[:, None]
        a = np.where(toe_pinned, pb - ell * dk, pa)
        b = np.where(toe_pinned, pb, a + ell * dk)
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
    longest: int,
    pace: float,
    quiet: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Targets of the frames between contacts: (ankle, ball, mask), (N,3)/(N,).

    Each contact leaves the foot with an offset from the synthesised one (``end_ankle``/
    ``end_ball`` (I,3): where the legs got it at the interval's last frame, which may fall short
    of the pins) and the next needs the offset of its first frame's pins. Through the gap the
    offset goes from one to the other by a smoothstep of the foot's *progress*: its horizontal
    travel plus ``pace`` (ASF units per frame) for every frame, so it moves while the foot
    swings and barely while it is slow near the floor (an ease in time hurried the foot there,
    and a low fast foot is what skates). A gap longer than ``2·longest`` frames is eased over
    ``longest`` frames at each end, with no offset between; before the first contact and after
    the last, the offset is eased from and to 0. ``quiet`` (N,) marks contacts left unpinned
    (out of scope): they keep offset 0, so the foot is not moved while it stands there.
    """
    n = ankle.shape[0]
    mask = np.zeros(n, dtype=bool)
    if plan.starts.size == 0 or n == 0:
        return ankle.copy(), ball.copy(), mask
    u0, u1 = plan.starts, plan.stops
    off = [plan.ankle[u0] - ankle[u0], plan.ball[u0] - ball[u0]]  # entering each interval
    off += [end_ankle - ankle[u1 - 1], end_ball - ball[u1 - 1]]  # leaving it
    if quiet is not None and quiet.any():
        q0, q1 = runs(quiet & ~plan.contact)
        order = np.argsort(np.concatenate([u0, q0]), kind="stable")
        u0, u1 = np.concatenate([u0, q0])[order], np.concatenate([u1, q1])[order]
        off = [np.concatenate([x, np.zeros((q0.size, 3))])[order] for x in off]
    zero = np.zeros((1, 3))
    next_a, next_b = (np.concatenate([x, zero]) for x in off[:2])  # per gap, the offsets it joins
    prev_a, prev_b = (np.concatenate([zero, x]) for x in off[2:])
    lo = np.concatenate([[0], u1])  # gap [lo, hi)
    hi = np.concatenate([u0, [n]])
    mid = 0.5 * (ankle + ball)
    step = np.linalg.norm(np.diff(mid[:, [0, 2]], axis=0), axis=1) + pace
    prog = np.concatenate([[0.0], np.cumsum(step)])  # progress at each frame
    size = hi - lo
    gap = np.repeat(np.arange(lo.size), size)
    t = lo[gap] + np.arange(gap.size) - np.repeat(np.cumsum(size) - size, size)
    if t.size == 0:
        return ankle.copy(), ball.copy(), mask
    # the two frames a gap's ease runs between: its contacts' last and first frames (or the
    # motion's ends); a long gap eases over ``longest`` frames at each end instead
    a0 = np.maximum(lo - 1, 0)
    b0 = np.minimum(hi, n - 1)
    long = size > 2 * longest
    g_lo, g_hi, g_long = a0[gap], b0[gap], long[gap]
    span = np.maximum(prog[g_hi] - prog[g_lo], 1e-12)
    u = (prog[t] - prog[g_lo]) / span
    out_end = np.minimum(lo + longest, n - 1)[gap]
    in_start = np.maximum(hi - longest - 1, 0)[gap]
    u_out = (prog[t] - prog[g_lo]) / np.maximum(prog[out_end] - prog[g_lo], 1e-12)
    u_in = (prog[g_hi] - prog[t]) / np.maximum(prog[g_hi] - prog[in_start], 1e-12)
    w_prev = np.where(g_long, 1.0 - _smooth(u_out), 1.0 - _smooth(u))[:, None]
    w_next = np.where(g_long, 1.0 - _smooth(u_in), _smooth(u))[:, None]
    da = w_prev * prev_a[gap] + w_next * next_a[gap]
    db = w_prev * prev_b[gap] + w_next * next_b[gap]
    moved = (np.abs(da).max(axis=1) > 0) | (np.abs(db).max(axis=1) > 0)
    a2, b2 = ankle.copy(), ball.copy()
    a2[t] += da
    b2[t] += db
    mask[t[moved]] = True
    return a2, b2, mask
