"""A synthesis from end to end (docs/design.md §1.5–1.7, docs/formats.md): the walk
(``walk``), assembled into frames (``assembly``), its feet cleaned (``footskate``) and written
(``writer``).

``write_synthesis`` streams every stage, so any length is written in bounded memory;
``synthesize`` and ``clean_synthesis`` hold the whole result (the same frames) for small
outputs, tests and benchmarks.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass

import numpy as np

from ..graph.segments import Segments
from ..motion.blend import DEFAULT_TRANSITION
from ..motion.contacts import chunk_contacts
from .assembly import CHUNK_FRAMES, Frames, Synthesis, assemble, assemble_chunks, transition_method
from .footskate import (
    DEFAULT_FOOT_CLEANUP,
    CleanupParams,
    StreamCleanup,
    cleanup,
    cleanup_bounds,
    cleanup_params,
    segment_labels,
    walk_labels,
)
from .walk import STEP_BATCH, Steps, check_frames, plan_walk, walk_steps
from .walkgraph import WalkGraph
from .writer import MotionWriter, write_stream


def synthesize(
    graph: WalkGraph,
    segments: Segments,
    n_frames: int,
    seed: int,
    start: int | None = None,
    *,
    hard_cut: bool = False,
    foot_cleanup: str = DEFAULT_FOOT_CLEANUP,
    transition: str = DEFAULT_TRANSITION,
) -> Synthesis:
    """Plan the walk and assemble the motion (same inputs and seed ⇒ identical arrays);
    ``foot_cleanup``: ``"all"``, ``"seams"`` (the footskate cleanup's scope) or ``"off"``;
    ``transition``: a ``blend.TRANSITIONS`` key."""
    params = cleanup_params(foot_cleanup)
    walk = plan_walk(graph, segments, n_frames, seed, start)
    synth = assemble(segments, walk, hard_cut=hard_cut, transition=transition)
    return synth if params is None else clean_synthesis(segments, synth, params)


def clean_synthesis(
    segments: Segments,
    synth: Synthesis,
    params: CleanupParams | None = None,
    *,
    limits: list[np.ndarray] | None = None,
) -> Synthesis:
    """An in-memory synthesis with its planted feet pinned (``footskate.cleanup``): the frames
    ``cleaned_chunks`` streams for the same walk. ``params`` (default ``CleanupParams()``) and
    ``limits`` (default: ``cleanup_bounds``'s) are for experiments."""
    bounds, floor = cleanup_bounds(segments)
    q, t, report = cleanup(
        segments.rig,
        bounds if limits is None else limits,
        synth.root_translation,
        synth.local_rotations,
        walk_labels(segments, synth.walk),
        segments.fps,
        blended=synth.blended,
        meters_per_unit=segments.meters_per_unit,
        floor=floor,
        params=params,
    )
    return dataclasses.replace(synth, root_translation=t, local_rotations=q, cleanup=report)


def cleaned_frames(c) -> Frames:
    """A chunk the stream cleanup handed out, as output frames."""
    return Frames(
        c.start, c.root_translation, c.local_rotations, c.blended, c.changed, c.max_change_deg
    )


def cleaned_chunks(
    chunks: Iterable[Frames],
    segments: Segments,
    steps: list[Steps],
    params: CleanupParams | None = None,
) -> Iterator[Frames]:
    """Footskate cleanup (``footskate.StreamCleanup``) over a stream of synthesised chunks.

    ``steps`` is the walk's steps seen so far (appended to while chunks are made, as
    ``assemble_chunks``'s ``on_steps`` does); each chunk's contact labels come from them
    (``contacts.chunk_contacts``). Yields the cleaned frames, with what changed, as they are final.
    """
    limits, floor = cleanup_bounds(segments)
    stream = StreamCleanup(
        segments.rig,
        limits,
        segments.fps,
        meters_per_unit=segments.meters_per_unit,
        floor=floor,
        params=params,
    )
    labels = segment_labels(segments)
    row0, row1 = segments.seg_row_start, segments.seg_row_stop

    def out(cleaned) -> Iterator[Frames]:
        for c in cleaned:
            yield cleaned_frames(c)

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


@dataclass
class Written:
    """What ``write_synthesis`` wrote: the numbers the command prints."""

    n_frames: int = 0
    start: int = -1  # the walk's first node
    segments: int = 0  # steps that contribute frames
    transitions: int = 0
    clips: set[int] = dataclasses.field(default_factory=set)
    cleaned: int = 0  # frames footskate cleanup rewrote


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
    foot_cleanup: str = DEFAULT_FOOT_CLEANUP,
    transition: str = DEFAULT_TRANSITION,
) -> Written:
    """Walk, assemble and write the motion (and ``path.tsv``) chunk by chunk: memory does not
    grow with ``n_frames``. A request the disk cannot hold is refused after the first chunk
    (an estimate from its bytes per frame); a failure leaves no output (atomic).
    ``foot_cleanup``: ``"all"``, ``"seams"`` (the footskate cleanup's scope) or ``"off"``;
    ``transition``: a ``blend.TRANSITIONS`` key."""
    # bad settings fail before any work
    MotionWriter(segments, fmt, n_frames)
    check_frames(n_frames)
    params = cleanup_params(foot_cleanup)
    transition_method(transition, hard_cut, segments.blend)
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
    if params is not None:
        chunks = _counted(cleaned_chunks(chunks, segments, label_steps, params), done)
    text = (lambda: note(done)) if callable(note) else (lambda: note)
    write_stream(out, segments, fmt, n_frames, chunks, seen, path_tsv, text)
    return done


def _counted(chunks: Iterator[Frames], done: Written) -> Iterator[Frames]:
    for c in chunks:
        if c.changed is not None:
            done.cleaned += int(c.changed.sum())
        yield c
