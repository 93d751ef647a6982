"""The footskate cleanup over a motion that arrives in chunks (``mgpipe synthesize`` streams any
length through it), with memory bounded by the longest contact."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...motion.contacts import tidy
from ...motion.ik import find_legs
from ...motion.kinematics import Rig
from .params import TIDY_MARGIN, CleanupParams
from .solve import clean_columns, leg_joints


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
    scope ``"seams"`` a later blend could also bring it into scope). Every solve runs on a window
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
        floor: np.ndarray | None = None,
        params: CleanupParams | None = None,
    ) -> None:
        self.args = (rig, limits)
        self.fps = fps
        self.params = params or CleanupParams()
        self.kw = dict(meters_per_unit=meters_per_unit, floor=floor, params=self.params)
        ease = self.params.ease(fps)
        self.ease = ease
        swing = self.params.swing(fps)
        knee = int(np.ceil(4 * self.params.knee_sigma))
        # a gap's ease (up to 2·swing frames, to know where the gap ends) + lowering (running max
        # ± ease, Gaussian σ ease/2 to 4σ) + knee smoothing (4σ) + label tidying (gaps, minimum
        # duration, bridges) + the seams scope (± ease)
        self.reach = 2 * swing + 1 + 3 * ease + knee + int(round(0.1 * fps)) + ease + 8
        # how far before a contact's first frame its pins reach: a gap's ease-in, the lowering
        self.lowering_reach = 2 * swing + 3 * ease + knee + 2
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
