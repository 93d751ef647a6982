"""Segments: the graph's nodes, plus every frame of their clips so later stages need no clip
files."""

from __future__ import annotations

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
from ..io.h5 import FORMAT_VERSION, open_h5, string_array, write_dataset, write_h5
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


def build_segments(
    clip_paths: list[str | os.PathLike],
    length: int,
    blend: int,
) -> tuple[list[Clip], list[list[tuple[int, int]]]]:
    """Read clips, check they share a skeleton, cut them; clips shorter than Nb+1 are skipped."""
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
    clips: list[Clip] = []
    cuts: list[list[tuple[int, int]]] = []
    first: Clip | None = None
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
        clips.append(clip)
        cuts.append(cut(clip.n_frames, length))
    if not clips:  # the error alone: no warning line before it
        raise InputError(
            clip_paths[0],
            None,
            f"expected at least one clip long enough for a segment (≥ Nb + 1 = {blend + 1} frames)",
            f"found none of {len(clip_paths)}",
        )
    for line in skipped:
        print(line, file=sys.stderr)
    return clips, cuts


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
    frames: bool | Collection[str] = True,
) -> Segments:
    """Cut the clips into segments; ``mirror`` appends each clip's left–right mirror
    (``<name>~mirror``, ``mgpipe.motion.mirror``) after all the clips. The file is read back
    (``read_segments``'s checks); ``frames=False`` skips its per-frame arrays for a caller that
    wants only the nodes (``mgpipe segment`` prints a count: re-reading every frame it just wrote
    was 12 % of that stage, issue 24)."""
    clips, cuts = build_segments(clip_paths, length, blend)
    mirrored = [False] * len(clips)
    if mirror:
        clips, cuts, mirrored = _with_mirrors(clips, cuts)
    seg_clip = np.concatenate([np.full(len(c), k) for k, c in enumerate(cuts)]).astype(np.int64)
    seg_start = np.array([attrs for c in cuts for attrs, _ in c], dtype=np.int64)
    seg_stop = np.array([b for c in cuts for _, b in c], dtype=np.int64)
    offset = np.concatenate([[0], np.cumsum([c.n_frames for c in clips])]).astype(np.int64)
    shas = [c.source_sha256 for c in clips]
    c0 = clips[0]
    ids = [clip_identity(c, m) for c, m in zip(clips, mirrored)]
    fp = fingerprint(ids, length, blend, c0.skeleton_sha256)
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
        write_dataset(h5, "clip_names", string_array([c.name for c in clips]))
        write_dataset(h5, "clip_files", string_array([str(c.path) for c in clips]))
        write_dataset(h5, "clip_sha256", string_array(shas))
        write_dataset(h5, "clip_subjects", string_array([c.subject for c in clips]))
        write_dataset(h5, "clip_mirrored", np.array(mirrored, dtype=bool))
        write_dataset(h5, "clip_offset", offset)
        write_dataset(h5, "segment_clip", seg_clip)
        write_dataset(h5, "segment_start", seg_start)
        write_dataset(h5, "segment_stop", seg_stop)
        write_dataset(h5, "joint_names", string_array(c0.joint_names))
        write_dataset(h5, "parents", Rig.from_skeleton(c0.skeleton).parents)
        _write_frames(h5, clips)
        write_amc_layout(h5, c0.motion)
        write_dataset(h5, "skeleton_asf", np.array(c0.skeleton.text, dtype=object))
    return read_segments(path, frames=frames)


def _with_mirrors(
    clips: list[Clip], cuts: list[list[tuple[int, int]]]
) -> tuple[list[Clip], list[list[tuple[int, int]]], list[bool]]:
    """The clips, then each one's mirror cut the same way, mirrored about the actor's mean posture
    over all the clips (``mirror.posture_offsets``); which of them are mirrors."""
    rig = Rig.from_skeleton(clips[0].skeleton)
    try:
        plan = mirror_plan(rig)
    except InputError as err:
        raise InputError(clips[0].path, None, err.expected, err.found) from None
    offsets = posture_offsets(plan, rig, np.concatenate([c.local_rotations for c in clips]))
    mirrors = [mirror_clip(c, plan, rig, offsets) for c in clips]
    return clips + mirrors, cuts + cuts, [False] * len(clips) + [True] * len(clips)


def _write_frames(h5, clips: list[Clip]) -> None:
    """Every frame of the clips, concatenated, and their foot contact labels."""
    c0 = clips[0]
    write_dataset(h5, "root_translation", np.concatenate([c.root_translation for c in clips]), True)
    write_dataset(h5, "local_rotations", np.concatenate([c.local_rotations for c in clips]), True)
    write_dataset(h5, "positions", np.concatenate([c.positions for c in clips]), True)
    # contact labels, computed per clip (never across a clip boundary): mgpipe.motion.contacts
    rig = Rig.from_skeleton(c0.skeleton)
    mpu = c0.skeleton.meters_per_unit
    labels = [
        clip_contacts(c.positions, c.joint_names, rig.parents, c.fps, mpu, feet=rig.feet)
        for c in clips
    ]
    write_dataset(h5, "contacts", np.concatenate(labels).astype(np.uint8), True)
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
