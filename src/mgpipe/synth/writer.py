"""Writing a synthesis: the motion (AMC or BVH) and its ``path.tsv``, chunk by chunk.

Both files are written to temporary names and renamed into place only once everything is written
(``io.atomic``), and a request the disk cannot hold is refused after the first chunk. Chunked
output equals output written at once bit for bit, whatever the chunk size.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
from collections.abc import Callable, Iterator
from typing import IO

import numpy as np

from .. import __version__
from ..core.errors import InputError
from ..core.skeleton import Motion
from ..graph.segments import Segments
from ..io.amc import FPS_COMMENT, format_amc_frames, format_amc_head
from ..io.atomic import all_or_nothing, atomic_path, check_room, disk_full, disk_full_error
from ..io.pathtable import format_path
from ..io.textformat import fps_text
from ..motion.kinematics import Rig, pose_to_channels
from ..motion.rotations import Unwrap
from .assembly import CHUNK_FRAMES, Frames, Synthesis
from .walk import Steps, Walk

AMC_DECIMALS = 6
FORMATS = ("amc", "bvh", "glb")
#: A glTF animation is one buffer, written at the end: frames it may hold (~0.5 GB on the CMU rig).
GLB_MAX_FRAMES = 1_000_000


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
    own = [h for h in tpl.header if not h.startswith(FPS_COMMENT)]
    return own + [
        f"{FPS_COMMENT} {fps_text(segments.fps)}",
        f"# mgpipe {__version__} synthesize{(' ' + note) if note else ''}",
    ]


class MotionWriter:
    """Pose chunks of one motion → the bytes of its AMC, BVH or glTF file, chunk after chunk.

    Angle unwrapping is carried across chunks, so the concatenated bytes equal a file written at
    once (``to_motion`` + ``amc.format_amc``, or ``bvh.format_bvh``) bit for bit. A BVH rig's
    BVH is written on its own hierarchy (``io.bvhrig``); a glTF file is made whole at ``tail``.
    """

    def __init__(self, segments: Segments, fmt: str, n_frames: int, note: str = "") -> None:
        if fmt not in FORMATS:
            raise InputError.of_param("fmt", "expected amc, bvh or glb", f"found {fmt!r}")
        if fmt == "glb" and n_frames > GLB_MAX_FRAMES:
            raise InputError.of_param(
                "n_frames",
                f"expected at most {GLB_MAX_FRAMES:,} frames for a glTF file (one buffer)",
                f"found {n_frames:,} (write .amc or .bvh, streamed)",
            )
        self.segments, self.fmt, self.n_frames, self.note = segments, fmt, n_frames, note
        self.rig = segments.rig
        self.unwraps: dict[str, Unwrap] = {}
        from ..io.bvhrig import RigBVHWriter, skeleton_layout
        from ..io.bvhwrite import DegreeUnwrap

        self.degree_unwrap = DegreeUnwrap()
        layout = skeleton_layout(segments.skeleton) if fmt == "bvh" else None
        self.rig_bvh = None if layout is None else RigBVHWriter(segments.skeleton, layout)
        self.kept: list[Frames] = []

    def tail(self) -> bytes:
        """What follows the last chunk: the whole file for glTF, nothing otherwise."""
        if self.fmt != "glb":
            return b""
        from ..io.gltf import format_glb

        root_t = np.concatenate([c.root_translation for c in self.kept])
        local = np.concatenate([c.local_rotations for c in self.kept])
        self.kept = []
        return format_glb(self.segments.skeleton, root_t, local, self.segments.fps)

    def head(self) -> bytes:
        if self.fmt == "glb":
            return b""
        if self.rig_bvh is not None:
            return self.rig_bvh.head(self.n_frames, self.segments.fps)
        if self.fmt == "bvh":
            from ..io.bvhwrite import bvh_header

            return bvh_header(self.segments.skeleton, self.n_frames, self.segments.fps)
        tpl = dataclasses.replace(
            self.segments.amc_template, header=amc_header(self.segments, self.note)
        )
        return format_amc_head(tpl)

    def frames(self, chunk: Frames) -> bytes:
        if self.fmt == "glb":
            self.kept.append(chunk)
            return b""
        if self.rig_bvh is not None:
            return self.rig_bvh.rows(chunk.root_translation, chunk.local_rotations)
        if self.fmt == "bvh":
            from ..io.bvhwrite import bvh_rows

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


# --------------------------------------------------------------------------------------------
# path.tsv rows (the format: io.pathtable)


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


class _PathRows:
    """The rows of the steps seen so far, written as soon as what they record is known.

    Without footskate cleanup a row is known when its step is; with it a row waits until its
    frames are written (it records what the cleanup changed there), and ``changes`` holds the
    written chunks from the oldest waiting row's first frame on."""

    def __init__(
        self,
        steps: list[Steps],
        segments: Segments,
        n_frames: int,
        tsv: tuple[str | os.PathLike, IO[str]] | None,
        first: Frames,
    ) -> None:
        self.steps, self.segments, self.n_frames, self.tsv = steps, segments, n_frames, tsv
        self.changes = [first]

    def written(self, chunk: Frames) -> None:
        self.changes.append(chunk)

    def release(self, written: int, final: bool = False) -> None:
        """Write the rows whose frames before ``written`` are all out (all of them if ``final``)."""
        steps, changes = self.steps, self.changes
        cleaned = any(c.changed is not None for c in changes)
        while steps:
            b = steps[0]
            ready = np.minimum(b.output_stop, self.n_frames) <= written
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
                steps.pop(0)
            else:
                steps[0] = Steps(
                    b.nodes[k:],
                    b.transition[k:],
                    b.output_start[k:],
                    b.output_stop[k:],
                    b.first + k,
                )
            if self.tsv is not None:
                record = _changes(changes) if cleaned else None
                rows = path_rows(part, self.segments, self.n_frames, record)
                _put(*self.tsv, format_path(rows, header=False))
        keep = int(steps[0].output_start[0]) if steps else written
        while changes and changes[0].start + changes[0].n <= keep:
            changes.pop(0)


def _changes(chunks: list[Frames]) -> tuple[np.ndarray, np.ndarray, int]:
    """The cleanup records of consecutive chunks: (changed, degrees, first frame)."""
    changed = [c.changed if c.changed is not None else np.zeros(c.n, bool) for c in chunks]
    deg = [c.change_deg if c.change_deg is not None else np.zeros(c.n) for c in chunks]
    return np.concatenate(changed), np.concatenate(deg), chunks[0].start


# --------------------------------------------------------------------------------------------
# the files


def _put(target: str | os.PathLike, f: IO, data: str | bytes | None) -> None:
    """Write ``data`` to ``f`` (None: flush it); a full disk names ``target``."""
    try:
        f.write(data) if data is not None else f.flush()
    except OSError as err:
        if disk_full(err):
            raise disk_full_error(target) from None
        raise


def write_stream(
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
    chunk (its bytes per frame × N); rename both into place only when everything is written.
    ``steps_seen``: the walk's steps as the chunks are made (appended to meanwhile)."""
    with contextlib.ExitStack() as stack:
        stack.enter_context(all_or_nothing())  # the motion and its path.tsv, both or neither
        tmp = stack.enter_context(atomic_path(out))
        fh = stack.enter_context(open(tmp, "wb"))
        tsv = None
        if path_tsv is not None:
            tsv_tmp = stack.enter_context(atomic_path(path_tsv))
            tsv = (
                path_tsv,
                stack.enter_context(open(tsv_tmp, "w", encoding="utf-8", newline="\n")),
            )
            _put(*tsv, format_path([]))
        first = next(chunks, None)
        if first is None:
            raise InputError.of_param("n_frames", "expected at least one frame", "found none")
        writer = MotionWriter(segments, fmt, n_frames, note())
        head, body = writer.head(), writer.frames(first)
        per_frame = len(body) / max(first.n, 1)
        check_room(
            out,
            int(len(head) + per_frame * n_frames),
            f"{n_frames:,} frames at ~{per_frame:.0f} bytes each",
        )
        _put(out, fh, head)
        _put(out, fh, body)
        rows = _PathRows(steps_seen, segments, n_frames, tsv, first)
        written = first.n
        rows.release(written)
        for c in chunks:
            _put(out, fh, writer.frames(c))
            written = c.start + c.n
            rows.written(c)
            rows.release(written)
        rows.release(written, final=True)
        _put(out, fh, writer.tail())
        _put(out, fh, None)  # flush here, where a full disk names the right file
        if tsv is not None:
            _put(*tsv, None)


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
    write_stream(out, segments, fmt, n, chunks, steps, path_tsv, lambda: note)
