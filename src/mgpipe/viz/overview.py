"""``mgpipe overview``: one small HTML page with the motion playing and the run's figures as
tables, for Snakemake's single-file report.

The report shows HTML inline but as a data URL, and Chromium drops data URLs over 2 MB: the
plotly viewer (5 MB) and the GIF (3 MB) arrive blank or as downloads. This page stays far under
that: the skeleton is drawn on a canvas by twenty lines of JavaScript from joint positions at
``fps_view`` frames per second, in centimetres as int16 (an hour would still be 40 MB, so the
length is capped at ``MAX_SECONDS``), and the metrics and graph summary are HTML tables.
"""

from __future__ import annotations

import base64
import html
import json
import os
from typing import Any

import numpy as np

from ..evaluate.metrics import format_report
from ..io.atomic import write_text
from .render.camera import body_sides
from .viewer.data import SIDE_COLORS
from .viewer.motion import load_motion

#: Seconds of motion the page holds (from the start): 2 minutes at 30 fps and 31 joints is
#: 1.3 MB of base64, under the 2 MB a data URL may have once the report encodes it again.
MAX_SECONDS = 60.0
#: The page's own size limit (bytes): the report embeds it as a data URL.
MAX_BYTES = 1_400_000

_PAGE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{title}</title>
<style>
body {{ font: 14px/1.4 system-ui, sans-serif; margin: 1em; color: #222; }}
canvas {{ background: #f6f6f2; border: 1px solid #ccc; display: block; }}
table {{ border-collapse: collapse; margin: 0.5em 0 1em; }}
td, th {{ border: 1px solid #ccc; padding: 2px 8px; text-align: right; }}
th {{ background: #eee; }} td:first-child, th:first-child {{ text-align: left; }}
pre {{ font-size: 12px; background: #f6f6f2; padding: 0.5em; overflow-x: auto; }}
.legend span {{ display: inline-block; width: 1em; height: 0.6em; margin: 0 0.3em 0 1em; }}
</style></head><body>
<h2>{title}</h2>
<p>{caption}</p>
<canvas id="stage" width="720" height="405"></canvas>
<p><button id="play">pause</button> <span id="clock"></span>
<span class="legend"><span style="background:#1f77b4"></span>left
<span style="background:#d62728"></span>right<span style="background:#555"></span>centre</span>
</p>
<h3>Graph</h3>
{graph}
<h3>Metrics</h3>
{metrics}
<script id="motion" type="application/json">{data}</script>
<script>
const D = JSON.parse(document.getElementById("motion").textContent);
const raw = Uint8Array.from(atob(D.positions), c => c.charCodeAt(0));
const P = new Int16Array(raw.buffer), J = D.parents.length, F = P.length / (3 * J);
const cv = document.getElementById("stage"), g = cv.getContext("2d");
let f = 0, playing = true, last = null;
function draw() {{
  const o = f * J * 3, rx = P[o], rz = P[o + 2], s = cv.height / 250;
  const X = i => cv.width / 2 + (P[i] - rx + 0.35 * (P[i + 2] - rz)) * s;  // oblique side view
  const Y = i => cv.height - 20 - P[i + 1] * s;
  g.clearRect(0, 0, cv.width, cv.height);
  g.strokeStyle = "#ddd"; g.lineWidth = 1;
  for (let x = -1000; x <= 1000; x += 100) {{
    const u = cv.width / 2 + (x - rx % 100) * s; g.beginPath();
    g.moveTo(u, cv.height - 20); g.lineTo(u, cv.height - 25); g.stroke();
  }}
  g.lineWidth = 3;
  for (let j = 0; j < J; j++) {{
    const p = D.parents[j]; if (p < 0) continue;
    const a = o + 3 * j, b = o + 3 * p;
    g.strokeStyle = D.colours[D.side[j]];
    g.beginPath();
    g.moveTo(X(b), Y(b)); g.lineTo(X(a), Y(a));
    g.stroke();
  }}
  document.getElementById("clock").textContent =
    (f / D.fps).toFixed(1) + " / " + (F / D.fps).toFixed(1) + " s";
  document.body.dataset.frame = f;
}}
function tick(t) {{
  if (playing) {{
    if (last !== null) f = (f + Math.round((t - last) * D.fps / 1000)) % F;
    if (last === null || Math.round((t - last) * D.fps / 1000) > 0) last = t;
    draw();
  }}
  requestAnimationFrame(tick);
}}
document.getElementById("play").onclick = e => {{
  playing = !playing; last = null; e.target.textContent = playing ? "pause" : "play";
}};
draw(); requestAnimationFrame(tick);
</script></body></html>
"""


def _table(rows: list[tuple[str, str]], head: tuple[str, str] = ("", "")) -> str:
    cells = "".join(f"<tr><td>{html.escape(k)}</td><td>{html.escape(v)}</td></tr>" for k, v in rows)
    return f"<table><tr><th>{head[0]}</th><th>{head[1]}</th></tr>{cells}</table>"


def _value(v: Any) -> str:
    if isinstance(v, bool) or v is None:
        return {True: "yes", False: "no", None: "-"}[v]
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def graph_table(summary: dict[str, Any]) -> str:
    """graph.json's scalar entries as a two-column table."""
    rows = [
        (k.replace("_", " "), _value(v))
        for k, v in summary.items()
        if not isinstance(v, (dict, list))
    ]
    return _table(rows, ("graph.json", "value"))


def metrics_table(report: dict[str, Any]) -> str:
    """metrics.json as the plain-text table ``mgpipe metrics`` prints (aligned columns)."""
    return f"<pre>{html.escape(format_report(report))}</pre>"


def write_overview(
    out: str | os.PathLike,
    segments: str | os.PathLike,
    amc: str | os.PathLike,
    path: str | os.PathLike,
    metrics: str | os.PathLike,
    graph_summary: str | os.PathLike,
    title: str = "",
    fps_view: float = 30.0,
) -> dict[str, Any]:
    """Write the page; return what it holds (frames, bytes)."""
    m = load_motion(segments, amc, path, title)
    step = max(1, int(round(m.fps / fps_view)))
    keep = min(m.positions.shape[0], int(MAX_SECONDS * m.fps))
    pos = np.round(m.positions[:keep:step] * 100.0)
    pos = np.clip(pos, -32767, 32767).astype("<i2")
    with open(metrics, encoding="utf-8") as fh:
        report = json.load(fh)
    with open(graph_summary, encoding="utf-8") as fh:
        summary = json.load(fh)
    data = {
        "fps": m.fps / step,
        "parents": [int(p) for p in m.parents],
        "side": body_sides(m.joint_names).tolist(),
        "colours": list(SIDE_COLORS),
        "positions": base64.b64encode(pos.tobytes()).decode("ascii"),
    }
    shown = pos.shape[0] * step / m.fps
    caption = (
        f"{html.escape(m.title)}: the first {shown:.1f} s of the motion ({m.positions.shape[0]} "
        f"frames at {m.fps:g} fps in all), seen from the side as the root walks; "
        f"{pos.shape[0]} frames at {m.fps / step:g} fps."
    )
    page = _PAGE.format(
        title=html.escape(m.title),
        caption=caption,
        graph=graph_table(summary),
        metrics=metrics_table(report),
        data=json.dumps(data).replace("</", "<\\/"),
    )
    size = len(page.encode("utf-8"))
    if size > MAX_BYTES:  # cannot happen within MAX_SECONDS with a CMU skeleton
        raise ValueError(f"overview page of {size} bytes, over {MAX_BYTES}")
    write_text(out, page)
    return {"frames": int(pos.shape[0]), "bytes": size, "seconds": shown}
