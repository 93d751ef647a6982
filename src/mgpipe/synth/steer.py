"""Live steering (docs/serve.md): the path-following search replanned from the current pose
toward a goal that changes while the motion plays.

The goal is a short path: a straight line from where the next segment starts, in the commanded
direction at the commanded speed, or toward a clicked point. Every replan runs one ``follow``
search (the same tables, cost, merging and frontier cap as ``mgpipe synthesize --follow``) from
the last committed step; its best walk is the plan, and steps are committed from the plan's
head only as the stream needs frames. A committed step is never replanned, so the frames already
streamed stay what they were; the committed steps are a graph walk like any other
(``walk_of``), assembled and cleaned by the same code.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..core.errors import InputError
from ..graph.segments import Segments
from .follow import FollowParams, Level, Search, root_level, walk_of
from .ground_path import STEP_M, GroundPath
from .reference import path_reference
from .tracks import SegmentTracks, segment_tracks
from .walk import Walk, check_start
from .walkgraph import WalkGraph

#: The live search: a shorter horizon and frontier than a batch plan (the replan budget is
#: 10 ms); measured with benchmarks/bench_serve.py (docs/serve.md).
STEER_PARAMS = FollowParams(horizon=1.5, commit=0.25, max_frontier=12)
MAX_SPEED_MPS = 3.0  # a commanded speed above this is refused (faster than the walk data runs)
MIN_SPEED_MPS = 0.1
GOAL_AHEAD_S = 3.0  # the straight goal reaches this many seconds past the horizon
REACHED_M = 0.5  # a clicked target this close is reached: the goal goes straight on from there
MAX_TARGET_M = 1000.0  # a target farther than this from the origin is refused


@dataclass(frozen=True)
class Command:
    """What the user asks: a heading (radians, the facing rule ``atan2(dx, dz)``) and a speed
    (m/s), or a target point on the ground ((x, z) metres) walked to at that speed."""

    heading: float = 0.0
    speed: float = 1.0
    target: tuple[float, float] | None = None

    def check(self) -> Command:
        """The command itself if every value is in range (names the first that is not)."""
        if not math.isfinite(self.heading):
            raise InputError.of_param("heading", "expected finite radians", f"found {self.heading}")
        if not (math.isfinite(self.speed) and MIN_SPEED_MPS <= self.speed <= MAX_SPEED_MPS):
            raise InputError.of_param(
                "speed",
                f"expected {MIN_SPEED_MPS:g} … {MAX_SPEED_MPS:g} m/s",
                f"found {self.speed}",
            )
        if self.target is not None:
            x, z = self.target
            if not all(math.isfinite(v) and abs(v) <= MAX_TARGET_M for v in (x, z)):
                raise InputError.of_param(
                    "target", f"expected (x, z) within {MAX_TARGET_M:g} m", f"found {self.target}"
                )
        return self


def goal_path(at: complex, cmd: Command, horizon: float) -> GroundPath:
    """The path the next search follows, starting at ground point ``at`` (``z + i·x``): a line
    in the commanded direction, or to the target (and straight on past it)."""
    ahead = cmd.speed * (horizon + GOAL_AHEAD_S) + 1.0
    if cmd.target is not None:
        goal = complex(cmd.target[1], cmd.target[0])
        d = goal - at
        if abs(d) > REACHED_M:
            direction = d / abs(d)
            ahead = max(ahead, abs(d) + 1.0)
        else:
            direction = complex(math.cos(cmd.heading), math.sin(cmd.heading))
    else:
        direction = complex(math.cos(cmd.heading), math.sin(cmd.heading))
    n = max(int(math.ceil(ahead / STEP_M)), 1)
    w = at + direction * np.linspace(0.0, ahead, n + 1)
    return GroundPath(points=np.stack([w.imag, w.real], axis=1), length=ahead, loop=False)


class Steering:
    """The committed walk and the plan ahead of it, replanned on demand.

    ``replan(cmd)`` searches from the last committed step toward the command's goal and keeps
    the best walk as the plan; ``commit()`` moves the plan's first step into the committed walk
    (replanning first if the plan is used up). Deterministic: the same commands in the same
    order give the same walk.
    """

    def __init__(
        self,
        graph: WalkGraph,
        segments: Segments,
        params: FollowParams = STEER_PARAMS,
        *,
        start: int | None = None,
        tracks: SegmentTracks | None = None,
        heading: float = 0.0,
    ) -> None:
        params.check()
        check_start(graph, start)
        self.graph, self.segments, self.p = graph, segments, params
        self.t = tracks if tracks is not None else segment_tracks(segments, graph, params.sample)
        self.cmd = Command(heading=heading, speed=_pace(self.t))
        first = root_level(
            self.t, np.array([int(graph.nodes[0] if start is None else start)]), 0j, heading
        )
        self.search = Search(self.t, path_reference(self.goal(first), None, 1.0), params)
        self.committed: list[Level] = [first]
        self.plan: list[Level] = []
        self.replans = 0  # searches run
        self.searched = False  # whether the last ``replan`` ran one
        self._planned_for: tuple | None = None

    @property
    def speed(self) -> float:
        """The sources' median speed (m/s): the pace a command starts at."""
        return _pace(self.t)

    def goal(self, root: Level, cmd: Command | None = None) -> GroundPath:
        """The goal path from where the step after ``root`` starts (its frame len − Nb)."""
        n = int(root.node[0])
        at = complex(root.pos[0] + root.rot[0] * self.t.rel_b[n])
        return goal_path(at, cmd or self.cmd, self.p.horizon)

    def replan(self, cmd: Command | None = None) -> list[Level]:
        """Plan from the last committed step toward ``cmd`` (default: the last command).

        When neither has changed since the last search its plan is the answer (the search is
        deterministic: the same root and goal give the same walk) and none is run:
        ``searched`` says which happened."""
        if cmd is not None:
            self.cmd = cmd.check()
        key = (len(self.committed), self.cmd)
        self.searched = key != self._planned_for or not self.plan
        if not self.searched:
            return self.plan
        self._planned_for = key
        root = self.committed[-1].take(np.array([0]))
        root.cost = np.zeros(1)
        root.s0 = np.array([-self.t.travel_b[int(root.node[0])]])  # the goal starts there
        s = self.search
        s.ref = path_reference(self.goal(root), None, self.cmd.speed)
        s.next_start(root)
        first = s.expand(root)
        first.parent[:] = -1
        s.stats.searches += 1
        self.plan = s.search(first)
        self.replans += 1
        return self.plan

    def commit(self) -> Level:
        """The plan's first step, now part of the walk (frames up to its end − Nb are final)."""
        if not self.plan:
            self.replan()
        step = self.plan.pop(0)
        step.parent = np.array([-1])
        self.committed.append(step)
        return step

    @property
    def final_frames(self) -> int:
        """Output frames no later step can change: up to the last step's end − Nb."""
        last = self.committed[-1]
        return int(last.f0[0] + self.t.length[int(last.node[0])] - self.t.nb)

    def walk(self, n_frames: int | None = None) -> Walk:
        """The committed steps as a ``Walk`` of ``n_frames`` (default: every final frame)."""
        n = self.final_frames if n_frames is None else n_frames
        return walk_of(self.t, self.segments, self.committed, n)


def _pace(t: SegmentTracks) -> float:
    v = t.speed
    return float(min(max(v, MIN_SPEED_MPS), MAX_SPEED_MPS)) if math.isfinite(v) else 1.0
