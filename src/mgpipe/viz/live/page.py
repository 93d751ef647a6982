"""The live page: ``live.html`` (a ``str.format`` template) around ``live.css`` and ``live.js``
(package data), with the skeleton's description embedded as JSON; plotly.js is served beside it.

The skeleton is drawn as the viewer draws it (``viewer.figures``: one trace of bones, the head's
ball and the shadow; the side colours of ``viewer.data``), from positions the server streams.
"""

from __future__ import annotations

import functools
import html
import json
from importlib import resources

from ...synth.live import LEAD_S, LiveSession
from ...synth.steer import MAX_SPEED_MPS, MIN_SPEED_MPS, REACHED_M
from ..render.camera import body_sides
from ..viewer.data import BLEND_COLOR, FOLLOW_EYE, SCALE, SHADOW_COLOR, SIDE_COLORS

#: The package data files the page is made of (pyproject.toml declares them).
ASSETS = ("live.html", "live.css", "live.js")
CONFIG_ID = "mgpipe-live-config"
SCENE_ID = "mgpipe-live-scene"
MAP_ID = "mgpipe-live-map"


@functools.cache
def asset(name: str) -> str:
    return resources.files(__package__).joinpath(name).read_text(encoding="utf-8")


def live_config(session: LiveSession) -> dict:
    """What the page needs to draw streamed frames and steer: bones, colours, rates, limits."""
    seg = session.seg
    names = list(seg.rig.names)
    parents = list(seg.rig.parents)
    bones = [[int(p), j] for j, p in enumerate(parents) if p >= 0]
    sides = body_sides(names)
    return {
        "format": "mgpipe-live",
        "version": 1,
        "fps": seg.fps,
        "step": session.view_step,
        "fps_view": seg.fps / session.view_step,
        "scale": SCALE,
        "joints": names,
        "bones": bones,
        "head": names.index("head") if "head" in names else -1,
        "bone_sides": [int(sides[j]) for _, j in bones],
        "side_colors": list(SIDE_COLORS),
        "blend_color": BLEND_COLOR,
        "shadow_color": SHADOW_COLOR,
        "follow_eye": list(FOLLOW_EYE),
        "speed": round(session.steer.speed, 4),
        "min_speed": MIN_SPEED_MPS,
        "max_speed": MAX_SPEED_MPS,
        "lead_s": LEAD_S,
        "reached_m": REACHED_M,
    }


def live_page(config: dict, title: str) -> str:
    """The page's HTML."""
    tokens = {"CONFIG_ID": CONFIG_ID, "SCENE_ID": SCENE_ID, "MAP_ID": MAP_ID}
    js, css = asset("live.js"), asset("live.css")
    for token, value in tokens.items():
        js, css = js.replace(token, value), css.replace(token, value)
    text = json.dumps(config, separators=(",", ":"), allow_nan=False).replace("<", "\\u003c")
    return asset("live.html").format(
        title=html.escape(title),
        css=css,
        config_id=CONFIG_ID,
        config=text,
        scene_id=SCENE_ID,
        map_id=MAP_ID,
        script=js,
    )
