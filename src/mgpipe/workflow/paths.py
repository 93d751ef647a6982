"""Path following in the workflow (docs/follow.md): the config's ``paths:``, ``follow:`` and
``path_studies:``, checked at parse time, and a path study's summary table and plot.

A path study is a grid over the graph's and the search's parameters and the path itself; its
point directories nest the parameters in pipeline order (segments, graph, then the motion), so
points that differ only in the path or the search share the segments, distances and graph.
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Container, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..core.errors import InputError
from ..io.atomic import atomic_path, write_text
from ..synth.ground_path import path_from_spec
from .summary import group_rows

#: Grid parameter → its column (and path part), in pipeline order.
PATH_STUDY_PARAMS = {
    "segment.length": "segment_length",
    "segment.blend": "segment_blend",
    "graph.threshold": "graph_threshold",
    "path": "path",
    "path.size": "path_size",
    "follow.horizon": "follow_horizon",
    "follow.commit": "follow_commit",
    "follow.transition_cost": "follow_transition_cost",
}
COLUMNS = list(PATH_STUDY_PARAMS.values())
_LEVELS = [f"{col}~{{{col}}}" for col in COLUMNS]
PATH_STAGE_DIRS = {
    "segments": "/".join(_LEVELS[:2]),
    "graph": "/".join(_LEVELS[:3]),
    "motion": "/".join(_LEVELS),
}


def path_spec(paths: Mapping[str, Any], name: str, size: Any = None) -> tuple[str, int | None]:
    """The ``--follow`` JSON of configured path ``name`` (its ``size`` replaced when given; a
    study's ``path_size`` of ``default`` keeps it) and its frame cap (None: until it is done)."""
    spec = dict(paths[name])
    frames = spec.pop("frames", None)
    if size not in (None, "default"):
        spec["size"] = float(size)
    return json.dumps(spec, sort_keys=True, separators=(",", ":")), frames


def write_follow_file(out: str, spec: str, log: str | None = None) -> None:
    """The ``--follow`` JSON of a path as a file: jobs read the path from it, so a polyline of
    any size passes (inline, a long one is refused as a file name or by the kernel's limit on
    one argument)."""
    write_text(out, spec + "\n")
    if log is not None:
        write_text(log, f"wrote {out} ({len(spec) + 1} bytes)\n")


def check_paths(config: Mapping[str, Any]) -> None:
    """Every configured path must be a valid spec (the same check as ``--follow``)."""
    for name in config.get("paths", {}):
        spec, _ = path_spec(config["paths"], name)
        path_from_spec(json.loads(spec), f"config paths.{name}")


@dataclass(frozen=True)
class PathStudy:
    dataset: str
    points: Any  # snakemake.utils.Paramspace over COLUMNS
    varied: list[str]


def _default(config: Mapping[str, Any], dotted: str) -> Any:
    if dotted == "path.size":
        return "default"
    if dotted == "path":
        raise KeyError(dotted)
    section, key = dotted.split(".")
    return config[section][key]


def load_path_studies(config: Mapping[str, Any], datasets: Container[str]) -> dict[str, PathStudy]:
    """Study name → its dataset and the Paramspace of its points (``path`` must be in the grid)."""
    import pandas as pd
    from snakemake.utils import Paramspace

    out = {}
    for name, spec in config.get("path_studies", {}).items():
        where = f"config path_studies.{name}"
        if spec["dataset"] not in datasets:
            raise InputError(where, None, f"dataset '{spec['dataset']}' is not defined")
        unknown = [p for p in spec["grid"].get("path", []) if p not in config.get("paths", {})]
        if "path" not in spec["grid"] or unknown:
            raise InputError(
                where,
                None,
                "expected grid.path: names from the config's paths: "
                f"({', '.join(config.get('paths', {})) or 'none defined'})",
                f"found {unknown or 'no grid.path'}",
            )
        grid = {p: spec["grid"].get(p) or [_default(config, p)] for p in PATH_STUDY_PARAMS}
        rows = [dict(zip(COLUMNS, values)) for values in itertools.product(*grid.values())]
        for row in rows:
            if row["segment_blend"] > row["segment_length"]:
                raise InputError(
                    where,
                    None,
                    f"segment.blend (Nb={row['segment_blend']}) must not exceed segment.length "
                    f"(L={row['segment_length']})",
                )
            if row["path_size"] != "default":
                if "shape" not in config["paths"][row["path"]]:
                    raise InputError(
                        where,
                        None,
                        "expected grid path.size only with shapes",
                        f"found path '{row['path']}', a polyline",
                    )
                path_from_spec(
                    json.loads(path_spec(config["paths"], row["path"], row["path_size"])[0]), where
                )
        space = Paramspace(pd.DataFrame(rows, columns=COLUMNS, dtype=object))
        if space.wildcard_pattern != PATH_STAGE_DIRS["motion"]:
            raise AssertionError(f"Paramspace layout changed: {space.wildcard_pattern}")
        out[name] = PathStudy(spec["dataset"], space, [PATH_STUDY_PARAMS[p] for p in spec["grid"]])
    return out


# --------------------------------------------------------------------------------------------
# summary

#: column → (key in metrics.json's "follow" / "ratios" / derived, format)
SUMMARY = {
    "deviation_mean_m": ("follow", "{:.4f}"),
    "deviation_p95_m": ("follow", "{:.4f}"),
    "deviation_max_m": ("follow", "{:.4f}"),
    "progress_m": ("follow", "{:.2f}"),
    "path_length_m": ("follow", "{:.2f}"),
    "progress_ratio": ("follow", "{:.3f}"),
    "seconds": ("follow", "{:.2f}"),
    "transitions_per_min": ("derived", "{:.2f}"),
    "accel_p999_ratio": ("ratios", "{:.3f}"),
    "root_step_ratio": ("ratios", "{:.3f}"),
    "skating_ratio": ("ratios", "{:.3f}"),
    "compute_s": ("benchmark", "{:.2f}"),
    "compute_per_motion_s": ("derived", "{:.4f}"),
}
RATIO_KEYS = {
    "accel_p999_ratio": "accel_p999",
    "root_step_ratio": "root_step_max",
    "skating_ratio": "skating",
}
PLOTTED = {
    "deviation_mean_m": ("deviation from the path: mean (m)", None),
    "deviation_p95_m": ("deviation: 95th percentile (m)", None),
    "progress_ratio": ("progress / (sources' median speed × time)", 0.9),
    "transitions_per_min": ("blended transitions per minute", None),
    "accel_p999_ratio": ("joint acceleration p99.9 / worst source", 1.2),
    "skating_ratio": ("foot skating / worst source", 1.0),
    "root_step_ratio": ("root step max / worst source", 1.2),
    "compute_per_motion_s": ("follow job wall s per s of motion (load!)", 0.1),
}


def _benchmark_seconds(path: str) -> float:
    """Wall seconds from a Snakemake benchmark TSV (column ``s``)."""
    lines = Path(path).read_text(encoding="utf-8").splitlines()
    head = lines[0].split("\t")
    return float(lines[1].split("\t")[head.index("s")])


def summarise(
    points: list[dict[str, Any]], metrics: list[str], benchmarks: list[str]
) -> list[dict[str, Any]]:
    """One row per point: its parameters, how it follows, its seams and its compute time."""
    rows = []
    for point, mpath, bpath in zip(points, metrics, benchmarks):
        m = json.loads(Path(mpath).read_text(encoding="utf-8"))
        f, out = m["follow"], m["output"]
        row: dict[str, Any] = {c: point[c] for c in COLUMNS}
        for col, (src, _) in SUMMARY.items():
            if src == "follow":
                row[col] = f.get(col)
            elif src == "ratios":
                row[col] = m.get("ratios", {}).get(RATIO_KEYS[col])
        row["transitions_per_min"] = out["transitions"] / (out["seconds"] / 60.0)
        row["compute_s"] = _benchmark_seconds(bpath)
        row["compute_per_motion_s"] = row["compute_s"] / f["seconds"]
        rows.append(row)
    return rows


def _fmt(col: str, value: Any) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "nan"
    if col in SUMMARY:
        return SUMMARY[col][1].format(float(value))
    return str(value)


def write_table(path: str, rows: list[dict[str, Any]]) -> None:
    cols = COLUMNS + list(SUMMARY)
    lines = ["\t".join(cols)] + ["\t".join(_fmt(c, r[c]) for c in cols) for r in rows]
    write_text(path, "\n".join(lines) + "\n")


def plot(path: str, rows: list[dict[str, Any]], varied: list[str], title: str) -> None:
    """Each plotted figure against the first varied parameter other than the path (one line per
    path and other varied value), with the issue's bar as a dashed line where there is one."""
    from matplotlib.figure import Figure

    others = [p for p in varied if p != "path"]
    x_param = others[0] if others else "path"
    series = [p for p in varied if p != x_param]
    xs, numeric_x, groups = group_rows(rows, x_param, series)
    fig = Figure(figsize=(16, 7.5), layout="constrained")
    axes = fig.subplots(2, 4)
    for ax, (col, (label, bar)) in zip(axes.ravel(), PLOTTED.items()):
        for key, members in groups:
            px, py = [], []
            for i, x in enumerate(xs):
                vals = [r[col] for r in members if r[x_param] == x and r[col] is not None]
                if vals:
                    px.append(float(x) if numeric_x else i)
                    py.append(sum(vals) / len(vals))
            name = ", ".join(f"{p}={v}" for p, v in zip(series, key)) or None
            ax.plot(px, py, marker="o", label=name)
        if bar is not None:
            ax.axhline(bar, color="0.4", linestyle="--", linewidth=1, label="bar")
        ax.set_title(label, fontsize=10)
        ax.set_xlabel(x_param)
        if not numeric_x:
            ax.set_xticks(range(len(xs)), [str(x) for x in xs])
        ax.grid(alpha=0.3)
    if series:
        axes.ravel()[0].legend(fontsize=8)
    fig.suptitle(title)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=90)


def main(snakemake: Any) -> None:
    """Entry point for Snakemake's ``script:`` (its ``snakemake`` object)."""
    p = snakemake.params
    rows = summarise(p.points, list(snakemake.input.metrics), list(p.benchmarks))
    write_table(snakemake.output.table, rows)
    plot(
        snakemake.output.plot,
        rows,
        p.varied,
        f"path study {snakemake.wildcards.pstudy} on {p.dataset}: {len(rows)} points",
    )
    print(f"{len(rows)} points → {snakemake.output.table}, {snakemake.output.plot}")
