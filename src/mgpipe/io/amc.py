"""Acclaim AMC (motion) reading and writing.

AMC bodies are parsed column-wise with numpy (one pass per bone over all frames); only when that
fast path finds something irregular does the careful line-by-line parser run, and it is the one
that names the offending line. Valid files never pay for the careful parser. The text is read as
``textinput`` describes; frame numbers are ASCII integers below 2**63.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np

from ..core.errors import InputError, shorten
from ..core.skeleton import Motion, Skeleton
from .atomic import write_bytes
from .textinput import finite_number, read_text, split_lines, too_large

_INT = re.compile(r"[+-]?[0-9]+")
INT64_LIMIT = 2**63


def parse_amc(path: str | os.PathLike, skeleton: Skeleton, careful: bool = False) -> Motion:
    """Read an AMC against its skeleton. Values stay in the file's unit (see ``Motion.angle_unit``).

    ``careful=True`` skips the column-wise fast path (the line-by-line parser alone: benchmarks).
    """
    path = str(path)
    try:
        lines = split_lines(read_text(path, "AMC"))
        header, angle_unit, body_start = _amc_header(lines, path)
        motion = None if careful else _parse_amc_fast(lines, body_start, skeleton, path)
        if motion is None:
            motion = _parse_amc_careful(lines, body_start, skeleton, path)
    except MemoryError:
        raise too_large(path, "AMC") from None
    motion.angle_unit = angle_unit
    motion.header = header
    motion.path = path
    return motion


def _is_int(s: str) -> bool:
    """An ASCII integer literal (``int()`` alone also takes ``1_0`` and other scripts' digits)."""
    return _INT.fullmatch(s) is not None


def _amc_header(lines: list[str], path: str) -> tuple[list[str], str, int]:
    header: list[str] = []
    angle_unit = "deg"
    for i, ln in enumerate(lines):
        s = ln.strip()
        if not s:
            continue
        if s.startswith("#"):
            header.append(s)
            continue
        if s.startswith(":"):
            key = s.split()[0].upper()
            if key == ":RADIANS":
                angle_unit = "rad"
            elif key == ":DEGREES":
                angle_unit = "deg"
            elif key == ":FULLY-SPECIFIED":
                pass
            else:
                raise InputError(
                    path,
                    i + 1,
                    "expected ':FULLY-SPECIFIED', ':DEGREES' or ':RADIANS'",
                    f"found {shorten(key)}",
                )
            continue
        if _is_int(s):
            return header, angle_unit, i
        raise InputError(
            path, i + 1, "expected a frame number after the AMC header", f"found {shorten(s)}"
        )
    if not any(ln.strip() for ln in lines):
        raise InputError(
            path, 1, "expected an AMC motion (':FULLY-SPECIFIED' and frames)", "found an empty file"
        )
    raise InputError(path, len(lines), "expected at least one frame", "found the end of the file")


def channel_layout(order: list[str], skeleton: Skeleton) -> tuple[list[str], list[str]]:
    """The channel columns (bone, dof) of frames naming the bones in ``order``."""
    cb: list[str] = []
    cd: list[str] = []
    for b in order:
        for d in skeleton.dofs_of(b):
            cb.append(b)
            cd.append(d)
    return cb, cd


def _parse_amc_fast(lines: list[str], start: int, skeleton: Skeleton, path: str) -> Motion | None:
    """Column-wise parse assuming every frame repeats the first frame's layout; None if it does
    not."""
    body = lines[start:]
    while body and not body[-1].strip():
        body.pop()
    expected = set(skeleton.amc_bones)
    stride = len(expected) + 1
    if len(body) < stride or len(body) % stride:
        return None
    order = [ln.split(None, 1)[0] if ln.strip() else "" for ln in body[1:stride]]
    if set(order) != expected or len(order) != len(expected):
        return None
    n = len(body) // stride
    frame_lines = body[0::stride]
    joined = "\n".join(frame_lines)
    if not joined.isascii() or "_" in joined:
        return None  # the careful parser names the line
    try:
        frames = np.array(frame_lines, dtype=np.int64)
    except (ValueError, OverflowError):
        return None
    if not 0 <= int(frames[0]) < INT64_LIMIT - n or not (np.diff(frames) == 1).all():
        return None
    cols = []
    for k, bone in enumerate(order):
        nd = skeleton.dof_count(bone)
        text = " ".join(body[k + 1 :: stride])
        if not text.isascii() or text.count("_") != n * bone.count("_"):
            return None  # a non-ASCII or '_' number: the careful parser names the line
        toks = text.split()
        if len(toks) != n * (nd + 1) or toks[0 :: nd + 1] != [bone] * n:
            return None
        del toks[0 :: nd + 1]
        try:
            vals = np.array(toks, dtype=np.float64).reshape(n, nd)
        except ValueError:
            return None
        cols.append(vals)
    channels = np.concatenate(cols, axis=1) if cols else np.zeros((n, 0))
    if not np.isfinite(channels).all():
        return None
    cb, cd = channel_layout(order, skeleton)
    return Motion(
        channels=channels, channel_bones=cb, channel_dofs=cd, bone_order=order, frame_numbers=frames
    )


def _parse_amc_careful(lines: list[str], start: int, skeleton: Skeleton, path: str) -> Motion:
    """Line-by-line parse that names the first offending line; also the benchmark's baseline."""
    expected = skeleton.amc_bones
    expected_set = set(expected)
    rows: list[dict[str, list[float]]] = []
    frames: list[int] = []
    order: list[str] | None = None
    current: dict[str, list[float]] | None = None
    frame_line = 0

    def close_frame(at_line: int, found: str) -> None:
        assert current is not None
        missing = [b for b in expected if b not in current]
        if missing:
            raise InputError(
                path,
                at_line,
                f"expected bone {missing[0]!r} in frame {frames[-1]} (begun at line {frame_line})",
                f"found {found}",
            )

    for i in range(start, len(lines)):
        no = i + 1
        s = lines[i].strip()
        if not s:
            continue
        if s.startswith("#") or s.startswith(":"):
            raise InputError(
                path, no, "expected a frame number or a bone line", f"found {shorten(s)}"
            )
        toks = s.split()
        if len(toks) == 1 and _is_int(toks[0]):
            num = int(toks[0])
            if not -INT64_LIMIT <= num < INT64_LIMIT:
                raise InputError(
                    path,
                    no,
                    "expected a frame number of at most 19 digits (below 2**63)",
                    f"found {shorten(toks[0])}",
                )
            if current is not None:
                close_frame(no, f"frame number {num}")
                if order is None:
                    order = list(current)
            if frames and num != frames[-1] + 1:
                raise InputError(
                    path, no, f"expected frame number {frames[-1] + 1}", f"found {num}"
                )
            frames.append(num)
            frame_line = no
            current = {}
            rows.append(current)
            continue
        bone = toks[0]
        if current is None:
            raise InputError(path, no, "expected a frame number", f"found {shorten(s)}")
        if bone not in expected_set:
            if bone in skeleton.bones:
                raise InputError(
                    path, no, "expected a bone with dofs", f"found {bone!r}, which has none"
                )
            raise InputError(
                path,
                no,
                f"expected a bone of {Path(skeleton.path).name or 'the skeleton'}",
                f"found unknown bone {shorten(bone)}",
            )
        if bone in current:
            raise InputError(
                path, no, f"expected {bone!r} once in frame {frames[-1]}", "found it twice"
            )
        nd = skeleton.dof_count(bone)
        if len(toks) - 1 != nd:
            raise InputError(
                path, no, f"expected {nd} values for {bone!r}", f"found {len(toks) - 1}"
            )
        current[bone] = [finite_number(t, path, no, bone) for t in toks[1:]]
    if current is None:
        raise InputError(
            path, len(lines), "expected at least one frame", "found the end of the file"
        )
    close_frame(len(lines), "the end of the file")
    if order is None:
        order = list(current)
    cb, cd = channel_layout(order, skeleton)
    channels = np.array([[v for b in order for v in row[b]] for row in rows], dtype=np.float64)
    return Motion(
        channels=channels.reshape(len(rows), len(cb)),
        channel_bones=cb,
        channel_dofs=cd,
        bone_order=order,
        frame_numbers=np.array(frames, dtype=np.int64),
    )


def parse_amc_baseline(path: str | os.PathLike, skeleton: Skeleton) -> Motion:
    """The straightforward line-by-line parser alone (for benchmarks and cross-checks)."""
    return parse_amc(path, skeleton, careful=True)


def format_amc(motion: Motion, decimals: int | None = None) -> bytes:
    """AMC text without per-frame Python work.

    ``decimals=None`` keeps 10 significant digits (exact round trip of any source value, one ``%``
    format over all values); an int writes that many fixed decimals with the vectorised formatter
    (``textformat``), several times faster — what large synthesized outputs use. The text is
    ``format_amc_head`` then ``format_amc_frames`` (a long motion is written in chunks of frames).
    """
    return format_amc_head(motion) + format_amc_frames(motion, decimals)


def format_amc_head(motion: Motion) -> bytes:
    """The header lines: the motion's ``#`` comments, ``:FULLY-SPECIFIED`` and the angle unit."""
    header = [h for h in motion.header if h.startswith("#")]
    head = "\n".join(
        header + [":FULLY-SPECIFIED", ":RADIANS" if motion.angle_unit == "rad" else ":DEGREES"]
    )
    return (head + "\n").encode("utf-8")


def format_amc_frames(motion: Motion, decimals: int | None = None) -> bytes:
    """The frames of ``motion`` (numbered by ``frame_numbers``), as in :func:`format_amc`."""
    order: list[int] = []  # channel columns, bone by bone in file order
    for bone in motion.bone_order:
        order += [k for k, b in enumerate(motion.channel_bones) if b == bone]
    vals = motion.channels[:, order] + 0.0  # -0.0 → 0.0, so equal motions give equal bytes
    n = vals.shape[0]
    if decimals is not None:
        from .textformat import format_records

        template: list[bytes | tuple[int, int, int]] = [(1, 0, 1), b"\n"]
        at = 0
        for bone in motion.bone_order:
            k = motion.channel_bones.count(bone)
            template += [bone.encode("utf-8"), (0, at, at + k), b"\n"]
            at += k
        return format_records(
            [(vals, decimals), (np.asarray(motion.frame_numbers, dtype=float)[:, None], 0)],
            template,
        )
    parts = ["%d"] + [
        bone.replace("%", "%%") + " %.10g" * motion.channel_bones.count(bone)
        for bone in motion.bone_order
    ]
    frame_fmt = "\n".join(parts) + "\n"
    table = np.empty((n, vals.shape[1] + 1), dtype=object)
    table[:, 0] = motion.frame_numbers.astype(np.int64).tolist() if n else []
    table[:, 1:] = vals.tolist() if n else []
    return ((frame_fmt * n) % tuple(table.ravel().tolist())).encode("utf-8")


def write_amc(path: str | os.PathLike, motion: Motion, decimals: int | None = None) -> None:
    """Write an AMC atomically (see :func:`format_amc`)."""
    write_bytes(path, format_amc(motion, decimals))


def amc_first_frame_bones(path: str | os.PathLike, max_lines: int = 400) -> list[str]:
    """Bone names of an AMC's first frame, from its head only: enough to tell (cheaply, before any
    job runs) whether a clip was recorded on a given skeleton."""
    path = str(path)
    with open(path, encoding="utf-8", errors="replace") as fh:
        lines = [ln for _, ln in zip(range(max_lines), fh)]
    _, _, start = _amc_header(lines, path)
    bones: list[str] = []
    for ln in lines[start + 1 :]:
        tok = ln.split(None, 1)[0] if ln.strip() else ""
        if _is_int(tok):
            break
        if tok:
            bones.append(tok)
    return bones


#: The comment line that gives an AMC's frame rate (AMC has no field for it): ``# fps: 120``.
#: mgpipe writes it into every AMC it makes (a synthesis, a clip from BVH) and reads it back.
FPS_COMMENT = "# fps:"


def amc_fps(header: list[str]) -> float | None:
    """The frame rate an AMC's ``# fps:`` comment gives (None without one, or an unreadable one)."""
    for line in header:
        if line.startswith(FPS_COMMENT):
            try:
                fps = float(line[len(FPS_COMMENT) :].split()[0])
            except (ValueError, IndexError):
                return None
            return fps if np.isfinite(fps) and fps > 0 else None
    return None
