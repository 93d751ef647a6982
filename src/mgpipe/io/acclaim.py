"""Acclaim ASF (skeleton) and AMC (motion) reading and writing.

AMC bodies are parsed column-wise with numpy (one pass per bone over all frames); only when that
fast path finds something irregular does the careful line-by-line parser run, and it is the one
that names the offending line. Valid files never pay for the careful parser.

Both accept exactly one language (a property test holds them to it): lines end at ``\n`` (or
``\r\n``, ``\r``), so a line number is what an editor or ``sed -n Np`` shows; numbers are ASCII
decimal literals (``[+-]digits[.digits][e[+-]digits]``: no ``_`` separators, no other scripts'
digits), finite; frame numbers are ASCII integers below 2**63.
"""

from __future__ import annotations

import hashlib
import os
import re
from pathlib import Path

import numpy as np

from ..core.errors import InputError, shorten
from ..core.skeleton import ALL_DOFS, ROOT, ROTATION_DOFS, TRANSLATION_DOFS, Bone, Motion, Skeleton
from .atomic import write_bytes

# --------------------------------------------------------------------------------------------
# reading text


def _an(kind: str) -> str:
    """The article: 'an AMC', 'an ASF', 'a BVH'."""
    return ("an " if kind[:1].upper() in "AEIOU" else "a ") + kind


def _read_text(path: str | os.PathLike, kind: str) -> str:
    p = Path(path)
    try:
        raw = p.read_bytes()
    except FileNotFoundError:
        raise InputError(
            p, None, f"expected an existing {kind} file", "found no such file"
        ) from None
    except IsADirectoryError:
        raise InputError(p, None, f"expected {_an(kind)} file", "found a folder") from None
    except OSError as err:
        raise InputError(
            p, None, f"expected a readable {kind} file", f"found {err.strerror or err}"
        ) from None
    if raw.startswith(b"\xef\xbb\xbf"):
        raw = raw[3:]
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        line = raw[: e.start].count(b"\n") + 1
        raise InputError(p, line, f"expected a text {kind} file", "found binary data") from None
    if "\x00" in text:
        line = text[: text.index("\x00")].count("\n") + 1
        raise InputError(p, line, f"expected a text {kind} file", "found binary data (NUL byte)")
    return text


def split_lines(text: str) -> list[str]:
    """Lines ending at ``\n``, ``\r\n`` or ``\r`` only (``str.splitlines`` also breaks at form
    feeds, ``\x1c``…``\x1e``, ``\x85`` and U+2028, which editors do not count)."""
    if "\r" in text:
        text = text.replace("\r\n", "\n").replace("\r", "\n")
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    return lines


_INT = re.compile(r"[+-]?[0-9]+")
INT64_LIMIT = 2**63


def _float(tok: str, path: str, line: int, what: str) -> float:
    v = None
    if tok.isascii() and "_" not in tok:
        try:
            v = float(tok)
        except ValueError:
            pass
    if v is None:
        raise InputError(path, line, f"expected a number for {what}", f"found {shorten(tok)}")
    return v


def _finite(tok: str, path: str, line: int, what: str) -> float:
    v = _float(tok, path, line, what)
    if not np.isfinite(v):
        raise InputError(
            path, line, f"expected a finite number for {what}", f"found {shorten(tok)}"
        )
    return v


def _limit_value(tok: str, path: str, line: int) -> float:
    t = tok.lower()
    if t in ("inf", "+inf", "infinity"):
        return float("inf")
    if t in ("-inf", "-infinity"):
        return float("-inf")
    return _finite(tok, path, line, "a limit")


# --------------------------------------------------------------------------------------------
# ASF


_SECTIONS = (":version", ":name", ":units", ":documentation", ":root", ":bonedata", ":hierarchy")


def parse_asf(path: str | os.PathLike) -> Skeleton:
    """Read an Acclaim ASF skeleton, validating the hierarchy and each bone's dof/limits."""
    path = str(path)
    try:
        return parse_asf_text(_read_text(path, "ASF"), path)
    except MemoryError:
        raise too_large(path, "ASF") from None


def parse_asf_text(text: str, path: str = "<asf>") -> Skeleton:
    """Parse ASF text already in memory (e.g. the copy stored in a clip's HDF5)."""
    lines = split_lines(text)
    if not any(ln.strip() and not ln.lstrip().startswith("#") for ln in lines):
        raise InputError(
            path,
            1,
            "expected an ASF skeleton (':version', ':root', ':bonedata', ':hierarchy')",
            "found an empty file",
        )

    sections: dict[str, list[tuple[int, str]]] = {}
    section_line: dict[str, int] = {}
    current: str | None = None
    for no, ln in enumerate(lines, 1):
        s = ln.strip()
        if not s or s.startswith("#"):
            continue
        if s.startswith(":"):
            key, _, rest = s.partition(" ")
            key = key.lower()
            if key not in _SECTIONS:
                raise InputError(
                    path,
                    no,
                    "expected an ASF section keyword (" + ", ".join(_SECTIONS) + ")",
                    f"found {shorten(key)}",
                )
            if key in sections:
                raise InputError(path, no, f"expected one {key} section", "found a second one")
            current = key
            section_line[key] = no
            sections[key] = [(no, rest.strip())] if rest.strip() else []
            continue
        if current is None:
            raise InputError(
                path,
                no,
                "expected an ASF section keyword such as ':version'",
                f"found {shorten(s)}",
            )
        sections[current].append((no, s))

    last_line = len(lines)
    for key in (":root", ":bonedata", ":hierarchy"):
        if key not in sections:
            raise InputError(path, last_line, f"expected a {key} section", "found none")

    version = sections.get(":version", [(0, "1.10")])
    version = version[0][1] if version else "1.10"
    name = sections.get(":name", [(0, "")])
    name = name[0][1] if name else ""

    length_unit, mass_unit, angle_unit = 1.0, 1.0, "deg"
    for no, s in sections.get(":units", []):
        toks = s.split()
        if len(toks) != 2:
            raise InputError(
                path, no, "expected '<unit> <value>' under :units", f"found {shorten(s)}"
            )
        key, val = toks[0].lower(), toks[1]
        if key == "length":
            length_unit = _finite(val, path, no, "the length unit")
            if length_unit <= 0:
                raise InputError(path, no, "expected a positive length unit", f"found {val}")
        elif key == "mass":
            mass_unit = _finite(val, path, no, "the mass unit")
        elif key == "angle":
            v = val.lower()
            if v in ("deg", "degree", "degrees"):
                angle_unit = "deg"
            elif v in ("rad", "radian", "radians"):
                angle_unit = "rad"
            else:
                raise InputError(
                    path, no, "expected angle unit 'deg' or 'rad'", f"found {shorten(val)}"
                )
    to_deg = 1.0 if angle_unit == "deg" else 180.0 / np.pi
    documentation = "\n".join(s for _, s in sections.get(":documentation", []))

    # :root
    root_order: tuple[str, ...] | None = None
    root_axis = "XYZ"
    root_position = np.zeros(3)
    root_orientation = np.zeros(3)
    for no, s in sections[":root"]:
        toks = s.split()
        key = toks[0].lower()
        if key == "order":
            order = tuple(t.upper() for t in toks[1:])
            bad = [t for t in order if t.lower() not in ROTATION_DOFS + TRANSLATION_DOFS]
            if bad or len(set(order)) != len(order) or not order:
                raise InputError(
                    path,
                    no,
                    "expected root order of distinct TX TY TZ RX RY RZ",
                    f"found {shorten(' '.join(toks[1:]))}",
                )
            root_order = order
        elif key == "axis":
            root_axis = _axis_order(toks[1] if len(toks) > 1 else "", path, no)
        elif key in ("position", "orientation"):
            if len(toks) != 4:
                raise InputError(
                    path, no, f"expected 3 numbers after root {key}", f"found {len(toks) - 1}"
                )
            vals = np.array([_finite(t, path, no, f"root {key}") for t in toks[1:]])
            if key == "position":
                root_position = vals
            else:
                root_orientation = _scaled(vals, to_deg, path, no, "root orientation")
        else:
            raise InputError(
                path,
                no,
                "expected 'order', 'axis', 'position' or 'orientation' in :root",
                f"found {shorten(toks[0])}",
            )
    if root_order is None:
        raise InputError(
            path, section_line[":root"], "expected an 'order' line in :root", "found none"
        )

    bones = _parse_bonedata(sections[":bonedata"], path, to_deg, section_line[":bonedata"])
    parents, children = _parse_hierarchy(
        sections[":hierarchy"], bones, path, section_line[":hierarchy"]
    )

    return Skeleton(
        name=name,
        bones=bones,
        parents=parents,
        children=children,
        root_order=root_order,
        root_axis=root_axis,
        root_position=root_position,
        root_orientation=root_orientation,
        length_unit=length_unit,
        mass_unit=mass_unit,
        angle_unit=angle_unit,
        version=version,
        documentation=documentation,
        text=text,
        path=path,
    )


def _scaled(vals: np.ndarray, factor: float, path: str, no: int, what: str) -> np.ndarray:
    """Values times the unit factor (radians → degrees), which must stay finite."""
    with np.errstate(over="ignore"):
        out = vals * factor
    if not np.isfinite(out).all():
        raise InputError(
            path,
            no,
            f"expected {what} angles that stay finite in degrees",
            f"found {' '.join(f'{v:g}' for v in vals)} radians",
        )
    return out


def _axis_order(tok: str, path: str, no: int) -> str:
    t = tok.upper()
    if len(t) != 3 or sorted(t) != ["X", "Y", "Z"]:
        raise InputError(path, no, "expected an axis order such as XYZ", f"found {shorten(tok)}")
    return t


def _parse_bonedata(
    items: list[tuple[int, str]], path: str, to_deg: float, start: int
) -> dict[str, Bone]:
    bones: dict[str, Bone] = {}
    i = 0
    while i < len(items):
        no, s = items[i]
        if s.lower() != "begin":
            raise InputError(
                path, no, "expected 'begin' of a bone in :bonedata", f"found {shorten(s)}"
            )
        begin_line = no
        fields: dict[str, object] = {}
        limits: list[tuple[float, float]] = []
        limits_line = None
        i += 1
        closed = False
        while i < len(items):
            no, s = items[i]
            toks = s.split()
            key = toks[0].lower()
            if key == "end":
                closed = True
                i += 1
                break
            if key == "begin":
                raise InputError(path, no, "expected 'end' of the previous bone", "found 'begin'")
            if key == "id":
                fields["id"] = int(_finite(toks[1], path, no, "bone id")) if len(toks) > 1 else None
            elif key == "name":
                if len(toks) != 2:
                    raise InputError(path, no, "expected 'name <bone>'", f"found {shorten(s)}")
                fields["name"] = toks[1]
            elif key == "direction":
                if len(toks) != 4:
                    raise InputError(
                        path, no, "expected 3 numbers after direction", f"found {len(toks) - 1}"
                    )
                fields["direction"] = np.array(
                    [_finite(t, path, no, "direction") for t in toks[1:]]
                )
                fields["direction_line"] = no
            elif key == "length":
                if len(toks) != 2:
                    raise InputError(
                        path, no, "expected one number after length", f"found {len(toks) - 1}"
                    )
                fields["length"] = _finite(toks[1], path, no, "length")
            elif key == "axis":
                if len(toks) != 5:
                    raise InputError(
                        path, no, "expected 'axis <a> <b> <c> <order>'", f"found {shorten(s)}"
                    )
                fields["axis"] = _scaled(
                    np.array([_finite(t, path, no, "axis") for t in toks[1:4]]),
                    to_deg,
                    path,
                    no,
                    "axis",
                )
                fields["axis_order"] = _axis_order(toks[4], path, no)
            elif key == "dof":
                dof = tuple(t.lower() for t in toks[1:])
                bad = [t for t in dof if t not in ALL_DOFS]
                if bad or len(set(dof)) != len(dof):
                    raise InputError(
                        path,
                        no,
                        "expected distinct dofs among rx ry rz tx ty tz l",
                        f"found {shorten(' '.join(toks[1:]))}",
                    )
                fields["dof"] = dof
                fields["dof_line"] = no
            elif key == "limits" or s.startswith("("):
                body = s[len("limits") :] if key == "limits" else s
                if key == "limits":
                    limits_line = no
                for pair in re.findall(r"\(([^)]*)\)", body) or [None]:
                    if pair is None:
                        raise InputError(
                            path, no, "expected '(min max)' limits", f"found {shorten(s)}"
                        )
                    vals = pair.split()
                    if len(vals) != 2:
                        raise InputError(
                            path,
                            no,
                            "expected two values in a limits pair",
                            f"found {shorten('(' + pair + ')')}",
                        )
                    limits.append(
                        (_limit_value(vals[0], path, no), _limit_value(vals[1], path, no))
                    )
            elif key in ("bodymass", "cofmass"):
                pass
            else:
                raise InputError(
                    path,
                    no,
                    "expected a bone field (id, name, direction, length, axis, dof, limits)",
                    f"found {shorten(toks[0])}",
                )
            i += 1
        if not closed:
            raise InputError(
                path,
                items[-1][0],
                f"expected 'end' of the bone begun at line {begin_line}",
                "found the end of :bonedata",
            )
        for req in ("name", "direction", "length", "axis"):
            if req not in fields:
                raise InputError(
                    path, begin_line, f"expected '{req}' in the bone begun here", "found none"
                )
        name = str(fields["name"])
        if name == ROOT:
            raise InputError(
                path, begin_line, "expected a bone other than 'root' in :bonedata", "found 'root'"
            )
        if name in bones:
            raise InputError(
                path, begin_line, "expected bone names to be unique", f"found {name!r} twice"
            )
        dof = tuple(fields.get("dof", ()))  # type: ignore[arg-type]
        if limits and len(limits) != len(dof):
            raise InputError(
                path,
                limits_line or begin_line,
                f"expected {len(dof)} limits for the {len(dof)} dofs of {name!r}",
                f"found {len(limits)}",
            )
        direction = np.asarray(fields["direction"], dtype=float)
        with np.errstate(over="ignore", under="ignore"):
            norm = float(np.sqrt(np.sum(direction * direction)))
        if not np.isfinite(norm) or (norm == 0 and direction.any()):
            raise InputError(
                path,
                int(fields["direction_line"]),  # type: ignore[call-overload]
                "expected a direction whose length is a finite, non-zero number",
                f"found {' '.join(f'{v:g}' for v in direction)} (its length "
                f"{'overflows' if norm else 'underflows to 0'})",
            )
        if norm > 0:
            direction = direction / norm
        bones[name] = Bone(
            name=name,
            direction=direction,
            length=float(fields["length"]),  # type: ignore[arg-type]
            axis=np.asarray(fields["axis"], dtype=float),
            axis_order=str(fields["axis_order"]),
            dof=dof,
            limits=limits,
            id=fields.get("id"),
            dof_line=fields.get("dof_line"),
        )  # type: ignore[arg-type]
    if not bones:
        raise InputError(path, start, "expected at least one bone in :bonedata", "found none")
    return bones


def _parse_hierarchy(
    items: list[tuple[int, str]], bones: dict[str, Bone], path: str, start: int
) -> tuple[dict[str, str], dict[str, list[str]]]:
    parents: dict[str, str] = {}
    parent_line: dict[str, int] = {}
    children: dict[str, list[str]] = {}
    for no, s in items:
        toks = s.split()
        if toks[0].lower() in ("begin", "end"):
            continue
        parent, kids = toks[0], toks[1:]
        for b in [parent] + kids:
            if b != ROOT and b not in bones:
                raise InputError(
                    path, no, "expected a bone defined in :bonedata", f"found {shorten(b)}"
                )
        if not kids:
            raise InputError(path, no, f"expected children after {parent!r}", "found none")
        for k in kids:
            if k == ROOT:
                raise InputError(
                    path, no, "expected 'root' to have no parent", f"found it under {parent!r}"
                )
            if k in parents:
                raise InputError(
                    path,
                    no,
                    f"expected one parent for {k!r}",
                    f"found {parents[k]!r} (line {parent_line[k]}) and {parent!r}",
                )
            parents[k] = parent
            parent_line[k] = no
            children.setdefault(parent, []).append(k)
    # cycle / reachability
    for b in parents:
        seen = {b}
        p = parents[b]
        while p != ROOT:
            if p in seen:
                raise InputError(
                    path,
                    parent_line[b],
                    "expected a tree under 'root'",
                    f"found a cycle through {b!r}",
                )
            seen.add(p)
            if p not in parents:
                break
            p = parents[p]
    reached = {ROOT}
    stack = [ROOT]
    while stack:
        for k in children.get(stack.pop(), []):
            if k not in reached:
                reached.add(k)
                stack.append(k)
    missing = [b for b in bones if b not in reached]
    if missing:
        # no cycles are left (checked above): each missing bone's chain ends at a bone without
        # a parent, which is what is not attached to root
        top = missing[0]
        while top in parents:
            top = parents[top]
        attached = [b for b in missing if b in parents]
        more = f" ({len(missing)} bones in all)" if len(missing) > 5 else ""
        raise InputError(
            path,
            parent_line[attached[0]] if attached else start,
            "expected every bone reachable from 'root' in :hierarchy",
            f"found {', '.join(map(repr, missing[:5]))}{more} unreachable "
            f"(no line attaches {top!r} to a parent)",
        )
    return parents, children


# --------------------------------------------------------------------------------------------
# AMC


def parse_amc(path: str | os.PathLike, skeleton: Skeleton, careful: bool = False) -> Motion:
    """Read an AMC against its skeleton. Values stay in the file's unit (see ``Motion.angle_unit``).

    ``careful=True`` skips the column-wise fast path (the line-by-line parser alone: benchmarks).
    """
    path = str(path)
    try:
        lines = split_lines(_read_text(path, "AMC"))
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


def too_large(path: str | os.PathLike, kind: str) -> InputError:
    """The error for an input that does not fit in memory (``MemoryError`` while reading it)."""
    try:
        size = f"{os.path.getsize(path) / 1e6:.0f} MB"
    except OSError:
        size = "a size"
    return InputError(
        path,
        None,
        f"expected {_an(kind)} file that fits in memory",
        f"found {size}, more than this machine (or its memory limit) can hold",
    )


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


def _channel_layout(order: list[str], skeleton: Skeleton) -> tuple[list[str], list[str]]:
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
    cb, cd = _channel_layout(order, skeleton)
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
        current[bone] = [_finite(t, path, no, bone) for t in toks[1:]]
    if current is None:
        raise InputError(
            path, len(lines), "expected at least one frame", "found the end of the file"
        )
    close_frame(len(lines), "the end of the file")
    if order is None:
        order = list(current)
    cb, cd = _channel_layout(order, skeleton)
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
    return (head + "\n").encode("ascii")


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
            template += [bone.encode("ascii"), (0, at, at + k), b"\n"]
            at += k
        return format_records(
            [(vals, decimals), (np.asarray(motion.frame_numbers, dtype=float)[:, None], 0)],
            template,
        )
    parts = ["%d"] + [
        bone + " %.10g" * motion.channel_bones.count(bone) for bone in motion.bone_order
    ]
    frame_fmt = "\n".join(parts) + "\n"
    table = np.empty((n, vals.shape[1] + 1), dtype=object)
    table[:, 0] = motion.frame_numbers.astype(np.int64).tolist() if n else []
    table[:, 1:] = vals.tolist() if n else []
    return ((frame_fmt * n) % tuple(table.ravel().tolist())).encode("ascii")


def write_amc(path: str | os.PathLike, motion: Motion, decimals: int | None = None) -> None:
    """Write an AMC atomically (see :func:`format_amc`)."""
    write_bytes(path, format_amc(motion, decimals))


def file_sha256(path: str | os.PathLike) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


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
