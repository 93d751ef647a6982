"""The skeleton and motion of one Acclaim clip, as data: what every reader produces and every
stage consumes (the ASF/AMC text itself is read in ``mgpipe.io.asf``, read and written in
``mgpipe.io.amc``)."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field

import numpy as np

ROTATION_DOFS = ("rx", "ry", "rz")
TRANSLATION_DOFS = ("tx", "ty", "tz")
ALL_DOFS = ROTATION_DOFS + TRANSLATION_DOFS + ("l",)
ROOT = "root"
#: The foot bones (ankle → ball) of a CMU skeleton: contacts, cleanup and metrics use them.
CMU_FEET = ("lfoot", "rfoot")


@dataclass
class Bone:
    """One ASF bone. ``direction`` is a unit vector in the global rest frame; ``axis`` is in
    degrees."""

    name: str
    direction: np.ndarray
    length: float
    axis: np.ndarray
    axis_order: str = "XYZ"
    dof: tuple[str, ...] = ()
    limits: list[tuple[float, float]] = field(default_factory=list)
    id: int | None = None
    dof_line: int | None = None  # line of the ``dof`` field in the ASF, for later errors


@dataclass
class Skeleton:
    """A parsed ASF. ``bones`` excludes the root; ``order`` lists bones parent-before-child."""

    name: str
    bones: dict[str, Bone]
    parents: dict[str, str]
    children: dict[str, list[str]]
    root_order: tuple[str, ...]
    root_axis: str
    root_position: np.ndarray
    root_orientation: np.ndarray
    length_unit: float = 1.0
    mass_unit: float = 1.0
    angle_unit: str = "deg"
    version: str = "1.10"
    documentation: str = ""
    text: str = ""
    path: str = ""

    @property
    def joint_names(self) -> list[str]:
        """Root first, then every bone with its parent earlier in the list."""
        out = [ROOT]
        stack = list(reversed(self.children.get(ROOT, [])))
        while stack:
            b = stack.pop()
            out.append(b)
            stack.extend(reversed(self.children.get(b, [])))
        return out

    @property
    def amc_bones(self) -> list[str]:
        """Bones that an AMC frame must name: the root and every bone with dofs, in ASF order."""
        return [ROOT] + [b.name for b in self.bones.values() if b.dof]

    def dof_count(self, bone: str) -> int:
        return len(self.root_order) if bone == ROOT else len(self.bones[bone].dof)

    def dofs_of(self, bone: str) -> tuple[str, ...]:
        if bone == ROOT:
            return tuple(d.lower() for d in self.root_order)
        return self.bones[bone].dof

    @property
    def meters_per_unit(self) -> float:
        """ASF ``length`` is the multiplier applied to inches: 0.45 ⇒ 1 unit = 0.0254/0.45 m."""
        return 0.0254 / self.length_unit

    @property
    def feet(self) -> tuple[str, str] | None:
        """The foot bones (each from the ankle to the ball): a rig's ``feet L R`` documentation
        line (BVH rigs write one, ``feet none`` for no feet: ``mgpipe.io.bvhrig``), else CMU's."""
        for line in self.documentation.split("\n"):
            toks = line.split()
            if toks[:1] == ["feet"]:
                return (toks[1], toks[2]) if len(toks) == 3 else None
        return CMU_FEET

    @property
    def sha256(self) -> str:
        return hashlib.sha256(self.text.encode("utf-8")).hexdigest()


@dataclass
class Motion:
    """A parsed AMC: raw channel values exactly as in the file, in the file's angle unit.

    ``channels[:, k]`` is dof ``channel_dofs[k]`` of bone ``channel_bones[k]``; ``bone_order`` is
    the order bones appear in each frame (kept so a written file reads like the source).
    """

    channels: np.ndarray
    channel_bones: list[str]
    channel_dofs: list[str]
    bone_order: list[str]
    frame_numbers: np.ndarray
    angle_unit: str = "deg"
    header: list[str] = field(default_factory=list)
    path: str = ""

    @property
    def n_frames(self) -> int:
        return int(self.channels.shape[0])

    @property
    def column_index(self) -> dict[tuple[str, str], int]:
        """(bone, dof) → column of ``channels``."""
        return {(b, d): k for k, (b, d) in enumerate(zip(self.channel_bones, self.channel_dofs))}

    def bone_channels(self, bone: str) -> np.ndarray:
        """(frames × dofs) values of one bone, columns in the bone's dof order."""
        idx = [k for k, b in enumerate(self.channel_bones) if b == bone]
        return self.channels[:, idx]
