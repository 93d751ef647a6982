"""The HDF5 clip store: one clip per file, everything later stages need (layout:
docs/formats.md), written and read the way every mgpipe HDF5 file is (``h5``).
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import h5py
import numpy as np

from .. import __version__
from ..core.checks import check_positive, name_problem
from ..core.clip import Clip
from ..core.errors import InputError
from ..core.skeleton import Motion, Skeleton
from ..motion.contacts import ground_misfit
from ..motion.kinematics import Rig, forward_kinematics, motion_to_pose
from ..motion.retarget import plan_retarget, retarget_motion
from .amc import channel_layout, parse_amc
from .asf import parse_asf, parse_asf_text
from .h5 import (
    FORMAT_VERSION,
    H5Input,
    checked_fps,
    open_any_h5,
    open_h5,
    string_array,
    write_dataset,
    write_h5,
)
from .h5layout import (
    FLOAT,
    INT,
    array,
    attr_choice,
    attr_float,
    attr_int,
    attr_text,
    bad,
    text,
    texts,
)
from .textinput import file_sha256, too_large

CLIP_FORMAT = "mgpipe-clip"
#: Joint positions beyond this (metres) are refused: the point-cloud distances and the metrics
#: square positions and speeds, which must stay finite (1e150² is far from float64's 1.8e308).
MAX_POSITION_M = 1e150


def write_amc_layout(h5: h5py.Group, motion: Motion) -> None:
    """The AMC layout (channel columns, bone order, header) needed to write a motion back."""
    write_dataset(h5, "channel_bones", string_array(motion.channel_bones))
    write_dataset(h5, "channel_dofs", string_array(motion.channel_dofs))
    write_dataset(h5, "amc_bone_order", string_array(motion.bone_order))
    write_dataset(h5, "amc_header", string_array(motion.header))


def read_amc_layout(
    h5: H5Input,
    skeleton: Skeleton,
    channels: np.ndarray,
    frame_numbers: np.ndarray,
    path: str = "",
) -> Motion:
    """A Motion in the stored layout (``@angle_unit`` of the file) holding the given values,
    checked against ``skeleton``: the bone order names each of its bones with dofs once, the
    channel columns are those bones' dofs in that order, and the header lines are comments."""
    order = texts(h5, "amc_bone_order")
    if sorted(order) != sorted(skeleton.amc_bones):
        raise bad(
            h5,
            f"amc_bone_order naming each of the {len(skeleton.amc_bones)} bones with dofs of the "
            "stored ASF once",
            f"{len(order)} names ({', '.join(order[:3])[:60]}…)",
        )
    bones = texts(h5, "channel_bones")
    dofs = texts(h5, "channel_dofs", len(bones))
    if (bones, dofs) != channel_layout(order, skeleton):
        raise bad(h5, "channel_bones and channel_dofs of the bone order's dofs", "others")
    if channels.shape[1:] != (len(bones),):
        raise bad(h5, f"channels of {len(bones)} columns", f"shape {channels.shape}")
    header = texts(h5, "amc_header")
    wrong = [h for h in header if not h.startswith("#") or "\n" in h or "\r" in h]
    if wrong:
        raise bad(h5, "amc_header lines that are '#' comments", f"{wrong[0]!r:.60}")
    return Motion(
        channels=channels,
        channel_bones=bones,
        channel_dofs=dofs,
        bone_order=order,
        frame_numbers=frame_numbers,
        angle_unit=attr_choice(h5, "angle_unit", ("deg", "rad")),
        header=header,
        path=path,
    )


def check_rig(h5: H5Input, rig: Rig) -> None:
    """``joint_names`` and ``parents`` are the stored ASF's hierarchy (so the parents are in
    range and acyclic, and the frame arrays' joints are the skeleton's)."""
    j = rig.n_joints
    names = texts(h5, "joint_names", j)
    if names != list(rig.names):
        raise bad(h5, f"joint_names of the stored ASF ({', '.join(rig.names[:3])}, …)", "others")
    parents = array(h5, "parents", INT, (j,))
    if not np.array_equal(parents, rig.parents):
        raise bad(h5, "parents of the stored ASF's hierarchy", f"{parents[:6].tolist()}…")


def write_clip(
    path: str | os.PathLike,
    skeleton: Skeleton,
    motion: Motion,
    *,
    fps: float = 120.0,
    name: str | None = None,
    source_sha256: str | None = None,
    subject: str | None = None,
    recorded_on: Skeleton | None = None,
    root_scale: float = 1.0,
    source_format: str = "amc",
    check_fit: bool = False,
) -> None:
    """Compute FK once and store the clip with its raw channels and the skeleton (atomically).

    ``recorded_on``: the ASF the AMC was captured on when ``motion`` was retargeted onto
    ``skeleton`` (``mgpipe.motion.retarget``); default ``skeleton`` itself. ``check_fit``
    (``convert``): refuse a motion whose feet stay far from the ground, the one sign of another
    skeleton's AMC that survives matching bone names and dof counts.
    """
    fps = check_positive(fps, "fps")
    recorded_on = recorded_on or skeleton
    given_name, given_subject = bool(name), bool(subject)
    name = name or Path(motion.path).stem
    subject = subject or subject_of(recorded_on.path)
    check_stored_names(
        (motion.path, skeleton.path, recorded_on.path),
        (name, given_name, motion.path),
        (subject, given_subject, recorded_on.path),
    )
    rig = Rig.from_skeleton(skeleton)
    root_t, local_m = motion_to_pose(skeleton, motion, rig, as_matrix=True)
    positions, _ = forward_kinematics(rig, root_t, local_m, rotations=False)
    from scipy.spatial.transform import Rotation

    n_frames = motion.n_frames
    local_q = (
        Rotation.from_matrix(local_m.reshape(-1, 3, 3)).as_quat().reshape(n_frames, rig.n_joints, 4)
    )
    with np.errstate(invalid="ignore", over="ignore"):
        far = ~(np.abs(positions) * skeleton.meters_per_unit < MAX_POSITION_M)
    if far.any():
        bad = int(np.flatnonzero(far.any(axis=(1, 2)))[0])
        # the skeleton alone reaches that far (bone lengths), or the motion does (translations)
        with np.errstate(over="ignore"):
            reach = np.abs(rig.offsets).max() * rig.n_joints * skeleton.meters_per_unit
        raise InputError(
            skeleton.path if not reach < MAX_POSITION_M else (motion.path or "<amc>"),
            None,
            f"expected joint positions within {MAX_POSITION_M:.0e} m (forward kinematics of "
            f"{Path(skeleton.path).name} and this AMC; distances square them)",
            f"found {'an overflow' if not np.isfinite(positions[bad]).all() else 'one beyond'} "
            f"at frame {int(motion.frame_numbers[bad])} (bone lengths or translations too large)",
        )
    if check_fit:
        misfit = ground_misfit(positions * skeleton.meters_per_unit)
        if misfit is not None:
            raise InputError(
                motion.path or "<amc>",
                None,
                f"expected a motion that fits {Path(skeleton.path).name} (feet near the ground; "
                "is this the AMC of another skeleton?)",
                misfit,
            )
    with write_h5(path) as h5:
        attrs = h5.attrs
        attrs["format"] = CLIP_FORMAT
        attrs["format_version"] = FORMAT_VERSION
        attrs["mgpipe_version"] = __version__
        attrs["name"] = name
        attrs["fps"] = float(fps)
        attrs["n_frames"] = n_frames
        attrs["angle_unit"] = motion.angle_unit
        attrs["source_format"] = source_format
        attrs["source_amc"] = Path(motion.path).name
        attrs["source_asf"] = Path(skeleton.path).name
        attrs["source_sha256"] = source_sha256 or file_sha256(motion.path)
        attrs["skeleton_sha256"] = skeleton.sha256
        attrs["meters_per_unit"] = skeleton.meters_per_unit
        attrs["subject"] = subject
        attrs["recorded_asf"] = Path(recorded_on.path).name
        attrs["recorded_asf_sha256"] = recorded_on.sha256
        attrs["root_scale"] = float(root_scale)
        write_dataset(h5, "joint_names", string_array(rig.names))
        write_dataset(h5, "parents", rig.parents)
        write_dataset(h5, "positions", positions, by_frames=True)
        write_dataset(h5, "root_translation", root_t, by_frames=True)
        write_dataset(h5, "local_rotations", local_q, by_frames=True)
        write_dataset(h5, "channels", motion.channels, by_frames=True)
        write_amc_layout(h5, motion)
        write_dataset(h5, "frame_numbers", motion.frame_numbers, by_frames=True)
        sk = h5.create_group("skeleton", track_order=False)
        sk.attrs["name"] = skeleton.name
        sk.attrs["length_unit"] = skeleton.length_unit
        write_dataset(sk, "asf", np.array(skeleton.text, dtype=object))
        write_dataset(sk, "offsets", rig.offsets)
        write_dataset(sk, "axes", rig.axes)
        write_dataset(sk, "rot_dofs", string_array(rig.rot_dofs))


def check_stored_names(
    paths: tuple[str | os.PathLike | None, ...],
    name: tuple[str, bool, str | os.PathLike],
    subject: tuple[str, bool, str | os.PathLike],
) -> None:
    """Refuse, before any work, a clip name or subject that a file mgpipe writes could not hold
    (``core.checks.name_problem``: a tab or newline breaks path.tsv, a byte that is not UTF-8
    breaks HDF5 strings), and source file names that are not UTF-8 (stored as attributes).
    ``name`` and ``subject`` are (value, given as a parameter, the file it comes from else): a
    name taken from a file name is the file's fault, one given the parameter's."""
    for path in dict.fromkeys(p for p in paths if p):
        if any("\ud800" <= c <= "\udfff" for c in Path(path).name):
            raise InputError(
                path,
                None,
                "expected a file name in UTF-8 (it is stored in the clip)",
                "found a byte that is not UTF-8; rename the file",
            )
    for param, (value, given, source) in (("name", name), ("subject", subject)):
        why = name_problem(value)
        if why is None:
            continue
        if given:
            raise InputError.of_param(
                param, f"expected a {param} with no control character", f"found {why}"
            )
        stem = "the clip name" if param == "name" else "the subject"
        raise InputError(
            source,
            None,
            f"expected a file name usable as {stem} (no control character), or --{param}",
            f"found {why}; rename it",
        )


def subject_of(asf: str | os.PathLike) -> str:
    """Subject of an ASF file: the leading digits of its stem (CMU ``07-walk.asf`` → ``07``), else
    the stem (``walker.ASF`` → ``walker``)."""
    stem = Path(asf).stem
    digits = re.match(r"\d+", stem)
    return digits.group(0) if digits else stem


def convert(
    asf: str | os.PathLike,
    amc: str | os.PathLike,
    out: str | os.PathLike,
    fps: float = 120.0,
    name: str | None = None,
    retarget: str | os.PathLike | None = None,
    subject: str | None = None,
) -> None:
    """One ASF/AMC pair → one clip HDF5; with ``retarget``, played on that ASF instead."""
    skel = parse_asf(asf)
    motion = parse_amc(amc, skel)
    try:
        if retarget is None:
            write_clip(out, skel, motion, fps=fps, name=name, subject=subject, check_fit=True)
            return
        target = parse_asf(retarget)
        plan = plan_retarget(skel, target)
        moved, _ = retarget_motion(skel, motion, target, plan)
        write_clip(
            out,
            target,
            moved,
            fps=fps,
            name=name,
            subject=subject,
            recorded_on=skel,
            root_scale=plan.root_scale,
        )
    except MemoryError:
        raise too_large(amc, "AMC") from None


def convert_bvh(
    bvh: str | os.PathLike,
    out: str | os.PathLike,
    fps: float | None = None,
    name: str | None = None,
    subject: str | None = None,
    meters_per_unit: float | None = None,
    feet: tuple[str, str] | None = None,
):
    """One BVH file → one clip HDF5 on the equivalent of its hierarchy (``bvhrig``); fps from its
    Frame Time unless given. Returns ``(RigChoice, fps)``: what was guessed, for the caller."""
    from .bvh import read_bvh
    from .bvhrig import bvh_fps, bvh_motion, rig_skeleton

    try:
        parsed = read_bvh(bvh)
        skel, layout, choice = rig_skeleton(parsed, meters_per_unit, feet)
        rate = check_positive(fps, "fps") if fps is not None else None
        rate = rate or bvh_fps(parsed.frame_time, parsed.frame_time_text)
        motion = bvh_motion(parsed, skel, layout, rate)
        write_clip(out, skel, motion, fps=rate, name=name, subject=subject, source_format="bvh")
    except MemoryError:
        raise too_large(bvh, "BVH") from None
    return choice, rate


def open_clip_file(path: str | os.PathLike) -> H5Input:
    return open_h5(path, CLIP_FORMAT, "clip", "mgpipe convert")


def read_clip(path: str | os.PathLike) -> Clip:
    """A clip file, its whole layout checked (docs/formats.md, Clip): every dataset's dtype and
    shape against the stored ASF and ``@n_frames``, the values finite, the attributes typed."""
    with open_clip_file(path) as h5:
        skel = parse_asf_text(text(h5, "skeleton/asf"), f"{path}:/skeleton/asf")
        if attr_text(h5, "skeleton_sha256") != skel.sha256:
            raise bad(h5, "@skeleton_sha256 of the stored ASF", "another")
        skel.path = attr_text(h5, "source_asf")
        rig = Rig.from_skeleton(skel)
        check_rig(h5, rig)
        n, j = attr_int(h5, "n_frames", 1), rig.n_joints
        c = len(h5["channel_bones"])
        motion = read_amc_layout(
            h5,
            skel,
            channels=array(h5, "channels", FLOAT, (n, c), finite=True),
            frame_numbers=array(h5, "frame_numbers", INT, (n,)),
            path=attr_text(h5, "source_amc"),
        )
        attr_float(h5, "meters_per_unit", positive=True)
        return Clip(
            name=attr_text(h5, "name", name=True),
            skeleton=skel,
            motion=motion,
            positions=array(h5, "positions", FLOAT, (n, j, 3), finite=True),
            root_translation=array(h5, "root_translation", FLOAT, (n, 3), finite=True),
            local_rotations=array(h5, "local_rotations", FLOAT, (n, j, 4), finite=True),
            joint_names=list(rig.names),
            fps=attr_float(h5, "fps", positive=True),
            source_sha256=attr_text(h5, "source_sha256"),
            skeleton_sha256=skel.sha256,
            path=str(path),
            subject=attr_text(h5, "subject", subject_of(skel.path), name=True),
            recorded_asf_sha256=attr_text(h5, "recorded_asf_sha256", skel.sha256),
            root_scale=attr_float(h5, "root_scale", positive=True, default=1.0),
        )


def describe(path: str | os.PathLike) -> str:
    """A readable summary of any mgpipe HDF5 file (of any layout version)."""
    h5 = open_any_h5(path)
    fmt, raw = f"mgpipe-{h5.kind}", h5.h5
    lines = [f"{path}"]
    with h5:
        for key, value in sorted(h5.attrs.items()):
            if isinstance(value, bytes):
                value = value.decode(errors="replace")
            lines.append(f"  @{key}: {value}")
        if fmt == CLIP_FORMAT:
            n_frames = int(h5.attrs["n_frames"])
            fps = checked_fps(h5)
            pos = h5["positions"]
            lines.append(
                f"  clip: {n_frames} frames at {fps:g} fps = {n_frames / fps:.2f} s, "
                f"{pos.shape[1]} joints"
            )
            frames = pos[()]
            mpu = float(h5.attrs["meters_per_unit"])
            root = frames[:, 0]
            path_len = np.linalg.norm(np.diff(root[:, [0, 2]], axis=0), axis=1).sum() * mpu
            lines.append(
                f"  root travels {path_len:.2f} m on the ground; height "
                f"{root[:, 1].min() * mpu:.2f}–{root[:, 1].max() * mpu:.2f} m"
            )

        def visit(name: str, obj: object) -> None:
            if isinstance(obj, h5py.Dataset):
                filters = [
                    f for f in (obj.compression, "fletcher32" if obj.fletcher32 else "") if f
                ]
                lines.append(
                    f"  /{name}: {obj.shape} {obj.dtype}" + "".join(f", {f}" for f in filters)
                )

        raw.visititems(visit)
    return "\n".join(lines)
