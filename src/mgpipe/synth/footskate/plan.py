"""Contact plans: where each planted foot is pinned, and how it is drawn onto its pins and let go
(docs/formats.md, "Footskate cleanup").

Per foot, every *contact interval* (a run of frames where its heel or toe is planted) is pinned:
the pinned point stays at one world position — where its contact started, moved with the rest of
the interval's pins onto the mean of the synthesised foot over the interval — while heel and toe
are both planted both stay (the foot lies still), while only one is the other follows the
captured foot direction, turned in smoothly after a both-planted phase. Before an interval the
foot is drawn onto its pins, after it the remaining offset decays, so nothing pops. Loops run
over the phases of one interval (heel, both, toe: a handful), never over frames.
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
