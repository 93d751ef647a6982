"""Path following: incremental beam search over graph walks (docs/follow.md).

From where the motion is, walks of the graph covering the next ``horizon`` seconds are the
candidates. Their cost is the integral over their frames of

    d(t)² + behind_weight · max(0, s_ref(t) − σ(t))²      (metres², × seconds)

where d is the root's distance from the path near where it is along it, σ that arc length, and
s_ref the arc length the reference pace reaches by then (``reference``: the sources' median
speed, slowed where the path turns tighter than the data turns at that speed, from the turning
table). The first term keeps the root on the path, the second keeps it at pace: dawdling costs,
and a corner the data can only take slowly is planned slowly rather than cut.

Walks are extended level by level (one graph step each), all candidates of a level at once; at
each level the walks that cannot beat the best complete one are dropped (costs only grow), those
at the same placement are merged, and at most ``max_frontier`` are kept, ranked by cost plus a
guess of what is still to come. The first ``commit`` seconds of the best walk are kept and the
search starts again from there. A candidate needs no pose: every segment's root track is tabled
once (``tracks``) and composed with the report's alignment rule, vectorised over candidates. The
planned ``Walk`` is assembled by ``assembly.assemble`` exactly like a random one.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..core.errors import InputError
from ..graph.segments import Segments
from ..motion.blend import GroundTransform
from .ground_path import GroundPath, project, track
from .reference import PathReference, path_reference
from .tracks import SegmentTracks, segment_tracks
from .turning import TurningTable
from .walk import Walk, check_start
from .walkgraph import WalkGraph

HORIZON_DENSE_S = 2.5  # default horizon when the graph has ≥ DENSE_DEGREE successors per node
HORIZON_SPARSE_S = 3.0  # … else: with few transitions a turn takes more steps to reach
DENSE_DEGREE = 4.0


@dataclass(frozen=True)
class FollowParams:
    """Search settings (seconds of motion; weights are unitless)."""

    horizon: float | None = None  # s searched ahead; None: by the graph's connectivity (below)
    commit: float = 1.0  # how much of the best walk is kept per search
    behind_weight: float = 1.0  # weight of the falling-behind term against the distance term
    sample: int = 5  # cost evaluated every `sample` frames (root tracks are smooth)
    max_frontier: int = 32  # partial walks kept per level (beyond: the best ranked; counted)
    transition_cost: float = 0.01  # m²·s added per blended transition (fewer seams)
    outlook_heading: float = 1.0  # weight of the heading term when ranking a capped frontier
    aim: float = 0.5  # metres: the ranking aims at the path this far on from where a walk is
    merge: float = 0.025  # metres (and its angle at 1 m): walks this alike at one node are one
    tolerance: float = 0.5  # metres: a p95 deviation above it is reported as not followed

    def check(self) -> None:
        """Each setting in its range, naming the first that is not (the CLI shows its flag)."""
        for name in ("horizon", "commit"):
            v = getattr(self, name)
            if v is None and name == "horizon":
                continue
            if not (math.isfinite(v) and v > 0):
                raise InputError.of_param(name, "expected seconds > 0", f"found {v:g}")
        most = self.horizon if self.horizon is not None else HORIZON_DENSE_S
        if self.commit > most:
            raise InputError.of_param(
                "commit",
                f"expected at most the horizon ({most:g} s"
                + (")" if self.horizon is not None else ", the shortest automatic one)"),
                f"found {self.commit:g}",
            )
        for name in ("behind_weight", "transition_cost"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise InputError.of_param(name, "expected a number ≥ 0", f"found {v}")
        if not (math.isfinite(self.tolerance) and self.tolerance > 0):
            raise InputError.of_param("tolerance", "expected metres > 0", f"found {self.tolerance}")
        for name in ("sample", "max_frontier"):
            if getattr(self, name) < 1:
                raise InputError.of_param(name, "expected ≥ 1", f"found {getattr(self, name)}")


def auto_horizon(params: FollowParams, graph: WalkGraph) -> FollowParams:
    """``params`` with its horizon set: as given, else by the graph's mean successors per node
    (docs/follow.md: walk, 7.1 per node, 2.5 s; walker_fwd3, 2.1, 3 s)."""
    if params.horizon is not None:
        return params
    deg = np.mean([graph.targets[int(i)].size for i in graph.nodes]) if graph.nodes.size else 0
    h = HORIZON_DENSE_S if deg >= DENSE_DEGREE else HORIZON_SPARSE_S
    return dataclasses.replace(params, horizon=h)


@dataclass
class FollowStats:
    """What the search did (for the report and the benchmark)."""

    searches: int = 0
    candidates: int = 0  # partial walks evaluated
    capped_levels: int = 0  # levels where the frontier exceeded max_frontier
    levels: int = 0
    pruned: int = 0  # partial walks dropped because they already cost more than the bound
    merged: int = 0  # partial walks dropped as the same placement as a cheaper one
    finished: bool = False
    source_speed: float = float("nan")
    planned: np.ndarray | None = None  # (F, 2) root on the ground as planned, metres
    reference: PathReference | None = None  # the path with the pace planned along it
    turning: TurningTable | None = None  # what the clips can turn at each speed
    horizon: float = float("nan")  # the horizon searched (s): as given or ``auto_horizon``


@dataclass
class Level:
    """Partial walks (struct of arrays): last segment, its ground placement and the walk's cost.

    The segment's frames are at ``pos + rot·rel`` (ground points ``z + i·x``, ``rot`` = e^{iθ});
    ``s0``: the arc length its frame k is guessed at is ``s0 + travel[k]`` (set from where its
    last counted frame projected); ``f0``: output frame of its first frame; ``parent``: index into
    the previous level.
    """

    node: np.ndarray
    trans: np.ndarray
    rot: np.ndarray
    pos: np.ndarray
    s0: np.ndarray
    f0: np.ndarray
    cost: np.ndarray
    parent: np.ndarray

    def take(self, idx: np.ndarray) -> Level:
        return Level(*(getattr(self, k)[idx] for k in self.__dataclass_fields__))

    @property
    def size(self) -> int:
        return int(self.node.size)


def root_level(tabs: SegmentTracks, nodes: np.ndarray, at: complex, heading: float) -> Level:
    """First steps at ``nodes`` (K,), each placed with its first frame at ground point ``at``
    facing ``heading``: a search's start (arc 0, frame 0, no cost yet)."""
    return Level(
        node=nodes,
        trans=np.zeros(nodes.size, dtype=bool),
        rot=np.exp(1j * (heading - tabs.facing0[nodes])),
        pos=np.full(nodes.size, complex(at)),
        s0=np.zeros(nodes.size),
        f0=np.zeros(nodes.size, dtype=np.int64),
        cost=np.zeros(nodes.size),
        parent=np.full(nodes.size, -1),
    )


class Search:
    """Beam search over walks along one reference; ``begin`` sets where a search starts (frame,
    arc), ``search`` finds the best walk's steps from candidate first steps."""

    def __init__(self, tabs: SegmentTracks, ref: PathReference, params: FollowParams) -> None:
        self.t = tabs
        self.ref = ref
        self.p = params
        self.stats = FollowStats(
            source_speed=tabs.speed, reference=ref, turning=tabs.turning, horizon=params.horizon
        )
        self.h_frames = max(int(round(params.horizon * tabs.fps)), 1)
        self.c_frames = max(int(round(params.commit * tabs.fps)), 1)
        self.dt = tabs.sample / tabs.fps
        self.e_cost = np.where(tabs.e_trans, params.transition_cost, 0.0)
        self.e_skip = np.where(tabs.e_trans, tabs.nb, 0)
        self.deg = np.diff(tabs.offsets)
        self.begin(0, 0.0)

    def begin(self, f_start: int, s_now: float) -> None:
        """The next search starts at output frame ``f_start`` with the root at arc ``s_now``:
        the reference pace is measured from there (falling behind earlier is not carried)."""
        self.f_start, self.h_end = f_start, f_start + self.h_frames
        ahead = np.arange(self.h_frames + self.t.length.max() + 1) / self.t.fps
        self.s_ref = self.ref.arc_after(s_now, ahead)  # by output frame − f_start

    def step_cost(self, lv: Level, skip: np.ndarray | int) -> np.ndarray:
        """Cost of the segments of ``lv`` (its frames before ``skip`` not counted: the blend
        belongs to the previous one); moves each ``s0`` to where its last counted frame lies."""
        t = self.t
        w = lv.pos[:, None] + lv.rot[:, None] * t.rel[lv.node]  # (K, S)
        trav = t.travel[lv.node]
        sig, d2 = self.ref.project(w, lv.s0[:, None] + trav)
        ks = t.ks[None]
        stop = np.minimum(t.length[lv.node], self.h_end - lv.f0)[:, None]  # counted up to
        valid = (ks >= np.reshape(skip, (-1, 1))) & (ks < stop)
        lag = self.s_ref.take(np.maximum(lv.f0 - self.f_start, 0)[:, None] + ks) - sig
        behind = np.maximum(lag, 0.0)
        e = d2 + self.p.behind_weight * behind * behind
        cost = np.where(valid, e, 0.0).sum(axis=1) * self.dt
        last = np.maximum(np.minimum((stop[:, 0] - 1) // t.sample, t.ks.size - 1), 0)
        rows = np.arange(lv.size)
        ok = valid[rows, last]
        lv.s0 = np.where(ok, sig[rows, last] - trav[rows, last], lv.s0)
        return cost

    def expand(self, lv: Level) -> Level:
        """Every successor of every partial walk, placed by the alignment rule, with its cost."""
        t = self.t
        cnt = self.deg[lv.node]
        par = np.repeat(np.arange(lv.size), cnt)
        start = np.cumsum(cnt) - cnt - t.offsets[lv.node]
        e = np.arange(par.size) - np.repeat(start, cnt)  # edge index
        rot = lv.rot[par]
        kid = Level(
            node=t.succ[e],
            trans=t.e_trans[e],
            rot=rot * t.e_rot[e],
            pos=lv.pos[par] + rot * t.e_rel[e],
            s0=lv.s0[par] + t.e_travel[e],
            f0=lv.f0[par] + t.e_frames[e],
            cost=lv.cost[par] + self.e_cost[e],
            parent=par,
        )
        kid.cost += self.step_cost(kid, self.e_skip[e])
        self.stats.candidates += kid.size
        return kid

    def total(self, lv: Level) -> np.ndarray:
        return lv.f0 + self.t.length[lv.node]

    def search(self, first: Level) -> list[Level]:
        """Beam search from the candidate first steps (costed); the best walk's steps."""
        levels = [first]
        best: tuple[int, int] | None = None
        bound = math.inf
        lv = first
        while True:
            self.stats.levels += 1
            done = self.total(lv) >= self.h_end
            if done.any():
                k = np.flatnonzero(done)
                j = int(k[np.argmin(lv.cost[k])])
                if lv.cost[j] < bound:
                    bound, best = float(lv.cost[j]), (len(levels) - 1, j)
            open_ = ~done
            keep = np.flatnonzero(open_ & (lv.cost < bound))
            self.stats.pruned += int(open_.sum()) - keep.size
            if keep.size == 0:
                break
            if self.p.merge > 0 and keep.size > 1:
                n_before = keep.size
                keep = self.merge(lv, keep)
                self.stats.merged += n_before - keep.size
            if keep.size > self.p.max_frontier:
                self.stats.capped_levels += 1
                rank = lv.cost[keep] + self.outlook(lv.take(keep))
                keep = np.sort(keep[np.argsort(rank, kind="stable")[: self.p.max_frontier]])
            kids = self.expand(lv.take(keep))
            kids.parent = keep[kids.parent]
            levels.append(kids)
            lv = kids
        assert best is not None  # every level advances: some walk reaches the horizon
        steps = []
        li, j = best
        while li >= 0:
            steps.append(levels[li].take(np.array([j])))
            j = int(levels[li].parent[j])
            li -= 1
        return steps[::-1]

    def outlook(self, lv: Level) -> np.ndarray:
        """A guess of the cost still to come, to rank partial walks when the frontier is capped
        (never to bound): the end frame's distance and lag held for the rest of the horizon,
        plus the sideways drift its direction of travel would cause at the reference pace, aimed
        at the path ``aim`` metres on (pure pursuit: an offset is an error of direction too)."""
        t = self.t
        n = lv.node
        w = lv.pos + lv.rot * t.rel_end[n]
        sig, d2 = self.ref.project(w, lv.s0 + t.travel_end[n])
        end = lv.f0 + t.length[n]
        behind = np.maximum(self.s_ref.take(np.maximum(end - 1 - self.f_start, 0)) - sig, 0.0)
        aim = self.ref.at(sig + self.p.aim) - w
        aim = aim / np.maximum(np.abs(aim), 1e-9)
        rest = np.maximum(self.h_end - end, 0) / t.fps
        v = self.ref.pace.take(self.ref.index(sig)[0])
        # |u − a|/2 = sin(half the angle between unit directions u and a)
        drift = (0.5 * v * rest * np.abs(lv.rot * t.dir_end[n] - aim)) ** 2
        return rest * (d2 + self.p.behind_weight * behind**2 + self.p.outlook_heading * drift)

    def merge(self, lv: Level, keep: np.ndarray) -> np.ndarray:
        """Of partial walks at the same node, output frame and (within ``merge``) the same
        placement and arc length, keep the cheapest: their futures are the same motion."""
        q = 1.0 / self.p.merge
        pos = lv.pos[keep]
        key = lv.node[keep].astype(np.int64)
        for v in (
            lv.f0[keep],
            np.floor(pos.real * q),
            np.floor(pos.imag * q),
            np.floor((np.angle(lv.rot[keep]) + math.pi) * q),
            np.floor(lv.s0[keep] * q),
        ):  # one int64 key (wrapping multiply): equal placements give equal keys
            key = key * 1_000_003 + v.astype(np.int64)
        order = np.lexsort((lv.cost[keep], key))
        k = key[order]
        first = np.append(True, k[1:] != k[:-1])
        return np.sort(keep[order[first]])

    def place_root(self, root: Level) -> float:
        """Re-measure the arc length at the root's frame len − Nb against the path (exact local
        projection); shift the root's ``s0`` to it and return it."""
        t = self.t
        n = int(root.node[0])
        w = complex(root.pos[0] + root.rot[0] * t.rel_b[n])
        guess = float(root.s0[0] + t.travel_b[n])
        sp, _ = project(self.ref.path, np.array([[w.imag, w.real]]), guess - 1.0, guess + 2.0)
        root.s0 = np.array([float(sp[0]) - t.travel_b[n]])
        return float(sp[0])

    def next_start(self, root: Level) -> tuple[int, float]:
        """Where the search after committing ``root`` starts: its frame len − Nb and arc."""
        s_now = self.place_root(root)
        f = int(root.f0[0] + self.t.length[int(root.node[0])] - self.t.nb)
        self.begin(f, s_now)
        return f, s_now


def _plan(
    search: Search, graph: WalkGraph, max_frames: int, start: int | None
) -> tuple[list[Level], int]:
    """Committed steps and the output length (frames)."""
    t, path = search.t, search.ref.path
    nodes = graph.nodes if start is None else np.array([start], dtype=np.int64)
    first = root_level(t, nodes, complex(path.points[0, 1], path.points[0, 0]), path.heading)
    first.cost = search.step_cost(first, 0)
    committed: list[Level] = []
    while True:
        search.stats.searches += 1
        steps = search.search(first)
        limit = search.f_start + search.c_frames
        keep = [st for k, st in enumerate(steps) if k == 0 or int(st.f0[0]) < limit]
        committed.extend(keep)
        root = keep[-1].take(np.array([0]))
        f_next, s_now = search.next_start(root)
        if s_now >= path.length or f_next >= max_frames:
            break
        root.cost = np.zeros(1)
        first = search.expand(root)
        first.parent[:] = -1
    track_xz = planned_track(t, committed)
    s, _ = track(path, track_xz)
    reached = np.flatnonzero(s >= path.length - 1e-6)
    end = int(reached[0]) + 1 if reached.size else search.f_start
    n = min(end, max_frames, search.f_start)
    search.stats.finished = bool(reached.size) and end <= n
    search.stats.planned = track_xz[:n]
    return committed, n


def planned_track(t: SegmentTracks, steps: list[Level]) -> np.ndarray:
    """Root (x, z) per output frame as planned (a blend window shows the outgoing segment)."""
    node = np.concatenate([st.node for st in steps])
    rot = np.concatenate([st.rot for st in steps])
    pos = np.concatenate([st.pos for st in steps])
    f0 = np.concatenate([st.f0 for st in steps])
    trans = np.concatenate([st.trans for st in steps])
    total = int(f0[-1] + t.length[node[-1]])
    w = pos[:, None] + rot[:, None] * t.full[node]  # (S, Lmax)
    k = np.arange(t.full.shape[1])[None]
    ok = (k < t.length[node][:, None]) & (k >= np.where(trans, t.nb, 0)[:, None])
    out = np.empty((total, 2))
    frame = (f0[:, None] + k)[ok]
    out[frame, 0] = w[ok].imag
    out[frame, 1] = w[ok].real
    return out


def walk_of(tabs: SegmentTracks, segments: Segments, steps: list[Level], n_frames: int) -> Walk:
    """The ``Walk`` of committed steps, its first run placed where the planner put it."""
    node = np.concatenate([st.node for st in steps])
    trans = np.concatenate([st.trans for st in steps])
    f0 = np.concatenate([st.f0 for st in steps]).astype(np.int64)
    total = int(f0[-1] + tabs.length[node[-1]])
    n0 = int(node[0])
    mpu = segments.meters_per_unit
    at = complex(steps[0].pos[0])
    start_tf = GroundTransform(
        angle=float(np.angle(steps[0].rot[0])),
        origin=tuple(float(v) for v in tabs.origin[n0] / mpu),
        target=(at.imag / mpu, at.real / mpu),
    )
    return Walk(
        nodes=node,
        transition=trans,
        output_start=f0,
        output_stop=np.append(f0[1:], total),
        n_frames=int(n_frames),
        total=total,
        start=start_tf,
    )


def plan_follow(
    graph: WalkGraph,
    segments: Segments,
    path: GroundPath,
    params: FollowParams | None = None,
    *,
    max_frames: int | None = None,
    start: int | None = None,
    tracks: SegmentTracks | None = None,
) -> tuple[Walk, FollowStats]:
    """The walk that follows ``path`` (metres), ending when the path is done or at ``max_frames``.

    Without ``max_frames`` the motion is capped at twice the time the path takes at the sources'
    median speed plus 30 s; a path not finished by then is reported by ``stats.finished``.
    ``tracks``: the segments' tables (``segment_tracks``) when already made for this graph.
    Deterministic: the same inputs give the same walk (ties go to the lower node index).
    """
    params = params or FollowParams()
    params.check()
    check_start(graph, start)
    params = auto_horizon(params, graph)
    if max_frames is not None and max_frames <= 0:
        raise InputError.of_param("max_frames", "expected a frame count > 0", f"found {max_frames}")
    tabs = tracks if tracks is not None else segment_tracks(segments, graph, params.sample)
    if max_frames is None:
        v = tabs.speed if math.isfinite(tabs.speed) and tabs.speed > 0.05 else 0.05
        max_frames = int(math.ceil((2 * path.length / v + 30.0) * tabs.fps))
    search = Search(tabs, path_reference(path, tabs.turning, tabs.speed), params)
    steps, n_frames = _plan(search, graph, max_frames, start)
    return walk_of(tabs, segments, steps, n_frames), search.stats
