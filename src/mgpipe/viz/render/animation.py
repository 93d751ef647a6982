"""The animation: a stick figure of the synthesized motion seen by a chase camera, with ground
grid, shadow, trail, the current clip and a flag over every blend.

Drawn straight into palette images with Pillow, an order of magnitude faster than matplotlib per
frame and with no colour quantization: all geometry is projected for all frames at once; per
frame, Pillow draws ~100 lines at 2× size, which is box-filtered down (anti-aliasing) and mapped
to one fixed palette (stable colours, byte-identical output for equal inputs).
"""

from __future__ import annotations

import os
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import matplotlib
import numpy as np
from PIL import Image, ImageDraw, ImageFont

from ...core.errors import InputError
from ...io.atomic import atomic_path
from .camera import Camera, CameraPath, body_sides, follow, ground_height, hip_facing, smooth
from .canvas import clip_colors
from .inputs import RenderInputs, output_clip_index, transition_windows

GIF_SIZE = (480, 360)
# Colours (RGB); the GIF palette holds these, their blends with the ground (for the anti-aliased
# edges of the supersampled drawing) and one solid entry per clip.
BG, GRID, TRAIL, SHADOW = (236, 238, 232), (198, 202, 194), (110, 140, 200), (186, 190, 182)
CENTRE, LEFT, RIGHT = (55, 55, 55), (31, 119, 180), (214, 39, 40)
TEXT, FLASH, WHITE, BAR = (20, 20, 20), (230, 60, 30), (255, 255, 255), (150, 150, 150)
NOSE = (245, 180, 0)
TARGET = (170, 60, 170)  # the path to follow, on the ground (only when there is one)
TARGET_STEP_M = 0.2  # the path is drawn through points this far apart
SUPERSAMPLE = 2
GRID_RADIUS = 9  # ground grid lines at 1 m, ±9 m around the camera target
TRAIL_SECONDS = 4.0  # the root's ground path shown behind the figure
FLASH_SECONDS = 0.2  # the TRANSITION flag stays on at least this long, so it is seen at 30 fps
TEXT_TOP, TEXT_BOTTOM = 48, 36  # image rows (1× px) the text takes above and below the figure
HEAD_RADIUS = 0.11  # m
NOSE_LENGTH = 0.2  # m from the head's centre, towards the hip facing
NOSE_SMOOTH = 0.25  # s: the facing the nose shows, without the hips' sway at every step
DEFAULT_CAMERA = Camera()


def gif_palette(clip_rgb: np.ndarray, target: bool = False) -> Image.Image:
    """A fixed palette image: ground blends of every drawing colour, white-on-flash blends, clip
    colours. ``target`` adds the path's colour at the end (a motion without one keeps its
    palette, byte for byte)."""
    bg = np.array(BG, dtype=float)
    base = [GRID, TRAIL, SHADOW, CENTRE, LEFT, RIGHT, TEXT, FLASH, BAR, WHITE, NOSE]
    ramp = np.linspace(0.0, 1.0, 9)[1:, None]
    cols = [bg] + [ramp * np.array(c, float) + (1 - ramp) * bg for c in base]
    cols.append(ramp * np.array(WHITE, float) + (1 - ramp) * np.array(FLASH, float))
    if target:
        cols.append(ramp * np.array(TARGET, float) + (1 - ramp) * bg)
    table = np.concatenate([np.atleast_2d(c) for c in cols]).round().astype(int)
    room = 256 - table.shape[0]
    table = np.concatenate([table, np.asarray(clip_rgb, dtype=int)[:room]]).reshape(-1)
    pal = Image.new("P", (1, 1))
    pal.putpalette(table.tolist() + [0] * (768 - table.size))
    return pal


def animation_frames(inp: RenderInputs, fps_out: float, seconds: float) -> np.ndarray:
    """Output frame indices shown: every (fps/fps_out)-th frame, at most ``seconds`` long."""
    step = max(1, int(round(inp.fps / fps_out)))
    n = min(int(round(seconds * fps_out)), int(np.ceil(inp.positions.shape[0] / step)))
    return np.arange(n) * step


@dataclass
class StickFigure:
    """The stick figure and the ground around it in image pixels (2× size), per shown frame."""

    camera: CameraPath
    joints: np.ndarray  # (n, J, 2) joint positions
    shadows: np.ndarray  # (n, J, 2) joints dropped onto the floor
    bone_order: np.ndarray  # (n, B) far to near (painter's order), indices into ``bones``
    bones: np.ndarray  # (B,) joints with a parent: bone b runs parents[b] → b
    parents: np.ndarray
    bone_rgb: list[tuple[int, int, int]]  # (B,) centre/left/right colour
    head: int  # joint index of the head, -1 if there is none
    nose: np.ndarray  # (n, 2, 2) head centre and nose tip
    nose_behind: np.ndarray  # (n,) bool: the tip is further from the camera than the head centre
    grid: np.ndarray  # (n, L, 2, 2) ground grid line ends
    trail: np.ndarray  # (F, 3) the root's ground path, metres
    trail_frames: int
    target: np.ndarray | None = None  # (P, 3) the path to follow on the ground, metres


def stage_figure(inp: RenderInputs, frames: np.ndarray, cam: Camera, size: tuple[int, int]):
    """Project the figure, its shadow, its nose and the ground grid for every shown frame at
    once (``size``: the drawing's pixels)."""
    pos = inp.positions * inp.mpu  # (F, J, 3) metres
    ground = ground_height(pos)
    names, parents = inp.seg.joint_names, inp.seg.parents
    rows = (TEXT_TOP * SUPERSAMPLE, size[1] - TEXT_BOTTOM * SUPERSAMPLE)
    camera = follow(pos, names, parents, inp.fps, frames, cam, size[0], rows)
    bones = np.flatnonzero(parents >= 0)
    shown = pos[frames]  # (n, J, 3)
    screen = camera.project(shown)  # (n, J, 3)
    shadow = shown.copy()
    shadow[..., 1] = ground
    depth = (screen[:, bones, 2] + screen[:, parents[bones], 2]) / 2
    head = names.index("head") if "head" in names else -1
    nose = np.zeros((frames.size, 2, 3))
    if head >= 0:
        facing = smooth(np.unwrap(hip_facing(pos, names, parents)), int(inp.fps * NOSE_SMOOTH) | 1)
        centre = (shown[:, head] + shown[:, parents[head]]) / 2
        ahead = np.stack([np.sin(facing), np.zeros_like(facing), np.cos(facing)], axis=1)
        nose = camera.project(np.stack([centre, centre + NOSE_LENGTH * ahead[frames]], axis=1))
    root = pos[:, 0]
    return StickFigure(
        camera=camera,
        joints=screen[..., :2],
        shadows=camera.project(shadow)[..., :2],
        bone_order=np.argsort(-depth, axis=1, kind="stable"),
        bones=bones,
        parents=parents,
        bone_rgb=[(CENTRE, LEFT, RIGHT)[k] for k in body_sides(names)[bones]],
        head=head,
        nose=nose[..., :2],
        nose_behind=nose[:, 1, 2] > nose[:, 0, 2],
        grid=camera.project(ground_grid(camera.target, ground, GRID_RADIUS))[..., :2],
        trail=np.stack([root[:, 0], np.full(len(root), ground), root[:, 2]], axis=1),
        trail_frames=int(TRAIL_SECONDS * inp.fps),
        target=None if inp.target is None else ground_polyline(inp.target.points, ground),
    )


def ground_polyline(points: np.ndarray, ground: float) -> np.ndarray:
    """(P, 3) the path's (x, z) points (metres) thinned to ``TARGET_STEP_M``, on the floor."""
    keep = max(int(round(TARGET_STEP_M / max(np.linalg.norm(points[1] - points[0]), 1e-9))), 1)
    pts = np.vstack([points[::keep], points[-1:]])
    return np.stack([pts[:, 0], np.full(len(pts), ground), pts[:, 1]], axis=1)


def ground_grid(target: np.ndarray, ground: float, radius: int) -> np.ndarray:
    """(n, 2K, 2, 3) ends of the 1 m grid lines (K = 2·radius + 1 along x, as many along z) on the
    floor around each target (n, 3)."""
    ticks = np.arange(-radius, radius + 1, dtype=float)
    base = np.floor(target[:, [0, 2]])  # (n, 2)
    k = ticks.size
    gx = base[:, None, 0] + ticks[None]  # (n, K)
    gz = base[:, None, 1] + ticks[None]
    gy = np.full_like(gx, ground)
    lo_z, hi_z = np.repeat(base[:, 1:2] - radius, k, 1), np.repeat(base[:, 1:2] + radius, k, 1)
    lo_x, hi_x = np.repeat(base[:, 0:1] - radius, k, 1), np.repeat(base[:, 0:1] + radius, k, 1)
    ends_x = np.stack([np.stack([gx, gy, lo_z], -1), np.stack([gx, gy, hi_z], -1)], 2)
    ends_z = np.stack([np.stack([lo_x, gy, gz], -1), np.stack([hi_x, gy, gz], -1)], 2)
    return np.concatenate([ends_x, ends_z], 1)


@dataclass
class Overlay:
    """What is written over the figure: time, clip, transition flag and the timeline."""

    dataset: str
    fps: float
    clip_names: list[str]
    clip_index: np.ndarray  # (F,) source clip of each output frame
    clip_rgb: list[tuple[int, int, int]]
    flash: np.ndarray  # (F,) bool: show the TRANSITION flag
    bar: Image.Image  # the timeline of the animated span, drawn once
    bar_y: int
    n_shown: int  # output frames the animation spans
    big: ImageFont.FreeTypeFont
    small: ImageFont.FreeTypeFont
    target: bool = False  # a path to follow is drawn


def _font(size: int) -> ImageFont.FreeTypeFont:
    return ImageFont.truetype(
        str(Path(matplotlib.get_data_path()) / "fonts" / "ttf" / "DejaVuSans.ttf"), size
    )


def overlay_for(inp: RenderInputs, frames: np.ndarray, size: tuple[int, int]) -> Overlay:
    """Clip colours, the flag's frames and the timeline bar (clip colours, seams as dark ticks)."""
    w, h = size
    ss = SUPERSAMPLE
    clip_index = output_clip_index(inp)
    clip_rgb = [
        tuple(c) for c in (clip_colors(len(inp.seg.clip_names)) * 255).round().astype(int).tolist()
    ]
    win = transition_windows(inp)
    hold = int(FLASH_SECONDS * inp.fps)
    flash = np.zeros(inp.positions.shape[0], dtype=bool)
    for s0, s1 in win:
        flash[s0 : max(s1, s0 + hold)] = True
    n_shown = int(frames[-1]) + 1
    bar_w, bar_h = (w - 20) * ss, 6 * ss
    cols = np.minimum((np.arange(bar_w) * n_shown) // bar_w, n_shown - 1)
    bar = np.array(clip_rgb, dtype=np.uint8)[clip_index[cols]]
    for s0, _ in win:
        if s0 < n_shown:
            x = int(s0 * bar_w / n_shown)
            bar[x : x + ss] = TEXT
    return Overlay(
        dataset=inp.dataset,
        fps=inp.fps,
        clip_names=inp.seg.clip_names,
        clip_index=clip_index,
        clip_rgb=clip_rgb,
        flash=flash,
        bar=Image.fromarray(np.repeat(bar[None], bar_h, axis=0), "RGB"),
        bar_y=(h - 12) * ss,
        n_shown=n_shown,
        big=_font(15 * ss),
        small=_font(12 * ss),
        target=inp.target is not None,
    )


def draw_figure(draw: ImageDraw.ImageDraw, fig: StickFigure, i: int, frame: int) -> None:
    """Grid, trail, shadow, bones far to near and the head of shown frame ``i`` (output
    ``frame``)."""
    ss = SUPERSAMPLE
    for (u0, v0), (u1, v1) in fig.grid[i].tolist():
        draw.line([(u0, v0), (u1, v1)], fill=GRID, width=ss)
    if fig.target is not None:
        draw_target(draw, fig, i)
    lo = max(0, frame - fig.trail_frames)
    if frame - lo >= 2:
        trail = fig.camera.at(i).project(fig.trail[None, lo : frame + 1 : 2])[0, :, :2]
        draw.line([tuple(p) for p in trail.tolist()], fill=TRAIL, width=2 * ss, joint="curve")
    parents = fig.parents
    shadow, joints = fig.shadows[i].tolist(), fig.joints[i].tolist()
    for b in fig.bones:
        draw.line([tuple(shadow[parents[b]]), tuple(shadow[b])], fill=SHADOW, width=5 * ss)
    for k in fig.bone_order[i]:
        b = fig.bones[k]
        draw.line([tuple(joints[parents[b]]), tuple(joints[b])], fill=fig.bone_rgb[k], width=4 * ss)
    if fig.head >= 0:
        draw_head(draw, fig, i)


def draw_head(draw: ImageDraw.ImageDraw, fig: StickFigure, i: int) -> None:
    """The head as a disc with a nose towards the body's facing: drawn after the disc when it
    points towards the camera, before it (so only its tip shows) when it points away."""
    (cx, cy), tip = fig.nose[i].tolist()
    r = HEAD_RADIUS * fig.camera.scale
    nose = [(cx, cy), tuple(tip)]
    if fig.nose_behind[i]:
        draw.line(nose, fill=NOSE, width=3 * SUPERSAMPLE)
    draw.ellipse([cx - r, cy - r, cx + r, cy + r], fill=CENTRE)
    if not fig.nose_behind[i]:
        draw.line(nose, fill=NOSE, width=3 * SUPERSAMPLE)


def draw_target(draw: ImageDraw.ImageDraw, fig: StickFigure, i: int) -> None:
    """The stretches of the path within the grid's reach of the camera target, as polylines."""
    cam = fig.camera.at(i)
    near = np.abs(fig.target[:, [0, 2]] - cam.target[0, [0, 2]]).max(axis=1) <= GRID_RADIUS
    if near.sum() < 2:
        return
    screen = cam.project(fig.target[None, near])[0, :, :2]
    idx = np.flatnonzero(near)
    breaks = np.flatnonzero(np.diff(idx) > 1) + 1
    for run in np.split(np.arange(idx.size), breaks):  # a few runs: where a loop re-enters
        if run.size >= 2:
            pts = [tuple(p) for p in screen[run].tolist()]
            draw.line(pts, fill=TARGET, width=5 * SUPERSAMPLE, joint="curve")


def draw_overlay(
    image: Image.Image, draw: ImageDraw.ImageDraw, hud: Overlay, frame: int, size: tuple[int, int]
) -> None:
    """Title and time, the clip's swatch and name, the TRANSITION flag, the key, the timeline."""
    w, h = size
    ss = SUPERSAMPLE
    ci = int(hud.clip_index[frame])
    draw.text(
        (10 * ss, 8 * ss), f"{hud.dataset}   t = {frame / hud.fps:5.2f} s", fill=TEXT, font=hud.big
    )
    draw.rectangle([10 * ss, 31 * ss, 22 * ss, 43 * ss], fill=hud.clip_rgb[ci])
    draw.text((28 * ss, 29 * ss), f"clip: {hud.clip_names[ci]}", fill=TEXT, font=hud.small)
    if hud.flash[frame]:
        draw.rectangle([(w - 118) * ss, 6 * ss, (w - 8) * ss, 30 * ss], fill=FLASH)
        draw.text(((w - 110) * ss, 9 * ss), "TRANSITION", fill=WHITE, font=hud.small)
    key = "grid 1 m   blue: left, red: right, yellow: facing" + (
        ", purple: path" if hud.target else ""
    )
    draw.text((10 * ss, (h - 32) * ss), key, fill=TEXT, font=hud.small)
    image.paste(hud.bar, (10 * ss, hud.bar_y))
    cx = (10 + (frame / max(hud.n_shown - 1, 1)) * (w - 21)) * ss
    y = hud.bar_y
    draw.polygon([(cx - 4 * ss, y - 6 * ss), (cx + 4 * ss, y - 6 * ss), (cx, y - ss)], fill=TEXT)


def render_animation(
    inp: RenderInputs,
    gif: str | os.PathLike,
    fps_out: float = 30.0,
    seconds: float = 10.0,
    size: tuple[int, int] = GIF_SIZE,
    cam: Camera = DEFAULT_CAMERA,
    mp4: str | os.PathLike | None = None,
) -> int:
    """Stick figure seen from a following camera, with ground grid, trail, shadow and seam flashes.

    Returns the number of frames written to ``gif`` (and to ``mp4`` when given and ffmpeg is on
    PATH).
    """
    frames = animation_frames(inp, fps_out, seconds)
    if frames.size == 0:
        raise InputError.of_param(
            "seconds",
            "expected at least one output frame to animate (seconds × fps_out ≥ 1)",
            "found none",
        )
    big_size = (size[0] * SUPERSAMPLE, size[1] * SUPERSAMPLE)
    fig = stage_figure(inp, frames, cam, big_size)
    hud = overlay_for(inp, frames, size)
    palette = gif_palette(np.array(hud.clip_rgb), target=inp.target is not None)
    images: list[Image.Image] = []
    for i, frame in enumerate(frames.tolist()):
        image = Image.new("RGB", big_size, BG)
        draw = ImageDraw.Draw(image)
        draw_figure(draw, fig, i, frame)
        draw_overlay(image, draw, hud, frame, size)
        small = image.reduce(SUPERSAMPLE)
        images.append(small.quantize(palette=palette, dither=Image.Dither.NONE))
    write_gif(images, gif, fps_out)
    if mp4 is not None:
        write_mp4(images, mp4, fps_out)
    return len(images)


def write_gif(images: list[Image.Image], out: str | os.PathLike, fps_out: float) -> None:
    """Looping GIF; centisecond frame durations alternate so they average ``1/fps_out``."""
    durations = np.diff(np.round(np.arange(len(images) + 1) * 100.0 / fps_out)).astype(int) * 10
    with atomic_path(out) as tmp:
        images[0].save(
            tmp,
            format="GIF",
            save_all=True,
            append_images=images[1:],
            loop=0,
            duration=durations.tolist(),
            optimize=False,
            disposal=1,
        )


def write_mp4(images: list[Image.Image], out: str | os.PathLike, fps_out: float) -> bool:
    """H.264 MP4 through ffmpeg when it is on PATH; returns False (writes nothing) otherwise."""
    ffmpeg = shutil.which("ffmpeg")
    if ffmpeg is None:
        return False
    w, h = images[0].size
    # fmt: off
    cmd = [
        ffmpeg, "-loglevel", "error", "-y",
        "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{w}x{h}", "-r", f"{fps_out:g}", "-i", "-",
        "-an", "-c:v", "libx264", "-pix_fmt", "yuv420p", "-bitexact", "-f", "mp4",
    ]
    # fmt: on
    with atomic_path(out) as tmp:
        proc = subprocess.Popen([*cmd, str(tmp)], stdin=subprocess.PIPE, stderr=subprocess.PIPE)
        assert proc.stdin is not None
        for im in images:
            proc.stdin.write(im.convert("RGB").tobytes())
        _, err = proc.communicate()
        if proc.returncode != 0:
            raise RuntimeError(f"ffmpeg failed: {err.decode(errors='replace')[-500:]}")
    return True
