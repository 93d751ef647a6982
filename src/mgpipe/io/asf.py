"""Acclaim ASF (skeleton) reading, validating the hierarchy and each bone's dofs and limits.

The text is read as ``textinput`` describes (the language both Acclaim readers accept); every
error names the offending line.
"""

from __future__ import annotations

import os
import re

import numpy as np

from ..core.errors import InputError, shorten
from ..core.skeleton import ALL_DOFS, ROOT, ROTATION_DOFS, TRANSLATION_DOFS, Bone, Skeleton
from .textinput import finite_number, read_text, split_lines, too_large

_SECTIONS = (":version", ":name", ":units", ":documentation", ":root", ":bonedata", ":hierarchy")


def parse_asf(path: str | os.PathLike) -> Skeleton:
    """Read an Acclaim ASF skeleton, validating the hierarchy and each bone's dof/limits."""
    path = str(path)
    try:
        return parse_asf_text(read_text(path, "ASF"), path)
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
            length_unit = finite_number(val, path, no, "the length unit")
            if length_unit <= 0:
                raise InputError(path, no, "expected a positive length unit", f"found {val}")
        elif key == "mass":
            mass_unit = finite_number(val, path, no, "the mass unit")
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
            vals = np.array([finite_number(t, path, no, f"root {key}") for t in toks[1:]])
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


def _limit_value(tok: str, path: str, line: int) -> float:
    """A limit: a finite number, or ±inf spelled out (an unbounded dof)."""
    t = tok.lower()
    if t in ("inf", "+inf", "infinity"):
        return float("inf")
    if t in ("-inf", "-infinity"):
        return float("-inf")
    return finite_number(tok, path, line, "a limit")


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
                fields["id"] = (
                    int(finite_number(toks[1], path, no, "bone id")) if len(toks) > 1 else None
                )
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
                    [finite_number(t, path, no, "direction") for t in toks[1:]]
                )
                fields["direction_line"] = no
            elif key == "length":
                if len(toks) != 2:
                    raise InputError(
                        path, no, "expected one number after length", f"found {len(toks) - 1}"
                    )
                fields["length"] = finite_number(toks[1], path, no, "length")
            elif key == "axis":
                if len(toks) != 5:
                    raise InputError(
                        path, no, "expected 'axis <a> <b> <c> <order>'", f"found {shorten(s)}"
                    )
                fields["axis"] = _scaled(
                    np.array([finite_number(t, path, no, "axis") for t in toks[1:4]]),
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
                pairs = re.findall(r"\(([^)]*)\)", body)
                if not pairs or re.sub(r"\([^)]*\)", "", body).strip():  # words around pairs
                    raise InputError(
                        path, no, "expected '(min max)' limits (pairs only)", f"found {shorten(s)}"
                    )
                for pair in pairs:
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
