"""The headline quality figures of ``mgpipe metrics``: the literature's feet and realism measures
(``feet``, ``realism``) for the output and for the sources, and their ratios (docs/design.md §6).

Sources are summarised twice: *median clip* (each clip scored alone: real capture of ordinary
quality is the bar) and *pooled* (all source frames at once; for realism, the half of the
clips against the other half, which is the Fréchet floor). A source clip's realism is scored
*held out*: its windows against the other clips' (precision), so the median clip says how an
unseen take of the same actor scores. Source clips are cut at capture glitches (``glitch_free``)
so one teleport does not set the sources' velocity spread.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from . import feet, realism

FOOT_KEYS = ("skating_ratio", "skate_mm", "penetrate_mm", "float_mm")
REALISM_KEYS = ("frechet_ratio", "precision", "recall")
MAX_ROOT_SPEED = 12.0  # m/s, faster than a sprint: a source step over it is a capture glitch
MAX_HELD_OUT_WINDOWS = 6000  # the held-out folds share one source × source distance matrix


def standard_metrics(
    output: np.ndarray | Sequence[np.ndarray],
    sources: Sequence[tuple[str, np.ndarray]],
    joint_names: Sequence[str],
    parents: np.ndarray,
    fps: float,
    meters_per_unit: float,
    foot_bones: Sequence[str] | None = feet.FEET,
) -> dict[str, Any]:
    """Figures of ``output`` (one motion, or several pooled: no window spans two) and of each
    source ((F, J, 3) positions in ASF units, all on one skeleton at ``fps``); empty without
    feet (``feet.foot_joints``) or sources."""
    fj = feet.foot_joints(joint_names, parents, foot_bones)
    body = realism.body_joints(joint_names, parents)
    if fj is None or body is None or not sources:
        return {}
    outs = [output] if isinstance(output, np.ndarray) else list(output)
    out = [feet.resample(p, fps, meters_per_unit) for p in outs]
    resampled = [feet.resample(p, fps, meters_per_unit) for _, p in sources]
    src = [glitch_free(p) for p in resampled]
    ground = feet.ground_height([q for pieces in src for q in pieces], fj)
    counts = [_pool([feet.foot_counts(q, fj, ground) for q in pieces]) for pieces in src]
    per_clip = [{"name": n, **c.figures()} for (n, _), c in zip(sources, counts)]
    report: dict[str, Any] = {
        "rate_fps": feet.RATE,
        "ground_m": ground,
        "source_glitches": int(sum(glitches(p).size for p in resampled)),
        "output": _pool([feet.foot_counts(p, fj, ground) for p in out]).figures(),
        "sources": per_clip,
        "sources_pooled": _pool(counts).figures(),
    }
    real = realism_figures(out, src, body, ground)
    report["realism"] = real.pop("details")
    report["output"].update(real.pop("output"))
    report["sources_pooled"].update(real.pop("pooled"))
    for row, p in zip(per_clip, real.pop("held_out")):
        row["precision"] = p
    report["sources_median"] = {
        k: _median([r[k] for r in per_clip]) for k in (*FOOT_KEYS, "contact_share", "precision")
    }
    report["ratios_median"] = {
        k: _ratio(report["output"][k], report["sources_median"][k]) for k in FOOT_KEYS
    }
    report["ratios_pooled"] = {
        k: _ratio(report["output"][k], report["sources_pooled"][k]) for k in FOOT_KEYS
    }
    return report


def glitch_free(p: np.ndarray, rate: float = feet.RATE) -> list[np.ndarray]:
    """A source motion (metres) cut where its root moves faster than ``MAX_ROOT_SPEED`` in one
    step (no pelvis does: a capture glitch, e.g. CMU 09_10's first frames at the origin), pieces
    of one frame dropped. The output is never cut: a jump there is a defect to be seen."""
    pieces = np.split(p, glitches(p, rate) + 1)
    return [q for q in pieces if len(q) > 1] or [p]


def glitches(p: np.ndarray, rate: float = feet.RATE) -> np.ndarray:
    """Frames k of a motion (metres) whose root step k → k+1 is faster than ``MAX_ROOT_SPEED``."""
    step = np.linalg.norm(np.diff(p[:, 0], axis=0), axis=-1) * rate
    return np.flatnonzero(step > MAX_ROOT_SPEED)


def _pool(counts: Sequence[feet.FootCounts]) -> feet.FootCounts:
    total = feet.FootCounts()
    for c in counts:
        total = total + c
    return total


def realism_figures(
    out: Sequence[np.ndarray],
    src: Sequence[Sequence[np.ndarray]],
    body: np.ndarray,
    ground: float,
) -> dict[str, Any]:
    """Fréchet ratio, precision and recall of the output motions; the half-vs-half floor and
    figures; each clip's held-out precision (20-fps metre positions; a clip: its pieces)."""
    feats = [[realism.frame_features(q, body, ground) for q in pieces] for pieces in src]
    scales = realism.group_scales([f for fs in feats for f in fs])

    def per_clip(stride: int) -> list[np.ndarray]:  # no window spans two pieces
        return [np.concatenate([realism.windows(f, scales, stride) for f in fs]) for fs in feats]

    dense = per_clip(1)  # Fréchet: every window
    sparse = per_clip(realism.STRIDE)  # k-NN manifolds: every STRIDE-th
    lengths = [sum(len(q) for q in pieces) for pieces in src]
    splits = [realism.halves(lengths, s) for s in range(realism.SPLITS)]
    if len(src) == 1:  # one clip: split it at its middle window
        dense, sparse = _split(dense[0]), _split(sparse[0])
        splits = [np.array([False, True])]
    all_dense, all_sparse = np.concatenate(dense), np.concatenate(sparse)
    basis = realism.Basis(all_sparse)  # the axes from every STRIDE-th window: as good, faster
    proj = [basis.project(w) for w in dense]
    pick = lambda ws, half, h: np.concatenate(  # noqa: E731
        [w for w, x in zip(ws, half) if x == h]
    )
    floors = [realism.frechet(pick(proj, h, False), pick(proj, h, True)) for h in splits]
    floor = float(np.median(floors))
    half = splits[0]
    out_f = [realism.frame_features(p, body, ground) for p in out]
    o_dense = np.concatenate([realism.windows(f, scales, stride=1) for f in out_f])
    o_sparse = np.concatenate([realism.windows(f, scales) for f in out_f])
    fd = realism.frechet(basis.project(o_dense), basis.project(all_dense))
    p, r = realism.precision_recall(all_sparse, o_sparse)
    pa, ra = realism.precision_recall(pick(sparse, half, True), pick(sparse, half, False))
    held = [float("nan")] * len(src)
    if len(sparse) == len(src) > 1 and len(all_sparse) <= MAX_HELD_OUT_WINDOWS:
        clip = np.repeat(np.arange(len(src)), [len(w) for w in sparse])
        held = realism.held_out_precision(all_sparse, clip).tolist()
    return {
        "output": {"frechet_ratio": _ratio(fd, floor), "precision": p, "recall": r},
        "pooled": {"frechet_ratio": 1.0, "precision": pa, "recall": ra},
        "held_out": held,
        "details": {
            "frechet": fd,
            "frechet_floor": floor,
            "dims": basis.dims,
            "explained": basis.explained,
            "windows_output": int(len(o_sparse)),
            "windows_sources": int(len(all_sparse)),
            "frechet_floors": floors,
            "windows_halves": [len(pick(sparse, half, h)) for h in (False, True)],
            "group_scales": scales,
        },
    }


def _split(w: np.ndarray) -> list[np.ndarray]:
    m = len(w) // 2
    return [w[:m], w[m:]]


def _median(values: Sequence[float]) -> float:
    v = [x for x in values if np.isfinite(x)]
    return float(np.median(v)) if v else float("nan")


def _ratio(a: float, b: float) -> float:
    return a / b if np.isfinite(a) and np.isfinite(b) and b > 0 else float("nan")


_ROWS = (("output", "output"), ("sources_median", "sources median"), ("sources_pooled", "pooled"))
_COLS = (
    ("skating_ratio", "skating", "{:.3f}"),
    ("skate_mm", "skate mm", "{:.1f}"),
    ("penetrate_mm", "penetr mm", "{:.1f}"),
    ("float_mm", "float mm", "{:.1f}"),
    ("frechet_ratio", "Fréchet", "{:.2f}"),
    ("precision", "precision", "{:.2f}"),
    ("recall", "recall", "{:.2f}"),
)


def number_text(fmt: str, value: Any) -> str:
    """``fmt`` of ``value``, never a negative zero (``-0``, ``-0.00``: a rounded tiny number)."""
    text = fmt.format(value)
    return text[1:] if text.startswith("-") and not text.strip("-0.") else text


def format_standard(rep: dict[str, Any]) -> str:
    """The headline block of the metrics report (empty without figures)."""
    if not rep:
        return ""

    def cell(v: Any, f: str) -> str:
        return f"{'-':>10}" if v is None or not np.isfinite(v) else f"{number_text(f, v):>10}"

    lines = ["motion".ljust(16) + "".join(f"{h:>10}" for _, h, _ in _COLS)]
    for key, label in _ROWS:
        lines.append(label.ljust(16) + "".join(cell(rep[key].get(k), f) for k, _, f in _COLS))
    ratios = rep["ratios_median"]
    lines.append(
        "output/median".ljust(16) + "".join(cell(ratios.get(k), "{:.2f}") for k, _, _ in _COLS)
    )
    d = rep["realism"]
    lines.append(
        f"20 fps, metres; ground {rep['ground_m']:.3f} m (5th percentile of the sources' lowest "
        "foot joint); skating: GMD ratio of frame pairs; skate/penetrate/float: PhysDiff on "
        f"joints; Fréchet {d['frechet']:.3g} / floor {d['frechet_floor']:.3g} (two halves of the "
        f"sources by clip; {d['dims']} components, {d['explained']:.0%} of the variance); "
        f"k = {realism.K} manifolds over {d['windows_output']} output and {d['windows_sources']} "
        "source windows of 0.5 s; sources median precision: each clip held out; capture "
        f"glitches cut in the sources: {rep.get('source_glitches', 0)}"
    )
    return "\n".join(lines)
