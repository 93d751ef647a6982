"""Walking the motion graph and assembling the blended motion (docs/design.md §1.5–1.7,
docs/formats.md).

The walk is planned step by step (a Python step per visited segment: one random draw), and the
output is assembled per *run* — a maximal chain of natural successors, i.e. one contiguous slice of
source frames under one ground transform — with one small vectorised blend per transition. Nothing
loops over frames.

Both stream: ``walk_steps`` yields the walk in batches of steps and ``assemble_chunks`` turns them
into chunks of final output frames (a frame is final once the next run starts after it), so
``write_synthesis`` writes any length in bounded memory. ``plan_walk``/``assemble``/``synthesize``
hold the whole result (the same arrays, concatenated) for small outputs, tests and benchmarks.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import networkx as nx
import numpy as np
from scipy.spatial.transform import Rotation

from .. import __version__
from ..core.errors import InputError
from ..core.skeleton import Motion
from ..graph.segments import Segments
from ..io.amc import format_amc_frames, format_amc_head
from ..io.atomic import atomic_path, check_room, disk_full, disk_full_error
from ..io.graphml import GraphArrays, from_networkx, read_graph_arrays
from ..motion.blend import TRANSITIONS, GroundTransform, align, blend, blend_weights, inertialize
from ..motion.kinematics import Rig, pose_to_channels
from ..motion.rotations import Unwrap, quats_to_angles

PATH_COLUMNS = (
    "step",
    "node",
    "clip",
    "source_start",
    "source_stop",
    "output_start",
    "output_stop",
    "transition",
    "subject",
    "mirrored",
    "blend",
    "cleanup_frames",
    "cleanup_max_deg",
)
# Readers need the first eight (files written before `subject`, `mirrored` existed have only
# those); further columns are kept as text, and missing known ones get PATH_DEFAULTS.
PATH_REQUIRED = PATH_COLUMNS[:8]
PATH_DEFAULTS: dict[str, object] = {
    "subject": "",
    "mirrored": 0,
    "blend": 0,
    "cleanup_frames": 0,
    "cleanup_max_deg": 0.0,
}
_PATH_TEXT = {"clip", "subject"}
_PATH_FLOAT = {"cleanup_max_deg"}
AMC_DECIMALS = 6
#: Largest output length ``synthesize`` accepts (``--frames``; the workflow schema's maximum for
#: ``synthesis.frames`` mirrors it): 10⁹ frames is 96 days at 120 fps, an AMC of ~1 TB.
MAX_FRAMES = 1_000_000_000
CHUNK_FRAMES = 8192  # output frames assembled and written at a time (memory: ~J·60 B per frame)
STEP_BATCH = 4096  # walk steps planned at a time


IDENTITY = GroundTransform()  # the first run's placement in a random walk: as captured


@dataclass
class WalkGraph:
    """A checked graph in array form: per node its successors and cumulative probabilities."""

    nodes: np.ndarray  # sorted segment indices
    targets: dict[int, np.ndarray]  # node → successor segment indices (sorted)
    cumulative: dict[int, np.ndarray]  # node → cumulative probabilities (last = 1)
    path: str = ""

    def next_node(self, node: int, u: float) -> int:
        """Successor of ``node`` for a uniform draw ``u`` in [0, 1)."""
        cum = self.cumulative[node]
        k = int(np.searchsorted(cum, u, side="right"))
        return int(self.targets[node][min(k, cum.size - 1)])


@dataclass
class Steps:
    """A batch of consecutive walk steps: segment, entered by a transition, output frame range."""

    nodes: np.ndarray  # (S,) segment index per step
    transition: np.ndarray  # (S,) bool
    output_start: np.ndarray  # (S,) first output frame of the step
    output_stop: np.ndarray  # (S,) one past its last output frame
    first: int = 0  # index of the batch's first step in the walk


@dataclass
class Walk:
    """The visited segments and where each lands in the output (rows of ``path.tsv``)."""

    nodes: np.ndarray  # segment index per step
    transition: np.ndarray  # bool: entered through a blended transition
    output_start: np.ndarray  # first output frame of the step
    output_stop: np.ndarray  # one past its last output frame
    n_frames: int  # requested output length
    total: int  # frames assembled (≥ n_frames; the tail beyond is dropped)
    start: GroundTransform = IDENTITY  # placement of the first run (path following)


@dataclass
class Frames:
    """Consecutive final output frames ``[start, start + n)``: pose and blend mask."""

    start: int
    root_translation: np.ndarray  # (n, 3)
    local_rotations: np.ndarray  # (n, J, 4) xyzw
    blended: np.ndarray  # (n,) bool
    changed: np.ndarray | None = None  # (n,) bool: rewritten by footskate cleanup
    change_deg: np.ndarray | None = None  # (n,) its largest leg-joint change, degrees

    @property
    def n(self) -> int:
        return int(self.blended.shape[0])


@dataclass
class Synthesis:
    """Synthesised pose (same layout as the segments' frame arrays) and the walk that made it."""

    root_translation: np.ndarray  # (N, 3)
    local_rotations: np.ndarray  # (N, J, 4) xyzw
    walk: Walk
    blended: np.ndarray  # (N,) bool: frame produced by a blend
    cleanup: object | None = None  # footskate.CleanupReport when the feet were cleaned


# --------------------------------------------------------------------------------------------
# graph


def load_graph(path: str | os.PathLike, segments: Segments) -> WalkGraph:
    """Read a GraphML motion graph and check it against ``segments`` (clear errors, exit 2)."""
    return check_graph(read_graph_arrays(path), segments, str(path))


def check_graph(
    graph: GraphArrays | nx.DiGraph, segments: Segments, path: str = "<graph>"
) -> WalkGraph:
    """Validate node ids, node attributes, probabilities, dead ends and the dataset fingerprint;
    the first offending node (in file order) is named. Arrays throughout: a graph of millions of
    edges is checked in seconds."""
    g = graph if isinstance(graph, GraphArrays) else from_networkx(graph)
    fp = g.attrs.get("segments_fingerprint")
    if fp != segments.fingerprint:
        raise InputError(
            path,
            None,
            f"expected a graph built from {segments.path or 'the segments'} "
            f"(segments_fingerprint {segments.fingerprint})",
            f"found {fp!r}; rebuild it with 'mgpipe distances' and 'mgpipe graph'",
        )
    if not g.directed:
        raise InputError(path, None, "expected a directed graph", "found an undirected one")
    if g.n_nodes == 0:
        raise InputError(path, None, "expected at least one node", "found an empty graph")
    if g.nodes.dtype != np.int64:  # ids that are not integers (a networkx graph built by hand)
        for key in g.nodes.tolist():
            try:
                i = int(key)
            except (TypeError, ValueError):
                raise InputError(
                    path, None, "expected node ids that are segment indices", f"found {key!r}"
                ) from None
            if not 0 <= i < segments.n or str(i) != str(key):
                raise InputError(
                    path, None, f"expected node ids 0…{segments.n - 1}", f"found {key!r}"
                )
        as_int = lambda a: np.array([int(k) for k in a.tolist()], dtype=np.int64)  # noqa: E731
        g = dataclasses.replace(g, nodes=as_int(g.nodes), src=as_int(g.src), dst=as_int(g.dst))
    ids = g.nodes
    bad = (ids < 0) | (ids >= segments.n)
    safe = np.where(bad, 0, ids)
    want = {
        "clip": np.array(segments.clip_names, dtype=object)[segments.seg_clip[safe]],
        "start": segments.seg_start[safe].astype(object),
        "stop": segments.seg_stop[safe].astype(object),
    }
    wrong = {k: np.zeros(ids.size, dtype=bool) for k in want}
    for k, v in want.items():
        got = g.node_data.get(k)
        if got is not None:
            wrong[k] = np.array([x is not None and x != y for x, y in zip(got, v)], dtype=bool)
    first = np.flatnonzero(bad | np.any(list(wrong.values()), axis=0))
    if first.size:
        f = int(first[0])
        if bad[f]:
            raise InputError(
                path, None, f"expected node ids 0…{segments.n - 1}", f"found {int(ids[f])!r}"
            )
        k = next(k for k in want if wrong[k][f])
        raise InputError(
            path,
            None,
            f"expected node {int(ids[f])} to have {k}={want[k][f]!r} as in the segments",
            f"found {g.node_data[k][f]!r}",
        )
    # edges sorted by (source, target): each node's successors in order, as one slice
    src, dst, w = g.src, g.dst, g.weight
    if np.any(np.diff(src) < 0) or np.any((np.diff(src) == 0) & (np.diff(dst) <= 0)):
        order = np.lexsort((dst, src))  # ('mgpipe graph' writes them sorted already)
        src, dst, w = src[order], dst[order], w[order]
    if g.multigraph or np.any((src[1:] == src[:-1]) & (dst[1:] == dst[:-1])):
        raise InputError(
            path, None, "expected at most one edge from a node to another", "found parallel edges"
        )
    lo = np.searchsorted(src, ids, side="left")
    hi = np.searchsorted(src, ids, side="right")
    dead = np.sort(ids[hi == lo])
    if dead.size:
        raise InputError(
            path,
            None,
            "expected a pruned graph, every node with an out-edge "
            "('mgpipe graph' prunes to the largest strongly connected component)",
            f"found {dead.size} dead end(s), e.g. node {int(dead[0])}",
        )
    ok_w = np.isfinite(w) & (w >= 0)
    n_bad = np.concatenate([[0], np.cumsum(~ok_w)])  # per node: counts over its slice
    n_pos = np.concatenate([[0], np.cumsum(ok_w & (w > 0))])
    node_bad = (n_bad[hi] > n_bad[lo]) | (n_pos[hi] == n_pos[lo])
    if node_bad.any():
        f = int(np.flatnonzero(node_bad)[0])
        raise InputError(
            path,
            None,
            f"expected finite, non-negative edge weights out of node {int(ids[f])}",
            f"found {w[lo[f] : hi[f]].tolist()}",
        )
    targets: dict[int, np.ndarray] = {}
    cumulative: dict[int, np.ndarray] = {}
    for i, a, b in zip(ids.tolist(), lo.tolist(), hi.tolist()):  # per node, not per frame
        ww = w[a:b]
        targets[i] = dst[a:b]
        cumulative[i] = np.cumsum(ww) / ww.sum()
        cumulative[i][-1] = 1.0
    return WalkGraph(
        nodes=np.array(sorted(targets), dtype=np.int64),
        targets=targets,
        cumulative=cumulative,
        path=path,
    )


# --------------------------------------------------------------------------------------------
# walk


def check_frames(n_frames: int) -> int:
    """``--frames`` within 1 … MAX_FRAMES."""
    if isinstance(n_frames, bool) or not isinstance(n_frames, int | np.integer):
        raise InputError.of_option("--frames", "expected an integer", f"found {n_frames!r}")
    if not 0 < n_frames <= MAX_FRAMES:
        raise InputError.of_option(
            "--frames", f"expected 1 ≤ N ≤ {MAX_FRAMES:,} (MAX_FRAMES)", f"found {n_frames}"
        )
    return int(n_frames)


def walk_steps(
    graph: WalkGraph,
    segments: Segments,
    n_frames: int,
    seed: int,
    start: int | None = None,
    batch: int = STEP_BATCH,
) -> Iterator[Steps]:
    """Visit segments from ``start`` (default: drawn by the seeded rng) until N frames are final,
    yielding the steps in batches.

    A natural successor adds its whole length; a transition overlaps Nb frames (the blend). The
    last ``Nb`` frames of the current segment are not final until the next step is known, so the
    walk goes on until ``total − Nb ≥ N``: a shorter output is then a prefix of a longer one.
    """
    from ..core.checks import check_seed

    check_frames(n_frames)
    rng = np.random.default_rng(check_seed(seed))
    if start is None:
        start = int(graph.nodes[rng.integers(graph.nodes.size)])
    elif start not in graph.targets:
        raise InputError(
            graph.path,
            None,
            "expected --start to be a node of the graph "
            f"({graph.nodes.size} nodes, e.g. {graph.nodes[0]})",
            f"found {start}",
        )
    nb = segments.blend
    length = (segments.seg_stop - segments.seg_start).tolist()
    nat = segments.natural_next().tolist()
    nodes, trans, ostart = [start], [False], [0]
    total = length[start]
    cur = start
    draws = rng.random(64)
    k = 0
    first = 0
    while total - nb < n_frames:
        if k == draws.size:
            draws, k = rng.random(64), 0
        nxt = graph.next_node(cur, float(draws[k]))
        k += 1
        if len(nodes) == batch:
            yield _steps(nodes, trans, ostart, None, first)
            first += len(nodes)
            nodes, trans, ostart = [], [], []
        if nat[cur] == nxt:
            ostart.append(total)
            trans.append(False)
            total += length[nxt]
        else:
            ostart.append(total - nb)
            trans.append(True)
            total += length[nxt] - nb
        nodes.append(nxt)
        cur = nxt
    yield _steps(nodes, trans, ostart, total, first)


def _steps(nodes: list, trans: list, ostart: list, total: int | None, first: int) -> Steps:
    """A batch; ``output_stop`` of its last step is the next batch's first start (filled in by
    the consumer) unless ``total`` ends the walk."""
    o = np.array(ostart, dtype=np.int64)
    stop = np.append(o[1:], -1 if total is None else total)
    return Steps(
        nodes=np.array(nodes, dtype=np.int64),
        transition=np.array(trans, dtype=bool),
        output_start=o,
        output_stop=stop,
        first=first,
    )


def _linked(batches: Iterable[Steps]) -> Iterator[Steps]:
    """Batches with every ``output_stop`` filled in: each is held back until the next arrives."""
    prev: Steps | None = None
    for b in batches:
        if prev is not None:
            prev.output_stop[-1] = b.output_start[0]
            yield prev
        prev = b
    if prev is not None:
        yield prev


def plan_walk(
    graph: WalkGraph, segments: Segments, n_frames: int, seed: int, start: int | None = None
) -> Walk:
    """The whole walk in memory (see ``walk_steps``)."""
    parts = list(_linked(walk_steps(graph, segments, n_frames, seed, start)))
    return Walk(
        nodes=np.concatenate([b.nodes for b in parts]),
        transition=np.concatenate([b.transition for b in parts]),
        output_start=np.concatenate([b.output_start for b in parts]),
        output_stop=np.concatenate([b.output_stop for b in parts]),
        n_frames=int(n_frames),
        total=int(parts[-1].output_stop[-1]),
    )


# --------------------------------------------------------------------------------------------
# assembly


def project_to_dofs(
    local: np.ndarray, rot_dofs: list[str], unwraps: dict[int, Unwrap] | None = None
) -> np.ndarray:
    """Snap 2-dof joints onto rotations their AMC channels can express (in place, returned).

    A slerp between two rotations about x then z is in general not one (it gains a small twist
    about the missing axis); AMC cannot store that, so it is dropped here, before writing, and the
    synthesised pose is exactly what the file holds. A slerp of two rotations about one axis stays
    about that axis, and 0-dof joints stay the identity, so only 2-dof joints need it. ``unwraps``
    (joint → :class:`Unwrap`) carries the angle unwrapping over consecutive chunks of one motion.
    """
    for j, seq in enumerate(rot_dofs):
        if len(seq) == 2 and local.shape[0]:
            state = None if unwraps is None else unwraps.setdefault(j, Unwrap())
            a = quats_to_angles(local[:, j], seq, degrees=False, unwrap=state)
            local[:, j] = Rotation.from_euler(seq, a).as_quat()
    return local


def _runs(batches: Iterable[Steps], segments: Segments) -> Iterator[tuple[int, int, int]]:
    """(first source row, one past the last, first output frame) of each chain of natural
    successors: a run is one contiguous slice of source frames under one ground transform. A run
    may go on across batches; it is yielded once the next run's first step is known."""
    row0 = segments.seg_row_start
    row1 = segments.seg_row_stop
    run: list[int] | None = None
    for b in batches:
        m = b.nodes.size
        is_start = b.transition.copy()
        if b.first == 0 and m:
            is_start[0] = True
        starts = np.flatnonzero(is_start).tolist()
        a, z, o = row0[b.nodes].tolist(), row1[b.nodes].tolist(), b.output_start.tolist()
        if run is not None:
            last = (starts[0] if starts else m) - 1  # the open run's last step in this batch
            if last >= 0:
                run[1] = z[last]
            if not starts:
                continue
            yield run[0], run[1], run[2]
            run = None
        for k, s0 in enumerate(starts):
            if k + 1 < len(starts):
                yield a[s0], z[starts[k + 1] - 1], o[s0]
            else:
                run = [a[s0], z[m - 1], o[s0]]
    if run is not None:
        yield run[0], run[1], run[2]


def assemble_chunks(
    segments: Segments,
    batches: Iterable[Steps],
    n_frames: int,
    *,
    hard_cut: bool = False,
    rig: Rig | None = None,
    chunk: int = CHUNK_FRAMES,
    on_steps: Callable[[Steps], None] | None = None,
    start: GroundTransform = IDENTITY,
    transition: str = "blend",
) -> Iterator[Frames]:
    """Source slices under their ground transforms, blended over Nb frames at each transition,
    yielded as chunks of the first ``n_frames`` output frames, in order (each final).

    ``hard_cut`` replaces the blend by a cut to the aligned new segment (weights all 1) — the
    baseline the quality metrics must tell apart. ``transition="inertialize"`` replaces it by
    ``blend.inertialize`` (the incoming motion plus a decaying offset). ``on_steps`` sees every
    batch of steps (with ``output_stop`` filled in) as it is used. ``start`` places the first run
    (identity: the source's own placement; path following puts it on the path). Memory: a buffer
    of about ``chunk`` frames plus the longest run (a clip), whatever ``n_frames`` is.
    """
    rig = rig or segments.rig
    c_root = rig.axes[0]
    nb = segments.blend
    if transition not in TRANSITIONS:
        raise ValueError(f"transition must be one of {TRANSITIONS}, got {transition!r}")
    inertial = transition == "inertialize" and not hard_cut
    w = np.ones(nb) if hard_cut else blend_weights(nb)
    rt, lq = segments.root_translation, segments.local_rotations
    j = lq.shape[1]
    cap = chunk + 2 * nb + 1
    buf_t = np.empty((cap, 3))
    buf_q = np.empty((cap, j, 4))
    buf_b = np.zeros(cap, dtype=bool)
    base = 0  # output frame held at buf[0]
    filled = 0  # frames held: [base, base + filled)
    unwraps: dict[int, Unwrap] = {}

    def emit(upto: int) -> Frames | None:
        """Hand out frames [base, upto) (clipped to N) and drop them from the buffer."""
        nonlocal base, filled, buf_t, buf_q, buf_b
        stop = min(upto, n_frames)
        k = stop - base
        if k <= 0:
            return None
        t, q, bl = buf_t[:k].copy(), buf_q[:k].copy(), buf_b[:k].copy()
        if bl.any():
            q[bl] = project_to_dofs(q[bl], rig.rot_dofs, unwraps)
        rest = filled - (upto - base)
        buf_t[:rest] = buf_t[upto - base : filled]
        buf_q[:rest] = buf_q[upto - base : filled]
        buf_b[:rest] = buf_b[upto - base : filled]
        buf_b[rest:] = False
        base, filled = upto, rest
        return Frames(start=stop - k, root_translation=t, local_rotations=q, blended=bl)

    def seen(batches: Iterable[Steps]) -> Iterator[Steps]:
        for b in _linked(batches):
            if on_steps is not None:
                on_steps(b)
            yield b

    for r, (a, b, o) in enumerate(_runs(seen(batches), segments)):
        if o >= n_frames:
            break  # the walk's tail beyond N (its last Nb frames are never final)
        if o - base >= chunk:  # frames before this run's start are final
            out = emit(o)
            if out is not None:
                yield out
        n = b - a
        need = o + n - base
        if need > buf_t.shape[0]:  # a run longer than the buffer: grow it (bounded by a clip)
            size = max(need, 2 * buf_t.shape[0])
            buf_t = np.concatenate([buf_t, np.empty((size - buf_t.shape[0], 3))])
            buf_q = np.concatenate([buf_q, np.empty((size - buf_q.shape[0], j, 4))])
            buf_b = np.concatenate([buf_b, np.zeros(size - buf_b.shape[0], dtype=bool)])
        i = o - base  # run start in the buffer
        src_t, src_q = rt[a:b], lq[a:b]
        if r == 0:
            tf = start
        else:
            # θ_d, T_d0: the current motion at the first blended frame, as already output.
            tf = align(src_t[0], src_q[0, 0], buf_t[i], buf_q[i, 0], c_root)
            prev_t, prev_q = buf_t[i : i + nb].copy(), buf_q[i : i + nb].copy()
        t, q_root = tf.apply(src_t, src_q[:, 0], c_root)
        buf_t[i : i + n] = t
        buf_q[i : i + n] = src_q
        buf_q[i : i + n, 0] = q_root
        buf_b[i + nb : i + n] = False
        if r > 0:
            mix = inertialize if inertial else partial(blend, weights=w)
            buf_t[i : i + nb], buf_q[i : i + nb] = mix(
                prev_t, prev_q, buf_t[i : i + nb], buf_q[i : i + nb]
            )
            buf_b[i : i + nb] = True
        else:
            buf_b[i : i + nb] = False
        filled = max(filled, i + n)
    while base < n_frames:
        out = emit(min(base + chunk, n_frames))
        if out is None:
            break
        yield out


def assemble(
    segments: Segments,
    walk: Walk,
    *,
    hard_cut: bool = False,
    rig: Rig | None = None,
    transition: str = "blend",
) -> Synthesis:
    """The whole motion of a planned walk in memory (see ``assemble_chunks``)."""
    steps = Steps(walk.nodes, walk.transition, walk.output_start, walk.output_stop.copy(), first=0)
    parts = list(
        assemble_chunks(
            segments,
            [steps],
            walk.n_frames,
            hard_cut=hard_cut,
            rig=rig,
            start=walk.start,
            transition=transition,
        )
    )
    return Synthesis(
        root_translation=np.concatenate([p.root_translation for p in parts]),
        local_rotations=np.concatenate([p.local_rotations for p in parts]),
        walk=walk,
        blended=np.concatenate([p.blended for p in parts]),
    )


def synthesize(
    graph: WalkGraph,
    segments: Segments,
    n_frames: int,
    seed: int,
    start: int | None = None,
    *,
    hard_cut: bool = False,
    foot_cleanup: str | None = None,
    transition: str = "blend",
) -> Synthesis:
    """Plan the walk and assemble the motion (same inputs and seed ⇒ identical arrays);
    ``foot_cleanup``: the footskate cleanup's scope (``"all"``, ``"seams"``) or None (off);
    ``transition``: ``"blend"`` (the report's) or ``"inertialize"``."""
    walk = plan_walk(graph, segments, n_frames, seed, start)
    synth = assemble(segments, walk, hard_cut=hard_cut, transition=transition)
    return synth if foot_cleanup is None else clean_synthesis(segments, synth, foot_cleanup)


def clean_synthesis(
    segments: Segments,
    synth: Synthesis,
    scope: str = "all",
    *,
    limits: list[np.ndarray] | None = None,
    **options,
) -> Synthesis:
    """An in-memory synthesis with its planted feet pinned (``footskate.cleanup``): the frames
    ``cleaned_chunks`` streams for the same walk. ``limits`` (default: ``cleanup_bounds``'s) and
    ``options`` (``max_lower``, ``knee_sigma``, …) are for experiments."""
    from .footskate import cleanup, cleanup_bounds, walk_labels

    bounds, floor = cleanup_bounds(segments)
    q, t, report = cleanup(
        segments.rig,
        bounds if limits is None else limits,
        synth.root_translation,
        synth.local_rotations,
        walk_labels(segments, synth.walk),
        segments.fps,
        blended=synth.blended,
        scope=scope,
        meters_per_unit=segments.meters_per_unit,
        floor=floor,
        **options,
    )
    return dataclasses.replace(synth, root_translation=t, local_rotations=q, cleanup=report)


# --------------------------------------------------------------------------------------------
# output


def path_rows(
    walk: Walk | Steps,
    segments: Segments,
    n_frames: int | None = None,
    changes: tuple[np.ndarray, np.ndarray, int] | None = None,
) -> list[tuple]:
    """Rows of ``path.tsv`` (steps that contribute frames to the first N). ``changes``:
    ``(changed (K,) bool, degrees (K,), first frame)`` — what footskate cleanup rewrote over output
    frames ``[first, first + K)``, which must cover these rows — summed up per row."""
    n = walk.n_frames if n_frames is None else n_frames
    first = getattr(walk, "first", 0)
    keep = walk.output_start < n
    stop = np.minimum(walk.output_stop, n)
    idx = np.flatnonzero(keep)
    nodes = walk.nodes[idx]
    clip = segments.seg_clip[nodes]
    s0 = segments.seg_start[nodes]
    subjects = (
        [segments.clip_subjects[c] for c in clip.tolist()]
        if segments.clip_subjects
        else [""] * idx.size
    )
    mirrored = (
        segments.clip_mirrored[clip].astype(int).tolist()
        if segments.clip_mirrored.size
        else [0] * idx.size
    )
    cols = zip(
        (idx + first).tolist(),
        nodes.tolist(),
        [segments.clip_names[c] for c in clip.tolist()],
        s0.tolist(),
        (s0 + stop[idx] - walk.output_start[idx]).tolist(),
        walk.output_start[idx].tolist(),
        stop[idx].tolist(),
        walk.transition[idx].astype(int).tolist(),
        subjects,
        mirrored,
        np.where(walk.transition[idx], segments.blend, 0).tolist(),
        *_cleanup_columns(walk.output_start[idx], stop[idx], changes),
    )
    return list(cols)


def _cleanup_columns(
    a: np.ndarray, b: np.ndarray, changes: tuple[np.ndarray, np.ndarray, int] | None
) -> tuple[list[int], list[str]]:
    """Per row [a, b): frames footskate cleanup rewrote and their largest change (3 decimals)."""
    if changes is None:
        return [0] * a.size, ["0.000"] * a.size
    changed, deg, first = changes
    cum = np.concatenate([[0], np.cumsum(changed)])
    count = cum[b - first] - cum[a - first]
    top = [float(deg[x - first : y - first].max()) if y > x else 0.0 for x, y in zip(a, b)]
    return count.tolist(), [f"{v:.3f}" for v in top]


def format_path(rows: list[tuple], header: bool = True) -> str:
    head = "\t".join(PATH_COLUMNS) + "\n" if header else ""
    return head + "".join("\t".join(map(str, r)) + "\n" for r in rows)


def read_path(path: str | os.PathLike) -> list[dict[str, object]]:
    """``path.tsv`` back as dicts (ints where the column is numeric), naming any malformed line."""
    what = "expected a path.tsv from 'mgpipe synthesize'"
    try:
        raw = Path(path).read_bytes()
    except FileNotFoundError:
        raise InputError(path, None, what, "found no such file") from None
    except IsADirectoryError:
        raise InputError(path, None, what, "found a folder") from None
    except OSError as err:
        raise InputError(path, None, what, f"found it unreadable ({err.strerror})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        line = raw[: e.start].count(b"\n") + 1
        raise InputError(path, line, "expected a text path.tsv", "found binary data") from None
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    header = tuple(lines[0].split("\t")) if lines else ()
    if header[: len(PATH_REQUIRED)] != PATH_REQUIRED:
        raise InputError(
            path,
            1,
            f"expected the header columns {' '.join(PATH_REQUIRED)} (then any others)",
            f"found {lines[0][:60]!r}" if lines else "an empty file",
        )
    numeric = [column in PATH_COLUMNS and column not in _PATH_TEXT for column in header]
    out = []
    for no, ln in enumerate(lines[1:], 2):
        vals = ln.split("\t")
        if len(vals) != len(header):
            raise InputError(
                path,
                no,
                f"expected {len(header)} tab-separated columns",
                f"found {len(vals)}",
            )
        row: dict[str, object] = {}
        for column, text, num in zip(header, vals, numeric):
            if not num:
                row[column] = text
                continue
            if column in _PATH_FLOAT:
                row[column] = _degrees(text, path, no, column)
                continue
            if not (text.isascii() and text.isdigit() and len(text) <= 18):
                raise InputError(
                    path,
                    no,
                    f"expected a non-negative integer below 10**18 in column {column}",
                    f"found {text[:40]!r}",
                )
            row[column] = int(text)
        for column, value in PATH_DEFAULTS.items():
            row.setdefault(column, value)
        out.append(row)
    if not out:
        raise InputError(path, 2, "expected at least one visited segment", "found only the header")
    return out


def _degrees(text: str, path: str | os.PathLike, no: int, column: str) -> float:
    """A path.tsv angle column: a finite, non-negative decimal (ASCII)."""
    try:
        value = float(text) if text.isascii() and "_" not in text else float("nan")
    except ValueError:
        value = float("nan")
    if not (np.isfinite(value) and value >= 0):
        raise InputError(
            path, no, f"expected a non-negative number in column {column}", f"found {text[:40]!r}"
        )
    return value


def to_motion(
    segments: Segments, synth: Synthesis, rig: Rig | None = None, note: str = ""
) -> Motion:
    """AMC channels in the dataset's layout and angle unit (root's global rotation → local)."""
    rig = rig or segments.rig
    tpl = segments.amc_template
    ch = pose_to_channels(rig, tpl, synth.root_translation, synth.local_rotations)
    return dataclasses.replace(
        tpl,
        channels=ch,
        frame_numbers=np.arange(1, ch.shape[0] + 1),
        header=amc_header(segments, note),
        path="",
    )


def amc_header(segments: Segments, note: str = "") -> list[str]:
    """The synthesized AMC's comment lines: the sources' and one naming mgpipe and ``note``."""
    tpl = segments.amc_template
    return list(tpl.header) + [f"# mgpipe {__version__} synthesize{(' ' + note) if note else ''}"]


class MotionWriter:
    """Pose chunks of one motion → the bytes of its AMC or BVH file, chunk after chunk.

    Angle unwrapping is carried across chunks, so the concatenated bytes equal a file written at
    once (``to_motion`` + ``acclaim.format_amc``, or ``bvh.format_bvh``) bit for bit.
    """

    def __init__(self, segments: Segments, fmt: str, n_frames: int, note: str = "") -> None:
        if fmt not in ("amc", "bvh"):
            raise InputError.of_option("--format", "expected amc or bvh", f"found {fmt!r}")
        self.segments, self.fmt, self.n_frames, self.note = segments, fmt, n_frames, note
        self.rig = segments.rig
        self.unwraps: dict[str, Unwrap] = {}
        from ..io.bvh import DegreeUnwrap

        self.degree_unwrap = DegreeUnwrap()

    def head(self) -> bytes:
        if self.fmt == "bvh":
            from ..io.bvh import bvh_header

            return bvh_header(self.segments.skeleton, self.n_frames, self.segments.fps)
        tpl = dataclasses.replace(
            self.segments.amc_template, header=amc_header(self.segments, self.note)
        )
        return format_amc_head(tpl)

    def frames(self, chunk: Frames) -> bytes:
        if self.fmt == "bvh":
            from ..io.bvh import bvh_rows

            return bvh_rows(
                self.rig, chunk.root_translation, chunk.local_rotations, unwrap=self.degree_unwrap
            )
        tpl = self.segments.amc_template
        ch = pose_to_channels(
            self.rig, tpl, chunk.root_translation, chunk.local_rotations, self.unwraps
        )
        numbers = np.arange(chunk.start + 1, chunk.start + chunk.n + 1)
        motion = dataclasses.replace(tpl, channels=ch, frame_numbers=numbers, path="")
        return format_amc_frames(motion, AMC_DECIMALS)


@dataclass
class Written:
    """What ``write_synthesis`` wrote: the numbers the command prints."""

    n_frames: int = 0
    start: int = -1  # the walk's first node
    segments: int = 0  # steps that contribute frames
    transitions: int = 0
    clips: set[int] = dataclasses.field(default_factory=set)
    cleaned: int = 0  # frames footskate cleanup rewrote


def _write_stream(
    out: str | os.PathLike,
    segments: Segments,
    fmt: str,
    n_frames: int,
    chunks: Iterator[Frames],
    steps_seen: list[Steps],
    path_tsv: str | os.PathLike | None,
    note: Callable[[], str],
) -> None:
    """Write the chunks (and the steps' path rows) to temp files; check the disk after the first
    chunk (its bytes per frame × N); rename both into place only when everything is written."""
    with contextlib.ExitStack() as stack:
        tmp = stack.enter_context(atomic_path(out))
        fh = stack.enter_context(open(tmp, "wb"))
        tsv = None
        if path_tsv is not None:
            tsv_tmp = stack.enter_context(atomic_path(path_tsv))
            tsv = stack.enter_context(open(tsv_tmp, "w", encoding="utf-8", newline="\n"))

        def put(target: str | os.PathLike, f, data) -> None:
            try:
                f.write(data) if data is not None else f.flush()
            except OSError as err:
                if disk_full(err):
                    raise disk_full_error(target) from None
                raise

        if tsv is not None:
            put(path_tsv, tsv, format_path([]))
        first = next(chunks, None)
        if first is None:
            raise InputError.of_option("--frames", "expected at least one frame", "found none")
        writer = MotionWriter(segments, fmt, n_frames, note())
        head, body = writer.head(), writer.frames(first)
        per_frame = len(body) / max(first.n, 1)
        check_room(
            out,
            int(len(head) + per_frame * n_frames),
            f"{n_frames:,} frames at ~{per_frame:.0f} bytes each",
        )
        put(out, fh, head)
        put(out, fh, body)

        # With footskate cleanup a row waits until its frames are written (it records what the
        # cleanup changed there); ``changes`` holds those frames' records from ``base`` on.
        written, base, changes = first.n, first.start, [first]

        def rows(final: bool = False) -> None:
            nonlocal base
            cleaned = any(c.changed is not None for c in changes)
            while steps_seen:
                b = steps_seen[0]
                ready = np.minimum(b.output_stop, n_frames) <= written
                k = (
                    b.nodes.size
                    if final or not cleaned
                    else int(np.argmin(ready) if not ready.all() else ready.size)
                )
                if k == 0:
                    break
                part = Steps(
                    b.nodes[:k], b.transition[:k], b.output_start[:k], b.output_stop[:k], b.first
                )
                if k == b.nodes.size:
                    steps_seen.pop(0)
                else:
                    steps_seen[0] = Steps(
                        b.nodes[k:],
                        b.transition[k:],
                        b.output_start[k:],
                        b.output_stop[k:],
                        b.first + k,
                    )
                if tsv is not None:
                    record = _changes(changes) if cleaned else None
                    put(
                        path_tsv,
                        tsv,
                        format_path(path_rows(part, segments, n_frames, record), header=False),
                    )
            keep = int(steps_seen[0].output_start[0]) if steps_seen else written
            while changes and changes[0].start + changes[0].n <= keep:
                changes.pop(0)
            base = changes[0].start if changes else written

        rows()
        for c in chunks:
            put(out, fh, writer.frames(c))
            written = c.start + c.n
            changes.append(c)
            rows()
        rows(final=True)
        put(out, fh, None)  # flush here, where a full disk names the right file
        if tsv is not None:
            put(path_tsv, tsv, None)


def _changes(chunks: list[Frames]) -> tuple[np.ndarray, np.ndarray, int]:
    """The cleanup records of consecutive chunks: (changed, degrees, first frame)."""
    changed = [c.changed if c.changed is not None else np.zeros(c.n, bool) for c in chunks]
    deg = [c.change_deg if c.change_deg is not None else np.zeros(c.n) for c in chunks]
    return np.concatenate(changed), np.concatenate(deg), chunks[0].start


def cleaned_chunks(
    chunks: Iterable[Frames],
    segments: Segments,
    steps: list[Steps],
    scope: str,
) -> Iterator[Frames]:
    """Footskate cleanup (``footskate.StreamCleanup``) over a stream of synthesised chunks.

    ``steps`` is the walk's steps seen so far (appended to while chunks are made, as
    ``assemble_chunks``'s ``on_steps`` does); each chunk's contact labels come from them
    (``contacts.chunk_contacts``). Yields the cleaned frames, with what changed, as they are final.
    """
    from ..motion.contacts import chunk_contacts
    from .footskate import StreamCleanup, cleanup_bounds, segment_labels

    limits, floor = cleanup_bounds(segments)
    stream = StreamCleanup(
        segments.rig,
        limits,
        segments.fps,
        meters_per_unit=segments.meters_per_unit,
        scope=scope,
        floor=floor,
    )
    labels = segment_labels(segments)
    row0, row1 = segments.seg_row_start, segments.seg_row_stop

    def out(cleaned) -> Iterator[Frames]:
        for c in cleaned:
            yield Frames(
                c.start,
                c.root_translation,
                c.local_rotations,
                c.blended,
                c.changed,
                c.max_change_deg,
            )

    for chunk in chunks:
        while len(steps) > 1 and steps[0].output_stop.max() < chunk.start:
            steps.pop(0)  # steps wholly before this chunk are not needed again
        nodes = np.concatenate([b.nodes for b in steps])
        starts = np.concatenate([b.output_start for b in steps])
        lab = chunk_contacts(labels, row0[nodes], row1[nodes], starts, chunk.start, chunk.n)
        yield from out(
            stream.push(chunk.root_translation, chunk.local_rotations, chunk.blended, lab)
        )
    yield from out(stream.finish())


def write_synthesis(
    out: str | os.PathLike,
    graph: WalkGraph,
    segments: Segments,
    n_frames: int,
    seed: int,
    start: int | None = None,
    *,
    hard_cut: bool = False,
    fmt: str = "amc",
    path_tsv: str | os.PathLike | None = None,
    note: Callable[[Written], str] | str = "",
    chunk: int = CHUNK_FRAMES,
    batch: int = STEP_BATCH,
    foot_cleanup: str | None = None,
    transition: str = "blend",
) -> Written:
    """Walk, assemble and write the motion (and ``path.tsv``) chunk by chunk: memory does not
    grow with ``n_frames``. A request the disk cannot hold is refused after the first chunk
    (an estimate from its bytes per frame); a failure leaves no output (atomic).
    ``foot_cleanup``: the footskate cleanup's scope (``"all"``, ``"seams"``) or None (off);
    ``transition``: ``"blend"`` (the report's) or ``"inertialize"``."""
    MotionWriter(segments, fmt, n_frames)  # an unknown format fails before any work
    done = Written(n_frames=n_frames)
    seen: list[Steps] = []
    label_steps: list[Steps] = []
    seg_clip = segments.seg_clip

    def on_steps(b: Steps) -> None:
        if done.start < 0:
            done.start = int(b.nodes[0])
        used = b.output_start < n_frames
        done.segments += int(used.sum())
        done.transitions += int(b.transition[used].sum())
        done.clips.update(np.unique(seg_clip[b.nodes[used]]).tolist())
        seen.append(b)
        label_steps.append(b)

    batches = walk_steps(graph, segments, n_frames, seed, start, batch)
    chunks = assemble_chunks(
        segments,
        batches,
        n_frames,
        hard_cut=hard_cut,
        chunk=chunk,
        on_steps=on_steps,
        transition=transition,
    )
    if foot_cleanup is not None:
        chunks = _counted(cleaned_chunks(chunks, segments, label_steps, foot_cleanup), done)
    text = (lambda: note(done)) if callable(note) else (lambda: note)
    _write_stream(out, segments, fmt, n_frames, chunks, seen, path_tsv, text)
    return done


def _counted(chunks: Iterator[Frames], done: Written) -> Iterator[Frames]:
    for c in chunks:
        if c.changed is not None:
            done.cleaned += int(c.changed.sum())
        yield c


def write_outputs(
    out: str | os.PathLike,
    segments: Segments,
    synth: Synthesis,
    *,
    fmt: str = "amc",
    path_tsv: str | os.PathLike | None = None,
    note: str = "",
    chunk: int = CHUNK_FRAMES,
    cleanup=None,
) -> None:
    """Write an in-memory synthesis (AMC or BVH, and optionally ``path.tsv``), each atomically:
    the same bytes ``write_synthesis`` writes for the same walk. ``cleanup`` (default
    ``synth.cleanup``): the ``footskate.CleanupReport`` whose changes path.tsv records."""
    n = synth.walk.n_frames
    w = synth.walk
    rep = cleanup if cleanup is not None else synth.cleanup
    chunks = (
        Frames(
            a,
            synth.root_translation[a : a + chunk],
            synth.local_rotations[a : a + chunk],
            synth.blended[a : a + chunk],
            None if rep is None else rep.changed[a : a + chunk],
            None if rep is None else rep.max_change_deg[a : a + chunk],
        )
        for a in range(0, n, chunk)
    )
    steps = [Steps(w.nodes, w.transition, w.output_start, w.output_stop, first=0)]
    _write_stream(out, segments, fmt, n, chunks, steps, path_tsv, lambda: note)
