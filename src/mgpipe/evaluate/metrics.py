"""Quality of synthesised motion against its sources (docs/design.md §5), from joint positions.

Every figure is computed the same way for the output and for each source clip, so the ratios say
whether the transitions added anything the capture did not already have. Units are SI: positions
are scaled by the skeleton's metres per unit and frame differences by the frame rate.

- ``root_step_max`` (m/frame): largest horizontal (x, z) root displacement between two frames.
- ``accel_max``, ``accel_p999`` (m/s²): ``|p[t+1] − 2 p[t] + p[t−1]| · fps²`` over every joint
  and interior frame; max and 99.9th percentile. A cut shows up as a spike in one or two frames.
- ``skating`` (m/s): mean horizontal speed of the feet while they are in ground contact
  (``skating_p95``: its 95th percentile). Foot point = the end of ``lfoot`` / ``rfoot`` (the ball
  of the foot, where a planted foot pivots; the toe tips are noisier markers). Contact rule, per
  foot: height ≤ that motion's low height (5th percentile of the point's height) + 2 cm **and**
  |vertical speed| ≤ 0.15 m/s. Speeds are central differences.
- ``turn_left_deg``, ``turn_right_deg``: total heading change to the left and to the right, from
  the root's facing ``atan2(G[0,2], G[2,2])`` unwrapped and smoothed over 1 s (a gait cycle, so
  the pelvis's sway at every step cancels); a positive step (towards the skeleton's left, +x when
  facing +z) is a left turn. A mirrored clip swaps the two.
- ``skating_planted`` (m/s, ``skating_planted_p95``): mean horizontal speed of the heel and toe
  points over the frames the shared contact labels (``mgpipe.motion.contacts``, the ones footskate
  cleanup pins) mark as planted. A source is labelled from its own positions; the output from its
  sources through ``path.tsv`` (a blended frame is planted where both sides are), so a foot that
  slides in the output counts however fast it slides; without ``path.tsv`` (or a source it names)
  the output is labelled from its own positions.
- ``clips_visited``, ``nodes_visited``, ``transitions`` (from ``path.tsv``): diversity;
  ``subjects_visited``, ``source_clips_visited`` (a clip and its mirror count once) too;
  ``cleanup_frames``, ``cleanup_max_deg``: what footskate cleanup changed.

The old ``skating`` rule is kept unchanged so figures stay comparable; it also counts swing frames
of a foot that passes low (on walker_fwd3 about half of its sources' "skating" is swing at
1.5–2 m/s), which no cleanup can remove — ``skating_planted`` measures the planted feet only.

The headline figures are the literature's (``standard``: GMD skating ratio, PhysDiff skate,
penetrate and float, Fréchet ratio, precision, recall), which use no label of ours;
``skating_planted`` labels frames with the rule the cleanup pins, so it judges the cleanup only.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from scipy.ndimage import uniform_filter1d

from ..core.errors import InputError
from ..core.skeleton import Skeleton
from ..io.amc import parse_amc
from ..io.atomic import write_text
from ..motion.blend import root_global
from ..motion.contacts import DEFAULT_RULE, clip_contacts, contact_points, walk_contacts
from ..motion.kinematics import Rig, forward_kinematics, motion_to_pose
from ..motion.mirror import MIRROR_SUFFIX
from ..motion.rotations import root_facing
from .skeletons import load_skeleton
from .standard import format_standard, number_text, standard_metrics

FEET = ("lfoot", "rfoot")
CONTACT_MARGIN_M = 0.02
CONTACT_VSPEED_MPS = 0.15
LOW_PERCENTILE = 5.0
TURN_SMOOTHING_S = 1.0


def foot_contact(
    positions: np.ndarray,
    joint_names: Sequence[str],
    fps: float,
    meters_per_unit: float,
    feet: Sequence[str] = FEET,
) -> tuple[np.ndarray, np.ndarray]:
    """Contact mask and horizontal speed (m/s), both (F−2, feet), for interior frames 1…F−2."""
    idx = [list(joint_names).index(f) for f in feet]
    p = positions[:, idx] * meters_per_unit  # (F, feet, 3)
    v = (p[2:] - p[:-2]) * (0.5 * fps)
    y = p[1:-1, :, 1]
    low = np.percentile(p[:, :, 1], LOW_PERCENTILE, axis=0)
    contact = (y <= low + CONTACT_MARGIN_M) & (np.abs(v[..., 1]) <= CONTACT_VSPEED_MPS)
    return contact, np.hypot(v[..., 0], v[..., 2])


def joint_accelerations(positions: np.ndarray, fps: float, meters_per_unit: float) -> np.ndarray:
    """(F−2, J) acceleration magnitudes in m/s² at the interior frames (central second
    difference)."""
    d2 = positions[2:] - 2.0 * positions[1:-1] + positions[:-2]
    return np.linalg.norm(d2, axis=-1) * (meters_per_unit * fps * fps)


def root_steps(positions: np.ndarray, meters_per_unit: float) -> np.ndarray:
    """(F−1,) horizontal root displacement per frame in metres."""
    return np.linalg.norm(np.diff(positions[:, 0, [0, 2]], axis=0), axis=-1) * meters_per_unit


def turns(facing: np.ndarray, fps: float) -> tuple[float, float]:
    """(left, right) total heading change in degrees of a facing series (F,) in radians."""
    if facing.size < 2:
        return 0.0, 0.0
    size = max(1, int(round(TURN_SMOOTHING_S * fps)))
    # odd reflection at both ends keeps a steady turn steady there (a flat pad would not)
    pad = min(size, facing.size - 1)
    x = np.pad(np.unwrap(facing), pad, mode="reflect", reflect_type="odd")
    step = np.diff(uniform_filter1d(x, size, mode="nearest")[pad : pad + facing.size])
    return float(np.degrees(step[step > 0].sum())), float(np.degrees(-step[step < 0].sum()))


def max_joint_acceleration(positions: np.ndarray, fps: float, meters_per_unit: float) -> np.ndarray:
    """(F,) largest joint acceleration magnitude of each frame, m/s² (end frames NaN)."""
    return _per_frame_acceleration(positions, fps, meters_per_unit, np.max)


def mean_joint_acceleration(
    positions: np.ndarray, fps: float, meters_per_unit: float
) -> np.ndarray:
    """(F,) mean over joints of the acceleration magnitude, m/s² (end frames NaN).

    The sharper seam detector of the two: marker noise jolts one joint, a bad seam the whole body.
    """
    return _per_frame_acceleration(positions, fps, meters_per_unit, np.mean)


def _per_frame_acceleration(positions, fps, meters_per_unit, reduce) -> np.ndarray:
    out = np.full(positions.shape[0], np.nan)
    if positions.shape[0] >= 3:
        out[1:-1] = reduce(joint_accelerations(positions, fps, meters_per_unit), axis=-1)
    return out


def root_speed(positions: np.ndarray, fps: float, meters_per_unit: float) -> np.ndarray:
    """(F,) horizontal root speed in m/s from the step into each frame (frame 0 NaN)."""
    out = np.full(positions.shape[0], np.nan)
    out[1:] = root_steps(positions, meters_per_unit) * fps
    return out


def motion_metrics(
    positions: np.ndarray,
    joint_names: Sequence[str],
    fps: float,
    meters_per_unit: float,
    facing: np.ndarray | None = None,
    feet: Sequence[str] | None = FEET,
) -> dict[str, float]:
    """Smoothness and skating figures of one motion (positions: F × J × 3, ASF units); with the
    root's facing angles (F,) also its left and right turns."""
    n_frames = positions.shape[0]
    out: dict[str, float] = {"frames": int(n_frames), "seconds": n_frames / fps}
    if facing is not None:
        out["turn_left_deg"], out["turn_right_deg"] = turns(facing, fps)
    out["root_step_max"] = (
        float(root_steps(positions, meters_per_unit).max()) if n_frames > 1 else 0.0
    )
    out.update(
        accel_max=0.0,
        accel_p999=0.0,
        contact_fraction=float("nan"),
        skating=float("nan"),
        skating_p95=float("nan"),
    )
    if n_frames > 2:
        acc = joint_accelerations(positions, fps, meters_per_unit)
        out["accel_max"] = float(acc.max())
        out["accel_p999"] = float(np.percentile(acc, 99.9))
        if feet and all(foot in joint_names for foot in feet):  # without feet: no skating
            contact, speed = foot_contact(positions, joint_names, fps, meters_per_unit, feet)
            contact_speed = speed[contact]
            out["contact_fraction"] = float(contact.mean())
            out["skating"] = float(contact_speed.mean()) if contact_speed.size else 0.0
            out["skating_p95"] = (
                float(np.percentile(contact_speed, 95)) if contact_speed.size else 0.0
            )
    return out


def planted_skating(
    positions: np.ndarray,
    labels: np.ndarray,
    joint_names: Sequence[str],
    parents: np.ndarray,
    fps: float,
    meters_per_unit: float,
    feet: Sequence[str] | None = FEET,
) -> tuple[float, float]:
    """Mean and 95th percentile horizontal speed (m/s) of the labelled points (``labels``
    (F, 2, 2) from ``mgpipe.motion.contacts``) over interior frames; NaN without contact points."""
    idx = contact_points(joint_names, parents, feet)
    f = positions.shape[0]
    if idx is None or f < 3:
        return float("nan"), float("nan")
    p = positions[:, idx.reshape(-1)] * meters_per_unit
    v = (p[2:] - p[:-2]) * (0.5 * fps)
    s = np.hypot(v[..., 0], v[..., 2])[labels.reshape(f, -1)[1:-1]]
    if not s.size:
        return 0.0, 0.0
    return float(s.mean()), float(np.percentile(s, 95))


def path_metrics(rows: Sequence[dict[str, Any]]) -> dict[str, int | float]:
    """Diversity of a walk from its ``path.tsv`` rows, and what footskate cleanup changed (frames
    rewritten, largest change of a leg joint's rotation in degrees; 0 in older files)."""
    sources = {str(row["clip"]).removesuffix(MIRROR_SUFFIX) for row in rows}
    return {
        "clips_visited": len({row["clip"] for row in rows}),
        "source_clips_visited": len(sources),
        "subjects_visited": len({row.get("subject", "") for row in rows}),
        "nodes_visited": len({row["node"] for row in rows}),
        "steps": len(rows),
        "transitions": int(sum(int(row["transition"]) for row in rows)),
        "cleanup_frames": int(sum(int(row.get("cleanup_frames", 0)) for row in rows)),
        "cleanup_max_deg": float(max(float(row.get("cleanup_max_deg", 0.0)) for row in rows)),
    }


def evaluate(
    output: str | os.PathLike,
    asf: str | os.PathLike,
    sources: Sequence[str | os.PathLike],
    *,
    path: str | os.PathLike | None = None,
    fps: float | None = None,
    follow: str | None = None,
) -> dict[str, Any]:
    """Metrics of ``output`` and of every source (all AMC on ``asf``) and the output/source ratios.

    ``ratios``: against the largest value over the sources (the worst clip); ``ratios_median``:
    against the median source clip (real mocap is the bar, not its worst clip). ``follow`` (a
    ``--follow`` path) adds how the output's root follows it (``ground_path.follow_metrics``).
    ``fps``: default the output's ``# fps:`` comment (mgpipe writes one), else 120.
    """
    from ..core.checks import check_positive
    from ..io.amc import amc_fps

    skel = load_skeleton(asf)
    if fps is None:
        fps = amc_fps(parse_amc(output, skel).header) or 120.0
    fps = check_positive(fps, "fps")
    rig = Rig.from_skeleton(skel)
    mpu = skel.meters_per_unit

    labels: dict[str, np.ndarray] = {}  # source clip name → its contact labels
    target = None
    if follow is not None:  # a bad path fails before any work
        from ..synth.ground_path import load_path

        target = load_path(follow)
    roots: list[np.ndarray] = []  # (F, 2) root on the ground, metres: sources, then output
    kept: list[tuple[str, np.ndarray]] = []  # (name, positions): sources, then output

    def figures(
        positions: np.ndarray, root_local: np.ndarray, name: str, lab: np.ndarray | None = None
    ) -> dict[str, float]:
        roots.append(positions[:, 0, ::2] * mpu)
        kept.append((name, positions))
        facing = root_facing(root_global(root_local, rig.axes[0]))
        m = motion_metrics(positions, rig.names, fps, mpu, facing, rig.feet)
        if lab is None:
            lab = labels[name] = clip_contacts(
                positions, rig.names, rig.parents, fps, mpu, feet=rig.feet
            )
        m["skating_planted"], m["skating_planted_p95"] = planted_skating(
            positions, lab, rig.names, rig.parents, fps, mpu, rig.feet
        )
        return m

    def one(p: str | os.PathLike, lab: np.ndarray | None = None) -> dict[str, float]:
        root_t, local = motion_to_pose(skel, parse_amc(p, skel), rig)
        pos = forward_kinematics(rig, root_t, local, rotations=False)[0]
        return figures(pos, local[:, 0], Path(p).stem, lab)

    report: dict[str, Any] = {
        "units": {
            "root_step_max": "m/frame",
            "accel_max": "m/s^2",
            "accel_p999": "m/s^2",
            "skating": "m/s",
            "skating_p95": "m/s",
            "turn_left_deg": "deg",
            "turn_right_deg": "deg",
            "skating_planted": "m/s",
            "skating_planted_p95": "m/s",
        },
        "fps": fps,
        "meters_per_unit": mpu,
        "contact_rule": f"{'/'.join(rig.feet or ('(no feet)',))} end height <= "
        f"{LOW_PERCENTILE:g}th "
        f"percentile + {CONTACT_MARGIN_M} m and |v_y| <= "
        f"{CONTACT_VSPEED_MPS} m/s",
        "contact_rule_planted": DEFAULT_RULE.describe(),
    }
    report["sources"] = []
    for s in sources:
        if Path(s).suffix.lower() in (".h5", ".hdf5"):
            for name, pos, root_local in stored_sources(s, skel):
                report["sources"].append({"name": name, **figures(pos, root_local, name)})
        else:
            report["sources"].append({"name": Path(s).name, **one(s)})
    rows = None
    if path is not None:
        from ..io.pathtable import check_path_rows, read_path

        n_out = parse_amc(output, skel).n_frames
        rows = read_path(path, n_frames=n_out)
    out_labels = None
    stored = any(Path(s).suffix.lower() in (".h5", ".hdf5") for s in sources)
    if rows is not None and (stored or all(r["clip"] in labels for r in rows)):
        # a clip or segments file names every clip the walk can use: a name it lacks is an error,
        # as in render and viewer; AMC sources may be a subset, so there the output's own labels
        # stand in
        check_path_rows(rows, path, clip_frames={k: len(v) for k, v in labels.items()})
        out_labels = path_contacts(rows, labels, n_out, fps)
        report["contact_labels_output"] = "from the sources through path.tsv"
    else:
        report["contact_labels_output"] = "from the output's own positions"
    out = one(output, out_labels)
    if rows is not None:
        out.update(path_metrics(rows))
    report["output"] = {"name": Path(output).name, **out}
    report["standard"] = standard_metrics(
        kept[-1][1], kept[:-1], rig.names, rig.parents, fps, mpu, rig.feet
    )
    if report["sources"]:
        report["turn_balance"] = {
            "output_left_deg": out["turn_left_deg"],
            "output_right_deg": out["turn_right_deg"],
            "sources_left_deg": sum(r["turn_left_deg"] for r in report["sources"]),
            "sources_right_deg": sum(r["turn_right_deg"] for r in report["sources"]),
        }
        ratios, median = {}, {}
        for k in RATIO_KEYS:
            vals = [s[k] for s in report["sources"] if np.isfinite(s[k])]
            ref = max(vals) if vals else float("nan")
            mid = float(np.median(vals)) if vals else float("nan")
            ratios[k] = out[k] / ref if ref > 0 else float("nan")
            median[k] = out[k] / mid if mid > 0 else float("nan")
        report["ratios"] = ratios
        report["ratios_median"] = median
    if target is not None:
        from ..synth.corners import corner_metrics
        from ..synth.ground_path import follow_metrics, median_speed
        from ..synth.turning import turning_table

        speed = median_speed(roots[:-1], fps) if len(roots) > 1 else None
        report["follow"] = follow_metrics(target, roots[-1], fps, speed)
        if speed is not None and np.isfinite(speed):
            table = turning_table(roots[:-1], None, fps)
            report["follow"]["corners"] = corner_metrics(target, roots[-1], fps, speed, table)
            report["follow"]["turning_table"] = table.rows()
    return report


RATIO_KEYS = ("root_step_max", "accel_max", "accel_p999", "skating", "skating_planted")


def path_contacts(
    rows: Sequence[dict[str, Any]],
    clip_labels: dict[str, np.ndarray],
    n_frames: int,
    fps: float = 120.0,
) -> np.ndarray:
    """(n_frames, 2, 2) labels of a synthesised motion from its ``path.tsv`` rows and its source
    clips' labels (clip name → (F, 2, 2)), by ``contacts.walk_contacts``: a row also lends the
    frames its segment gave up to the next row's blend (``blend`` column, when present)."""
    names = sorted(clip_labels)
    offset = dict(zip(names, np.cumsum([0] + [len(clip_labels[c]) for c in names])))
    cat = np.concatenate([clip_labels[c] for c in names])
    nxt = [int(r.get("blend", 0)) for r in rows[1:]] + [0]
    start = np.array([offset[r["clip"]] + int(r["source_start"]) for r in rows], dtype=np.int64)
    size = np.array([int(r["output_stop"]) - int(r["output_start"]) + b for r, b in zip(rows, nxt)])
    ends = np.array([offset[r["clip"]] + len(clip_labels[r["clip"]]) for r in rows])
    stop = np.minimum(start + size, ends)
    o = np.array([int(r["output_start"]) for r in rows], dtype=np.int64)
    return walk_contacts(cat, start, stop, o, n_frames, fps)


def stored_sources(
    path: str | os.PathLike, skel: Skeleton
) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """(name, positions (F,J,3), root local rotations (F,4)) of each clip in a clip or segments
    HDF5 (a segments file: every clip the graph was built from, retargeted and mirrored ones
    included), checked to be on ``skel``."""
    from ..graph.segments import SEGMENTS_FORMAT, read_segments
    from ..io.h5 import open_any_h5
    from ..io.store import read_clip

    with open_any_h5(path) as h5:  # refuses what reads another file, whatever the format
        fmt = f"mgpipe-{h5.kind}"
    if fmt == SEGMENTS_FORMAT:
        seg = read_segments(path)
        found, rows = seg.skeleton_sha256, seg.clip_offset
        out = [
            (n, seg.positions[a:b], seg.local_rotations[a:b, 0])
            for n, a, b in zip(seg.clip_names, rows[:-1].tolist(), rows[1:].tolist())
        ]
    else:
        clip = read_clip(path)
        found = clip.skeleton_sha256
        out = [(clip.name, clip.positions, clip.local_rotations[:, 0])]
    if found != skel.sha256:
        raise InputError(
            path, None, f"expected clips on {Path(skel.path).name}", "found another skeleton"
        )
    return out


_COLUMNS = [
    ("frames", "frames", "{:d}"),
    ("root_step_max", "step mm/f", "{:.2f}"),
    ("accel_max", "acc max", "{:.0f}"),
    ("accel_p999", "acc p99.9", "{:.0f}"),
    ("skating", "skate m/s", "{:.3f}"),
    ("skating_p95", "skate p95", "{:.3f}"),
    ("skating_planted", "planted", "{:.3f}"),
    ("contact_fraction", "contact", "{:.2f}"),
    ("turn_left_deg", "left °", "{:.0f}"),
    ("turn_right_deg", "right °", "{:.0f}"),
    ("clips_visited", "clips", "{:d}"),
    ("subjects_visited", "subjects", "{:d}"),
    ("nodes_visited", "nodes", "{:d}"),
]


def format_report(report: dict[str, Any]) -> str:
    """A plain-text table: output, sources, then output / worst-source and output / median-source
    ratios."""
    rows = [report["output"]] + list(report["sources"])
    names = [row["name"] for row in rows] + ["output/worst source"]
    width = max(len(n) for n in names) + 2
    head = "motion".ljust(width) + "".join(f"{heading:>11}" for _, heading, _ in _COLUMNS)
    headline = format_standard(report.get("standard", {}))
    lines = [headline, "", "diagnostics (skating_planted: our contact labels, the cleanup's rule)"]
    lines = (lines if headline else []) + [head]
    for row in rows:
        cells = []
        for key, _, fmt in _COLUMNS:
            value = row.get(key)
            if not _finite(value):
                cells.append(f"{'-':>11}")
            else:
                value = value * 1000 if key == "root_step_max" else value
                cells.append(f"{number_text(fmt, int(value) if fmt == '{:d}' else value):>11}")
        lines.append(row["name"].ljust(width) + "".join(cells))
    for ratios, label in (("ratios", "output/worst source"), ("ratios_median", "output/median")):
        if ratios in report:
            cells = [
                f"{number_text('{:.2f}', value):>11}" if _finite(value) else f"{'':>11}"
                for value in (report[ratios].get(key) for key, _, _ in _COLUMNS)
            ]
            lines.append(label.ljust(width) + "".join(cells))
    if "turn_balance" in report:
        t = report["turn_balance"]
        lines.append(
            f"turns (heading change, deg): sources left {t['sources_left_deg']:.0f} / right "
            f"{t['sources_right_deg']:.0f}; output left {t['output_left_deg']:.0f} / right "
            f"{t['output_right_deg']:.0f}"
        )
    if "follow" in report:
        f = report["follow"]
        ratio = f.get("progress_ratio")
        lines.append(
            f"path: deviation mean {f['deviation_mean_m']:.3f} m, p95 {f['deviation_p95_m']:.3f} "
            f"m, max {f['deviation_max_m']:.3f} m; progress {f['progress_m']:.1f} of "
            f"{f['path_length_m']:.1f} m in {f['seconds']:.1f} s"
            + (f" ({ratio:.2f} × the sources' median speed)" if ratio is not None else "")
        )
        from ..synth.corners import corner_lines

        lines.extend(corner_lines(f.get("corners", [])))
    lines.append(
        f"units: root step mm/frame, acceleration m/s² (|Δ²p|·fps², fps={report['fps']:g}), "
        "skating m/s; contact: " + report["contact_rule"]
    )
    return "\n".join(lines)


def _finite(value: Any) -> bool:
    """A figure to print: not missing (None in a metrics.json read back) and not NaN."""
    return value is not None and bool(np.isfinite(value))


def _plain(v: Any) -> Any:
    """JSON-safe: NaN (a figure that does not apply) becomes null."""
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, float) and not np.isfinite(v):
        return None
    return v


def write_json(path: str | os.PathLike, report: dict[str, Any]) -> None:
    write_text(path, json.dumps(_plain(report), indent=2, sort_keys=True, allow_nan=False) + "\n")
