"""glTF 2.0 out (binary ``.glb``): the skeleton as a skin's joints, the motion as one animation at
the source's frame times, a simple visible body, in metres, Y up (docs/formats.md, "glTF").

Written with pygltflib (the glTF document model; we only lay out the one binary buffer). The
joints are placed as a BVH's are (``bvhwrite``): node ``b`` sits at the *start* of bone ``b``, its
translation the parent bone's vector, its rotation ``C·M·Cᵀ``, so node world positions are our
FK's bone ends (a leaf bone's end is an extra node ``<b>_end``). The body is one box per bone,
weighted wholly to the node the bone hangs from, coloured by side (left blue, right red).
"""

from __future__ import annotations

import os
import re

import numpy as np

from .. import __version__
from ..core.skeleton import Skeleton

FLOAT, UINT16, UINT32 = 5126, 5123, 5125
ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER = 34962, 34963
COLORS = {"left": (0.16, 0.40, 0.85, 1.0), "right": (0.85, 0.20, 0.16, 1.0)}
CENTRE = (0.80, 0.80, 0.78, 1.0)
HEAD = ("head", "Head")
_SIDES = (("l", "r"), ("L", "R"), ("Left", "Right"), ("left", "right"))


def side_of(name: str, names: set[str]) -> str:
    """``left``/``right`` for a joint whose mirror partner exists (``lfemur``/``rfemur``,
    ``LeftLeg``/``RightLeg``, ``Foot_L``/``Foot_R``, ``mixamorig:LeftArm``), else ``centre``."""
    base = re.split(r"[:|]", name)[-1]
    ns = name[: len(name) - len(base)]
    for left, right in _SIDES:
        for a, b, side in ((left, right, "left"), (right, left, "right")):
            if base.startswith(a) and ns + b + base[len(a) :] in names:
                return side
            for sep in ("_", "."):
                if base.endswith(sep + a) and ns + base[: -len(a)] + b in names:
                    return side
    return "centre"


def _box(start: np.ndarray, end: np.ndarray, half: float) -> tuple[np.ndarray, np.ndarray]:
    """24 vertices (4 per face) and their normals of a box from ``start`` to ``end``."""
    d = end - start
    length = np.linalg.norm(d)
    a = d / length
    ref = np.array([0.0, 0.0, 1.0]) if abs(a[1]) > 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(a, ref)
    u /= np.linalg.norm(u)
    v = np.cross(a, u)
    verts, normals = [], []
    for axis, (p, q) in ((a, (u, v)), (u, (v, a)), (v, (a, u))):
        for sign in (1.0, -1.0):
            c = (start + end) / 2 + sign * axis * (length / 2 if axis is a else half)
            sp = length / 2 if p is a else half
            sq = length / 2 if q is a else half
            quad = [c + sp * p * x + sq * q * y for x, y in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
            if sign < 0:
                quad = quad[::-1]
            verts += quad
            normals += [sign * axis] * 4
    return np.array(verts), np.array(normals)


def _continuous(q: np.ndarray) -> np.ndarray:
    """Quaternions (F, J, 4) with signs flipped so consecutive keys are within 90° (glTF players
    interpolate between the stored keys as they are)."""
    dot = np.einsum("fjk,fjk->fj", q[1:], q[:-1])
    flips = np.cumprod(np.where(dot < 0, -1.0, 1.0), axis=0)
    out = q.copy()
    out[1:] *= flips[..., None]
    return out


def format_glb(
    skeleton: Skeleton, root_translation: np.ndarray, local_rotations: np.ndarray, fps: float
) -> bytes:
    """The ``.glb`` bytes of a pose (root translation + local ``M_j`` quaternions, F frames)."""
    import pygltflib as g

    from ..motion.kinematics import Rig
    from .bvhwrite import bvh_rotations

    rig = Rig.from_skeleton(skeleton)
    mpu = skeleton.meters_per_unit
    n, jn = local_rotations.shape[0], rig.n_joints
    kids = [np.flatnonzero(rig.parents == j).tolist() for j in range(jn)]
    # nodes: joints (at bone starts), then an end node under each leaf
    names = list(rig.names) + [f"{rig.names[j]}_end" for j in range(jn) if not kids[j]]
    parent = list(rig.parents) + [j for j in range(jn) if not kids[j]]
    trans = [np.zeros(3)] + [rig.offsets[p] * mpu for p in rig.parents[1:]]
    trans += [rig.offsets[j] * mpu for j in range(jn) if not kids[j]]
    trans = np.array(trans)
    rest = np.zeros_like(trans)  # bind pose: every rotation identity, root at the origin
    for i in range(1, len(names)):
        rest[i] = rest[parent[i]] + trans[i]

    blob = bytearray()
    views: list[g.BufferView] = []
    accessors: list[g.Accessor] = []

    def add(data: np.ndarray, kind: str, target: int | None = None, bounds: bool = False) -> int:
        arr = np.ascontiguousarray(data)
        while len(blob) % 4:
            blob.append(0)
        views.append(
            g.BufferView(buffer=0, byteOffset=len(blob), byteLength=arr.nbytes, target=target)
        )
        blob.extend(arr.tobytes())
        comp = {np.float32: FLOAT, np.uint16: UINT16, np.uint32: UINT32}[arr.dtype.type]
        flat = arr.reshape(arr.shape[0], -1)
        acc = g.Accessor(
            bufferView=len(views) - 1, componentType=comp, count=arr.shape[0], type=kind
        )
        if bounds:
            acc.min = [float(x) for x in flat.min(axis=0)]
            acc.max = [float(x) for x in flat.max(axis=0)]
        accessors.append(acc)
        return len(accessors) - 1

    # the body: a box per bone of non-zero length, on the node it hangs from
    present = set(rig.names)
    pos, nor, col, jnt, idx = [], [], [], [], []
    for j in range(1, jn):
        vec = rig.offsets[j] * mpu
        length = float(np.linalg.norm(vec))
        if length <= 1e-9:
            continue
        half = 0.055 if rig.names[j] in HEAD else float(np.clip(0.12 * length, 0.012, 0.035))
        v, nrm = _box(rest[j], rest[j] + vec, half)
        base = sum(len(p) for p in pos)
        pos.append(v)
        nor.append(nrm)
        side = side_of(rig.names[j], present)
        col.append(np.tile(COLORS.get(side, CENTRE), (24, 1)))
        jnt.append(np.full((24, 4), [j, 0, 0, 0]))
        idx.append(base + np.array([[f, f + 1, f + 2, f, f + 2, f + 3] for f in range(0, 24, 4)]))
    attrs = g.Attributes(
        POSITION=add(np.concatenate(pos).astype(np.float32), "VEC3", ARRAY_BUFFER, True),
        NORMAL=add(np.concatenate(nor).astype(np.float32), "VEC3", ARRAY_BUFFER),
        COLOR_0=add(np.concatenate(col).astype(np.float32), "VEC4", ARRAY_BUFFER),
        JOINTS_0=add(np.concatenate(jnt).astype(np.uint16), "VEC4", ARRAY_BUFFER),
        WEIGHTS_0=add(
            np.tile(np.array([1, 0, 0, 0], np.float32), (sum(len(p) for p in pos), 1)),
            "VEC4",
            ARRAY_BUFFER,
        ),
    )
    indices = add(np.concatenate(idx).reshape(-1).astype(np.uint32), "SCALAR", ELEMENT_ARRAY_BUFFER)
    ibm = np.tile(np.eye(4, dtype=np.float32), (len(names), 1, 1))
    ibm[:, 3, :3] = -rest  # column-major: the translation is the last column
    ibm_acc = add(ibm.reshape(len(names), 16), "MAT4")

    # the animation: every frame keyed at its own time, k / fps
    times = add((np.arange(n) / fps).astype(np.float32), "SCALAR", bounds=True)
    rot = _continuous(bvh_rotations(rig, np.asarray(local_rotations, dtype=float)))
    moving = [j for j in range(jn) if j == 0 or rig.rot_dofs[j]]
    samplers = [
        g.AnimationSampler(
            input=times, output=add((root_translation * mpu).astype(np.float32), "VEC3")
        )
    ]
    channels = [
        g.AnimationChannel(sampler=0, target=g.AnimationChannelTarget(node=0, path="translation"))
    ]
    for j in moving:
        samplers.append(
            g.AnimationSampler(input=times, output=add(rot[:, j].astype(np.float32), "VEC4"))
        )
        channels.append(
            g.AnimationChannel(
                sampler=len(samplers) - 1, target=g.AnimationChannelTarget(node=j, path="rotation")
            )
        )

    nodes = [
        g.Node(
            name=names[i],
            translation=[float(x) for x in trans[i]]
            if i
            else [float(x) for x in root_translation[0] * mpu],
            children=[k for k in range(1, len(names)) if parent[k] == i],
        )
        for i in range(len(names))
    ]
    body = len(nodes)
    nodes.append(g.Node(name="body", mesh=0, skin=0))
    doc = g.GLTF2(
        asset=g.Asset(version="2.0", generator=f"mgpipe {__version__}"),
        scene=0,
        scenes=[g.Scene(name=skeleton.name or "mgpipe", nodes=[0, body])],
        nodes=nodes,
        meshes=[
            g.Mesh(
                name="body",
                primitives=[g.Primitive(attributes=attrs, indices=indices, material=0)],
            )
        ],
        materials=[
            g.Material(
                name="body",
                pbrMetallicRoughness=g.PbrMetallicRoughness(
                    metallicFactor=0.0, roughnessFactor=0.8
                ),
            )
        ],
        skins=[
            g.Skin(
                name="skeleton",
                joints=list(range(len(names))),
                skeleton=0,
                inverseBindMatrices=ibm_acc,
            )
        ],
        animations=[g.Animation(name="motion", samplers=samplers, channels=channels)],
        accessors=accessors,
        bufferViews=views,
        buffers=[g.Buffer(byteLength=len(blob))],
        extras={"fps": float(fps), "frames": int(n)},
    )
    doc.set_binary_blob(bytes(blob))
    return b"".join(doc.save_to_bytes())


def write_glb(
    path: str | os.PathLike,
    skeleton: Skeleton,
    root_translation: np.ndarray,
    local_rotations: np.ndarray,
    fps: float,
) -> None:
    """Write a pose as ``.glb``, atomically."""
    from .atomic import write_bytes

    write_bytes(
        path,
        format_glb(
            skeleton,
            np.asarray(root_translation, dtype=float),
            np.asarray(local_rotations, dtype=float),
            float(fps),
        ),
    )
