"""Foot contacts: per frame, whether each foot's heel and toe are planted (docs/formats.md).

One definition for every stage: labels are computed once per clip (``mgpipe segment`` stores them
in ``segments.h5``), synthesis carries them to the output frames, footskate cleanup pins the feet
they mark, the graph can penalise transitions whose blend pairs different states, and the figures
plot them.

Points. Per foot (``lfoot``, ``rfoot``) two points of the CMU leg: the *heel* is the start of the
foot bone (the ankle, end of the tibia) and the *toe* is the end of the foot bone (the ball, where
a planted foot pivots). The toe tips (end of ``ltoes``/``rtoes``) are not used: they are the
noisiest markers and are carried rigidly by the foot. A skeleton without ``lfoot``/``rfoot`` has no
contact points: its labels are all False and nothing is pinned.

Rule, per clip and point, in SI units (positions × metres per unit; speed = the *horizontal*
speed, central difference over ±1/60 s):

- ground = the point's resting height in the clip: the median height of its slow frames (clips
  stand on different floors; a heel and a toe rest at different heights above the floor);
- a contact starts where height ≤ ground + 2 cm **and** speed ≤ 0.3 m/s, and lasts while
  height ≤ ground + 3 cm **and** speed ≤ 0.5 m/s (hysteresis: no flicker at the thresholds).
  Horizontal, because a planted point that rolls (a heel lifting, a toe taking the weight)
  moves up, not along the floor: with the 3-D speed a run's 0.1-s stance, all landing and lift,
  was mostly missed. The hold speed is the literature's low-and-slow limit (0.5 m/s);
  ``benchmarks/contact_agreement.py`` checks the labels against that rule on every shared set;
- gaps of at most 3 frames (at 120 fps; the rule is in seconds) inside a contact are filled, then
  contacts shorter than 6 frames are dropped, and a foot whose heel and toe are both off for at
  most 3 frames stays in contact (``bridge``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

FEET: tuple[str, str] | None = ("lfoot", "rfoot")  # CMU's; a rig says its own (Rig.feet)
POINTS = ("heel", "toe")
CONTACT_PENALTY = 4.0  # graph --contact-aware: d' = d·(1 + 4·mismatch share)


@dataclass(frozen=True)
class ContactRule:
    """Thresholds of the contact labels (metres, m/s, seconds)."""

    low_percentile: float = 5.0
    height_on: float = 0.02
    height_off: float = 0.03
    speed_on: float = 0.3  # horizontal
    speed_off: float = 0.5
    speed_span: float = 1 / 60  # speed = central difference over ± this
    max_gap: float = 3 / 120
    min_duration: float = 6 / 120

    def describe(self) -> str:
        return (
            "heel = foot bone start, toe = foot bone end; ground = median height of the slow "
            f"frames per clip and point; on: height <= ground + {self.height_on} m "
            f"and horizontal speed (over +-{self.speed_span:.4g} s) <= {self.speed_on} m/s; "
            f"hold: <= {self.height_off} m and "
            f"<= {self.speed_off} m/s; gaps <= {self.max_gap:.4g} s filled; contacts < "
            f"{self.min_duration:.4g} s dropped"
        )


DEFAULT_RULE = ContactRule()


def contact_points(
    joint_names: Sequence[str], parents: np.ndarray, feet: Sequence[str] | None = FEET
) -> np.ndarray | None:
    """(2, 2) joint indices whose *positions* are [[l heel, l toe], [r heel, r toe]], or None.

    Positions are bone ends, so the heel (start of the foot bone) is the position of its parent.
    ``feet``: the foot bones (``Rig.feet``; None: no feet).
    """
    names = list(joint_names)
    if feet is None or not all(f in names for f in feet):
        return None
    foot = [names.index(f) for f in feet]
    return np.array([[int(parents[j]), j] for j in foot], dtype=np.int64)


def runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """[start, stop) of every run of True in a 1-D bool array."""
    m = np.concatenate([[False], np.asarray(mask, dtype=bool), [False]])
    d = np.diff(m.astype(np.int8))
    return np.flatnonzero(d == 1), np.flatnonzero(d == -1)


def hysteresis(on: np.ndarray, hold: np.ndarray) -> np.ndarray:
    """Schmitt trigger along axis 0: True from a frame where ``on`` holds until ``hold`` fails.

    Vectorised: a frame is in contact iff ``hold`` holds and the last ``on`` frame is later than
    the last frame where ``hold`` failed. Shapes (F, …).
    """
    on = on & hold
    f = on.shape[0]
    idx = np.arange(f).reshape((f,) + (1,) * (on.ndim - 1))
    last_on = np.maximum.accumulate(np.where(on, idx, -1), axis=0)
    last_break = np.maximum.accumulate(np.where(hold, -1, idx), axis=0)
    return hold & (last_on > last_break)


def paint(n: int, starts: np.ndarray, stops: np.ndarray) -> np.ndarray:
    """(n,) bool, True inside every [start, stop) (vectorised: a difference array)."""
    d = np.zeros(n + 1, dtype=np.int64)
    np.add.at(d, starts, 1)
    np.add.at(d, stops, -1)
    return np.cumsum(d[:-1]) > 0


def _clean(mask: np.ndarray, max_gap: int, min_len: int) -> np.ndarray:
    """Fill interior False runs of ≤ ``max_gap`` frames, then drop True runs < ``min_len``."""
    n = mask.size
    s, e = runs(~mask)
    fill = (s > 0) & (e < n) & (e - s <= max_gap)
    out = mask | paint(n, s[fill], e[fill])
    s, e = runs(out)
    short = e - s < min_len
    return out & ~paint(n, s[short], e[short])


def ground_heights(y: np.ndarray, speed: np.ndarray, rule: ContactRule = DEFAULT_RULE):
    """(P,) resting height of each point: the median height of its slow frames (speed ≤
    ``speed_on``; at least 1 % of the clip), else its ``low_percentile`` height.

    A low percentile alone is pulled down by a few glitched frames (CMU 07_05's right toe dips
    4 cm below the floor) and, on uneven terrain, by the lowest step; the slow frames are where
    the point rests. (F, P) heights and speeds.
    """
    out = np.percentile(y, rule.low_percentile, axis=0)
    slow = speed <= rule.speed_on
    for p in range(y.shape[1]):  # a handful of points
        if slow[:, p].mean() >= 0.01:
            out[p] = np.median(y[slow[:, p], p])
    return out


def horizontal_speed(points: np.ndarray, fps: float, span: float) -> np.ndarray:
    """(F, P) horizontal speed of points (F, P, 3): central difference over ± ``span`` seconds
    (at least one frame), one-sided at the ends."""
    f = points.shape[0]
    k = max(int(round(span * fps)), 1)
    i = np.arange(f)
    hi, lo = np.minimum(i + k, f - 1), np.maximum(i - k, 0)
    d = points[hi][..., [0, 2]] - points[lo][..., [0, 2]]
    return np.linalg.norm(d, axis=-1) * (fps / np.maximum(hi - lo, 1))[:, None]


def detect(points: np.ndarray, fps: float, rule: ContactRule = DEFAULT_RULE) -> np.ndarray:
    """Contact labels of one clip. ``points``: (F, P, 3) positions in metres → (F, P) bool."""
    points = np.asarray(points, dtype=float)
    f = points.shape[0]
    out = np.zeros(points.shape[:2], dtype=bool)
    if f < 3:
        return out
    speed = horizontal_speed(points, fps, rule.speed_span)
    y = points[..., 1]
    h = y - ground_heights(y, speed, rule)
    on = (h <= rule.height_on) & (speed <= rule.speed_on)
    hold = (h <= rule.height_off) & (speed <= rule.speed_off)
    lab = hysteresis(on, hold)
    gap = int(round(rule.max_gap * fps))
    min_len = int(round(rule.min_duration * fps))
    for p in range(lab.shape[1]):
        out[:, p] = _clean(lab[:, p], gap, min_len)
    return out


def bridge(labels: np.ndarray, max_gap: int) -> np.ndarray:
    """Carry a foot's labels (F, 2: heel, toe) over gaps of ≤ ``max_gap`` frames where neither
    point is planted (e.g. heel lifts a frame before the toe lands): the foot stays in one
    contact instead of being released and pinned again."""
    union = labels.any(axis=1)
    n = union.size
    s, e = runs(~union)
    gap = paint(n, *[x[(s > 0) & (e < n) & (e - s <= max_gap)] for x in (s, e)])
    prev = np.maximum.accumulate(np.where(union, np.arange(n), 0))
    out = labels.copy()
    out[gap] = labels[prev[gap]]
    return out


def clip_contacts(
    positions: np.ndarray,
    joint_names: Sequence[str],
    parents: np.ndarray,
    fps: float,
    meters_per_unit: float,
    rule: ContactRule = DEFAULT_RULE,
    feet: Sequence[str] | None = FEET,
) -> np.ndarray:
    """(F, 2, 2) bool labels [frame, foot (l, r), point (heel, toe)] of one clip's positions
    (F, J, 3) in ASF units; all False for a skeleton without its ``feet``."""
    f = positions.shape[0]
    idx = contact_points(joint_names, parents, feet)
    if idx is None:
        return np.zeros((f, 2, 2), dtype=bool)
    pts = positions[:, idx.reshape(-1)] * meters_per_unit
    return tidy(detect(pts, fps, rule).reshape(f, 2, 2), fps, rule)


def tidy(labels: np.ndarray, fps: float, rule: ContactRule = DEFAULT_RULE) -> np.ndarray:
    """(F, 2, 2) labels with the rule's gaps filled and short contacts dropped per point, then
    each foot bridged over short gaps (``bridge``). Applied to every clip's labels, and again to
    a synthesised motion's (a blend's "both planted" can cut a contact short)."""
    gap = int(round(rule.max_gap * fps))
    min_len = int(round(rule.min_duration * fps))
    out = np.empty_like(labels)
    for f in range(labels.shape[1]):
        for p in range(labels.shape[2]):
            out[:, f, p] = _clean(labels[:, f, p], gap, min_len)
        out[:, f] = bridge(out[:, f], gap)
    return out


def walk_contacts(
    labels: np.ndarray,
    row_start: np.ndarray,
    row_stop: np.ndarray,
    output_start: np.ndarray,
    n_frames: int,
    fps: float | None = None,
    rule: ContactRule = DEFAULT_RULE,
) -> np.ndarray:
    """Labels of a synthesised motion from its sources' labels: (n_frames, 2, 2) bool.

    Step k put source rows ``[row_start[k], row_stop[k])`` at output frames from
    ``output_start[k]`` (frames outside ``[0, n_frames)`` are dropped); where two steps overlap (a
    blend) a point is planted only if both sources say so — a foot that one side swings is never
    pinned. With ``fps`` the result is ``tidy``'d.
    """
    length = row_stop - row_start
    total = int(length.sum())
    step = np.repeat(np.arange(length.size), length)
    offset = np.arange(total) - np.repeat(np.cumsum(length) - length, length)
    out_idx = output_start[step] + offset
    keep = (out_idx >= 0) & (out_idx < n_frames)
    out = np.ones((n_frames,) + labels.shape[1:], dtype=bool)
    np.logical_and.at(out, out_idx[keep], labels[(row_start[step] + offset)[keep]])
    covered = np.zeros(n_frames, dtype=bool)
    covered[out_idx[keep]] = True
    out[~covered] = False
    return out if fps is None else tidy(out, fps, rule)


def window_labels(
    labels: np.ndarray, seg_row_start: np.ndarray, seg_row_stop: np.ndarray, nb: int
) -> tuple[np.ndarray, np.ndarray]:
    """Per segment, the labels of its first and of its last ``nb`` frames, flattened:
    (N, nb·P) each — what a transition i → j blends is ``last[i]`` against ``first[j]``."""
    flat = labels.reshape(labels.shape[0], -1)
    k = np.arange(nb)
    return (
        flat[seg_row_start[:, None] + k].reshape(seg_row_start.size, -1),
        flat[seg_row_stop[:, None] - nb + k].reshape(seg_row_stop.size, -1),
    )


class ContactPenalty:
    """A distance matrix as the graph reads it (``shape``, row slices), with contact mismatch
    penalised: ``d'_ij = d_ij · (1 + weight · m_ij)``.

    ``m_ij`` is the share of (frame, point) pairs of the blend window i → j (the last Nb frames
    of i against the first Nb of j) whose contact labels differ: a planted foot blended with a
    swinging one. Multiplicative, so it is scale-free like the distances and the automatic
    threshold (which then picks the same share of pairs, favouring contact-consistent ones).
    Rows are computed on demand from two (N, Nb·P) label arrays: no N×N matrix is held.
    """

    def __init__(self, dist, first: np.ndarray, last: np.ndarray, weight: float):
        self.dist = dist
        self.shape = tuple(dist.shape)
        self.first = first.astype(np.float32)
        self.last = last.astype(np.float32)
        self.weight = float(weight)

    def mismatch(self, rows: np.ndarray) -> np.ndarray:
        """(len(rows), N) share of differing labels over the blend windows rows → every j."""
        e = self.last[rows]
        bits = max(e.shape[1], 1)
        diff = e @ (1.0 - self.first).T + (1.0 - e) @ self.first.T
        return diff / bits

    def __getitem__(self, key):
        rows = np.arange(self.shape[0])[key]
        block = np.asarray(self.dist[key], dtype=float)
        return block * (1.0 + self.weight * self.mismatch(np.atleast_1d(rows)).reshape(block.shape))


def chunk_contacts(
    labels: np.ndarray,
    row_start: np.ndarray,
    row_stop: np.ndarray,
    output_start: np.ndarray,
    start: int,
    n: int,
) -> np.ndarray:
    """Raw (untidied) labels of output frames ``[start, start + n)`` of a walk: what
    ``footskate.StreamCleanup.push`` takes with a streamed chunk. Steps as in ``walk_contacts``;
    only those overlapping the chunk are used."""
    near = (output_start < start + n) & (output_start + (row_stop - row_start) > start)
    if n <= 0:
        return np.zeros((0,) + labels.shape[1:], dtype=bool)
    return walk_contacts(labels, row_start[near], row_stop[near], output_start[near] - start, n)


#: A clip whose lowest joint stays this far under (or over) the ground (y = 0, metres) in 95% of
#: its frames does not fit its skeleton: the AMC of another skeleton played on this ASF, or a
#: wrong unit. Every clip of the shared CMU, walker and dance sets stays within -0.07 … 0.41 m.
GROUND_UNDER_M = -0.10
GROUND_OVER_M = 0.5


def ground_misfit(positions_m: np.ndarray) -> str | None:
    """What says a motion does not fit its skeleton, or None: the lowest joint of each frame
    (``positions_m``: F×J×3, y up, metres) far under or over the ground through the clip."""
    if positions_m.size == 0:
        return None
    low = positions_m[:, :, 1].min(axis=1)
    high, below = np.percentile(low, [95.0, 5.0])
    if high < GROUND_UNDER_M:
        return f"found the lowest joint {-high:.2f} m or more under the ground in 95% of frames"
    if below > GROUND_OVER_M:
        return f"found the lowest joint {below:.2f} m or more over the ground in 95% of frames"
    return None
