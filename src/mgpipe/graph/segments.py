"""Segments: the graph's nodes, plus every frame of their clips so later stages need no clip
files."""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import os
import sys
from collections.abc import Collection
from dataclasses import dataclass, field

import numpy as np

from ..core.clip import Clip
from ..core.errors import InputError
from ..core.skeleton import Motion, Skeleton
from ..io.asf import parse_asf_text
from ..io.h5 import (
    FORMAT_VERSION,
    frames_dataset,
    open_h5,
    string_array,
    write_dataset,
    write_h5,
)
from ..io.h5layout import (
    BOOL,
    FLOAT,
    INT,
    array,
    attr_float,
    attr_int,
    attr_text,
    bad,
    declared,
    text,
    texts,
)
from ..io.store import check_rig, read_amc_layout, read_clip, write_amc_layout
from ..motion.contacts import DEFAULT_RULE, clip_contacts
from ..motion.kinematics import Rig
from ..motion.mirror import MIRROR_SUFFIX, mirror_clip, mirror_plan, posture_offsets

SEGMENTS_FORMAT = "mgpipe-segments"


def cut(n_frames: int, length: int) -> list[tuple[int, int]]:
    """Consecutive non-overlapping [start, stop) ranges of ``length``; the last absorbs the rest.

    A clip shorter than ``length`` is one (short) segment; callers drop clips under Nb+1 frames.
    """
    k = max(n_frames // length, 1 if n_frames > 0 else 0)
    if k == 0:
        return []
    starts = [i * length for i in range(k)]
    stops = starts[1:] + [n_frames]
    return list(zip(starts, stops))


@dataclass
class Segments:
    """Nodes and the frames they index. Frame arrays concatenate all kept clips
    (``clip_offset``)."""

    length: int
    blend: int
    fps: float
    clip_names: list[str]
    clip_files: list[str]
    clip_sha256: list[str]
    clip_offset: np.ndarray  # (C+1,) first row of each clip in the frame arrays
    seg_clip: np.ndarray  # (N,) clip index
    seg_start: np.ndarray  # (N,) first frame, within the clip
    seg_stop: np.ndarray  # (N,) one past the last frame, within the clip
    joint_names: list[str]
    parents: np.ndarray
    root_translation: np.ndarray  # (T, 3)
    local_rotations: np.ndarray  # (T, J, 4)
    positions: np.ndarray  # (T, J, 3)
    asf_text: str
    skeleton_sha256: str
    meters_per_unit: float
    amc_template: Motion  # channel layout, bone order, angle unit and header for writing AMC
    fingerprint: str
    path: str = ""
    clip_subjects: list[str] = field(default_factory=list)  # (C,) who was recorded ("" unknown)
    clip_mirrored: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))  # (C,)
    contacts: np.ndarray | None = None  # (T, 2, 2) bool: [frame, foot (l, r), (heel, toe)]

    @property
    def n(self) -> int:
        return int(self.seg_clip.shape[0])

    @property
    def seg_row_start(self) -> np.ndarray:
        return self.clip_offset[self.seg_clip] + self.seg_start

    @property
    def seg_row_stop(self) -> np.ndarray:
        return self.clip_offset[self.seg_clip] + self.seg_stop

    def natural_next(self) -> np.ndarray:
        """(N,) index of the next segment of the same clip, -1 for a clip's last segment."""
        nxt = np.arange(1, self.n + 1)
        last = np.append(self.seg_clip[1:] != self.seg_clip[:-1], True)
        nxt[last] = -1
        return nxt

    @functools.cached_property
    def skeleton(self) -> Skeleton:
        """The dataset's skeleton, parsed once from the stored ASF text."""
        return parse_asf_text(self.asf_text, f"{self.path}:/skeleton/asf")

    @functools.cached_property
    def rig(self) -> Rig:
        return Rig.from_skeleton(self.skeleton)


def fingerprint(clip_sha: list[str], length: int, blend: int, skeleton_sha: str = "") -> str:
    """Identity of a segments file for later stages: the clips (in order), L, Nb and the skeleton
    (the same AMC on another ASF moves differently, so its distances differ too)."""
    digest = hashlib.sha256()
    for sha in clip_sha:
        digest.update(sha.encode())
    digest.update(f"L={length};Nb={blend}".encode())
    if skeleton_sha:
        digest.update(f";skeleton={skeleton_sha}".encode())
    return digest.hexdigest()[:16]


@dataclass(frozen=True)
class _Head:
    """A clip as the nodes and the file's header need it, without its frames."""

    path: str
    name: str
    n_frames: int
    source_sha256: str
    subject: str
    identity: str  # ``clip_identity``: what its frames depend on


def _check_cut_params(clip_paths: list[str | os.PathLike], length: int, blend: int) -> None:
    if not clip_paths:
        raise InputError.of_param(
            "clip_paths", "expected at least one clip HDF5 file", "found none"
        )
    if length < 1:
        raise InputError.of_param("length", "expected --length ≥ 1", f"found {length}")
    if blend < 1:
        raise InputError.of_param("blend", "expected --blend ≥ 1", f"found {blend}")
    if blend > length:
        raise InputError.of_param(
            "blend", "expected --blend (Nb) ≤ --length (L)", f"found Nb={blend} > L={length}"
        )


def scan_clips(
    clip_paths: list[str | os.PathLike], length: int, blend: int, rotations: bool = False
) -> tuple[Clip, list[_Head], list[list[tuple[int, int]]], list[np.ndarray]]:
    """Read and check every clip once (one skeleton; clips shorter than Nb+1 are skipped with a
    warning) and cut it, keeping only its header: (the first kept clip whole, for the file's
    layout; the kept clips' headers; their cuts; their local rotations when ``rotations``,
    which the mirror's posture offsets average over)."""
    _check_cut_params(clip_paths, length, blend)
    heads: list[_Head] = []
    cuts: list[list[tuple[int, int]]] = []
    rots: list[np.ndarray] = []
    first: Clip | None = None
    kept: Clip | None = None
    skipped: list[str] = []
    for clip_path in clip_paths:
        clip = read_clip(clip_path)
        if first is None:
            first = clip
        elif clip.skeleton_sha256 != first.skeleton_sha256:
            raise InputError(
                clip_path,
                None,
                f"expected the skeleton of {first.path} (all clips of a dataset "
                "must share one skeleton)",
                "found a different skeleton",
            )
        if clip.n_frames < blend + 1:
            skipped.append(
                f"WARNING {clip_path}: skipped, {clip.n_frames} frames is too short for one "
                f"segment (L={length}, Nb={blend})"
            )
            continue
        heads.append(
            _Head(
                str(clip.path),
                clip.name,
                clip.n_frames,
                clip.source_sha256,
                clip.subject,
                clip_identity(clip),
            )
        )
        cuts.append(cut(clip.n_frames, length))
        kept = kept or clip
        if rotations:
            rots.append(clip.local_rotations)
    if not heads:  # the error alone: no warning line before it
        raise InputError(
            clip_paths[0],
            None,
            f"expected at least one clip long enough for a segment (≥ Nb + 1 = {blend + 1} frames)",
            f"found none of {len(clip_paths)}",
        )
    for line in skipped:
        print(line, file=sys.stderr)
    assert kept is not None
    return kept, heads, cuts, rots


def clip_identity(clip: Clip, mirrored: bool = False) -> str:
    """What a clip's frames depend on: its AMC bytes, the ASF it was recorded on when that is not
    the dataset's (retargeted), and whether it is mirrored. Plain clips: the AMC's sha256."""
    ident = clip.source_sha256
    if clip.recorded_asf_sha256 and clip.recorded_asf_sha256 != clip.skeleton_sha256:
        ident += f"@{clip.recorded_asf_sha256}"
    return ident + (MIRROR_SUFFIX if mirrored else "")


def write_segments(
    path: str | os.PathLike,
    clip_paths: list[str | os.PathLike],
    length: int,
    blend: int,
    mirror: bool = False,
    read_back: bool = True,
) -> Segments:
    """Cut the clips into segments; ``mirror`` appends each clip's left–right mirror
    (``<name>~mirror``, ``mgpipe.motion.mirror``) after all the clips.

    Clips are read twice, once to cut and once to copy their frames into the file, so the stage
    holds one clip at a time beside the file it builds (at 200k mirrored frames 1.2 GiB peak
    held every clip; benchmarks/bench_scale.py). Returns the file read back (``read_back``
    False: without its frames, what the CLI needs to report)."""
    c0, heads, cuts, rots = scan_clips(clip_paths, length, blend, rotations=mirror)
    rig = Rig.from_skeleton(c0.skeleton)
    mirrored = [False] * len(heads)
    plan = offsets = None
    if mirror:
        try:
            plan = mirror_plan(rig)
        except InputError as err:
            raise InputError(c0.path, None, err.expected, err.found) from None
        offsets = posture_offsets(plan, rig, np.concatenate(rots))
        del rots
        heads = heads + [
            dataclasses.replace(h, name=h.name + MIRROR_SUFFIX, identity=h.identity + MIRROR_SUFFIX)
            for h in heads
        ]
        cuts, mirrored = cuts + cuts, mirrored + [True] * len(mirrored)
    seg_clip = np.concatenate([np.full(len(c), k) for k, c in enumerate(cuts)]).astype(np.int64)
    seg_start = np.array([attrs for c in cuts for attrs, _ in c], dtype=np.int64)
    seg_stop = np.array([b for c in cuts for _, b in c], dtype=np.int64)
    offset = np.concatenate([[0], np.cumsum([h.n_frames for h in heads])]).astype(np.int64)
    fp = fingerprint([h.identity for h in heads], length, blend, c0.skeleton_sha256)
    with write_h5(path) as h5:
        attrs = h5.attrs
        attrs["format"] = SEGMENTS_FORMAT
        attrs["format_version"] = FORMAT_VERSION
        attrs["length"] = length
        attrs["blend"] = blend
        attrs["fps"] = c0.fps
        attrs["fingerprint"] = fp
        attrs["skeleton_sha256"] = c0.skeleton_sha256
        attrs["meters_per_unit"] = c0.skeleton.meters_per_unit
        attrs["angle_unit"] = c0.motion.angle_unit
        attrs["mirror"] = bool(mirror)
        write_dataset(h5, "clip_names", string_array([h.name for h in heads]))
        write_dataset(h5, "clip_files", string_array([h.path for h in heads]))
        write_dataset(h5, "clip_sha256", string_array([h.source_sha256 for h in heads]))
        write_dataset(h5, "clip_subjects", string_array([h.subject for h in heads]))
        write_dataset(h5, "clip_mirrored", np.array(mirrored, dtype=bool))
        write_dataset(h5, "clip_offset", offset)
        write_dataset(h5, "segment_clip", seg_clip)
        write_dataset(h5, "segment_start", seg_start)
        write_dataset(h5, "segment_stop", seg_stop)
        write_dataset(h5, "joint_names", string_array(c0.joint_names))
        write_dataset(h5, "parents", rig.parents)
        _write_frames(h5, c0, heads, offset, rig, (plan, offsets) if mirror else None)
        write_amc_layout(h5, c0.motion)
        write_dataset(h5, "skeleton_asf", np.array(c0.skeleton.text, dtype=object))
    return read_segments(path, frames=read_back)


def _write_frames(h5, c0: Clip, heads: list[_Head], offset: np.ndarray, rig: Rig, mirror) -> None:
    """Every frame of the clips at its row, and their foot contact labels, one clip at a time
    (its mirror, when ``mirror`` = (plan, offsets), at its row among the mirrors); labels are
    computed per clip (never across a clip boundary): mgpipe.motion.contacts."""
    t, j = int(offset[-1]), rig.n_joints
    out = {
        "root_translation": frames_dataset(h5, "root_translation", (t, 3), np.float64),
        "local_rotations": frames_dataset(h5, "local_rotations", (t, j, 4), np.float64),
        "positions": frames_dataset(h5, "positions", (t, j, 3), np.float64),
        "contacts": frames_dataset(h5, "contacts", (t, 2, 2), np.uint8),
    }
    mpu = c0.skeleton.meters_per_unit
    plain = len(heads) // 2 if mirror else len(heads)

    def put(k: int, clip: Clip) -> None:
        a, b = int(offset[k]), int(offset[k + 1])
        out["root_translation"][a:b] = clip.root_translation
        out["local_rotations"][a:b] = clip.local_rotations
        out["positions"][a:b] = clip.positions
        labels = clip_contacts(
            clip.positions, clip.joint_names, rig.parents, clip.fps, mpu, feet=rig.feet
        )
        out["contacts"][a:b] = labels.astype(np.uint8)

    for k in range(plain):
        clip = c0 if k == 0 else read_clip(heads[k].path)
        put(k, clip)
        if mirror:
            put(plain + k, mirror_clip(clip, mirror[0], rig, mirror[1]))
    h5.attrs["contact_rule"] = DEFAULT_RULE.describe()


def read_segments(path: str | os.PathLike, frames: bool | Collection[str] = True) -> Segments:
    """Read a segments file; ``frames=False`` leaves the per-frame arrays empty (T = 0) for stages
    that need only the nodes (the graph), skipping most of the file's bytes; a collection of
    names (``root_translation``, ``local_rotations``, ``positions``) reads only those (render
    needs only the positions: at 1M frames the rotations are 0.7 GB of gzip).

    The whole layout is checked once, here (docs/formats.md, Segments): dtypes and shapes, the
    clips' rows and the segments' frames in range and consistent, the hierarchy the stored ASF's,
    values finite, names writable (``core.checks.name_problem``)."""
    with open_h5(path, SEGMENTS_FORMAT, "segments", "mgpipe segment") as h5:
        length = attr_int(h5, "length", 1)
        blend = attr_int(h5, "blend", 1, length)
        asf = text(h5, "skeleton_asf")
        skel = parse_asf_text(asf, f"{path}:/skeleton/asf")
        rig = Rig.from_skeleton(skel)
        check_rig(h5, rig)
        names = texts(h5, "clip_names", names=True)
        c = len(names)
        if len(set(names)) != c:
            raise bad(h5, "distinct clip_names", "a name twice")
        offset = array(h5, "clip_offset", INT, (c + 1,), lo=0)
        t = int(offset[-1]) if offset.size else 0
        if offset[0] != 0 or np.any(np.diff(offset) <= 0):
            raise bad(h5, "clip_offset rising from 0 (every clip has frames)", f"{offset[:6]}")
        seg_clip = array(h5, "segment_clip", INT, (None,), lo=0, hi=c - 1)
        n = seg_clip.size
        seg_start = array(h5, "segment_start", INT, (n,), lo=0)
        seg_stop = array(h5, "segment_stop", INT, (n,), lo=0)
        _check_cuts(h5, seg_clip, seg_start, seg_stop, np.diff(offset), blend)
        j = rig.n_joints

        def frame_data(name: str, shape: tuple) -> np.ndarray:
            want = frames if isinstance(frames, bool) else name in frames
            if not want:
                return np.empty((0,) + shape[1:], declared(h5, name, FLOAT, shape).dtype)
            return array(h5, name, FLOAT, shape, finite=True)

        c0 = len(h5["channel_bones"])
        template = read_amc_layout(
            h5, skel, channels=np.zeros((0, c0)), frame_numbers=np.zeros(0, dtype=np.int64)
        )
        seg = Segments(
            length=length,
            blend=blend,
            fps=attr_float(h5, "fps", positive=True),
            clip_names=names,
            clip_files=texts(h5, "clip_files", c),
            clip_sha256=texts(h5, "clip_sha256", c),
            clip_offset=offset.astype(np.int64),
            seg_clip=seg_clip.astype(np.int64),
            seg_start=seg_start.astype(np.int64),
            seg_stop=seg_stop.astype(np.int64),
            joint_names=list(rig.names),
            parents=rig.parents,
            root_translation=frame_data("root_translation", (t, 3)),
            local_rotations=frame_data("local_rotations", (t, j, 4)),
            positions=frame_data("positions", (t, j, 3)),
            asf_text=asf,
            skeleton_sha256=attr_text(h5, "skeleton_sha256"),
            meters_per_unit=attr_float(h5, "meters_per_unit", positive=True),
            amc_template=template,
            fingerprint=attr_text(h5, "fingerprint"),
            path=str(path),
            clip_subjects=(
                texts(h5, "clip_subjects", c, names=True) if "clip_subjects" in h5 else [""] * c
            ),
            clip_mirrored=(
                array(h5, "clip_mirrored", BOOL, (c,), lo=0, hi=1).astype(bool)
                if "clip_mirrored" in h5
                else np.zeros(c, dtype=bool)
            ),
            # labels are small (T × 4 bytes) and the graph needs them: always read
            contacts=(
                array(h5, "contacts", BOOL, (t, 2, 2), lo=0, hi=1).astype(bool)
                if "contacts" in h5
                else None
            ),
        )
    seg.__dict__.update(skeleton=skel, rig=rig)  # parsed above: the cached properties
    return seg


def _check_cuts(h5, seg_clip, start, stop, clip_frames, blend: int) -> None:
    """Segments numbered clip by clip, each within its clip and at least ``@blend`` frames long
    (a transition blends a segment's last Nb frames)."""
    if seg_clip.size == 0:
        raise bad(h5, "at least one segment", "none")
    if np.any(np.diff(seg_clip) < 0):
        raise bad(h5, "segment_clip numbered clip by clip (non-decreasing)", "it decreasing")
    wrong = (stop > clip_frames[seg_clip]) | (stop - start < blend)
    if wrong.any():
        i = int(np.flatnonzero(wrong)[0])
        raise bad(
            h5,
            f"segments within their clip's frames and ≥ @blend = {blend} frames long",
            f"segment {i}: frames {int(start[i])}…{int(stop[i])} of clip {int(seg_clip[i])} "
            f"({int(clip_frames[seg_clip[i]])} frames)",
        )
