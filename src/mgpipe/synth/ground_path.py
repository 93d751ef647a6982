"""Target paths on the ground for path following (docs/follow.md): specs, shapes, tracking.

A path is a polyline in metres on the ground plane — x right, z forward, in the ASF's Y-up frame —
given as ``{points: [[x, z], …], loop: false}`` or as a named shape ``{shape, size, length}``.
It is resampled at one uniform arc-length step, so the point at arc length ``s`` is a single
interpolation (what the search evaluates for every candidate frame).
"""

from __future__ import annotations

import functools
import json
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..core.errors import InputError, shorten
from ..io.jsontext import parse_json, read_json

SHAPES = ("line", "circle", "figure8", "zigzag")
STEP_M = 0.05  # resampling step: ≤ 2.5 cm from the true polyline, far below the errors measured
SHAPE_ARG = re.compile(r"([A-Za-z0-9_]+):([^:]+)(?::([^:]+))?")
_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
# Bounds that keep a path, its resampling and its planning finite and small (docs/follow.md):
MAX_PATH_M = 10_000.0  # longest path (and a shape's one lap, or 8 legs): 2 h of walking
MIN_PATH_M = 0.01  # shortest path, smallest shape size: 1 cm
MAX_COORD_M = 1e6  # points within 1000 km of the origin
MAX_VERTICES = 4_000_000  # a loop's points × laps before resampling
MAX_SPEED_MPS = 15.0  # faster than any human: what a frame cap can walk (``check_walkable``)
SPEED_WINDOW_S = 1.0  # speeds over one second: a stride, so the pelvis' sway cancels


@dataclass(frozen=True, eq=False)
class GroundPath:
    """A path resampled at a uniform arc-length step.

    ``points`` (P, 2) are (x, z) metres at arc lengths ``0, step, …, length`` (P − 1 steps).
    """

    points: np.ndarray
    length: float
    loop: bool
    spec: dict[str, Any] = field(default_factory=dict)

    @property
    def step(self) -> float:
        return self.length / (self.points.shape[0] - 1)

    @property
    def heading(self) -> float:
        """Facing angle about Y along the first segment: ``atan2(dx, dz)`` (the facing rule)."""
        d = self.points[1] - self.points[0]
        return float(math.atan2(d[0], d[1]))

    def at(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(x, z) at arc lengths ``s`` (any shape). Before the start: the first point; past the end:
        straight on along the last step (so a walker that overshoots is still pulled forward)."""
        u = np.maximum(np.asarray(s, dtype=float) * (1.0 / self.step), 0.0)
        i = np.minimum(u.astype(np.int64), self.points.shape[0] - 2)
        f = u - i
        x, z, dx, dz = self._columns
        return x.take(i) + f * dx.take(i), z.take(i) + f * dz.take(i)

    @functools.cached_property
    def _columns(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """x, z of the points and their steps as contiguous 1-D arrays (fast ``take``)."""
        x = np.ascontiguousarray(self.points[:, 0])
        z = np.ascontiguousarray(self.points[:, 1])
        return x, z, np.diff(x), np.diff(z)

    def describe(self) -> str:
        return json.dumps(self.spec, sort_keys=True, separators=(",", ":"))


# --------------------------------------------------------------------------------------------
# specs


def resample(vertices: np.ndarray, length: float | None = None, loop: bool = False) -> np.ndarray:
    """Uniform arc-length resampling of a polyline (V, 2); a loop closes it and repeats its laps up
    to ``length``; an open one is cut at ``length``. Returns (P, 2) with P − 1 equal steps."""
    v = np.asarray(vertices, dtype=float)
    if loop and np.any(v[-1] != v[0]):
        v = np.vstack([v, v[:1]])
    seg = np.linalg.norm(np.diff(v, axis=0), axis=1)
    v = v[np.append(True, seg > 0)]  # repeated points carry no direction
    cum = np.concatenate([[0.0], np.cumsum(seg[seg > 0])])
    total = float(cum[-1])
    want = total if length is None else float(length)
    if loop and want > total:
        laps = int(math.ceil(want / total))
        v = np.vstack([v] + [v[1:]] * (laps - 1))
        cum = np.concatenate([cum] + [cum[1:] + k * total for k in range(1, laps)])
    n = max(int(math.ceil(want / STEP_M)), 1)
    s = np.linspace(0.0, want, n + 1)
    return np.stack([np.interp(s, cum, v[:, 0]), np.interp(s, cum, v[:, 1])], axis=1)


def shape_vertices(
    shape: str, size: float, length: float | None = None
) -> tuple[np.ndarray, bool, float]:
    """Vertices (V, 2), whether it is a loop, and the default length, for a named shape.

    All start at the origin heading +z. ``line``: straight on, ``size`` metres by default.
    ``circle``: radius ``size``, centre (size, 0), one lap by default. ``figure8``: two circles of
    radius ``size`` meeting at the origin (centres (±size, 0)), one lap = 4π·size. ``zigzag``:
    legs of ``size`` metres at ±45° to +z, so every corner turns 90°; 8 legs by default. Loops
    repeat and open shapes extend to a longer ``length``.
    """
    if shape == "line":
        return np.array([[0.0, 0.0], [0.0, max(size, length or 0.0)]]), False, size
    if shape == "zigzag":
        legs = max(8, int(math.ceil((length or 0.0) / size)))
        h = size / math.sqrt(2.0)
        x = np.array([0.0] + [h if i % 2 == 0 else 0.0 for i in range(legs)])
        return np.stack([x, np.arange(legs + 1) * h], axis=1), False, 8 * size
    k = max(int(math.ceil(2 * math.pi * size / 0.01)), 64)  # 1 cm chords: flat to < 0.1 mm
    phi = np.linspace(0.0, 2 * math.pi, k + 1)
    a = np.stack([size - size * np.cos(phi), size * np.sin(phi)], axis=1)
    if shape == "circle":
        return a, True, 2 * math.pi * size
    if shape == "figure8":
        b = np.stack([-size + size * np.cos(phi), size * np.sin(phi)], axis=1)
        return np.vstack([a, b[1:]]), True, 4 * math.pi * size
    raise ValueError(shape)


def _number(
    v: Any, source: str, key: str, lo: float = -MAX_COORD_M, hi: float = MAX_COORD_M
) -> float:
    """A JSON number in ``lo`` … ``hi`` (metres)."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise InputError(
            source, None, f"expected a number for '{key}'", f"found {shorten(repr(v))}"
        )
    ok = lo <= v <= hi  # exact for ints of any size; False for NaN
    if not ok:
        what = f"a number > 0, {lo:g}…{hi:g} m," if lo > 0 else f"a number in {lo:g}…{hi:g} m"
        raise InputError(source, None, f"expected {what} for '{key}'", f"found {v!r:.40}")
    return float(v)


def _size(v: Any, source: str, key: str) -> float:
    """A size or length: ``MIN_PATH_M`` … ``MAX_PATH_M`` metres."""
    return _number(v, source, key, MIN_PATH_M, MAX_PATH_M)


#: One lap (circle, figure8), the default 8 legs (zigzag) or the line, per metre of size.
_LAP_PER_SIZE = {"line": 1.0, "circle": 2 * math.pi, "figure8": 4 * math.pi, "zigzag": 8.0}


def _check_laps(points: int, laps: int, source: str) -> None:
    """A loop is repeated lap by lap before resampling: bound what that makes."""
    if points * laps > MAX_VERTICES:
        raise InputError(
            source,
            None,
            f"expected a loop of at most {MAX_VERTICES:,} points × laps",
            f"found {points} points × {laps} laps",
        )


def path_from_spec(spec: Any, source: str = "<path>") -> GroundPath:
    """Check a spec (the JSON/YAML mapping) and build the path; bad specs raise InputError."""
    if not isinstance(spec, dict):
        raise InputError(
            source,
            None,
            "expected a mapping {points: [[x, z], …], loop: false} or {shape, size, length}",
            f"found {shorten(repr(spec))}",
        )
    if "shape" in spec:
        extra = set(spec) - {"shape", "size", "length"}
        if extra:
            raise InputError(
                source, None, "expected only shape, size and length", f"found {sorted(extra)}"
            )
        shape = spec["shape"]
        if shape not in SHAPES:
            raise InputError(
                source, None, f"expected a shape among {', '.join(SHAPES)}", f"found {shape!r}"
            )
        if "size" not in spec:
            raise InputError(source, None, f"expected a size in metres for shape {shape}", None)
        size = _size(spec["size"], source, "size")
        if size * _LAP_PER_SIZE[shape] > MAX_PATH_M:
            raise InputError(
                source,
                None,
                f"expected a {shape} whose size × {_LAP_PER_SIZE[shape]:.4g} (one lap or the "
                f"default legs) is ≤ {MAX_PATH_M:g} m",
                f"found size {size:g}",
            )
        length = None
        if spec.get("length") is not None:
            length = _size(spec["length"], source, "length")
        verts, loop, default = shape_vertices(shape, size, length)
        length = length or default
        _check_laps(verts.shape[0], math.ceil(length / default) if loop else 1, source)
        norm = {"shape": shape, "size": size, "length": length}
        return GroundPath(resample(verts, length, loop), length, loop, norm)
    extra = set(spec) - {"points", "loop", "length"}
    if extra or "points" not in spec:
        raise InputError(
            source,
            None,
            "expected a mapping with 'points' (and optional 'loop', 'length') or 'shape'",
            f"found keys {sorted(spec)}",
        )
    pts = spec["points"]
    if not isinstance(pts, Sequence) or isinstance(pts, str) or len(pts) < 2:
        n = len(pts) if isinstance(pts, Sequence) and not isinstance(pts, str) else pts
        raise InputError(source, None, "expected at least two points [x, z]", f"found {n!r}")
    for k, p in enumerate(pts):
        if not isinstance(p, Sequence) or isinstance(p, str) or len(p) != 2:
            raise InputError(
                source, None, f"expected point {k} as [x, z] in metres", f"found {p!r}"
            )
        for v in p:
            _number(v, source, f"points[{k}]")  # within MAX_COORD_M
    loop = spec.get("loop", False)
    if not isinstance(loop, bool):
        raise InputError(source, None, "expected loop: true or false", f"found {loop!r}")
    v = np.array(pts, dtype=float)
    if loop:
        v = np.vstack([v, v[:1]])
    total = float(np.linalg.norm(np.diff(v, axis=0), axis=1).sum())
    if total <= 0:
        raise InputError(
            source, None, "expected a path of non-zero length", "found all points equal"
        )
    if not MIN_PATH_M <= total <= MAX_PATH_M:
        raise InputError(
            source,
            None,
            f"expected a path {MIN_PATH_M:g}…{MAX_PATH_M:g} m long",
            f"found {total:.6g} m",
        )
    length = total
    if spec.get("length") is not None:
        length = _size(spec["length"], source, "length")
        _check_laps(v.shape[0], math.ceil(length / total) if loop else 1, source)
        if not loop and length > total * (1 + 1e-9):
            raise InputError(
                source,
                None,
                f"expected length ≤ the open path's {total:.3f} m (or loop: true to repeat it)",
                f"found {length:g}",
            )
    norm = {"points": v[: len(pts)].tolist(), "loop": loop, "length": length}
    return GroundPath(resample(v, length, loop), length, loop, norm)


_WHAT = "a path JSON file, inline JSON or SHAPE:SIZE[:LENGTH] (shapes: " + ", ".join(SHAPES) + ")"
_INLINE = "<inline>"  # where an inline spec's errors are; shown as the parameter ``follow``


def load_path(arg: str) -> GroundPath:
    """``--follow`` argument: a JSON file, inline JSON (``{…}``) or ``SHAPE:SIZE[:LENGTH]``. An
    inline spec's error names the parameter ``follow`` (the CLI shows it as ``--follow``)."""
    try:
        return _load_path(arg)
    except InputError as err:
        if err.file != _INLINE:
            raise
        raise InputError.of_param("follow", err.expected, err.found) from None


def _load_path(arg: str) -> GroundPath:
    text = arg.strip()
    if text.startswith("{"):
        return path_from_spec(parse_json(text, _INLINE), _INLINE)
    m = SHAPE_ARG.fullmatch(text)
    if m and not Path(text).is_file():
        spec: dict[str, Any] = {"shape": m.group(1)}
        for key, raw in (("size", m.group(2)), ("length", m.group(3))):
            if raw is None:
                continue
            if not _NUMBER.fullmatch(raw):  # ASCII decimals, as every number mgpipe reads
                raise InputError(
                    _INLINE, None, f"expected {key} in metres after ':'", f"found {raw!r}"
                )
            spec[key] = float(raw)
        return path_from_spec(spec, _INLINE)
    return path_from_spec(read_json(text, _WHAT), text)


def check_walkable(path: GroundPath, n_frames: int | None, fps: float) -> None:
    """Refuse a path longer than ``n_frames`` (a ``--frames`` cap) can walk even at
    ``MAX_SPEED_MPS``: planning would search a path the motion cannot reach."""
    if n_frames is None:
        return
    reach = n_frames / fps * MAX_SPEED_MPS
    if path.length > reach:
        raise InputError.of_param(
            "n_frames",
            f"expected a frame cap that can walk the path ({n_frames} frames at {fps:g} fps "
            f"reach {reach:.3g} m at {MAX_SPEED_MPS:g} m/s)",
            f"found a path of {path.length:.6g} m",
        )


# --------------------------------------------------------------------------------------------
# tracking a root track along the path


def project(
    path: GroundPath, xz: np.ndarray, lo: float, hi: float
) -> tuple[np.ndarray, np.ndarray]:
    """Nearest point of the path's stretch [lo, hi] (metres of arc) to each of ``xz`` (F, 2):
    its arc length and the distance, both (F,). Exact projection onto the resampled steps."""
    n = path.points.shape[0] - 1
    i0 = int(np.clip(math.floor(lo / path.step), 0, n - 1))
    i1 = int(np.clip(math.ceil(hi / path.step), i0 + 1, n))
    a = path.points[i0:i1]
    ab = path.points[i0 + 1 : i1 + 1] - a  # (W, 2)
    rel = xz[:, None, :] - a[None]  # (F, W, 2)
    t = np.clip(np.einsum("fwk,wk->fw", rel, ab) / np.einsum("wk,wk->w", ab, ab), 0.0, 1.0)
    d2 = np.sum((rel - t[..., None] * ab[None]) ** 2, axis=-1)
    k = np.argmin(d2, axis=1)
    rows = np.arange(xz.shape[0])
    s = (i0 + k + t[rows, k]) * path.step
    return s, np.sqrt(d2[rows, k])


def track(
    path: GroundPath, xz: np.ndarray, chunk: int = 30, back: float = 0.5, margin: float = 1.0
) -> tuple[np.ndarray, np.ndarray]:
    """Where a root track (F, 2, metres) is along the path: arc length and distance per frame.

    Projection is local — each chunk of frames looks only near where the previous chunk ended
    (from ``back`` metres behind to as far as the chunk walked plus ``margin``) — so where a path
    crosses itself (figure eight) the track stays on its own branch. One step per chunk.
    """
    f = xz.shape[0]
    s = np.empty(f)
    d = np.empty(f)
    step = np.append(0.0, np.linalg.norm(np.diff(xz, axis=0), axis=1))
    cur = 0.0
    for a in range(0, f, chunk):
        b = min(a + chunk, f)
        walked = float(step[a:b].sum())
        s[a:b], d[a:b] = project(path, xz[a:b], cur - back - walked, cur + walked + margin)
        cur = float(s[b - 1])
    return s, d


def median_speed(tracks: Sequence[np.ndarray], fps: float) -> float:
    """Median horizontal root speed (m/s) over all one-second windows of the given tracks
    ((F, 2) metres each); tracks shorter than a second are skipped. NaN if none."""
    w = max(int(round(SPEED_WINDOW_S * fps)), 1)
    v = [np.linalg.norm(t[w:] - t[:-w], axis=1) * (fps / w) for t in tracks if t.shape[0] > w]
    return float(np.median(np.concatenate(v))) if v else float("nan")


FINISH_TOLERANCE_M = 0.02  # a path counts as finished this close to its end: the planner stops
# where its predicted root track ends it, and the blends move the written root by millimetres


def follow_metrics(
    path: GroundPath, xz: np.ndarray, fps: float, source_speed: float | None = None
) -> dict[str, Any]:
    """How well a root track (F, 2, metres) follows ``path``.

    Deviation = distance of the root from the path where it is along it (``track``): mean, 95th
    percentile and max. Progress = arc length reached at the last frame. With the sources'
    median speed, ``progress_ratio`` = progress / the distance the sources cover at that speed in
    the same time (the bar is 0.9).
    """
    s, d = track(path, xz)
    frames = int(xz.shape[0])
    secs = frames / fps
    out: dict[str, Any] = {
        "path": path.spec,
        "path_length_m": path.length,
        "frames": frames,
        "seconds": secs,
        "deviation_mean_m": float(d.mean()),
        "deviation_p95_m": float(np.percentile(d, 95)),
        "deviation_max_m": float(d.max()),
        "progress_m": float(s[-1]),
        "progress_fraction": float(s[-1] / path.length),
        "finished": bool(s[-1] >= path.length - FINISH_TOLERANCE_M),
    }
    if source_speed is not None and np.isfinite(source_speed):
        out["source_median_speed_mps"] = float(source_speed)
        out["progress_ratio"] = float(s[-1] / (source_speed * secs)) if secs > 0 else float("nan")
    return out
