"""A parameter study's summary: one row per grid point (summary.tsv), the main curves
(summary.png).

Run by rule study_summary (workflow/scripts/study_summary.py); everything it needs arrives
through ``snakemake.input``/``params`` (never the config), so a changed grid reruns it and
nothing else.
"""

from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path
from typing import Any

from ..io.atomic import atomic_path, write_text
from .studies import COLUMNS as PARAMS

# column → (where it comes from, key, format)
COLUMNS: dict[str, tuple[str, str, str]] = {
    "threshold_used": ("graph", "threshold", "{:.4g}"),
    "nodes": ("graph", "nodes", "{:d}"),
    "transitions": ("graph", "transitions", "{:d}"),
    "scc_fraction": ("graph", "scc_fraction", "{:.4f}"),
    "transitions_per_min": ("derived", "", "{:.2f}"),
    "accel_max": ("output", "accel_max", "{:.1f}"),
    "accel_p999": ("output", "accel_p999", "{:.1f}"),
    "skating": ("output", "skating", "{:.4f}"),
    "skating_planted": ("output", "skating_planted", "{:.4f}"),
    "root_step_max": ("output", "root_step_max", "{:.4f}"),
    "clips_visited": ("output", "clips_visited", "{:d}"),
    "nodes_visited": ("output", "nodes_visited", "{:d}"),
    "blend_share": ("derived", "", "{:.3f}"),
    # the same figures for the source clips (worst clip): what "smooth" means for this data
    "source_accel_max": ("sources", "accel_max", "{:.1f}"),
    "source_accel_p999": ("sources", "accel_p999", "{:.1f}"),
    "source_skating": ("sources", "skating", "{:.4f}"),
    "source_skating_planted": ("sources", "skating_planted", "{:.4f}"),
}
REFERENCE = {
    "accel_p999": "source_accel_p999",
    "accel_max": "source_accel_max",
    "skating": "source_skating",
    "skating_planted": "source_skating_planted",
}
PLOTTED = [
    "nodes",
    "transitions",
    "scc_fraction",
    "transitions_per_min",
    "accel_p999",
    "accel_max",
    "skating",
    "nodes_visited",
]
LABELS = {
    "nodes": "graph nodes",
    "transitions": "graph transitions (edges)",
    "scc_fraction": "fraction of nodes in largest SCC",
    "transitions_per_min": "blended transitions per minute of output",
    "accel_p999": "joint acceleration p99.9 (m/s²)",
    "accel_max": "joint acceleration max (m/s²)",
    "skating": "foot skating (m/s)",
    "nodes_visited": "distinct nodes visited",
}


def summarise(
    points: list[dict[str, Any]], metrics: list[str], graphs: list[str]
) -> list[dict[str, Any]]:
    """One row per point: its parameters, graph size and connectivity, quality and diversity."""
    rows = []
    for point, mpath, gpath in zip(points, metrics, graphs):
        m = json.loads(Path(mpath).read_text())
        g = json.loads(Path(gpath).read_text())
        out = m["output"]
        row: dict[str, Any] = {p: point[p] for p in PARAMS}
        for col, (src, key, _) in COLUMNS.items():
            if src == "graph":
                row[col] = g[key]
            elif src == "output":
                row[col] = out[key]
            elif src == "sources":
                row[col] = max(src_clip[key] for src_clip in m["sources"])
        row["transitions_per_min"] = out["transitions"] / (out["seconds"] / 60.0)
        # blended output frames per output frame (over 1 once blends overlap: Nb > L − Nb)
        row["blend_share"] = out["transitions"] * int(point["segment_blend"]) / out["frames"]
        rows.append(row)
    return rows


def _fmt(col: str, value: Any) -> str:
    if col in COLUMNS:
        fmt = COLUMNS[col][2]
        return fmt.format(int(value)) if fmt == "{:d}" else fmt.format(float(value))
    return str(value)


def write_table(path: str, rows: list[dict[str, Any]]) -> None:
    cols = PARAMS + list(COLUMNS)
    lines = ["\t".join(cols)] + ["\t".join(_fmt(c, r[c]) for c in cols) for r in rows]
    write_text(path, "\n".join(lines) + "\n")


def sort_key(v: Any) -> tuple[int, float, str]:
    """Grid values in order: numbers by value, then anything else by name."""
    try:
        return (0, float(v), "")
    except (TypeError, ValueError):
        return (1, 0.0, str(v))


def group_rows(
    rows: list[dict[str, Any]], x_param: str, series: list[str]
) -> tuple[list[Any], bool, list[tuple[tuple, list[dict[str, Any]]]]]:
    """(the x values in order, whether they are all numbers, the rows per series key in order):
    what a summary plot draws, one line per combination of the ``series`` parameters."""
    xs = sorted({r[x_param] for r in rows}, key=sort_key)
    groups: dict[tuple, list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        groups[tuple(r[p] for p in series)].append(r)
    ordered = sorted(groups.items(), key=lambda kv: [sort_key(v) for v in kv[0]])
    return xs, all(sort_key(x)[0] == 0 for x in xs), ordered


def plot(path: str, rows: list[dict[str, Any]], varied: list[str], title: str) -> None:
    """Each plotted column against the first varied parameter (seeds pooled: mean, min–max bars)."""
    from matplotlib.figure import Figure

    axes_params = [p for p in varied if p != "synthesis_seed"] or ["synthesis_seed"]
    x_param, series_params = axes_params[0], axes_params[1:]
    xs, numeric_x, groups = group_rows(rows, x_param, series_params)
    fig = Figure(figsize=(16, 7.5), layout="constrained")
    axes = fig.subplots(2, 4)
    for ax, col in zip(axes.ravel(), PLOTTED):
        for key, members in groups:
            px, mean, lo, hi = [], [], [], []
            for i, x in enumerate(xs):
                vals = [float(r[col]) for r in members if r[x_param] == x]
                if not vals:
                    continue
                px.append(float(x) if numeric_x else i)
                mean.append(sum(vals) / len(vals))
                # max(0, …): the mean of equal values can round past them by an ulp
                lo.append(max(0.0, mean[-1] - min(vals)))
                hi.append(max(0.0, max(vals) - mean[-1]))
            label = ", ".join(f"{p}={v}" for p, v in zip(series_params, key)) or None
            ax.errorbar(px, mean, yerr=[lo, hi], marker="o", capsize=3, label=label)
        if col in REFERENCE:
            ref = max(float(r[REFERENCE[col]]) for r in rows)
            ax.axhline(ref, color="0.4", linestyle="--", linewidth=1, label="worst source clip")
        ax.set_title(LABELS[col], fontsize=10)
        ax.set_xlabel(x_param)
        if not numeric_x:
            ax.set_xticks(range(len(xs)), [str(x) for x in xs])
        ax.grid(alpha=0.3)
    if series_params:
        axes.ravel()[0].legend(fontsize=8)
    axes.ravel()[PLOTTED.index("accel_p999")].legend(fontsize=8)
    fig.suptitle(title)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=90)


def main(snakemake: Any) -> None:
    """Entry point for Snakemake's ``script:`` (its ``snakemake`` object)."""
    p = snakemake.params
    rows = summarise(p.points, list(snakemake.input.metrics), list(snakemake.input.graphs))
    write_table(snakemake.output.table, rows)
    plot(
        snakemake.output.plot,
        rows,
        p.varied,
        f"study {snakemake.wildcards.study} on {p.dataset}: {len(rows)} points",
    )
    print(f"{len(rows)} points → {snakemake.output.table}, {snakemake.output.plot}")


def graph_warnings(names: list[str], results: str = "results") -> list[str]:
    """``ds: warning`` for every dataset whose ``results/{ds}/graph.json`` carries warnings (a
    graph keeping < 90 % of its segments, walks blending > 50 %): the batch's closing summary,
    so a degenerate graph among many datasets is named at the end of the run, not only in its
    log (docs/workflow.md)."""
    out = []
    for ds in names:
        path = Path(results) / ds / "graph.json"
        if path.is_file():
            out += [f"{ds}: {w}" for w in json.loads(path.read_text()).get("warnings", [])]
    return out
