"""The animation's camera: an orthographic chase camera that follows the body and swings round
with its facing, and the projection of world points (metres) onto the image.

The facing here comes from the hips (``hip_facing``), not from the root rotation
(``rotations.root_facing``): it is what a viewer sees the body do, and it needs only joint
positions.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import uniform_filter1d


@dataclass(frozen=True)
class Camera:
    """Orthographic chase camera looking down by ``el`` degrees, ``side`` degrees off the heading.

    The heading is the body's facing (from the hips), smoothed over ``lag`` seconds: a turn first
    shows as the figure turning, then the camera swings round so the gait stays seen from the side.
    The zoom frames the figure: its standing height fills ``fill`` of the image rows left free
    between the text above and the timeline below.
    """

    side: float = 110.0  # 0 = from behind, 90 = from the figure's right, 180 = from the front
    el: float = 22.0
    lag: float = 2.0
    fill: float = 0.85


def view_basis(az: np.ndarray, el: float) -> np.ndarray:
    """(n, 3, 3) rows: screen right, screen up, view direction, for view azimuths ``az``
    (radians)."""
    e = np.radians(el)
    az = np.atleast_1d(np.asarray(az, dtype=float))
    fwd = np.stack(
        [np.sin(az) * np.cos(e), np.full_like(az, -np.sin(e)), np.cos(az) * np.cos(e)], axis=-1
    )
    right = np.stack([-np.cos(az), np.zeros_like(az), np.sin(az)], axis=-1)  # fwd × +Y, normalized
    up = np.cross(right, fwd)
    return np.stack([right, up, fwd], axis=1)


def project(
    points: np.ndarray,
    target: np.ndarray,
    basis: np.ndarray,
    scale: float,
    anchor: tuple[float, float],
) -> np.ndarray:
    """(n, …, 3) metres → (n, …, 3) pixel u, pixel v, depth under per-frame ``basis`` (n, 3, 3).

    ``target`` (n, 1…, 3) lands on the pixel ``anchor`` (u, v); ``scale`` is pixels per metre.
    """
    rel = np.einsum("nij,n...j->n...i", basis, points - target)
    u0, v0 = anchor
    return np.stack([u0 + rel[..., 0] * scale, v0 - rel[..., 1] * scale, rel[..., 2]], axis=-1)


def body_sides(names: list[str]) -> np.ndarray:
    """(J,) 0 = centre, 1 = left, 2 = right for CMU-style names (l*/r* pairs)."""
    names_set = set(names)
    out = np.zeros(len(names), dtype=np.int64)
    for j, name in enumerate(names):
        if name[:1] == "l" and "r" + name[1:] in names_set:
            out[j] = 1
        elif name[:1] == "r" and "l" + name[1:] in names_set:
            out[j] = 2
    return out


def hip_facing(positions: np.ndarray, names: list[str], parents: np.ndarray) -> np.ndarray:
    """(F,) body facing about +Y in radians (atan2(x, z) of forward), from the left/right hips.

    Forward = (left hip − right hip) × up, so a CMU skeleton in its rest pose faces +Z. Without
    an l*/r* pair under the root, the root's direction of travel stands in.
    """
    side = body_sides(names)
    kids = np.flatnonzero(parents == 0)
    left = [j for j in kids if side[j] == 1]
    right = [j for j in kids if side[j] == 2]
    if left and right:
        across = positions[:, left[0]] - positions[:, right[0]]
        fwd_x, fwd_z = -across[:, 2], across[:, 0]
    else:
        v = np.gradient(positions[:, 0], axis=0) if positions.shape[0] > 1 else np.zeros((1, 3))
        fwd_x, fwd_z = v[:, 0], v[:, 2]
    return np.arctan2(fwd_x, fwd_z)


def smooth(x: np.ndarray, width: int) -> np.ndarray:
    """Centred moving average of ``width`` samples along axis 0, edges held (``nearest``), so the
    camera does not sway with the hips."""
    if width <= 1 or x.shape[0] < 2:
        return x
    return uniform_filter1d(x, size=width, axis=0, mode="nearest")


@dataclass(frozen=True)
class CameraPath:
    """Where the camera looks in each shown frame: ``target`` (n, 3) metres, ``basis`` (n, 3, 3)
    (``view_basis``), drawn at ``scale`` pixels per metre with the target on pixel ``anchor``."""

    target: np.ndarray
    basis: np.ndarray
    scale: float
    anchor: tuple[float, float]

    def project(self, points: np.ndarray) -> np.ndarray:
        """(n, …, 3) metres in the shown frames → (n, …, 3) pixel u, v and depth."""
        expand = (slice(None),) + (None,) * (points.ndim - 2)
        return project(points, self.target[expand], self.basis, self.scale, self.anchor)

    def at(self, i: int) -> CameraPath:
        """The path of shown frame ``i`` alone (n = 1)."""
        return CameraPath(self.target[i : i + 1], self.basis[i : i + 1], self.scale, self.anchor)


def ground_height(positions_m: np.ndarray) -> float:
    """The floor (m): the 1st percentile over frames of the lowest joint."""
    return float(np.percentile(positions_m[..., 1].min(axis=1), 1))


def body_height(positions_m: np.ndarray, ground: float) -> float:
    """The figure's standing height above the floor (m): the 99th percentile over frames of the
    highest joint."""
    return float(np.percentile(positions_m[..., 1].max(axis=1), 99)) - ground


def follow(
    positions_m: np.ndarray,
    names: list[str],
    parents: np.ndarray,
    fps: float,
    frames: np.ndarray,
    cam: Camera,
    width: int,
    rows: tuple[float, float],
) -> CameraPath:
    """The chase camera over ``frames`` of a motion (F, J, 3) in metres, framing the figure in the
    image ``rows`` (top, bottom pixel) of an image ``width`` pixels wide.

    It aims at half the body's height above the root, from ``cam.side`` degrees off the hip
    facing smoothed over ``cam.lag`` seconds. Across the screen the aim follows the root smoothed
    over 0.8 s (no sway with the steps); along the view it follows the root itself, so the figure
    stays at its height in the picture even where the smoothed root lags (a cut). The zoom makes
    the body's height (seen ``cam.el`` degrees from above) fill ``cam.fill`` of the rows.
    """
    ground = ground_height(positions_m)
    height = max(body_height(positions_m, ground), 0.1)
    root = positions_m[frames, 0]
    smoothed = smooth(positions_m[:, 0], int(fps * 0.8) | 1)[frames]
    heading = smooth(np.unwrap(hip_facing(positions_m, names, parents)), int(fps * cam.lag) | 1)
    basis = view_basis(heading[frames] + np.radians(cam.side), cam.el)
    along = basis[:, 2] * [1.0, 0.0, 1.0]  # the view direction on the ground
    along /= np.linalg.norm(along, axis=1, keepdims=True)
    target = smoothed + np.sum((root - smoothed) * along, axis=1, keepdims=True) * along
    target[:, 1] = ground + height / 2
    top, bottom = rows
    scale = cam.fill * (bottom - top) / (height * np.cos(np.radians(cam.el)))
    return CameraPath(target, basis, float(scale), (width / 2, (top + bottom) / 2))
