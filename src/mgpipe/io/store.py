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
from ..core.checks import check_positive
from ..core.clip import Clip
from ..core.errors import InputError
from ..core.skeleton import Motion, Skeleton
from ..motion.contacts import ground_misfit
from ..motion.kinematics import Rig, forward_kinematics, motion_to_pose
from ..motion.retarget import plan_retarget, retarget_motion
from .amc import parse_amc
from .asf import parse_asf, parse_asf_text
from .h5 import (
    FORMAT_VERSION,
    RULES,
    H5Input,
    checked_fps,
    finite_array,
    open_h5,
    str_list,
    str_scalar,
    string_array,
    write_dataset,
    write_h5,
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
    h5: h5py.Group, channels: np.ndarray, frame_numbers: np.ndarray, path: str = ""
) -> Motion:
    """A Motion in the stored layout (``@angle_unit`` of the file) holding the given values."""
    return Motion(
        channels=channels,
        channel_bones=str_list(h5["channel_bones"]),
        channel_dofs=str_list(h5["channel_dofs"]),
        bone_order=str_list(h5["amc_bone_order"]),
        frame_numbers=frame_numbers,
        angle_unit=str(h5.attrs["angle_unit"]),
        header=str_list(h5["amc_header"]),
        path=path,
    )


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
    rig = Rig.from_skeleton(skeleton)
    root_t, local_m = motion_to_pose(skeleton, motion, rig, as_matrix=True)
    positions, _ = forward_kinematics(rig, root_t, local_m, rotations=False)
    from scipy.spatial.transform import Rotation

    n_frames = motion.n_frames
    local_q = (
        Rotation.from_matrix(local_m.reshape(-1, 3, 3)).as_quat().reshape(n_frames, rig.n_joints, 4)
    )
    name = name or Path(motion.path).stem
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
        attrs["subject"] = subject or subject_of(recorded_on.path)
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
    with open_clip_file(path) as h5:
        attrs = h5.attrs
        skel = parse_asf_text(str_scalar(h5["skeleton/asf"]), f"{path}:/skeleton/asf")
        skel.path = str(attrs["source_asf"])
        motion = read_amc_layout(
            h5,
            channels=h5["channels"][()],
            frame_numbers=h5["frame_numbers"][()],
            path=str(attrs["source_amc"]),
        )
        return Clip(
            name=str(attrs["name"]),
            skeleton=skel,
            motion=motion,
            positions=finite_array(h5, "positions"),
            root_translation=finite_array(h5, "root_translation"),
            local_rotations=finite_array(h5, "local_rotations"),
            joint_names=str_list(h5["joint_names"]),
            fps=checked_fps(h5),
            source_sha256=str(attrs["source_sha256"]),
            skeleton_sha256=str(attrs["skeleton_sha256"]),
            path=str(path),
            subject=str(attrs.get("subject", subject_of(str(attrs["source_asf"])))),
            recorded_asf_sha256=str(attrs.get("recorded_asf_sha256", attrs["skeleton_sha256"])),
            root_scale=float(attrs.get("root_scale", 1.0)),
        )


def describe(path: str | os.PathLike) -> str:
    """A readable summary of any mgpipe HDF5 file (of any layout version)."""
    try:
        raw = h5py.File(path, "r")
    except (FileNotFoundError, IsADirectoryError, OSError):
        raise InputError(
            path, None, "expected an HDF5 file", "found none that HDF5 can open"
        ) from None
    fmt = raw.attrs.get("format")
    fmt = fmt.decode() if isinstance(fmt, bytes) else str(fmt)
    h5 = H5Input(raw, str(path), fmt.removeprefix("mgpipe-"), RULES.get(fmt, "its rule"))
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
