"""BVH reading (to check our kinematics against independent conversions) and joint positions."""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from .errors import InputError


@dataclass
class BVH:
    names: list[str]             # joints and end sites ("<parent>_End"), parent-before-child
    parents: np.ndarray
    offsets: np.ndarray          # (J, 3)
    channels: list[list[str]]    # per joint, e.g. ["Xposition", ..., "Zrotation", ...]
    motion: np.ndarray           # (frames, total channels)
    frame_time: float

    def positions(self) -> np.ndarray:
        """Global joint positions (frames × joints × 3) by BVH forward kinematics."""
        n = self.motion.shape[0]
        pos = np.zeros((n, len(self.names), 3))
        rot = np.zeros((n, len(self.names), 3, 3))
        col = 0
        for j, chans in enumerate(self.channels):
            vals = self.motion[:, col:col + len(chans)]
            col += len(chans)
            trans = np.zeros((n, 3)) + self.offsets[j]
            rseq, rcols = "", []
            for k, c in enumerate(chans):
                if c.lower().endswith("position"):
                    trans[:, "xyz".index(c[0].lower())] = vals[:, k]
                else:
                    rseq += c[0].upper()
                    rcols.append(k)
            local = (Rotation.from_euler(rseq, vals[:, rcols], degrees=True).as_matrix()
                     if rseq else np.broadcast_to(np.eye(3), (n, 3, 3)))
            p = self.parents[j]
            if p < 0:
                pos[:, j] = trans
                rot[:, j] = local
            else:
                pos[:, j] = pos[:, p] + np.einsum("fab,fb->fa", rot[:, p], trans)
                rot[:, j] = rot[:, p] @ local
        return pos


def read_bvh(path: str | os.PathLike) -> BVH:
    path = str(path)
    with open(path, encoding="utf-8") as fh:
        lines = fh.read().splitlines()
    names: list[str] = []
    parents: list[int] = []
    offsets: list[list[float]] = []
    channels: list[list[str]] = []
    stack: list[int] = []
    i = 0
    pending: int | None = None
    while i < len(lines):
        toks = lines[i].split()
        i += 1
        if not toks:
            continue
        key = toks[0].upper()
        if key in ("ROOT", "JOINT", "END"):
            name = toks[1] if key != "END" else f"{names[stack[-1]]}_End"
            names.append(name)
            parents.append(stack[-1] if stack else -1)
            offsets.append([0.0, 0.0, 0.0])
            channels.append([])
            pending = len(names) - 1
        elif key == "{":
            assert pending is not None
            stack.append(pending)
        elif key == "}":
            stack.pop()
        elif key == "OFFSET":
            offsets[stack[-1]] = [float(t) for t in toks[1:4]]
        elif key == "CHANNELS":
            channels[stack[-1]] = toks[2:2 + int(toks[1])]
        elif key == "MOTION":
            break
    try:
        n = int(lines[i].split(":")[1])
        ft = float(lines[i + 1].split(":")[1])
        data = np.array(" ".join(lines[i + 2:i + 2 + n]).split(), dtype=np.float64)
    except (IndexError, ValueError):
        raise InputError(path, i + 1, "expected 'Frames:', 'Frame Time:' and motion rows",
                         "found something else") from None
    total = sum(len(c) for c in channels)
    if data.size != n * total:
        raise InputError(path, i + 3, f"expected {n} rows of {total} values", f"found {data.size} values")
    return BVH(names=names, parents=np.array(parents), offsets=np.array(offsets), channels=channels,
               motion=data.reshape(n, total), frame_time=ft)
