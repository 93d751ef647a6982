"""``mgpipe info``: a readable summary of every kind of file mgpipe reads or writes — ASF, AMC,
BVH, the HDF5 clips, segments and distances, GraphML, graph.json, metrics.json, path.tsv and a
``--follow`` path — read by the same readers the stages use, so a file info summarises is one a
stage would accept (and a broken one gets the stage's one-line error).

The kind comes from the HDF5 signature and its ``@format``, else from the extension (any case),
and for JSON from its keys.
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

import numpy as np

from ..core.errors import InputError

HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
KINDS = ".asf, .amc, .bvh, .h5 (clip, segments, distances), .graphml, .json, .tsv"
_FRAME = re.compile(rb"(?m)^[ \t]*[0-9]+[ \t]*\r?$")


def summarise(
    path: str | os.PathLike, asf: str | os.PathLike | None = None, fps: float | None = None
) -> str:
    """The summary of ``path`` (``asf``: the skeleton of an AMC, for its length and path)."""
    p = Path(path)
    if not p.is_file():
        raise InputError(p, None, f"expected a file ({KINDS})", "found none")
    with open(p, "rb") as fh:
        head = fh.read(8)
    if head == HDF5_SIGNATURE:
        return _hdf5(p)
    suffix = p.suffix.lower()
    reader = {
        ".asf": _asf,
        ".amc": lambda q: _amc(q, asf, fps),
        ".bvh": _bvh,
        ".graphml": _graphml,
        ".json": _json,
        ".tsv": _path_table,
    }.get(suffix)
    if reader is None:
        raise InputError(
            p,
            None,
            f"expected a file mgpipe reads or writes ({KINDS})",
            f"found {suffix or 'no extension'}",
        )
    return reader(p)


def _plural(n: int, word: str) -> str:
    return f"{n:,} {word}{'' if n == 1 else 's'}"


def _seconds(frames: int, fps: float) -> str:
    return f"{_plural(frames, 'frame')} = {frames / fps:.1f} s at {fps:g} fps"


# --------------------------------------------------------------------------------------------
# HDF5


def _hdf5(p: Path) -> str:
    from ..io.store import describe

    layout = describe(p)  # attributes and datasets; refuses what is not an mgpipe-style file
    fmt = re.search(r"^  @format: (\S+)$", layout, re.M)
    kind = fmt.group(1) if fmt else ""
    if kind == "mgpipe-segments":
        return f"{_segments(p)}\n{layout}"
    if kind == "mgpipe-distances":
        return f"{_distances(p)}\n{layout}"
    return layout  # a clip: describe summarises it (frames, joints, root path)


def _segments(p: Path) -> str:
    from ..graph.segments import read_segments

    seg = read_segments(p, frames=False)
    lengths = np.diff(seg.clip_offset)
    frames = int(lengths.sum())
    per_clip = np.bincount(seg.seg_clip, minlength=len(seg.clip_names))
    lines = [
        f"{p}: segments (mgpipe segment): {_plural(seg.n, 'segment')} of L = {seg.length} "
        f"frames (Nb = {seg.blend}) from {_plural(len(seg.clip_names), 'clip')}, "
        f"{_seconds(frames, seg.fps)}; {len(seg.joint_names)} joints",
    ]
    mirrored = int(seg.clip_mirrored.sum())
    subjects = sorted({s for s in seg.clip_subjects if s})
    if mirrored or len(subjects) > 1:
        lines.append(f"  {mirrored} mirrored clips; subjects {', '.join(subjects) or '-'}")
    if seg.contacts is None:
        lines.append("  contacts: none (a file of an older mgpipe; rebuild with mgpipe segment)")
    else:
        share = seg.contacts.reshape(len(seg.contacts), 2, 2).any(axis=2).mean(axis=0)
        lines.append(
            "  contacts (heel or toe planted), share of frames: "
            f"left foot {share[0]:.0%}, right foot {share[1]:.0%}"
        )
    for k, name in enumerate(seg.clip_names):
        lines.append(
            f"  clip {name}: {_plural(int(lengths[k]), 'frame')}, "
            f"{_plural(int(per_clip[k]), 'segment')}"
        )
    return "\n".join(lines)


def _distances(p: Path) -> str:
    from ..graph.distances_file import open_distances

    with open_distances(p) as df:
        n = df.distances.shape[0]
        line = (
            f"{p}: distances (mgpipe distances): {n:,}×{n:,} {df.metric} ({df.units}), "
            f"{df.layout} layout, blend window Nb = {df.blend}"
        )
        if df.layout == "dense" and n <= 4000:
            d = np.asarray(df.distances[()], dtype=float)
            off = d[~np.eye(n, dtype=bool)] if n > 1 else d.ravel()
            off = off[np.isfinite(off)]
            if off.size:
                q = np.quantile(off, [0.0, 0.01, 0.5, 1.0])
                line += (
                    f"; pairs i≠j: min {q[0]:.4g}, 1% {q[1]:.4g}, median {q[2]:.4g}, max {q[3]:.4g}"
                )
        elif df.layout == "csr":
            nnz = getattr(df.distances, "nnz", None)
            if nnz is not None:
                line += f"; {nnz:,} pairs kept under the radius"
    return line


# --------------------------------------------------------------------------------------------
# text files


def _asf(p: Path) -> str:
    from ..io.asf import parse_asf

    sk = parse_asf(p)
    dofs = sum(len(b.dof) for b in sk.bones.values())
    moving = sum(1 for b in sk.bones.values() if b.dof)
    return (
        f"{p}: ASF skeleton '{sk.name}': {_plural(len(sk.bones), 'bone')} besides the root "
        f"({moving} with dofs, {dofs} rotational dofs); root {' '.join(sk.root_order)}; "
        f"length unit {sk.length_unit:g} (1 unit = {sk.meters_per_unit:.6g} m)"
    )


def _amc(p: Path, asf: str | os.PathLike | None, fps: float | None) -> str:
    from ..io.amc import amc_first_frame_bones, amc_fps

    frames = _count_frames(p)
    with open(p, "rb") as fh:
        head = fh.read(4096).decode("utf-8", errors="replace").splitlines()
    header = [ln.strip() for ln in head if ln.strip().startswith("#")]
    unit = "radians" if any(ln.strip().upper().startswith(":RADIANS") for ln in head) else "degrees"
    bones = amc_first_frame_bones(p)
    said = amc_fps(header) if fps is None else None
    rate = "--fps" if fps is not None else "its '# fps:' comment" if said else "default 120; --fps"
    fps = fps or said or 120.0
    lines = [
        f"{p}: AMC motion: {_seconds(frames, fps)} ({rate}), "
        f"{_plural(len(bones), 'bone')} per frame, angles in {unit}",
    ]
    lines += [f"  {ln}" for ln in header[:4]]
    if asf is not None:
        from ..io.amc import parse_amc
        from ..io.asf import parse_asf
        from ..motion.kinematics import motion_positions

        sk = parse_asf(asf)
        motion = parse_amc(p, sk)
        pos = motion_positions(sk, motion) * sk.meters_per_unit
        lines.append(_root_line(pos[:, 0]))
    else:
        lines.append("  (give --asf SKELETON for where it goes)")
    return "\n".join(lines)


def _count_frames(p: Path) -> int:
    """Frame-number lines of an AMC, without reading it into memory (it may be streamed output
    of any length)."""
    import mmap

    if p.stat().st_size == 0:
        return 0
    with open(p, "rb") as fh, mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as mm:
        return sum(1 for _ in _FRAME.finditer(mm))


def _root_line(root: np.ndarray) -> str:
    travel = float(np.linalg.norm(np.diff(root[:, [0, 2]], axis=0), axis=1).sum())
    return (
        f"  root travels {travel:.2f} m on the ground; height "
        f"{root[:, 1].min():.2f}–{root[:, 1].max():.2f} m"
    )


def _bvh(p: Path) -> str:
    from ..io.bvh import read_bvh
    from ..io.bvhrig import bvh_fps

    b = read_bvh(p)
    joints = [n for n in b.names if not n.endswith("_End")]
    n = int(b.motion.shape[0])
    fps = bvh_fps(b.frame_time, b.frame_time_text)  # Frame Time 0.008333: 120
    root = b.positions()[:, 0] if n else np.zeros((0, 3))
    travel = float(np.linalg.norm(np.diff(root[:, [0, 2]], axis=0), axis=1).sum()) if n else 0.0
    return (
        f"{p}: BVH motion: {_plural(len(joints), 'joint')} ({b.motion.shape[1]} channels), "
        f"{_seconds(n, fps)}\n  root travels {travel:.2f} file units on the ground "
        "(mgpipe's BVH: ASF units)"
    )


def _graphml(p: Path) -> str:
    from ..io.graphml import read_graph_arrays

    g = read_graph_arrays(p)
    natural = int(g.natural.sum())
    clips = g.node_data.get("clip")
    n_clips = len({c for c in clips if c is not None}) if clips is not None else 0
    a = g.attrs
    line = (
        f"{p}: motion graph (mgpipe graph): {_plural(g.n_nodes, 'node')}, "
        f"{_plural(g.n_edges - natural, 'transition')} and {natural:,} natural edges"
        + (f", over {_plural(n_clips, 'clip')}" if n_clips else "")
    )
    keys = ("threshold", "threshold_rule", "metric", "units", "successor_factor", "contact_aware")
    extra = [f"{k} {a[k]}" for k in keys if k in a]
    return line + ("\n  " + "; ".join(extra) if extra else "")


def _json(p: Path) -> str:
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, ValueError) as err:
        line = getattr(err, "lineno", None)
        raise InputError(p, line, "expected JSON", f"found {getattr(err, 'msg', err)}") from None
    if isinstance(data, dict) and "output" in data and "sources" in data:
        from ..evaluate.metrics import format_report

        return f"{p}: metrics (mgpipe metrics)\n{format_report(data)}"
    if isinstance(data, dict) and "nodes" in data and "transitions" in data:
        return f"{p}: graph summary (mgpipe graph)\n" + "\n".join(
            f"  {k}: {v}" for k, v in data.items() if not isinstance(v, (dict, list))
        )
    if isinstance(data, dict) and ("points" in data or "shape" in data):
        from ..synth.ground_path import load_path

        path = load_path(str(p))
        return (
            f"{p}: a path to follow (--follow): {path.describe()[:200]}\n"
            f"  {path.length:.1f} m{', a loop' if path.loop else ''}"
        )
    raise InputError(
        p, None, "expected metrics.json, graph.json or a --follow path", "found other JSON"
    )


def _path_table(p: Path) -> str:
    from ..io.pathtable import read_path

    rows = read_path(p)
    frames = int(rows[-1]["output_stop"]) if rows else 0
    transitions = sum(int(r["transition"]) for r in rows)
    clips = {str(r["clip"]) for r in rows}
    subjects = {str(r["subject"]) for r in rows if r.get("subject")}
    mirrored = sum(int(r.get("mirrored") or 0) for r in rows)
    cleaned = sum(int(r.get("cleanup_frames") or 0) for r in rows)
    parts = [
        f"{p}: the walk of a synthesis (path.tsv): {_plural(len(rows), 'segment')} visited, "
        f"{_plural(frames, 'output frame')}, {_plural(transitions, 'transition')} (blended), "
        f"{_plural(len(clips), 'distinct clip')}"
    ]
    if len(subjects) > 1 or mirrored:
        parts.append(f"  subjects {', '.join(sorted(subjects))}; {mirrored} mirrored segments")
    parts.append(f"  {_plural(cleaned, 'frame')} rewritten by the foot cleanup")
    return "\n".join(parts)
