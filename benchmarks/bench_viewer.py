"""The HTML viewer: build time and size (20 s and 60 s walks; targets < 5 s, < 10 MB), and how it
plays in headless Chromium against the alternatives it was chosen over.

Run: python benchmarks/bench_viewer.py [--results results] [--gl3d-bundle plotly-gl3d.min.js]
       [--no-browser] [--seconds 5]

Inputs: results/walk/segments.h5 + results/walk.amc + path.tsv from a workflow run (--results),
else the real stages on the embedded data/walk in a temporary directory (L=30, Nb=10, seed 0; a
20 s and a 60 s walk). Variants, each on the 20 s walk at 30 embedded frames per second:

- ``player``  mgpipe.viz.viewer: plotly.js inlined, data once as JSON, the clock picks the frame.
- ``frames``  plotly's own animation: one plotly frame per embedded frame, play button + slider.
- ``gl3d``    the player with plotly's gl3d partial bundle (npm plotly.js-gl3d-dist-min, given by
  --gl3d-bundle; it has no bar trace, so the timeline's bars are left out).
- ``k3d``     k3d's standalone snapshot (time series of the skeleton), when k3d is installed.

Browser figures (Debian's chromium, software WebGL, 1280×800): load (s, cold then warm cache),
one frame's update (ms, mean over 12 jumps), and 5 s of playback: frames drawn and the motion's
speed against real time (1.0 = real speed; the player holds it by design and drops frames).
Software rendering on a shared 2-core machine is the worst case: compare the variants, measured
in the same browser one after the other, not the absolute numbers. Prints the load average.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

from common import best

from mgpipe.cli.main import main as mgpipe

REPO = Path(__file__).resolve().parents[1]
WALK = REPO / "data" / "walk"
sys.path.insert(0, str(REPO / "tests"))


def build_inputs(work: Path) -> dict[str, Path]:
    clips = []
    for amc in sorted(WALK.glob("*.amc")):
        out = work / "clips" / f"{amc.stem}.h5"
        assert mgpipe(["convert", str(WALK / "16.asf"), str(amc), "-o", str(out)]) == 0
        clips.append(str(out))
    seg, dist, graph = work / "segments.h5", work / "distances.h5", work / "graph.graphml"
    for argv in (
        ["segment", *clips, "-o", str(seg), "--length", "30", "--blend", "10"],
        ["distances", str(seg), "-o", str(dist), "--no-progress"],
        ["graph", str(dist), str(seg), "-o", str(graph)],
    ):
        assert mgpipe(argv) == 0, argv
    f = {"segments": seg}
    for name, n in (("20", 2400), ("60", 7200)):
        f[f"amc{name}"], f[f"path{name}"] = work / f"walk{name}.amc", work / f"path{name}.tsv"
        argv = ["synthesize", str(graph), str(seg), "-o", str(f[f"amc{name}"]), "--frames"]
        argv += [str(n), "--seed", "0", "--path", str(f[f"path{name}"])]
        assert mgpipe(argv) == 0
    return f


# --------------------------------------------------------------------------------------------
# the alternatives


def plotly_frames_page(m, fps_view: float = 30.0) -> str:
    """The same scene animated by plotly itself: a frame per embedded frame (figure trace and
    follow camera), an updatemenu play button and a slider, plotly's timing."""
    import numpy as np
    import plotly.io as pio

    from mgpipe.viz import viewer as v
    from mgpipe.viz.viewer import figures as vf

    data = v.viewer_data(m, fps_view)
    fig = v.scene_figure(data, m)
    bones = np.asarray(data["bones"]).reshape(-1, 2)
    q = np.asarray(data["positions"], dtype=float).reshape(len(data["frames"]), -1, 3) * 1e-4
    views = data["views"]
    frames, steps = [], []
    for k, f in enumerate(data["frames"]):
        x, y, z = vf._plotly_xyz(vf._figure_vertices(q[k], bones, data["head"]))
        c = [(q[k, 0, 2] - views["mid"][0]) * views["unit"], (q[k, 0, 0] - views["mid"][1])]
        c[1] *= views["unit"]
        cz = (views["follow_height"] - views["mid"][2]) * views["unit"]
        eye = views["follow_eye"]
        frames.append(
            dict(
                name=str(k),
                data=[dict(type="scatter3d", x=vf._none(x), y=vf._none(y), z=vf._none(z))],
                traces=[2],
                layout=dict(
                    scene=dict(
                        camera=dict(
                            center=dict(x=c[0], y=c[1], z=cz),
                            eye=dict(x=c[0] + eye[0], y=c[1] + eye[1], z=cz + eye[2]),
                        )
                    )
                ),
            )
        )
        steps.append(
            dict(method="animate", label=f"{f / m.fps:.2f}", args=[[str(k)], {"mode": "immediate"}])
        )
    dur = 1000.0 / data["fps_view"]
    play = dict(
        frame=dict(duration=dur, redraw=True), transition=dict(duration=0), fromcurrent=True
    )
    fig["layout"]["updatemenus"] = [
        dict(
            type="buttons",
            buttons=[
                dict(label="play", method="animate", args=[None, play]),
                dict(label="pause", method="animate", args=[[None], {"mode": "immediate"}]),
            ],
        )
    ]
    fig["layout"]["sliders"] = [dict(steps=steps)]
    fig["frames"] = frames
    return pio.to_html(fig, include_plotlyjs=True, div_id="mgpipe-scene", auto_play=False)


def k3d_page(m, fps_view: float = 30.0) -> str:
    import k3d
    import numpy as np

    from mgpipe.viz import viewer as v

    data = v.viewer_data(m, fps_view)
    q = np.asarray(data["positions"], dtype=np.float32).reshape(len(data["frames"]), -1, 3) * 1e-4
    q = q[..., [2, 0, 1]]  # k3d is z up, like plotly
    bones = np.asarray(data["bones"], dtype=np.uint32).reshape(-1, 2)
    plot = k3d.plot(height=700, camera_auto_fit=False, fps=data["fps_view"])
    series = {f"{k / data['fps_view']:.5f}": q[k] for k in range(q.shape[0])}
    plot += k3d.lines(series, bones, indices_type="segment", color=0x1B2A4A, width=0.03)
    trail = q[:, 0].copy()
    trail[:, 2] = 0
    plot += k3d.line(trail, color=0x888888, width=0.02, shader="simple")
    plot.snapshot_type = "full"
    return plot.get_snapshot()


# --------------------------------------------------------------------------------------------
# in the browser

PLAYER = {
    "ready": "window.mgpipeViewer.ready",
    "frame": """(async () => { const V = window.mgpipeViewer; const t = performance.now();
      for (let i = 0; i < 12; i++) { V.seek(i * 7 + 3);
        while (V.shown() !== i * 7 + 3) await new Promise(r => requestAnimationFrame(r)); }
      return (performance.now() - t) / 12; })()""",
    "play": """(async () => { const V = window.mgpipeViewer; V.seek(0); V.setPlaying(true);
      const t = performance.now(); await new Promise(r => setTimeout(r, SECONDS * 1000));
      const shown = V.shown(), el = (performance.now() - t) / 1000, drawn = V.stats.drawn;
      V.setPlaying(false);
      return JSON.stringify({drawn, speed: shown / (el * V.data.fps_view)}); })()""",
}
FRAMES = {
    "ready": "new Promise(r => setTimeout(r, 500))",
    "frame": """(async () => { const gd = document.getElementById('mgpipe-scene');
      const t = performance.now();
      for (let i = 0; i < 12; i++) await Plotly.animate(gd, [String(i * 7 + 3)],
          {frame: {duration: 0, redraw: true}, transition: {duration: 0}, mode: 'immediate'});
      return (performance.now() - t) / 12; })()""",
    "play": """(async () => { const gd = document.getElementById('mgpipe-scene'); let n = 0;
      await Plotly.animate(gd, ['0'], {mode: 'immediate', frame: {duration: 0, redraw: true}});
      gd.on('plotly_animatingframe', () => { n++; });
      Plotly.animate(gd, null, {frame: {duration: 1000 / 30, redraw: true},
                                transition: {duration: 0}, fromcurrent: true});
      await new Promise(r => setTimeout(r, SECONDS * 1000));
      Plotly.animate(gd, [null], {mode: 'immediate'});
      return JSON.stringify({drawn: n, speed: n / (SECONDS * 30)}); })()""",
}
K3D = {
    "ready": """(async () => {
      while (!window.K3DInstance) await new Promise(r => setTimeout(r, 50));
      window.K = await window.K3DInstance; })()""",
    "frame": """(async () => { const t = performance.now();
      for (let i = 0; i < 12; i++) { await K.setTime((i * 7 + 3) / 30);
        await new Promise(r => requestAnimationFrame(r)); }
      return (performance.now() - t) / 12; })()""",
    "play": """(async () => { await K.setTime(0); const t0 = K.parameters.time; K.startAutoPlay();
      await new Promise(r => setTimeout(r, SECONDS * 1000)); K.stopAutoPlay();
      return JSON.stringify({drawn: null, speed: (K.parameters.time - t0) / SECONDS}); })()""",
}


def browse(pages: dict[str, tuple[Path, dict]], seconds: float) -> dict[str, dict]:
    from browser import Chromium, chromium_path

    if chromium_path() is None:
        print("chromium not installed: browser figures skipped")
        return {}
    out = {}
    with Chromium(1280, 800, timeout=180) as b:
        for name, (page, js) in pages.items():
            r = {}
            for run in ("cold", "warm"):
                t = time.perf_counter()
                b.open(page)
                b.evaluate(js["ready"])
                r[f"load_{run}"] = time.perf_counter() - t
            r["frame_ms"] = b.evaluate(js["frame"])
            r.update(json.loads(b.evaluate(js["play"].replace("SECONDS", repr(seconds)))))
            r["errors"] = b.errors()
            b.events.clear()
            out[name] = r
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", help="a workflow results/ directory (its walk dataset)")
    ap.add_argument("--gl3d-bundle", help="plotly-gl3d.min.js (npm plotly.js-gl3d-dist-min)")
    ap.add_argument("--no-browser", action="store_true")
    ap.add_argument("--seconds", type=float, default=5.0, help="playback measured (default 5)")
    ap.add_argument("--keep", help="write the pages here (default: a temporary directory)")
    args = ap.parse_args()
    from mgpipe.viz import viewer as v
    from mgpipe.viz.viewer.page import _json

    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        if args.results:
            r = Path(args.results)
            f = {"segments": r / "walk/segments.h5", "amc20": r / "walk.amc"}
            f["path20"] = r / "walk/path.tsv"
        else:
            print("building inputs from data/walk with the real stages …", file=sys.stderr)
            f = build_inputs(work)
        out = Path(args.keep) if args.keep else work / "pages"
        out.mkdir(parents=True, exist_ok=True)
        print(f"load average {os.getloadavg()[0]:.2f} (2 cores)")
        for name in ("20", "60"):
            if f"amc{name}" not in f:
                continue
            page = out / f"viewer{name}.html"
            inputs = (page, f["segments"], f[f"amc{name}"], f[f"path{name}"])
            t = best(lambda inputs=inputs: v.write_viewer(*inputs))
            r = v.write_viewer(*inputs)
            print(
                f"player, {r['frames'] / 120:.0f} s walk: build {t:.2f} s (best of 3), "
                f"{r['bytes'] / 1e6:.2f} MB, {r['embedded']} frames embedded"
            )
        m = v.load_motion(f["segments"], f["amc20"], f["path20"])
        pages = {"player": (out / "viewer20.html", PLAYER)}
        t = time.perf_counter()
        (out / "frames.html").write_text(plotly_frames_page(m), encoding="utf-8")
        print(
            f"frames, 20 s walk: build {time.perf_counter() - t:.2f} s, "
            f"{(out / 'frames.html').stat().st_size / 1e6:.2f} MB"
        )
        pages["frames"] = (out / "frames.html", FRAMES)
        if args.gl3d_bundle:
            from plotly.offline import get_plotlyjs

            text = (out / "viewer20.html").read_text(encoding="utf-8")
            text = text.replace(get_plotlyjs(), Path(args.gl3d_bundle).read_text(encoding="utf-8"))
            # no bar trace in the gl3d bundle: the timeline keeps its transitions only
            tag = f'<script type="application/json" id="{v.FIGURES_ID}">'
            a = text.index(tag) + len(tag)
            b = text.index("</script>", a)
            figs = json.loads(text[a:b])
            figs["timeline"]["data"] = [t for t in figs["timeline"]["data"] if t["type"] != "bar"]
            text = text[:a] + _json(figs) + text[b:]
            (out / "gl3d.html").write_text(text, encoding="utf-8")
            print(f"gl3d bundle, 20 s walk: {(out / 'gl3d.html').stat().st_size / 1e6:.2f} MB")
            pages["gl3d"] = (out / "gl3d.html", PLAYER)
        try:
            t = time.perf_counter()
            (out / "k3d.html").write_text(k3d_page(m), encoding="utf-8")
            print(
                f"k3d, 20 s walk: build {time.perf_counter() - t:.2f} s, "
                f"{(out / 'k3d.html').stat().st_size / 1e6:.2f} MB"
            )
            pages["k3d"] = (out / "k3d.html", K3D)
        except ImportError:
            print("k3d not installed: skipped")
        if not args.no_browser:
            res = browse(pages, args.seconds)
            for name, r in res.items():
                drawn = "-" if r["drawn"] is None else f"{r['drawn']} frames drawn"
                print(
                    f"{name:7s} load {r['load_cold']:.2f} s cold, {r['load_warm']:.2f} s warm; "
                    f"one frame {r['frame_ms']:.0f} ms; {args.seconds:g} s playback: {drawn}, "
                    f"motion at {r['speed']:.2f}× real speed; {len(r['errors'])} JS errors"
                )
                for e in r["errors"][:3]:
                    print(f"    {e[:200]}")
        print(f"load average {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
