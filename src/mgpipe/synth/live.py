"""A steered motion as it plays (docs/serve.md): committed steps assembled into frames as they
come, their feet cleaned by the streaming cleanup, and the frames kept for saving.

The frames are made by the assembly's own buffer (``assembly.FrameBuffer``: the same alignment
and ``blend.TRANSITIONS`` mix at each seam) and ``footskate.StreamCleanup`` (the same frames a
cleanup of the whole motion gives), so a saved steered motion is what ``mgpipe synthesize``
would write for its walk. ``LiveSession.tick`` is the server's 0.1 s step: replan toward the
current command, then commit steps until the cleaned frames lead what the client has played.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field

import numpy as np

from ..graph.segments import Segments
from ..motion.blend import DEFAULT_TRANSITION
from ..motion.contacts import chunk_contacts
from ..motion.kinematics import forward_kinematics
from .assembly import CHUNK_FRAMES, FrameBuffer, Frames, Synthesis, transition_method
from .follow import Level, walk_of
from .footskate import StreamCleanup, cleanup_bounds, cleanup_params, segment_labels
from .steer import STEER_PARAMS, Command, Steering
from .synthesis import cleaned_frames
from .walk import MAX_FRAMES
from .walkgraph import WalkGraph
from .writer import write_outputs

LEAD_S = 0.75  # cleaned frames kept ready beyond what the client has played (at least)
LEAD_TICKS = 3.0  # … and at least this many times the slowest of the last ``LEAD_WINDOW`` ticks
LEAD_WINDOW = 50  # ticks (5 s): a loaded machine gets a longer lead, never a stall
MAX_BURST_S = 1.0  # motion one tick commits at most (a longer lead is reached over ticks)
MAX_AHEAD_S = 6.0  # never commit further than this beyond it (the cleanup may hold frames)


class LiveMotion:
    """Frames of a walk whose steps arrive one at a time; ``final`` frames are cleaned."""

    def __init__(
        self, segments: Segments, foot_cleanup: str = "all", transition: str = DEFAULT_TRANSITION
    ) -> None:
        self.seg = segments
        rig = segments.rig
        self.c_root = rig.axes[0]
        self.mix, self.w = transition_method(transition, False, segments.blend)
        self.buf = FrameBuffer(
            CHUNK_FRAMES,
            segments.blend,
            segments.local_rotations.shape[1],
            MAX_FRAMES,
            rig.rot_dofs,
        )
        params = cleanup_params(foot_cleanup)
        self.stream = None
        if params is not None:
            limits, floor = cleanup_bounds(segments)
            self.stream = StreamCleanup(
                rig,
                limits,
                segments.fps,
                meters_per_unit=segments.meters_per_unit,
                floor=floor,
                params=params,
            )
        self.labels = segment_labels(segments)
        self.place = None
        self.nodes: list[int] = []
        self.starts: list[int] = []
        self.parts: list[Frames] = []  # cleaned frames, in order
        self.final = 0  # frames in ``parts``

    def add(self, step: Level, start=None) -> None:
        """Put a committed step's frames into the buffer (``start``: the first step's placement;
        a transition is aligned and mixed; a natural successor goes on under its run's)."""
        seg = self.seg
        n, o = int(step.node[0]), int(step.f0[0])
        a, b = int(seg.seg_row_start[n]), int(seg.seg_row_stop[n])
        place = start if start is not None else (None if bool(step.trans[0]) else self.place)
        self.place = self.buf.put_run(
            seg.root_translation[a:b],
            seg.local_rotations[a:b],
            o,
            place,
            self.c_root,
            self.mix,
            self.w,
        )
        self.nodes.append(n)
        self.starts.append(o)

    def flush(self, upto: int) -> list[Frames]:
        """Hand frames before ``upto`` (final in the walk) to the cleanup; the cleaned frames that
        come out (also kept)."""
        raw = self.buf.emit(upto)
        if raw is None:
            return []
        if self.stream is None:
            out = [raw]
        else:
            nodes = np.asarray(self.nodes)
            seg = self.seg
            lab = chunk_contacts(
                self.labels,
                seg.seg_row_start[nodes],
                seg.seg_row_stop[nodes],
                np.asarray(self.starts),
                raw.start,
                raw.n,
            )
            pushed = self.stream.push(raw.root_translation, raw.local_rotations, raw.blended, lab)
            out = [cleaned_frames(c) for c in pushed]
        self.parts.extend(out)
        self.final += sum(f.n for f in out)
        return out

    def frames(self) -> Frames:
        """Every cleaned frame so far, as one block."""
        p = self.parts
        if not p:
            j = self.seg.local_rotations.shape[1]
            return Frames(0, np.zeros((0, 3)), np.zeros((0, j, 4)), np.zeros(0, dtype=bool))
        if len(p) > 1:

            def cat(k: str) -> np.ndarray | None:
                parts = [getattr(f, k) for f in p]
                return None if parts[0] is None else np.concatenate(parts)

            self.parts = p = [
                Frames(
                    0,
                    cat("root_translation"),
                    cat("local_rotations"),
                    cat("blended"),
                    cat("changed"),
                    cat("change_deg"),
                )
            ]
        return p[0]


@dataclass
class TickStats:
    """What the ticks did: search times (s, the ticks that ran one) and how far the cleaned
    frames led the client."""

    replan_s: list[float] = field(default_factory=list)
    tick_s: list[float] = field(default_factory=list)
    lead_frames: list[int] = field(default_factory=list)  # cleaned − played, after each tick
    stalls: int = 0  # ticks that found fewer cleaned frames than the client had played
    reused: int = 0  # ticks whose root and command were those of the last search (its plan)


class LiveSession:
    """One steered motion: the planner, its frames and the pace they are made at.

    ``tick(played)``: replan toward the current command from the last committed step, then
    commit until the cleaned frames lead ``played`` (the client's frame) by ``LEAD_S``, or by
    ``LEAD_TICKS`` times the slowest recent tick when the machine is slower than that.
    ``view(since)``: joint positions of the cleaned frames for the page, every ``step``-th.
    """

    def __init__(
        self,
        graph: WalkGraph,
        segments: Segments,
        *,
        start: int | None = None,
        foot_cleanup: str = "all",
        transition: str = DEFAULT_TRANSITION,
        view_step: int = 4,
        params=STEER_PARAMS,
    ) -> None:
        self.seg = segments
        self.steer = Steering(graph, segments, params, start=start)
        self.motion = LiveMotion(segments, foot_cleanup, transition)
        self.foot_cleanup, self.transition = foot_cleanup, transition
        first = self.steer.committed[0]
        self.motion.add(first, walk_of(self.steer.t, segments, [first], 1).start)
        self.view_step = view_step
        self.positions: list[np.ndarray] = []  # (J, 3) metres per view frame
        self.stats = TickStats()
        self.played = 0
        fps = segments.fps
        self.lead = int(round(LEAD_S * fps))
        self.ahead = int(round(MAX_AHEAD_S * fps))
        self.hold = 0 if self.motion.stream is None else self.motion.stream.reach
        self.burst = int(round(MAX_BURST_S * fps))

    def steer_to(self, cmd: Command) -> None:
        """The command the next tick plans for (checked now: a bad one is refused here)."""
        self.steer.cmd = cmd.check()

    def prime(self) -> None:
        """Tick until the first ``LEAD_S`` of cleaned frames are there (before serving)."""
        for _ in range(int(MAX_AHEAD_S / MAX_BURST_S) + 2):
            if self.motion.final >= self.lead:
                break
            self.tick(0)

    def tick(self, played: int | None = None) -> None:
        if played is not None:
            self.played = max(self.played, int(played))
        t0 = time.perf_counter()
        self.steer.replan()
        if self.steer.searched:
            self.stats.replan_s.append(time.perf_counter() - t0)
        else:
            self.stats.reused += 1
        if self.motion.final < self.played:
            self.stats.stalls += 1
        # commit what the cleanup will need to hand out ``lead`` frames (it holds ``hold``
        # frames back), then clean them in one push: one solve per tick, not one per step
        target, cap = self.played + self.lead, self.played + self.ahead
        cap = min(cap, self.steer.final_frames + self.burst)  # a tick's work stays bounded
        while self.motion.final < target and self.steer.final_frames < cap:
            self.motion.add(self.steer.commit())
            while self.steer.final_frames < min(target + self.hold, cap):
                self.motion.add(self.steer.commit())
            self._views(self.motion.flush(self.steer.final_frames))
        self.stats.tick_s.append(time.perf_counter() - t0)
        slowest = max(self.stats.tick_s[-LEAD_WINDOW:])
        lead = max(LEAD_S, LEAD_TICKS * slowest)
        self.lead = min(int(round(lead * self.seg.fps)), self.ahead - self.hold)
        self.stats.lead_frames.append(self.motion.final - self.played)

    def _views(self, chunks: list[Frames]) -> None:
        rig, mpu, k = self.seg.rig, self.seg.meters_per_unit, self.view_step
        for c in chunks:
            first = (-c.start) % k
            idx = np.arange(first, c.n, k)
            if idx.size:
                pos = forward_kinematics(
                    rig, c.root_translation[idx], c.local_rotations[idx], rotations=False
                )[0]
                self.positions.extend(pos * mpu)

    def root_track(self) -> np.ndarray:
        """(F, 2) metres: the root's (x, z) over the cleaned frames (what a save writes)."""
        return self.motion.frames().root_translation[:, [0, 2]] * self.seg.meters_per_unit

    def synthesis(self) -> Synthesis:
        """The cleaned frames so far with the walk that made them (for ``write_outputs``)."""
        f = self.motion.frames()
        walk = self.steer.walk(self.motion.final)
        rep = None if f.changed is None else _Report(f.changed, f.change_deg)
        return Synthesis(f.root_translation, f.local_rotations, walk, f.blended, cleanup=rep)

    def save(self, out: str | os.PathLike, path_tsv: str | os.PathLike) -> int:
        """Write the motion so far as AMC and its ``path.tsv``, atomically; frames written."""
        return self.write(self.synthesis(), out, path_tsv)

    def write(self, synth: Synthesis, out: str | os.PathLike, path_tsv: str | os.PathLike) -> int:
        """Write ``synth`` (from ``synthesis``, taken while the session is held) as ``save``
        does: the writing needs no lock, so the ticks go on meanwhile."""
        note = (
            f"steered frames={synth.walk.n_frames} start={int(synth.walk.nodes[0])} "
            f"segments={self.seg.fingerprint} foot-cleanup={self.foot_cleanup}"
            + ("" if self.transition == DEFAULT_TRANSITION else f" transition={self.transition}")
        )
        write_outputs(out, self.seg, synth, fmt="amc", path_tsv=path_tsv, note=note)
        return synth.walk.n_frames


@dataclass
class _Report:
    """What ``write_outputs`` reads of a cleanup report: per frame, changed and by how much."""

    changed: np.ndarray
    max_change_deg: np.ndarray
