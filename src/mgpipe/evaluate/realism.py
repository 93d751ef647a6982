"""Distribution realism: is the output's motion, 0.5 s at a time, motion the sources contain?
(docs/design.md §6)

Features, per frame of the 20-fps metre positions (``feet.resample``), all in the body's facing
frame so that neither where the motion is nor where it heads matters:

- *facing*: the heading of the horizontal vector across the hips plus across the shoulders
  (HumanML3D's; the two counter-rotate in gait, so their sum sways less than the pelvis);
- *pose*: every joint relative to the root, horizontally rotated into the facing frame, and its
  height above the sources' ground (the root's own height included);
- *velocity*: every joint's (root included) global velocity to the next frame, in that frame;
- *root speed* (horizontal, m/s) and *turn rate* (rad/s, the facing's wrapped change).

Each group is divided by its pooled-source RMS standard deviation times √(its size), so each
group has total variance 1 on the source frames: no unit and no group size dominates. A window is
``WINDOW`` consecutive frames' features side by side (0.5 s).

- Fréchet distance (the FID formula, ``scipy.linalg.sqrtm``) between windows starting at every
  frame (the most samples for the covariances), on the top ``FRECHET_DIMS`` principal components
  of the source windows (fitted on every ``STRIDE``-th), divided by the *floor*: the same
  distance between two halves of the sources split by clip (``halves``), the median over
  ``SPLITS`` seeded splits (one split swings with which clips land together: 0.35–8.2 on the
  walk); one clip: its two halves in time.
- Precision and recall (Kynkäänniemi et al. 2019) with k = 3, on windows every ``STRIDE`` frames
  (0.25 s; with every frame a window's nearest neighbours are its own 50-ms shifts, so the
  manifold would hug each clip and a real, unseen take would fall outside), in the full
  normalised window space: a sample lies inside a set's manifold if it is within the distance
  from some member to that member's k-th nearest neighbour in the set (exact distances).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy import linalg

from .feet import RATE

WINDOW = 10  # frames at 20 fps: 0.5 s
STRIDE = 5  # frames between window starts (0.25 s)
K = 3
FRECHET_DIMS = 16
SPLITS = 9
GROUPS = ("pose", "velocity", "root_speed", "turn_rate")


def body_joints(joint_names: Sequence[str], parents: np.ndarray) -> np.ndarray | None:
    """Joint indices whose positions are (l hip, r hip[, l shoulder, r shoulder]): the starts of
    the femurs and humeri (positions are bone ends, so their parents); None without femurs."""
    names = list(joint_names)
    out = []
    for bones in (("lfemur", "rfemur"), ("lhumerus", "rhumerus")):
        if all(b in names for b in bones):
            out += [int(parents[names.index(b)]) for b in bones]
        elif not out:
            return None
    return np.array(out, dtype=np.int64)


def facing(p: np.ndarray, body: np.ndarray) -> np.ndarray:
    """(F,) heading angle about +Y (0 = facing +Z, positive towards +X, as ``R_y``)."""
    across = p[:, body[0::2]] - p[:, body[1::2]]  # left minus right, per pair
    a = across.sum(axis=1)
    return np.arctan2(-a[:, 2], a[:, 0])  # forward = across × up = (−a_z, 0, a_x)


def _to_facing(v: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Rotate (F, …, 3) vectors by R_y(−θ) per frame."""
    c = np.cos(theta).reshape((-1,) + (1,) * (v.ndim - 2))
    s = np.sin(theta).reshape(c.shape)
    out = v.copy()
    out[..., 0] = c * v[..., 0] - s * v[..., 2]
    out[..., 2] = s * v[..., 0] + c * v[..., 2]
    return out


def frame_features(
    p: np.ndarray, body: np.ndarray, ground: float, rate: float = RATE
) -> dict[str, np.ndarray]:
    """Per group (``GROUPS``) an (F−1, d) array for frames 0…F−2 of one motion (20-fps metres):
    velocities need the next frame."""
    f, j = p.shape[:2]
    if f < 2:
        return {g: np.zeros((0, d)) for g, d in zip(GROUPS, (3 * j - 2, 3 * j, 1, 1))}
    theta = facing(p, body)
    rel = p - p[:, :1] * np.array([1.0, 0.0, 1.0])
    rel[..., 1] -= ground
    pose = _to_facing(rel, theta)[:-1].reshape(f - 1, -1)
    pose = np.delete(pose, [0, 2], axis=1)  # the root's own x, z are 0
    vel = _to_facing(np.diff(p, axis=0) * rate, theta[:-1]).reshape(f - 1, -1)
    speed = np.linalg.norm(np.diff(p[:, 0, [0, 2]], axis=0), axis=-1) * rate
    turn = np.angle(np.exp(1j * np.diff(theta))) * rate
    return {"pose": pose, "velocity": vel, "root_speed": speed[:, None], "turn_rate": turn[:, None]}


def group_scales(features: Sequence[dict[str, np.ndarray]]) -> dict[str, float]:
    """Per group, RMS standard deviation over the pooled frames times √(group size)."""
    out = {}
    for g in GROUPS:
        x = np.concatenate([f[g] for f in features])
        out[g] = float(np.sqrt(x.var(axis=0).sum())) if len(x) > 1 else 1.0
        out[g] = out[g] if out[g] > 0 else 1.0
    return out


def windows(
    feat: dict[str, np.ndarray], scales: dict[str, float], stride: int = STRIDE
) -> np.ndarray:
    """(n, WINDOW · D) normalised windows of one motion's frame features, every ``stride``."""
    x = np.concatenate([feat[g] / scales[g] for g in GROUPS], axis=1)
    n = (x.shape[0] - WINDOW) // stride + 1
    if n <= 0:
        return np.zeros((0, WINDOW * x.shape[1]))
    idx = np.arange(n)[:, None] * stride + np.arange(WINDOW)
    return x[idx].reshape(n, -1)


def halves(lengths: Sequence[int], seed: int = 0) -> np.ndarray:
    """(C,) bool: which half each clip goes to, balancing frames: clips in a random order
    (``seed``; 0 is longest first), each to the half with fewer frames. Deterministic."""
    n = len(lengths)
    order = sorted(range(n), key=lambda i: (-lengths[i], i))
    if seed:
        order = list(np.random.default_rng(seed).permutation(n))
    out = np.zeros(n, dtype=bool)
    size = [0, 0]
    for c in order:
        h = int(size[1] < size[0])
        out[c] = bool(h)
        size[h] += lengths[c]
    return out


class Basis:
    """The top principal axes of the source windows, for the Fréchet distance (from the smaller
    of the covariance and the Gram matrix, only the top ``dims`` eigenpairs)."""

    def __init__(self, source_windows: np.ndarray, dims: int = FRECHET_DIMS):
        self.mean = source_windows.mean(axis=0)
        x = source_windows - self.mean
        n, d = x.shape
        gram = n < d
        m = x @ x.T if gram else x.T @ x
        self.dims = int(max(min(dims, min(n, d) - 1), 1))
        top = (m.shape[0] - self.dims, m.shape[0] - 1)
        lam, vec = linalg.eigh(m, subset_by_index=top, driver="evx")
        lam, vec = np.maximum(lam[::-1], 0.0), vec[:, ::-1]
        axes = (x.T @ vec) / np.sqrt(np.where(lam > 0, lam, 1.0)) if gram else vec
        self.axes = axes.T
        total = float(np.trace(m))
        self.explained = float(lam.sum() / total) if total > 0 else 1.0

    def project(self, x: np.ndarray) -> np.ndarray:
        return (x - self.mean) @ self.axes.T


def frechet(a: np.ndarray, b: np.ndarray) -> float:
    """Fréchet distance between Gaussians fitted to two sample sets (n, d); NaN with < 2
    samples in either."""
    if len(a) < 2 or len(b) < 2:
        return float("nan")
    mu = a.mean(axis=0) - b.mean(axis=0)
    ca, cb = np.atleast_2d(np.cov(a, rowvar=False)), np.atleast_2d(np.cov(b, rowvar=False))
    root = linalg.sqrtm(ca @ cb)
    if not np.isfinite(root).all():  # a singular product: the usual tiny ridge
        eps = 1e-6 * np.eye(ca.shape[0])
        root = linalg.sqrtm((ca + eps) @ (cb + eps))
    tr = float(np.trace(np.real(root)))
    return float(max(mu @ mu + np.trace(ca) + np.trace(cb) - 2.0 * tr, 0.0))


def sq_dists(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(len(a), len(b)) squared Euclidean distances, by one matrix product."""
    d2 = np.einsum("ij,ij->i", a, a)[:, None] + np.einsum("ij,ij->i", b, b)[None, :] - 2 * a @ b.T
    return np.maximum(d2, 0.0)


def radii(x: np.ndarray, k: int = K, chunk: int = 512) -> np.ndarray:
    """(n,) distance from each sample to its k-th nearest other sample (inf with ≤ k samples).
    Exact, by blocks of one matrix product: in ~2,000 dimensions a k-d tree prunes nothing."""
    if len(x) <= k:
        return np.full(len(x), np.inf)
    out = np.empty(len(x))
    for a in range(0, len(x), chunk):
        d2 = sq_dists(x[a : a + chunk], x)
        d2[np.arange(d2.shape[0]), a + np.arange(d2.shape[0])] = np.inf  # not itself
        out[a : a + chunk] = np.sqrt(np.partition(d2, k - 1, axis=1)[:, k - 1])
    return out


def inside(ref: np.ndarray, ref_radii: np.ndarray, x: np.ndarray, chunk: int = 512) -> np.ndarray:
    """(len(x),) bool: inside the union of the balls around ``ref`` (exact, blocks as
    ``radii``)."""
    out = np.zeros(len(x), dtype=bool)
    if not len(x) or not len(ref):
        return out
    r2 = (ref_radii**2) * (1 + 1e-9) + 1e-12  # a duplicate of a member is inside
    for a in range(0, len(x), chunk):
        out[a : a + chunk] = (sq_dists(x[a : a + chunk], ref) <= r2[None, :]).any(axis=1)
    return out


def held_out_precision(x: np.ndarray, clip: np.ndarray, k: int = K) -> np.ndarray:
    """(C,) per clip label 0…C−1 of the windows ``x``, the share of its windows inside the
    manifold of the other clips' windows (radii among those): how an unseen take scores. One
    distance matrix for all folds."""
    d2 = sq_dists(x, x)
    np.fill_diagonal(d2, np.inf)
    out = np.full(int(clip.max()) + 1 if len(clip) else 0, np.nan)
    for c in range(out.size):
        mine, rest = clip == c, clip != c
        if not mine.any() or rest.sum() <= k:
            continue
        block = d2[np.ix_(rest, rest)]
        r2 = np.partition(block, k - 1, axis=1)[:, k - 1] * (1 + 1e-9) + 1e-12
        out[c] = float((d2[np.ix_(mine, rest)] <= r2[None, :]).any(axis=1).mean())
    return out


def precision_recall(real: np.ndarray, fake: np.ndarray, k: int = K) -> tuple[float, float]:
    """Kynkäänniemi et al.: share of ``fake`` inside the real manifold, of ``real`` inside the
    fake one."""
    if not len(real) or not len(fake):
        return float("nan"), float("nan")
    p = float(inside(real, radii(real, k), fake).mean())
    r = float(inside(fake, radii(fake, k), real).mean())
    return p, r
