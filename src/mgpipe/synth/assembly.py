"""A walk assembled into output frames (docs/design.md §1.5–1.7).

Assembly goes per *run* — a maximal chain of natural successors, i.e. one contiguous slice of
source frames under one ground transform — with one small vectorised transition (``blend.
TRANSITIONS``) per seam. Nothing loops over frames. ``assemble_chunks`` streams: a frame is final
once the next run starts after it, so any length is assembled in bounded memory; ``assemble``
holds the whole motion for small outputs, tests and benchmarks.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from ..core.errors import InputError
from ..graph.segments import Segments
from ..motion.blend import (
    DEFAULT_TRANSITION,
    TRANSITIONS,
    GroundTransform,
    Transition,
    align,
    blend,
    blend_weights,
)
from ..motion.kinematics import Rig
from ..motion.rotations import Unwrap, quats_to_angles
from .walk import IDENTITY, Steps, Walk, linked

CHUNK_FRAMES = 8192  # output frames assembled and written at a time (memory: ~J·60 B per frame)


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


def runs(batches: Iterable[Steps], segments: Segments) -> Iterator[tuple[int, int, int]]:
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


def transition_method(transition: str, hard_cut: bool, nb: int) -> tuple[Transition, np.ndarray]:
    """The registered transition ``transition`` and the weights it is called with; a hard cut is
    the blend with weights all 1 (a cut to the aligned new segment), whatever ``transition``."""
    if transition not in TRANSITIONS:
        raise InputError.of_param(
            "transition", f"expected one of {', '.join(TRANSITIONS)}", f"found {transition!r}"
        )
    if hard_cut:
        return blend, np.ones(nb)
    return TRANSITIONS[transition], blend_weights(nb)


class FrameBuffer:
    """Output frames ``[base, base + filled)`` not handed out yet: each run is written at its
    output frame, its first Nb frames mixed with the frames already there (the seam)."""

    def __init__(self, chunk: int, nb: int, n_joints: int, n_frames: int, rot_dofs: list[str]):
        cap = chunk + 2 * nb + 1
        self.t = np.empty((cap, 3))
        self.q = np.empty((cap, n_joints, 4))
        self.b = np.zeros(cap, dtype=bool)
        self.base = 0  # output frame held at row 0
        self.filled = 0
        self.nb, self.n_frames, self.rot_dofs = nb, n_frames, rot_dofs
        self.unwraps: dict[int, Unwrap] = {}

    def emit(self, upto: int) -> Frames | None:
        """Hand out frames [base, upto) (clipped to N) and drop them from the buffer."""
        stop = min(upto, self.n_frames)
        k = stop - self.base
        if k <= 0:
            return None
        t, q, bl = self.t[:k].copy(), self.q[:k].copy(), self.b[:k].copy()
        if bl.any():
            q[bl] = project_to_dofs(q[bl], self.rot_dofs, self.unwraps)
        rest = self.filled - (upto - self.base)
        self.t[:rest] = self.t[upto - self.base : self.filled]
        self.q[:rest] = self.q[upto - self.base : self.filled]
        self.b[:rest] = self.b[upto - self.base : self.filled]
        self.b[rest:] = False
        self.base, self.filled = upto, rest
        return Frames(start=stop - k, root_translation=t, local_rotations=q, blended=bl)

    def reserve(self, need: int) -> None:
        """Room for ``need`` rows: a run longer than the buffer grows it (bounded by a clip)."""
        if need > self.t.shape[0]:
            size = max(need, 2 * self.t.shape[0])
            j = self.q.shape[1]
            self.t = np.concatenate([self.t, np.empty((size - self.t.shape[0], 3))])
            self.q = np.concatenate([self.q, np.empty((size - self.q.shape[0], j, 4))])
            self.b = np.concatenate([self.b, np.zeros(size - self.b.shape[0], dtype=bool)])

    def put_run(
        self,
        src_t: np.ndarray,
        src_q: np.ndarray,
        o: int,
        place: GroundTransform | None,
        c_root: np.ndarray,
        mix: Transition,
        w: np.ndarray,
    ) -> GroundTransform:
        """Source frames (``src_t`` (n,3), ``src_q`` (n,J,4)) at output frame ``o``: the first run
        under ``place``; a later one aligned to the motion at its first frame and mixed in over
        the Nb frames it overlaps (``place`` None). Returns the placement used (live steering
        puts a run's later segments under it as they are committed, ``synth.live``)."""
        n, nb = src_t.shape[0], self.nb
        self.reserve(o + n - self.base)
        i = o - self.base  # run start in the buffer
        if place is None:
            # θ_d, T_d0: the current motion at the first blended frame, as already output.
            place = align(src_t[0], src_q[0, 0], self.t[i], self.q[i, 0], c_root)
            prev_t, prev_q = self.t[i : i + nb].copy(), self.q[i : i + nb].copy()
            seam = True
        else:
            seam = False
        t, q_root = place.apply(src_t, src_q[:, 0], c_root)
        self.t[i : i + n] = t
        self.q[i : i + n] = src_q
        self.q[i : i + n, 0] = q_root
        self.b[i + nb : i + n] = False
        if seam:
            self.t[i : i + nb], self.q[i : i + nb] = mix(
                prev_t, prev_q, self.t[i : i + nb], self.q[i : i + nb], w
            )
        self.b[i : i + nb] = seam
        self.filled = max(self.filled, i + n)
        return place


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
    transition: str = DEFAULT_TRANSITION,
) -> Iterator[Frames]:
    """Source slices under their ground transforms, mixed over Nb frames at each transition,
    yielded as chunks of the first ``n_frames`` output frames, in order (each final).

    ``transition``: the ``blend.TRANSITIONS`` method that mixes a seam; ``hard_cut`` replaces it
    by a cut to the aligned new segment — the baseline the quality metrics must tell apart.
    ``on_steps`` sees every batch of steps (with ``output_stop`` filled in) as it is used.
    ``start`` places the first run (identity: the source's own placement; path following puts it
    on the path). Memory: a buffer of about ``chunk`` frames plus the longest run (a clip),
    whatever ``n_frames`` is.
    """
    rig = rig or segments.rig
    c_root = rig.axes[0]
    nb = segments.blend
    mix, w = transition_method(transition, hard_cut, nb)
    rt, lq = segments.root_translation, segments.local_rotations
    buf = FrameBuffer(chunk, nb, lq.shape[1], n_frames, rig.rot_dofs)
    for r, (a, b, o) in enumerate(runs(_seen(batches, on_steps), segments)):
        if o >= n_frames:
            break  # the walk's tail beyond N (its last Nb frames are never final)
        if o - buf.base >= chunk:  # frames before this run's start are final
            out = buf.emit(o)
            if out is not None:
                yield out
        buf.put_run(rt[a:b], lq[a:b], o, start if r == 0 else None, c_root, mix, w)
    while buf.base < n_frames:
        out = buf.emit(min(buf.base + chunk, n_frames))
        if out is None:
            break
        yield out


def _seen(batches: Iterable[Steps], on_steps: Callable[[Steps], None] | None) -> Iterator[Steps]:
    """The batches linked (``walk.linked``), each shown to ``on_steps`` as it is used."""
    for b in linked(batches):
        if on_steps is not None:
            on_steps(b)
        yield b


def assemble(
    segments: Segments,
    walk: Walk,
    *,
    hard_cut: bool = False,
    rig: Rig | None = None,
    transition: str = DEFAULT_TRANSITION,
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
