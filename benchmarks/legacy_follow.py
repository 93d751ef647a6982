"""The planner as it was before issue 25 (main at 316672d), kept for the benchmarks to time and
score the new one against in the same process. Not part of the package.

Path following: incremental branch and bound over graph walks (docs/follow.md).

From where the motion is, every walk of the graph covering the next ``horizon`` seconds is a
candidate. Its cost is the integral over its frames of

    |x(t) − P(s(t))|² + behind_weight · max(0, s_ref(t) − s(t))²      (metres², × seconds)

where x is the root on the ground, s the arc length the root has travelled since the search
started (re-measured against the path before every search, so corners cut do not accumulate),
P(s) the path's point at that arc length and s_ref the arc length reached at the sources' median
speed (the penalty for falling behind). Costs only grow along a walk, so a partial walk that
already costs more than the best complete one is dropped (the bound); the first ``commit`` seconds
of the best walk are kept and the search starts again from there.

A candidate's root track needs no pose: every segment's root track, travel and facing are tabled
once from the segments file (``tracks``), and a walk's ground transform is composed with the
report's alignment rule (``blend.align``) on those tables, vectorised over all candidates of a
search level.
The planned ``Walk`` is assembled by ``assembly.assemble`` exactly like a random one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from legacy_tracks import SegmentTracks, segment_tracks  # noqa: E402, I001  (benchmarks/ on sys.path)

from mgpipe.core.errors import InputError
from mgpipe.graph.segments import Segments
from mgpipe.motion.blend import GroundTransform
from mgpipe.synth.ground_path import GroundPath, project, track
from mgpipe.synth.walk import Walk, check_start
from mgpipe.synth.walkgraph import WalkGraph


@dataclass(frozen=True)
class FollowParams:
    """Search settings (seconds of motion; weights are unitless)."""

    horizon: float = 3.0  # how far ahead walks are searched
    commit: float = 1.0  # how much of the best walk is kept per search
    behind_weight: float = 1.0  # weight of the falling-behind term against the distance term
    sample: int = 5  # cost evaluated every `sample` frames (root tracks are smooth)
    max_frontier: int = 128  # partial walks kept per level (beyond: the cheapest; counted)
    transition_cost: float = 0.01  # m²·s added per blended transition (fewer seams)
    outlook_heading: float = 1.0  # weight of the heading term when ranking a capped frontier
    merge: float = 0.025  # metres (and its angle at 1 m): walks this alike at one node are one
    tolerance: float = 0.5  # metres: a p95 deviation above it is reported as not followed

    def check(self) -> None:
        """Each setting in its range, naming the first that is not (the CLI shows its flag)."""
        for name in ("horizon", "commit"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise InputError.of_param(name, "expected seconds > 0", f"found {v:g}")
        if self.commit > self.horizon:
            raise InputError.of_param(
                "commit",
                f"expected at most the horizon ({self.horizon:g} s)",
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


@dataclass
class _Level:
    """Partial walks (struct of arrays): last segment, its ground placement and the walk's cost.

    ``ang``, ``wx``, ``wz``: the segment's frames are at ``R_y(ang)·rel + (wx, wz)``; ``s0``: arc
    length at its first frame; ``f0``: output frame of its first frame; ``parent``: index into the
    previous level.
    """

    node: np.ndarray
    trans: np.ndarray
    ang: np.ndarray
    wx: np.ndarray
    wz: np.ndarray
    s0: np.ndarray
    f0: np.ndarray
    cost: np.ndarray
    parent: np.ndarray

    def take(self, idx: np.ndarray) -> _Level:
        return _Level(*(getattr(self, k)[idx] for k in self.__dataclass_fields__))

    @property
    def size(self) -> int:
        return int(self.node.size)


class _Search:
    """One dataset and path; ``plan`` repeats searches until the path (or the frame cap) is done."""

    def __init__(self, tabs: SegmentTracks, path: GroundPath, params: FollowParams) -> None:
        self.t = tabs
        self.path = path
        self.p = params
        self.stats = FollowStats(source_speed=tabs.speed)
        self.h_frames = max(int(round(params.horizon * tabs.fps)), 1)
        self.c_frames = max(int(round(params.commit * tabs.fps)), 1)
        self.dt = params.sample / tabs.fps
        self.speed = tabs.speed if math.isfinite(tabs.speed) else 0.0

    # cost of placing segments `node` (K,) with their states; frames before `skip` are not counted
    def step_cost(self, lv: _Level, skip: np.ndarray) -> np.ndarray:
        t = self.t
        rel = t.rel[lv.node]  # (K, S, 2)
        c, s = np.cos(lv.ang)[:, None], np.sin(lv.ang)[:, None]
        x = lv.wx[:, None] + c * rel[..., 0] + s * rel[..., 1]
        z = lv.wz[:, None] - s * rel[..., 0] + c * rel[..., 1]
        sn = lv.s0[:, None] + t.travel[lv.node]
        px, pz = self.path.at(sn)
        frame = lv.f0[:, None] + t.ks[None]
        valid = (
            (t.ks[None] >= skip[:, None])
            & (t.ks[None] < t.length[lv.node][:, None])
            & (frame < self.h_end)
        )
        behind = np.maximum(self.s_ref0 + self.speed * (frame - self.f_start) / t.fps - sn, 0.0)
        e = (x - px) ** 2 + (z - pz) ** 2 + self.p.behind_weight * behind**2
        return np.where(valid, e, 0.0).sum(axis=1) * self.dt

    def expand(self, lv: _Level) -> _Level:
        """Every successor of every partial walk, placed by the alignment rule, with its cost."""
        t = self.t
        lo, hi = t.offsets[lv.node], t.offsets[lv.node + 1]
        cnt = hi - lo
        par = np.repeat(np.arange(lv.size), cnt)
        first = np.repeat(np.cumsum(cnt) - cnt, cnt)
        child = t.succ[np.arange(par.size) - first + np.repeat(lo, cnt)]
        pn = lv.node[par]
        trans = child != t.nat[pn]
        ang = lv.ang[par]
        c, s = np.cos(ang), np.sin(ang)
        # natural successor: same transform, next frame; transition: aligned at frame len − Nb
        rx = np.where(trans, t.rel_b[pn, 0], t.nat_rel[pn, 0])
        rz = np.where(trans, t.rel_b[pn, 1], t.nat_rel[pn, 1])
        # θ_d − θ_o: the new segment's first frame takes the facing the motion has at len − Nb
        new_ang = np.where(trans, ang + t.facing_b[pn] - t.facing0[child], ang)
        kid = _Level(
            node=child,
            trans=trans,
            ang=new_ang,
            wx=lv.wx[par] + c * rx + s * rz,
            wz=lv.wz[par] - s * rx + c * rz,
            s0=lv.s0[par] + np.where(trans, t.travel_b[pn], t.nat_travel[pn]),
            f0=lv.f0[par] + t.length[pn] - np.where(trans, t.nb, 0),
            cost=lv.cost[par],
            parent=par,
        )
        kid.cost = kid.cost + self.step_cost(kid, np.where(trans, t.nb, 0))
        if self.p.transition_cost:
            kid.cost = kid.cost + np.where(trans, self.p.transition_cost, 0.0)
        self.stats.candidates += kid.size
        return kid

    def total(self, lv: _Level) -> np.ndarray:
        return lv.f0 + self.t.length[lv.node]

    def dive(self, lv: _Level) -> list[_Level]:
        """A quick complete walk (cheapest step per counted frame) whose cost bounds the search."""
        i = int(np.argmin(lv.cost))
        steps = [lv.take(np.array([i]))]
        while self.total(steps[-1])[0] < self.h_end:
            kids = self.expand(steps[-1])
            gain = np.maximum(self.total(kids) - self.total(steps[-1])[0], 1)
            steps.append(
                kids.take(np.array([int(np.argmin((kids.cost - steps[-1].cost[0]) / gain))]))
            )
        return steps

    def search(self, first: _Level) -> list[_Level]:
        """Branch and bound over walks from the candidate first steps; the best walk's steps."""
        best_steps = self.dive(first)
        bound = float(best_steps[-1].cost[0])
        levels = [first]
        best: tuple[int, int] | None = None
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
                order = np.argsort(lv.cost[keep] + self.outlook(lv.take(keep)), kind="stable")
                keep = np.sort(keep[order[: self.p.max_frontier]])
            kids = self.expand(lv.take(keep))
            kids.parent = keep[kids.parent]
            levels.append(kids)
            lv = kids
        if best is None:
            return best_steps
        steps = []
        li, j = best
        while li >= 0:
            steps.append(levels[li].take(np.array([j])))
            j = int(levels[li].parent[j])
            li -= 1
        return steps[::-1]

    def outlook(self, lv: _Level) -> np.ndarray:
        """A guess of the cost still to come, to rank partial walks when the frontier is capped
        (never to bound): the end frame's error held for the rest of the horizon, plus the
        sideways drift a heading error would cause at the sources' speed."""
        t = self.t
        n = lv.node
        c, s = np.cos(lv.ang), np.sin(lv.ang)
        ex, ez = t.rel_end[n, 0], t.rel_end[n, 1]
        x = lv.wx + c * ex + s * ez
        z = lv.wz + -s * ex + c * ez
        se = lv.s0 + t.travel_end[n]
        px, pz = self.path.at(se)
        qx, qz = self.path.at(se + 0.5)
        heading = np.arctan2(qx - px, qz - pz)
        rest = np.maximum(self.h_end - (lv.f0 + t.length[n]), 0) / t.fps
        err = (x - px) ** 2 + (z - pz) ** 2
        drift = (self.speed * rest * np.sin(0.5 * (lv.ang + t.facing_end[n] - heading))) ** 2
        return rest * (err + self.p.outlook_heading * drift)

    def merge(self, lv: _Level, keep: np.ndarray) -> np.ndarray:
        """Of partial walks at the same node, output frame and (within ``merge``) the same
        placement and arc length, keep the cheapest: their futures are the same motion."""
        q = 1.0 / self.p.merge
        keys = (
            np.floor(lv.s0[keep] * q),
            np.floor(np.mod(lv.ang[keep], 2 * math.pi) * q),
            np.floor(lv.wz[keep] * q),
            np.floor(lv.wx[keep] * q),
            lv.f0[keep],
            lv.node[keep],
        )
        order = np.lexsort((lv.cost[keep],) + keys)
        k = np.stack([a[order] for a in keys], axis=1)
        first = np.append(True, np.any(k[1:] != k[:-1], axis=1))
        return np.sort(keep[order[first]])

    def resync(self, root: _Level) -> float:
        """Re-measure the arc length at the root's frame len − Nb against the path (local
        projection); shift the root's ``s0`` to it and return it."""
        t = self.t
        n = int(root.node[0])
        c, s = math.cos(root.ang[0]), math.sin(root.ang[0])
        bx, bz = t.rel_b[n]
        xz = np.array([[root.wx[0] + c * bx + s * bz, root.wz[0] - s * bx + c * bz]])
        guess = float(root.s0[0] + t.travel_b[n])
        sp, _ = project(self.path, xz, guess - 1.0, guess + 2.0)
        root.s0 = np.array([float(sp[0]) - t.travel_b[n]])
        return float(sp[0])

    def plan(
        self, max_frames: int, start: int | None, graph: WalkGraph
    ) -> tuple[list[_Level], int]:
        """Committed steps and the output length (frames)."""
        t = self.t
        nodes = graph.nodes if start is None else np.array([start], dtype=np.int64)
        x0, z0 = self.path.points[0]
        first = _Level(
            node=nodes,
            trans=np.zeros(nodes.size, dtype=bool),
            ang=self.path.heading - t.facing0[nodes],
            wx=np.full(nodes.size, x0),
            wz=np.full(nodes.size, z0),
            s0=np.zeros(nodes.size),
            f0=np.zeros(nodes.size, dtype=np.int64),
            cost=np.zeros(nodes.size),
            parent=np.full(nodes.size, -1),
        )
        self.f_start, self.s_ref0, self.h_end = 0, 0.0, self.h_frames
        first.cost = self.step_cost(first, np.zeros(nodes.size, dtype=np.int64))
        committed: list[_Level] = []
        while True:
            self.stats.searches += 1
            steps = self.search(first)
            limit = self.f_start + self.c_frames
            keep = [st for k, st in enumerate(steps) if k == 0 or int(st.f0[0]) < limit]
            committed.extend(keep)
            root = keep[-1].take(np.array([0]))
            s_now = self.resync(root)
            n = int(root.node[0])
            self.f_start = int(root.f0[0] + t.length[n] - t.nb)
            self.s_ref0 = s_now
            self.h_end = self.f_start + self.h_frames
            if s_now >= self.path.length or self.f_start >= max_frames:
                break
            root.cost = np.zeros(1)
            first = self.expand(root)
            first.parent[:] = -1
        track_xz = self.planned_track(committed)
        s, _ = track(self.path, track_xz)
        reached = np.flatnonzero(s >= self.path.length - 1e-6)
        end = int(reached[0]) + 1 if reached.size else self.f_start
        n = min(end, max_frames, self.f_start)
        self.stats.finished = bool(reached.size) and end <= n
        self.stats.planned = track_xz[:n]
        return committed, n

    def planned_track(self, steps: list[_Level]) -> np.ndarray:
        """Root (x, z) per output frame as planned (a blend window shows the outgoing segment)."""
        t = self.t
        node = np.concatenate([st.node for st in steps])
        ang = np.concatenate([st.ang for st in steps])
        wx = np.concatenate([st.wx for st in steps])
        wz = np.concatenate([st.wz for st in steps])
        f0 = np.concatenate([st.f0 for st in steps])
        trans = np.concatenate([st.trans for st in steps])
        total = int(f0[-1] + t.length[node[-1]])
        rel = t.full[node]  # (S, Lmax, 2)
        c, s = np.cos(ang)[:, None], np.sin(ang)[:, None]
        x = wx[:, None] + c * rel[..., 0] + s * rel[..., 1]
        z = wz[:, None] - s * rel[..., 0] + c * rel[..., 1]
        k = np.arange(rel.shape[1])[None]
        ok = (k < t.length[node][:, None]) & (k >= np.where(trans, t.nb, 0)[:, None])
        frame = (f0[:, None] + k)[ok]
        out = np.empty((total, 2))
        out[frame, 0] = x[ok]
        out[frame, 1] = z[ok]
        return out


def plan_follow(
    graph: WalkGraph,
    segments: Segments,
    path: GroundPath,
    params: FollowParams | None = None,
    *,
    max_frames: int | None = None,
    start: int | None = None,
) -> tuple[Walk, FollowStats]:
    """The walk that follows ``path`` (metres), ending when the path is done or at ``max_frames``.

    Without ``max_frames`` the motion is capped at twice the time the path takes at the sources'
    median speed plus 30 s; a path not finished by then is reported by ``stats.finished``.
    Deterministic: the same inputs give the same walk (ties go to the lower node index).
    """
    params = params or FollowParams()
    params.check()
    check_start(graph, start)
    if max_frames is not None and max_frames <= 0:
        raise InputError.of_param("max_frames", "expected a frame count > 0", f"found {max_frames}")
    tabs = segment_tracks(segments, graph, params.sample)
    if max_frames is None:
        v = tabs.speed if math.isfinite(tabs.speed) and tabs.speed > 0.05 else 0.05
        max_frames = int(math.ceil((2 * path.length / v + 30.0) * tabs.fps))
    search = _Search(tabs, path, params)
    steps, n_frames = search.plan(max_frames, start, graph)
    node = np.concatenate([st.node for st in steps])
    trans = np.concatenate([st.trans for st in steps])
    f0 = np.concatenate([st.f0 for st in steps]).astype(np.int64)
    total = int(f0[-1] + tabs.length[node[-1]])
    n0 = int(node[0])
    mpu = segments.meters_per_unit
    start_tf = GroundTransform(
        angle=float(steps[0].ang[0]),
        origin=tuple(float(v) for v in tabs.origin[n0] / mpu),
        target=(float(steps[0].wx[0] / mpu), float(steps[0].wz[0] / mpu)),
    )
    walk = Walk(
        nodes=node,
        transition=trans,
        output_start=f0,
        output_stop=np.append(f0[1:], total),
        n_frames=int(n_frames),
        total=total,
        start=start_tf,
    )
    return walk, search.stats
