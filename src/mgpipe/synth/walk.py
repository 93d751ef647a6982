"""The random walk over the motion graph (docs/design.md §1.5): which segments, in which order,
and where each lands in the output.

The walk is planned step by step (a Python step per visited segment: one random draw), never per
frame. ``walk_steps`` yields it in batches of steps, so any length streams in bounded memory;
``plan_walk`` holds the whole walk (the same arrays, concatenated) for small outputs and tests.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass

import numpy as np

from ..core.checks import check_seed
from ..core.errors import InputError
from ..graph.segments import Segments
from ..motion.blend import GroundTransform
from .walkgraph import WalkGraph

#: Largest output length ``synthesize`` accepts (``--frames``; the workflow schema's maximum for
#: ``synthesis.frames`` mirrors it): 10⁹ frames is 96 days at 120 fps, an AMC of ~1 TB.
MAX_FRAMES = 1_000_000_000
STEP_BATCH = 4096  # walk steps planned at a time

IDENTITY = GroundTransform()  # the first run's placement in a random walk: as captured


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


def check_frames(n_frames: int) -> int:
    """``n_frames`` within 1 … MAX_FRAMES."""
    if isinstance(n_frames, bool) or not isinstance(n_frames, int | np.integer):
        raise InputError.of_param("n_frames", "expected an integer", f"found {n_frames!r}")
    if not 0 < n_frames <= MAX_FRAMES:
        raise InputError.of_param(
            "n_frames", f"expected 1 ≤ N ≤ {MAX_FRAMES:,} (MAX_FRAMES)", f"found {n_frames}"
        )
    return int(n_frames)


def check_start(graph: WalkGraph, start: int | None) -> None:
    """A start node, when one is given, is a node of ``graph``."""
    if start is not None and start not in graph.targets:
        where = f" {graph.path}" if graph.path else ""
        raise InputError.of_param(
            "start",
            f"expected a node of the graph{where} "
            f"({graph.nodes.size} nodes, e.g. {graph.nodes[0]})",
            f"found {start}",
        )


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
    check_frames(n_frames)
    rng = np.random.default_rng(check_seed(seed))
    if start is None:
        start = int(graph.nodes[rng.integers(graph.nodes.size)])
    check_start(graph, start)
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


def linked(batches: Iterable[Steps]) -> Iterator[Steps]:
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
    parts = list(linked(walk_steps(graph, segments, n_frames, seed, start)))
    return Walk(
        nodes=np.concatenate([b.nodes for b in parts]),
        transition=np.concatenate([b.transition for b in parts]),
        output_start=np.concatenate([b.output_start for b in parts]),
        output_stop=np.concatenate([b.output_stop for b in parts]),
        n_frames=int(n_frames),
        total=int(parts[-1].output_stop[-1]),
    )
