"""BVH reading: the HIERARCHY (joints, offsets, any channel order per joint) and the MOTION rows,
checked as the Acclaim readers check their files (one ``InputError`` naming ``file:line``, what
was expected and what was found; ``textinput``'s language for numbers). Our rig of a BVH file is
built from this in ``bvhrig``; BVH forward kinematics (``BVH.positions``) checks our own.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from ..core.errors import InputError, shorten
from .textinput import finite_number, read_text, split_lines, too_large

CHANNEL_NAMES = {f"{a}{k}": (a.lower(), k) for a in "XYZ" for k in ("position", "rotation")}
_FRAMES = re.compile(r"frames\s*:\s*(\S*)\s*(.*)", re.I)
_FRAME_TIME = re.compile(r"frame\s+time\s*:\s*(\S*)\s*(.*)", re.I)
_INT = re.compile(r"[0-9]+")


@dataclass
class BVH:
    """A parsed BVH: nodes are joints and end sites (``<parent>_End``), parent before child."""

    names: list[str]
    parents: np.ndarray
    offsets: np.ndarray  # (J, 3)
    channels: list[list[str]]  # per node, e.g. ["Xposition", ..., "Zrotation", ...]
    motion: np.ndarray  # (frames, total channels)
    frame_time: float
    end_site: list[bool] = field(default_factory=list)
    lines: list[int] = field(default_factory=list)  # per node: the line of its ROOT/JOINT/End
    channel_lines: list[int] = field(default_factory=list)  # per node: its CHANNELS line (or 0)
    frame_time_text: str = ""
    motion_line: int = 0  # line of the first motion row
    path: str = ""

    @property
    def n_frames(self) -> int:
        return int(self.motion.shape[0])

    @property
    def joints(self) -> list[int]:
        """Node indices of the joints (not end sites)."""
        return [i for i, e in enumerate(self.end_site) if not e]

    def column_offsets(self) -> np.ndarray:
        """(nodes + 1,) first motion column of each node's channels."""
        return np.concatenate([[0], np.cumsum([len(c) for c in self.channels])])

    def positions(self) -> np.ndarray:
        """Global joint positions (frames × nodes × 3) by BVH forward kinematics: a position
        channel replaces that coordinate of the OFFSET, rotations apply in channel order."""
        n = self.motion.shape[0]
        pos = np.zeros((n, len(self.names), 3))
        rot = np.zeros((n, len(self.names), 3, 3))
        col = 0
        for j, chans in enumerate(self.channels):
            vals = self.motion[:, col : col + len(chans)]
            col += len(chans)
            trans = np.zeros((n, 3)) + self.offsets[j]
            rseq, rcols = "", []
            for k, c in enumerate(chans):
                if c.lower().endswith("position"):
                    trans[:, "xyz".index(c[0].lower())] = vals[:, k]
                else:
                    rseq += c[0].upper()
                    rcols.append(k)
            local = (
                Rotation.from_euler(rseq, vals[:, rcols], degrees=True).as_matrix()
                if rseq
                else np.broadcast_to(np.eye(3), (n, 3, 3))
            )
            p = self.parents[j]
            if p < 0:
                pos[:, j] = trans
                rot[:, j] = local
            else:
                pos[:, j] = pos[:, p] + np.einsum("fab,fb->fa", rot[:, p], trans)
                rot[:, j] = rot[:, p] @ local
        return pos


def read_bvh(path: str | os.PathLike) -> BVH:
    """Read and check a BVH file (hierarchy and motion)."""
    path = str(path)
    try:
        return parse_bvh_text(read_text(path, "BVH"), path)
    except MemoryError:
        raise too_large(path, "BVH") from None


def read_bvh_header(path: str | os.PathLike, max_lines: int = 100_000) -> BVH:
    """The hierarchy and frame time of a BVH file without its motion rows (which may be large):
    what a workflow checks before any job runs. ``motion`` is empty, ``n_frames`` 0."""
    path = str(path)
    lines: list[str] = []
    try:
        with open(path, encoding="utf-8-sig") as fh:
            for line in fh:
                lines.append(line.rstrip("\n"))
                if _FRAME_TIME.fullmatch(line.strip()) or len(lines) >= max_lines:
                    break
    except FileNotFoundError:
        raise InputError(
            path, None, "expected an existing BVH file", "found no such file"
        ) from None
    except (IsADirectoryError, PermissionError, OSError, UnicodeDecodeError) as err:
        why = "binary data" if isinstance(err, UnicodeDecodeError) else str(err)
        raise InputError(path, None, "expected a readable text BVH file", f"found {why}") from None
    h, i = parse_hierarchy(lines, path)
    _, i = _header_value(lines, i, _FRAMES, "Frames", path)
    ft_text, i = _header_value(lines, i, _FRAME_TIME, "Frame Time", path)
    ft = finite_number(ft_text, path, i, "the frame time")
    if ft <= 0:
        raise InputError(
            path, i, "expected a positive frame time (seconds)", f"found {shorten(ft_text)}"
        )
    return BVH(
        names=h.names,
        parents=np.array(h.parents, dtype=np.int64),
        offsets=np.array(h.offsets, dtype=float).reshape(-1, 3),
        channels=[list(c or []) for c in h.channels],
        motion=np.zeros((0, sum(len(c or []) for c in h.channels))),
        frame_time=ft,
        end_site=h.end,
        lines=h.lines,
        channel_lines=h.channel_lines,
        frame_time_text=ft_text,
        path=path,
    )


def _tokens(lines: list[str], start: int, stop: int) -> list[tuple[str, int]]:
    """Hierarchy tokens with their 1-based lines; braces are tokens even when glued to a word."""
    out = []
    for no in range(start, stop):
        for tok in lines[no].replace("{", " { ").replace("}", " } ").split():
            out.append((tok, no + 1))
    return out


class _Hierarchy:
    """The node lists the parser fills in."""

    def __init__(self) -> None:
        self.names: list[str] = []
        self.parents: list[int] = []
        self.offsets: list[np.ndarray | None] = []
        self.channels: list[list[str] | None] = []
        self.end: list[bool] = []
        self.lines: list[int] = []
        self.channel_lines: list[int] = []

    def add(self, name: str, parent: int, end: bool, line: int) -> int:
        self.names.append(name)
        self.parents.append(parent)
        self.offsets.append(None)
        self.channels.append([] if end else None)
        self.end.append(end)
        self.lines.append(line)
        self.channel_lines.append(0)
        return len(self.names) - 1


def parse_hierarchy(lines: list[str], path: str) -> tuple[_Hierarchy, int]:
    """The HIERARCHY section: nodes, and the index of the line after the root's closing brace."""
    first = next((i for i, ln in enumerate(lines) if ln.strip()), None)
    if first is None:
        raise InputError(
            path, 1, "expected a BVH file ('HIERARCHY', then 'ROOT')", "found an empty file"
        )
    if lines[first].strip().upper() != "HIERARCHY":
        raise InputError(
            path, first + 1, "expected 'HIERARCHY'", f"found {shorten(lines[first].strip())}"
        )
    motion = next(
        (i for i in range(first + 1, len(lines)) if lines[i].strip().upper() == "MOTION"), None
    )
    stop = len(lines) if motion is None else motion
    toks = _tokens(lines, first + 1, stop)
    last_line = stop if stop > first + 1 else first + 1
    h = _Hierarchy()
    k = 0

    def take(what: str) -> tuple[str, int]:
        nonlocal k
        if k >= len(toks):
            raise InputError(path, last_line, f"expected {what}", "found the end of the hierarchy")
        k += 1
        return toks[k - 1]

    def number(what: str) -> float:
        tok, no = take(what)
        return finite_number(tok, path, no, what)

    tok, no = take("'ROOT'")
    if tok.upper() != "ROOT":
        raise InputError(path, no, "expected 'ROOT'", f"found {shorten(tok)}")
    stack: list[int] = []  # open nodes
    pending: tuple[str, bool, int] | None = ("ROOT", False, no)
    seen: dict[str, int] = {}
    while True:
        if pending is not None:
            kind, end, at = pending
            pending = None
            if end:
                name = f"{h.names[stack[-1]]}_End"
                while name in seen:
                    name += "_"
            else:
                name, no = take(f"a joint name after {kind}")
                if name in ("{", "}"):
                    raise InputError(
                        path, no, f"expected a joint name after {kind}", f"found {name!r}"
                    )
                if name in seen:
                    raise InputError(
                        path,
                        no,
                        "expected joint names to be unique",
                        f"found {name!r} again (line {seen[name]})",
                    )
                if name == "root" and stack:
                    raise InputError(
                        path,
                        no,
                        "expected 'root' only as the ROOT's name",
                        "found a JOINT named 'root'",
                    )
            seen[name] = at
            brace, no = take("'{'")
            if brace != "{":
                raise InputError(
                    path, no, f"expected '{{' after {kind} {name}", f"found {shorten(brace)}"
                )
            stack.append(h.add(name, stack[-1] if stack else -1, end, at))
            continue
        cur = stack[-1]
        tok, no = take("'}'")
        key = tok.upper()
        if key == "OFFSET":
            if h.offsets[cur] is not None:
                raise InputError(path, no, "expected one OFFSET per joint", "found a second one")
            h.offsets[cur] = np.array([number("an OFFSET value") for _ in range(3)])
        elif key == "CHANNELS" and not h.end[cur]:
            if h.channels[cur] is not None:
                raise InputError(path, no, "expected one CHANNELS per joint", "found a second one")
            count, cno = take("a channel count")
            if not _INT.fullmatch(count) or int(count) > 6:
                raise InputError(
                    path, cno, "expected a channel count 0…6", f"found {shorten(count)}"
                )
            chans = []
            for _ in range(int(count)):
                c, cno = take("a channel name")
                norm = c[:1].upper() + c[1:].lower()
                if norm not in CHANNEL_NAMES:
                    raise InputError(
                        path, cno, "expected a channel Xposition … Zrotation", f"found {shorten(c)}"
                    )
                if norm in chans:
                    raise InputError(path, cno, "expected distinct channels", f"found {norm} twice")
                chans.append(norm)
            h.channels[cur], h.channel_lines[cur] = chans, no
        elif key in ("JOINT", "END") and not h.end[cur]:
            if h.offsets[cur] is None:
                raise InputError(path, no, f"expected OFFSET before {tok}", "found none")
            if key == "END":
                site, sno = take("'Site'")
                if site.upper() != "SITE":
                    raise InputError(
                        path, sno, "expected 'End Site'", f"found 'End {shorten(site)}'"
                    )
            pending = (tok, key == "END", no)
        elif key == "}":
            for what, missing in (
                ("OFFSET", h.offsets[cur] is None),
                ("CHANNELS", h.channels[cur] is None),
            ):
                if missing:
                    raise InputError(path, no, f"expected {what} in {h.names[cur]!r}", "found '}'")
            stack.pop()
            if not stack:
                break
        else:
            inside = "an End Site" if h.end[cur] else "a joint"
            raise InputError(
                path,
                no,
                f"expected OFFSET{'' if h.end[cur] else ', CHANNELS, JOINT, End Site'} or '}}' in "
                f"{inside}",
                f"found {shorten(tok)}",
            )
    if k < len(toks):
        tok, no = toks[k]
        raise InputError(
            path, no, "expected 'MOTION' after the root's closing '}'", f"found {shorten(tok)}"
        )
    if motion is None:
        raise InputError(
            path, len(lines), "expected 'MOTION' after the hierarchy", "found the end of the file"
        )
    return h, motion + 1


def _header_value(
    lines: list[str], i: int, pattern: re.Pattern[str], what: str, path: str
) -> tuple[str, int]:
    """The value of a ``Frames:`` or ``Frame Time:`` line at or after line index ``i``."""
    while i < len(lines) and not lines[i].strip():
        i += 1
    if i >= len(lines):
        raise InputError(path, len(lines), f"expected '{what}:'", "found the end of the file")
    m = pattern.fullmatch(lines[i].strip())
    if not m or not m.group(1) or m.group(2):
        raise InputError(
            path, i + 1, f"expected '{what}: <value>'", f"found {shorten(lines[i].strip())}"
        )
    return m.group(1), i + 1


def parse_bvh_text(text: str, path: str = "<bvh>") -> BVH:
    """Parse BVH text already in memory."""
    lines = split_lines(text)
    h, i = parse_hierarchy(lines, path)
    count, i = _header_value(lines, i, _FRAMES, "Frames", path)
    if not _INT.fullmatch(count) or int(count) < 1 or len(count) > 12:
        raise InputError(
            path, i, "expected a frame count ≥ 1 after 'Frames:'", f"found {shorten(count)}"
        )
    n = int(count)
    ft_text, i = _header_value(lines, i, _FRAME_TIME, "Frame Time", path)
    ft = finite_number(ft_text, path, i, "the frame time")
    if ft <= 0:
        raise InputError(
            path, i, "expected a positive frame time (seconds)", f"found {shorten(ft_text)}"
        )
    width = sum(len(c or []) for c in h.channels)
    motion, first = _motion_rows(lines, i, n, width, path)
    return BVH(
        names=h.names,
        parents=np.array(h.parents, dtype=np.int64),
        offsets=np.array(h.offsets, dtype=float).reshape(-1, 3),
        channels=[list(c or []) for c in h.channels],
        motion=motion,
        frame_time=ft,
        end_site=h.end,
        lines=h.lines,
        channel_lines=h.channel_lines,
        frame_time_text=ft_text,
        motion_line=first,
        path=path,
    )


def _motion_rows(
    lines: list[str], start: int, n: int, width: int, path: str
) -> tuple[np.ndarray, int]:
    """(n, width) values of the rows after line index ``start`` (blank lines skipped), and the
    1-based line of the first row. Fast path: one numpy parse of every row; on anything irregular
    the rows are checked one by one, naming the first bad line."""
    rows = [k for k in range(start, len(lines)) if lines[k].strip()]
    body = [lines[k] for k in rows[:n]]
    first = rows[0] + 1 if rows else len(lines)
    if len(rows) == n and n:
        joined = "\n".join(body)
        counts = np.fromiter(map(len, map(str.split, body)), np.int64, n)
        if joined.isascii() and "_" not in joined and (counts == width).all():
            try:
                vals = np.array(joined.split(), dtype=np.float64).reshape(n, width)
            except ValueError:
                vals = None
            if vals is not None and np.isfinite(vals).all():
                return vals, first
    out = np.empty((n, width))
    for r, k in enumerate(rows[:n]):
        toks = lines[k].split()
        if len(toks) != width:
            raise InputError(
                path,
                k + 1,
                f"expected {width} channel values in a motion row",
                f"found {len(toks)}",
            )
        out[r] = [finite_number(t, path, k + 1, "a channel value") for t in toks]
    if len(rows) < n:
        raise InputError(
            path, len(lines), f"expected {n} motion rows (Frames: {n})", f"found {len(rows)}"
        )
    if len(rows) > n:
        raise InputError(path, rows[n] + 1, f"expected {n} motion rows (Frames: {n})", "found more")
    return out, first
