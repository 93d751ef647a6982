"""A BVH hierarchy as our rig: the ASF equivalent every stage reads, and BVH written back on the
source's own hierarchy (docs/formats.md, "BVH rigs").

The equivalent is ASF text (so clips, segments and every later stage carry it as they carry an
ASF): one bone per BVH joint, named after it, starting where the BVH joint sits, with the joint's
rotation channels as its dofs (reversed: BVH ``Zrotation Xrotation Yrotation`` is ``R = Rz·Rx·Ry``,
which AMC dofs, applied first to last, spell ``ry rx rz``) and ``axis 0 0 0`` (so ``M`` is the
BVH joint's own rotation). A bone's vector is the OFFSET all its children share (a leaf: its End
Site); where children sit apart (the hips under the root, shoulders beside the neck) the bone has
length 0 and each child hangs off a dof-less *link* bone ``<child>_link`` carrying its OFFSET (the
ASF root has no length, so every root child with a non-zero OFFSET gets one). Its
``:documentation`` holds the hierarchy itself (``bvh …`` lines), the feet and a marker line.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.errors import InputError
from ..core.skeleton import ROOT, Motion, Skeleton
from .amc import FPS_COMMENT
from .asf import parse_asf_text
from .bvh import BVH, CHANNEL_NAMES, parse_hierarchy
from .textformat import fps_text

MARKER = "mgpipe-bvh-rig 1"
#: Length units a BVH may be in: (name, ASF ``length`` = inches per unit … 0.0254 / metres).
UNITS = (("m", "0.0254"), ("cm", "2.54"), ("mm", "25.4"), ("in", "1"), ("CMU ASF unit", "0.45"))
HUMAN_HEIGHT_M = 1.7
#: Non-root position channels must hold the OFFSET to this share of the rig's largest offset.
POSITION_TOLERANCE = 1e-4
_SIDE = (("left", "l"), ("right", "r"))


@dataclass(frozen=True)
class RigChoice:
    """What was decided about a rig, and whether it was guessed (``convert`` prints it)."""

    feet: tuple[str, str] | None
    feet_guessed: bool
    unit: str  # ASF ``length`` text
    unit_guessed: bool
    unit_name: str


def is_bvh_rig(skel: Skeleton) -> bool:
    return skel.documentation.split("\n", 1)[0].strip() == MARKER


def rig_feet(skel: Skeleton) -> tuple[str, str] | None:
    """The feet of a BVH rig (the joints at the ankles), as its ``feet`` line says."""
    for line in skel.documentation.split("\n"):
        toks = line.split()
        if toks[:1] == ["feet"] and len(toks) == 3:
            return toks[1], toks[2]
    return None


# --------------------------------------------------------------------------------------------
# guesses


def _plain(name: str) -> str:
    """``mixamorig:LeftFoot`` → ``leftfoot``: the part after a namespace, letters only."""
    return re.sub(r"[^a-z]", "", re.split(r"[:|]", name)[-1].lower())


def guess_feet(names: list[str]) -> tuple[str, str] | None:
    """The joints at the ankles by their names (CMU ``lfoot``, ``LeftFoot``, ``Foot_L``,
    ``L_Ankle``, …), or None. A BVH joint named after the foot sits at the ankle."""
    out = []
    for side, s in _SIDE:
        for stem in ("foot", "ankle"):
            wanted = {side + stem, s + stem, stem + side, stem + s}
            hits = [n for n in names if _plain(n) in wanted]
            if len(hits) == 1:
                out.append(hits[0])
                break
        else:
            return None
    return out[0], out[1]


def guess_unit(heights: np.ndarray) -> tuple[str, str]:
    """(name, ASF length) of the unit that makes the rest pose's height nearest a person's."""
    h = float(np.ptp(heights)) if heights.size else 0.0
    if not h > 0:
        return UNITS[0]
    return min(UNITS, key=lambda u: abs(math.log(h * 0.0254 / float(u[1]) / HUMAN_HEIGHT_M)))


def bvh_fps(frame_time: float, text: str = "") -> float:
    """Frames per second of a ``Frame Time``: the whole number whose frame time the text rounds
    (Blender writes 1/120 s as ``0.008333``, CMU's conversions ``.0083333``), else ``1/time``."""
    n = round(1.0 / frame_time)
    m = re.fullmatch(r"[+]?[0-9]*\.([0-9]+)", text.strip())
    if n >= 1 and m:
        if abs(1.0 / n - frame_time) <= 0.5 * 10.0 ** -len(m.group(1)) * (1 + 1e-9):
            return float(n)
    return 1.0 / frame_time


# --------------------------------------------------------------------------------------------
# the equivalent ASF


def _num(v: float) -> str:
    return repr(float(v) + 0.0)


def hierarchy_lines(bvh: BVH) -> list[str]:
    """The hierarchy in one canonical spelling (numbers as Python writes them), depth-first."""
    kids: dict[int, list[int]] = {i: [] for i in range(len(bvh.names))}
    for i, p in enumerate(bvh.parents.tolist()):
        if p >= 0:
            kids[p].append(i)
    out: list[str] = []

    def emit(i: int) -> None:
        if bvh.end_site[i]:
            out.extend(["End Site", "{", "OFFSET " + " ".join(map(_num, bvh.offsets[i])), "}"])
            return
        out.append(f"{'ROOT' if bvh.parents[i] < 0 else 'JOINT'} {bvh.names[i]}")
        out.append("{")
        out.append("OFFSET " + " ".join(map(_num, bvh.offsets[i])))
        out.append(" ".join([f"CHANNELS {len(bvh.channels[i])}", *bvh.channels[i]]))
        for k in kids[i]:
            emit(k)
        out.append("}")

    emit(0)
    return out


@dataclass(frozen=True)
class Layout:
    """A BVH hierarchy and our rig of it: the equivalent's bones, and per BVH motion column
    where its value comes from (a column of the AMC layout, or a constant OFFSET value)."""

    bvh: BVH  # hierarchy only (no motion rows)
    lines: list[str]  # canonical hierarchy lines
    bones: list[tuple[str, str, np.ndarray, tuple[str, ...]]]  # (name, parent, vector, dofs)
    root_order: tuple[str, ...]
    source: list[tuple[str, str] | float]  # per BVH column: (bone, dof) or a constant
    position_checks: list[tuple[int, int, float]]  # (BVH column, node, OFFSET value)


#: Words an ASF reads as its own where a bone name stands: no joint below the root may be one.
ASF_WORDS = frozenset({ROOT, "begin", "end"})


def _check_names(bvh: BVH) -> None:
    """Joint names the equivalent ASF can carry (the root's name is not used)."""
    for i in bvh.joints[1:]:
        name = bvh.names[i]
        if name.lower() in ASF_WORDS or name[0] in ":#":
            raise InputError(
                bvh.path,
                bvh.lines[i] if bvh.lines else None,
                "expected a joint name that is not root, begin or end and starts with neither "
                "':' nor '#' (the rig is ASF text)",
                f"found {name!r}",
            )


def layout_of(bvh: BVH) -> Layout:
    """The equivalent's bones and the column mapping of a parsed hierarchy."""
    _check_names(bvh)
    n = len(bvh.names)
    kids: dict[int, list[int]] = {i: [] for i in range(n)}
    for i, p in enumerate(bvh.parents.tolist()):
        if p >= 0:
            kids[p].append(i)
    taken = set(bvh.names)

    def fresh(name: str) -> str:
        while name in taken:
            name += "_"
        taken.add(name)
        return name

    bone_of = {0: ROOT}  # BVH joint → its bone (the bone that starts at it)
    end_of: dict[int, str] = {}  # node → the bone whose end is at it
    bones: list[tuple[str, str, np.ndarray, tuple[str, ...]]] = []
    for i in range(n):
        if bvh.end_site[i]:
            continue
        offs = [bvh.offsets[k] for k in kids[i]]
        shared = i > 0 and offs and all(np.array_equal(o, offs[0]) for o in offs)
        if i > 0:
            p = int(bvh.parents[i])
            parent = end_of.get(i, bone_of[p])
            rot = [c[0].lower() for c in bvh.channels[i] if c.endswith("rotation")]
            vec = offs[0] if shared else np.zeros(3)
            bones.append(
                (
                    bvh.names[i],
                    parent,
                    np.array(vec, dtype=float),
                    tuple(f"r{a}" for a in reversed(rot)),
                )
            )
            bone_of[i] = bvh.names[i]
        for k in kids[i]:
            if shared:
                end_of[k] = bone_of[i]
            elif not bvh.offsets[k].any():
                end_of[k] = bone_of[i]
            elif bvh.end_site[k]:
                bones.append((fresh(bvh.names[k]), bone_of[i], bvh.offsets[k].copy(), ()))
            else:
                link = fresh(f"{bvh.names[k]}_link")
                bones.append((link, bone_of[i], bvh.offsets[k].copy(), ()))
                end_of[k] = link
    root_ch = bvh.channels[0]
    pos = [c for c in root_ch if c.endswith("position")] or ["Xposition", "Yposition", "Zposition"]
    rot = [c for c in root_ch if c.endswith("rotation")]
    root_order = tuple(f"T{c[0]}" for c in pos) + tuple(f"R{c[0]}" for c in reversed(rot))
    source: list[tuple[str, str] | float] = []
    checks = []
    for i in range(n):
        for c in bvh.channels[i]:
            axis, kind = CHANNEL_NAMES[c]
            if i == 0:
                source.append((ROOT, ("t" if kind == "position" else "r") + axis))
            elif kind == "rotation":
                source.append((bvh.names[i], "r" + axis))
            else:
                value = float(bvh.offsets[i]["xyz".index(axis)])
                checks.append((len(source), i, value))
                source.append(value)
    return Layout(bvh, hierarchy_lines(bvh), bones, root_order, source, checks)


def asf_text(layout: Layout, unit: str, feet: tuple[str, str] | None) -> str:
    """The equivalent ASF of a layout (deterministic: equal hierarchies give equal text)."""
    bvh = layout.bvh
    out = [
        "# mgpipe: the ASF equivalent of a BVH hierarchy (docs/formats.md, 'BVH rigs')",
        ":version 1.10",
        f":name {bvh.names[0]}",
        ":units",
        "  mass 1.0",
        f"  length {unit}",
        "  angle deg",
        ":documentation",
        f"  {MARKER}",
        f"  feet {' '.join(feet) if feet else 'none'}",
        *(f"  bvh {ln}" for ln in layout.lines),
        ":root",
        "  order " + " ".join(layout.root_order),
        "  axis XYZ",
        "  position " + " ".join(map(_num, bvh.offsets[0])),
        "  orientation 0 0 0",
        ":bonedata",
    ]
    for k, (name, _, vec, dofs) in enumerate(layout.bones, 1):
        length = float(np.linalg.norm(vec))
        d = vec / length if length > 0 else np.zeros(3)
        out += ["  begin", f"    id {k}", f"    name {name}"]
        out += ["    direction " + " ".join(map(_num, d)), f"    length {_num(length)}"]
        out += ["    axis 0 0 0 XYZ"] + ([f"    dof {' '.join(dofs)}"] if dofs else []) + ["  end"]
    out += [":hierarchy", "  begin"]
    children: dict[str, list[str]] = {}
    for name, parent, _, _ in layout.bones:
        children.setdefault(parent, []).append(name)
    out += [f"    {p} {' '.join(c)}" for p, c in children.items()]
    out += ["  end"]
    return "\n".join(out) + "\n"


def rest_positions(bvh: BVH) -> np.ndarray:
    """(nodes, 3) BVH positions with every channel at 0 (positions channels: their OFFSET)."""
    pos = np.zeros((len(bvh.names), 3))
    for i, p in enumerate(bvh.parents.tolist()):
        pos[i] = bvh.offsets[i] + (pos[p] if p >= 0 else 0.0)
    return pos


def rig_skeleton(
    bvh: BVH,
    meters_per_unit: float | None = None,
    feet: tuple[str, str] | None = None,
) -> tuple[Skeleton, Layout, RigChoice]:
    """The equivalent skeleton of a BVH hierarchy, with the unit and feet given or guessed."""
    layout = layout_of(bvh)
    names = [bvh.names[i] for i in bvh.joints]
    if feet is not None:
        for f in feet:
            if f not in names[1:]:
                raise InputError.of_param(
                    "feet",
                    f"expected joints of {Path(bvh.path).name} below the root",
                    f"found {f!r}",
                )
        feet_guessed = False
    else:
        feet, feet_guessed = guess_feet(names[1:]), True
    if meters_per_unit is not None:
        if not (meters_per_unit > 0 and math.isfinite(meters_per_unit)):
            raise InputError.of_param(
                "meters_per_unit", "expected a positive number", f"found {meters_per_unit}"
            )
        unit, unit_name, unit_guessed = _num(0.0254 / meters_per_unit), "given", False
        unit = next((u for n, u in UNITS if float(u) == float(unit)), unit)
    else:
        unit_name, unit = guess_unit(rest_positions(bvh)[:, 1])
        unit_guessed = True
    skel = parse_asf_text(asf_text(layout, unit, feet), f"{bvh.path}:HIERARCHY")
    skel.path = bvh.path
    return skel, layout, RigChoice(feet, feet_guessed, unit, unit_guessed, unit_name)


def skeleton_layout(skel: Skeleton) -> Layout | None:
    """The hierarchy a BVH rig came from (None for an ASF rig)."""
    if not is_bvh_rig(skel):
        return None
    lines = [ln[4:] for ln in skel.documentation.split("\n") if ln.startswith("bvh ")]
    h, _ = parse_hierarchy(["HIERARCHY", *lines, "MOTION"], f"{skel.path}:documentation")
    bvh = BVH(
        names=h.names,
        parents=np.array(h.parents, dtype=np.int64),
        offsets=np.array(h.offsets, dtype=float).reshape(-1, 3),
        channels=[list(c or []) for c in h.channels],
        motion=np.zeros((0, sum(len(c or []) for c in h.channels))),
        frame_time=1.0,
        end_site=h.end,
        path=skel.path,
    )
    return layout_of(bvh)


# --------------------------------------------------------------------------------------------
# motion: BVH rows ↔ the AMC layout of the equivalent


def amc_template(skel: Skeleton, fps: float) -> Motion:
    """An empty motion in the equivalent's AMC layout (root, then every bone with dofs)."""
    bones, dofs = [], []
    for b in skel.amc_bones:
        for d in skel.dofs_of(b):
            bones.append(b)
            dofs.append(d)
    return Motion(
        channels=np.zeros((0, len(bones))),
        channel_bones=bones,
        channel_dofs=dofs,
        bone_order=list(skel.amc_bones),
        frame_numbers=np.zeros(0, dtype=np.int64),
        angle_unit="deg",
        header=[f"{FPS_COMMENT} {fps_text(fps)}"],
    )


def bvh_motion(bvh: BVH, skel: Skeleton, layout: Layout, fps: float) -> Motion:
    """The BVH's rows as a motion in the equivalent's AMC layout (values copied, not converted);
    position channels below the root must hold their joint's OFFSET."""
    scale = max(float(np.abs(bvh.offsets).max(initial=0.0)), 1e-12)
    for col, node, value in layout.position_checks:
        bad = np.flatnonzero(~(np.abs(bvh.motion[:, col] - value) <= POSITION_TOLERANCE * scale))
        if bad.size:
            r = int(bad[0])
            raise InputError(
                bvh.path,
                bvh.motion_line + r if bvh.motion_line else None,
                f"expected the position channels of joint {bvh.names[node]!r} (line "
                f"{bvh.channel_lines[node]}) to hold its OFFSET {_num(value)} in every frame "
                "(only the root may move: bone lengths are fixed)",
                f"found {bvh.motion[r, col]:g} in frame {r + 1}",
            )
    tpl = amc_template(skel, fps)
    where = {s: k for k, s in enumerate(layout.source) if isinstance(s, tuple)}
    cols = []
    for b, d in zip(tpl.channel_bones, tpl.channel_dofs):
        k = where.get((b, d))
        if k is not None:
            cols.append(bvh.motion[:, k])
        else:  # a root without position channels: its OFFSET, constant
            cols.append(np.full(bvh.n_frames, bvh.offsets[0]["xyz".index(d[1])]))
    channels = np.stack(cols, axis=1) if cols else np.zeros((bvh.n_frames, 0))
    return dataclasses.replace(
        tpl,
        channels=channels,
        frame_numbers=np.arange(1, bvh.n_frames + 1, dtype=np.int64),
        path=bvh.path,
    )


class BVHRows:
    """AMC-layout channel chunks → BVH rows on the source's hierarchy (column picks only)."""

    def __init__(self, skel: Skeleton, layout: Layout) -> None:
        tpl = amc_template(skel, 1.0)
        index = {(b, d): k for k, (b, d) in enumerate(zip(tpl.channel_bones, tpl.channel_dofs))}
        consts: list[float] = []
        pick: list[int] = []
        for src in layout.source:
            if isinstance(src, tuple):
                pick.append(index[src])
            else:
                pick.append(len(index) + len(consts))
                consts.append(src)
        self.consts = np.array(consts, dtype=float)
        self.pick = np.array(pick, dtype=np.int64)

    def __call__(self, channels: np.ndarray) -> np.ndarray:
        full = np.concatenate(
            [channels, np.broadcast_to(self.consts, (channels.shape[0], self.consts.size))], axis=1
        )
        return full[:, self.pick]


def layout_header(layout: Layout, n_frames: int, fps: float) -> bytes:
    """The source's hierarchy (tab-indented) and the MOTION header, ``Frame Time`` = 1/fps."""
    from .bvhwrite import frame_time_text

    out, depth = ["HIERARCHY"], 0
    for ln in layout.lines:
        if ln == "}":
            depth -= 1
        out.append("\t" * depth + ln)
        if ln == "{":
            depth += 1
    out += ["MOTION", f"Frames: {n_frames}", f"Frame Time: {frame_time_text(fps)}"]
    return ("\n".join(out) + "\n").encode("utf-8")


def write_rig_bvh(
    path: str | os.PathLike,
    skel: Skeleton,
    root_translation: np.ndarray,
    local_rotations: np.ndarray,
    fps: float,
) -> None:
    """A pose as BVH: on the source's hierarchy for a BVH rig, else one joint per ASF bone."""
    from .atomic import write_bytes
    from .bvhwrite import format_bvh

    layout = skeleton_layout(skel)
    if layout is None:
        write_bytes(path, format_bvh(skel, root_translation, local_rotations, fps))
        return
    writer = RigBVHWriter(skel, layout)
    write_bytes(
        path,
        writer.head(local_rotations.shape[0], fps) + writer.rows(root_translation, local_rotations),
    )


class RigBVHWriter:
    """Chunks of a pose → BVH bytes on a BVH rig's own hierarchy (unwrapping carried over)."""

    def __init__(self, skel: Skeleton, layout: Layout, decimals: int = 6) -> None:
        from ..motion.kinematics import Rig

        self.skel, self.layout, self.decimals = skel, layout, decimals
        self.rig = Rig.from_skeleton(skel)
        self.template = amc_template(skel, 1.0)
        self.pick = BVHRows(skel, layout)
        self.unwraps: dict = {}

    def head(self, n_frames: int, fps: float) -> bytes:
        return layout_header(self.layout, n_frames, fps)

    def rows(self, root_translation: np.ndarray, local_rotations: np.ndarray) -> bytes:
        from ..motion.kinematics import pose_to_channels
        from .textformat import format_table

        if not local_rotations.shape[0]:
            return b""
        ch = pose_to_channels(
            self.rig, self.template, root_translation, local_rotations, self.unwraps
        )
        return format_table(self.pick(ch), self.decimals)
