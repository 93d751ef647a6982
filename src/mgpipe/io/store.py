"""The HDF5 clip store: one clip per file, everything later stages need (layout:
docs/formats.md), and how every mgpipe HDF5 file is written and read.

Written: each dataset chunked with the ``fletcher32`` checksum (strings as fixed-length UTF-8, so
they are inside the checksummed chunks too), the file built in memory and written atomically
(``write_h5``) — HDF5 itself may crash on a full disk; a plain write fails cleanly. Read: through
``open_h5``, whose datasets and attributes turn a missing name or a corrupt chunk into one
InputError naming the file, the dataset and the rule that rebuilds it.
"""

from __future__ import annotations

import contextlib
import itertools
import os
import re
from collections.abc import Iterator
from pathlib import Path

import h5py
import numpy as np

from .. import __version__
from ..core.checks import check_positive
from ..core.clip import Clip
from ..core.errors import InputError
from ..core.skeleton import Motion, Skeleton
from ..motion.kinematics import Rig, forward_kinematics, motion_to_pose
from ..motion.retarget import plan_retarget, retarget_motion
from .acclaim import file_sha256, parse_amc, parse_asf, parse_asf_text, too_large
from .atomic import deferred_interrupt, write_bytes

CLIP_FORMAT = "mgpipe-clip"
#: Layout version of every mgpipe HDF5 file (clip, segments, distances): 2 = every dataset chunked
#: with fletcher32, strings fixed-length UTF-8 (docs/formats.md). Files of another version are
#: refused with the rule that rebuilds them.
FORMAT_VERSION = 2
#: The workflow rule (= the mgpipe command) that makes each kind of file, for "rebuild it" hints.
#: Joint positions beyond this (metres) are refused: the point-cloud distances and the metrics
#: square positions and speeds, which must stay finite (1e150² is far from float64's 1.8e308).
MAX_POSITION_M = 1e150
RULES = {"mgpipe-clip": "convert", "mgpipe-segments": "segment", "mgpipe-distances": "distances"}


def string_array(values: list[str]) -> np.ndarray:
    """(n,) object array of str, which ``write_dataset`` stores as UTF-8 strings."""
    return np.array(values, dtype=object)


def write_dataset(
    h5: h5py.Group,
    name: str,
    data: np.ndarray,
    by_frames: bool = False,
    chunks: tuple[int, ...] | None = None,
) -> h5py.Dataset:
    """One dataset the way every mgpipe file stores it: no timestamps (so equal inputs give equal
    bytes), chunked with the fletcher32 checksum (a scalar becomes shape (1,)), strings (object
    or str arrays) as fixed-length UTF-8, and ``by_frames`` arrays in chunks of 1024 frames,
    gzipped. Empty dimensions are resizable (a chunk cannot be empty)."""
    data = np.asarray(data)
    if data.dtype == object or data.dtype.kind == "U":
        enc = [str(v).encode("utf-8") for v in data.ravel().tolist()]
        data = np.array(enc, dtype=f"S{max([1] + [len(b) for b in enc])}").reshape(data.shape)
    if data.ndim == 0:
        data = data.reshape(1)
    kw: dict = {"track_times": False, "fletcher32": True}
    if chunks is None:
        top = min(data.shape[0], 1024) if by_frames else data.shape[0]
        chunks = (max(top, 1),) + tuple(max(k, 1) for k in data.shape[1:])
    if by_frames and data.size:
        kw.update(compression="gzip", compression_opts=1, shuffle=True)
    maxshape = tuple(None if k == 0 else k for k in data.shape)
    return h5.create_dataset(name, data=data, chunks=chunks, maxshape=maxshape, **kw)


_MEMORY_FILES = itertools.count()


@contextlib.contextmanager
def write_h5(path: str | os.PathLike) -> Iterator[h5py.File]:
    """An HDF5 file built in memory, written to ``path`` atomically when the block succeeds.

    HDF5 can crash (SIGSEGV) when the disk fills under it, which would leave a temp file; built in
    memory, the file's bytes go to disk in one plain write whose failure is a clean error (and
    the output's size is that of the data, already in memory). Ctrl-C is held back meanwhile and
    raised afterwards, never swallowed by h5py's cleanup callbacks.
    """
    with deferred_interrupt():
        h5 = h5py.File(
            f"mgpipe-{os.getpid()}-{next(_MEMORY_FILES)}.h5",
            "w",
            driver="core",
            backing_store=False,
            track_order=False,
        )
        try:
            yield h5
            h5.flush()
            image = h5.id.get_file_image()
        finally:
            h5.close()
    write_bytes(path, image)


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
) -> None:
    """Compute FK once and store the clip with its raw channels and the skeleton (atomically).

    ``recorded_on``: the ASF the AMC was captured on when ``motion`` was retargeted onto
    ``skeleton`` (``mgpipe.motion.retarget``); default ``skeleton`` itself.
    """
    fps = check_positive(fps, "--fps")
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
    with write_h5(path) as h5:
        attrs = h5.attrs
        attrs["format"] = CLIP_FORMAT
        attrs["format_version"] = FORMAT_VERSION
        attrs["mgpipe_version"] = __version__
        attrs["name"] = name
        attrs["fps"] = float(fps)
        attrs["n_frames"] = n_frames
        attrs["angle_unit"] = motion.angle_unit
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
            write_clip(out, skel, motion, fps=fps, name=name, subject=subject)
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


def _text(v: object, where: str) -> str:
    if isinstance(v, bytes | np.bytes_):
        try:
            return bytes(v).decode("utf-8")
        except UnicodeDecodeError:
            raise ValueError(f"{where} is not UTF-8") from None
    return str(v)


def str_list(ds: CheckedDataset | h5py.Dataset) -> list[str]:
    """A 1-D string dataset back as ``list[str]``."""
    return [_text(v, ds.name) for v in ds[()].tolist()]


def str_scalar(ds: CheckedDataset | h5py.Dataset) -> str:
    """A text dataset (one string, stored as shape (1,) or as a scalar) back as ``str``."""
    value = ds[()]
    if isinstance(value, np.ndarray):
        value = value.reshape(-1)[0] if value.size else b""
    return _text(value, ds.name)


class H5Input:
    """An mgpipe HDF5 file open for reading (``open_h5``): ``h5[name]`` and ``h5.attrs[key]``
    behave like h5py's, but a missing name or a corrupt chunk is one InputError naming the file,
    the dataset and the rule that rebuilds it (``snakemake --forcerun <rule>``)."""

    def __init__(self, h5: h5py.File, path: str, kind: str, rule: str) -> None:
        self.h5, self.path, self.kind, self.rule = h5, path, kind, rule
        self.attrs = CheckedAttrs(self, h5.attrs, "")

    def rebuild(self) -> str:
        return f"rebuild it (snakemake --forcerun {self.rule})"

    def missing(self, what: str) -> InputError:
        return InputError(
            self.path,
            None,
            f"expected {what} in this {self.kind} file",
            f"found none; {self.rebuild()}",
        )

    def corrupt(self, name: str, why: str) -> InputError:
        return InputError(self.path, None, f"corrupt dataset '{name}' ({why})", self.rebuild())

    def __getitem__(self, name: str) -> CheckedDataset:
        try:
            obj = self.h5[name]
        except KeyError:
            raise self.missing(f"dataset '{name}'") from None
        except OSError as err:
            raise self.corrupt(name, _reason(err)) from None
        if not isinstance(obj, h5py.Dataset):
            raise self.missing(f"dataset '{name}' (found a group)")
        return CheckedDataset(self, obj, name)

    def __contains__(self, name: str) -> bool:
        return name in self.h5

    def close(self) -> None:
        self.h5.close()

    def __enter__(self) -> H5Input:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _reason(err: BaseException) -> str:
    text = str(err)
    if "letcher" in text or "checksum" in text:
        return "checksum mismatch"
    if "filter returned failure" in text:
        return "a chunk does not decode"
    return " ".join(text.split())[:80]


class CheckedAttrs:
    """``attrs`` of an ``H5Input``: a missing key is the typed error, not a KeyError."""

    def __init__(self, owner: H5Input, attrs: h5py.AttributeManager, where: str) -> None:
        self.owner, self.raw, self.where = owner, attrs, where

    def __getitem__(self, key: str):
        try:
            return self.raw[key]
        except KeyError:
            raise self.owner.missing(f"attribute '{self.where}@{key}'") from None
        except OSError as err:
            raise self.owner.corrupt(f"{self.where}@{key}", _reason(err)) from None

    def get(self, key: str, default=None):
        try:
            return self.raw.get(key, default)
        except OSError as err:
            raise self.owner.corrupt(f"{self.where}@{key}", _reason(err)) from None

    def keys(self):
        return self.raw.keys()

    def __iter__(self):
        return iter(self.raw)

    def items(self):
        return [(k, self[k]) for k in self.raw.keys()]

    def __contains__(self, key: str) -> bool:
        return key in self.raw


class CheckedDataset:
    """A dataset of an ``H5Input``: reading a corrupt chunk is the typed error."""

    def __init__(self, owner: H5Input, ds: h5py.Dataset, name: str) -> None:
        self.owner, self.ds, self.name = owner, ds, name
        self.attrs = CheckedAttrs(owner, ds.attrs, name)

    def __getitem__(self, key):
        try:
            return self.ds[key]
        except OSError as err:
            raise self.owner.corrupt(self.name, _reason(err)) from None

    def __array__(self, dtype=None, copy=None):
        a = self[()]
        return a if dtype is None else a.astype(dtype)

    def __len__(self) -> int:
        return len(self.ds)

    @property
    def shape(self) -> tuple[int, ...]:
        return self.ds.shape

    @property
    def ndim(self) -> int:
        return self.ds.ndim

    @property
    def dtype(self) -> np.dtype:
        return self.ds.dtype

    @property
    def size(self) -> int:
        return self.ds.size


def open_h5(path: str | os.PathLike, fmt: str, kind: str, made_by: str) -> H5Input:
    """Open an mgpipe HDF5 for reading, checking its ``format`` and ``format_version``
    attributes (one clear error); see ``H5Input``."""
    what = f"a {kind} HDF5 file (from '{made_by}')"
    rule = RULES.get(fmt, made_by.split()[-1])
    try:
        h5 = h5py.File(path, "r")
    except FileNotFoundError:
        raise InputError(path, None, f"expected {what}", "found no such file") from None
    except IsADirectoryError:
        raise InputError(path, None, f"expected {what}", "found a folder") from None
    except OSError:
        hint = (
            ""
            if not Path(path).is_file()
            else f"; if mgpipe made it, rebuild it (snakemake --forcerun {rule})"
        )
        raise InputError(
            path, None, f"expected {what}", f"found something HDF5 cannot open{hint}"
        ) from None
    checked = H5Input(h5, str(path), kind, rule)
    try:
        found = checked.attrs.get("format")
        if found != fmt:
            raise InputError(
                path, None, f"expected {what} with format={fmt!r}", "found another kind of file"
            )
        version = checked.attrs.get("format_version", 1)
        if version != FORMAT_VERSION:
            raise InputError(
                path,
                None,
                f"expected format_version {FORMAT_VERSION} (mgpipe {__version__})",
                f"found {version}; {checked.rebuild()}",
            )
    except BaseException:
        h5.close()
        raise
    return checked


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


def finite_array(h5: H5Input, name: str) -> np.ndarray:
    """A numeric dataset read whole, which must hold only finite numbers."""
    a = h5[name][()]
    if a.size and not np.isfinite(a).all():
        row, *rest = np.argwhere(~np.isfinite(a))[0]
        raise InputError(
            h5.path,
            None,
            f"expected finite numbers in dataset '{name}'",
            f"found {a[(row, *rest)]} at row {row}; {h5.rebuild()}",
        )
    return a


def checked_fps(h5: H5Input) -> float:
    """The ``@fps`` of an mgpipe file, which must be finite and > 0."""
    fps = float(h5.attrs["fps"])
    if not np.isfinite(fps) or fps <= 0:
        raise InputError(
            h5.path, None, "expected @fps finite and > 0", f"found {fps:g}; {h5.rebuild()}"
        )
    return fps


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
