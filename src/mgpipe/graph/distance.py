"""Segment-to-segment distances: how well the end of segment i blends into the start of segment j.

Entry (i, j) compares the last ``Nb`` frames of segment i with the first ``Nb`` frames of segment j,
frame by frame (docs/design.md §1.2). Two metrics:

``joint_angle`` (the report's)
    Geodesic angle ``2·arccos|<q1, q2>|`` between local joint rotations, summed over bones with
    dofs and frames. The root is compared by its global rotation with the facing (yaw about Y)
    removed, so heading and ground position never count: transitions are re-aligned anyway.
    Stored normalised as mean degrees per bone-with-dofs per frame (weighted: by the sum of
    weights) so a threshold means the same for any ``Nb`` or skeleton; ``raw`` keeps the report's
    plain (weighted) sum in degrees.

``pointcloud`` (Kovar et al. 2002)
    Global joint positions over the window, optimally aligned by a rotation about Y plus a
    ground-plane translation (Kovar's closed form), mean squared distance per joint per frame in
    metres² (so it does not depend on the ASF length unit).

Both are computed as matrix products over row blocks (no loop over pairs), so memory is bounded by
the block size, not N². ``write_distances`` streams the blocks straight into the HDF5 file.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Iterator, Mapping
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any, TypeVar

import h5py
import numpy as np
from scipy.spatial.transform import Rotation

from ..core.blas import blas_one_thread
from ..core.errors import InputError
from ..io.atomic import atomic_path, check_room, deferred_interrupt
from ..io.h5 import FORMAT_VERSION, H5Input, open_h5
from ..motion.kinematics import Rig
from ..motion.rotations import root_facing, rot_y
from .segments import Segments

DISTANCES_FORMAT = "mgpipe-distances"
METRICS = ("joint_angle", "pointcloud")
UNITS = {"joint_angle": "deg per bone per frame", "pointcloud": "m^2 per joint per frame"}
# Work sizes. joint_angle: blocks of 64 rows, tiles of ~2^17 cells (1 MB: acc and tmp stay in
# L2) so each (4 × tile) slice of the right features is read from cache. pointcloud: blocks of up
# to 256 rows (its right features, Nb·J·3 per segment, are re-read once per block) and column
# tiles of 4096 (bounded temporaries at N = 20 000).
_ROWS_JOINT_ANGLE = 64
_ROWS_POINTCLOUD = 256
_TILE_CELLS = 1 << 17
_COLS_POINTCLOUD = 4096
# Off-diagonal values in the quantile sample of the auto threshold (docs/formats.md, Graph).
SAMPLE_VALUES = 4_000_000
T = TypeVar("T")


@dataclass
class DistanceResult:
    """In-memory distances (small N; large N goes through ``write_distances``)."""

    distances: np.ndarray  # (N, N) normalised
    raw: np.ndarray | None  # (N, N) joint_angle only: the report's sum in degrees
    metric: str
    units: str
    blend: int
    segments_fingerprint: str


def parse_weights(text: str | None) -> dict[str, float]:
    """``"lfemur=2,rfemur=2"`` → ``{"lfemur": 2.0, "rfemur": 2.0}`` (empty/None → {})."""
    out: dict[str, float] = {}
    if not text:
        return out
    for item in text.split(","):
        item = item.strip()
        if not item:
            continue
        name, sep, value = item.partition("=")
        try:
            w = float(value)
        except ValueError:
            w = float("nan")
        if not sep or not name.strip() or not np.isfinite(w) or w < 0:
            raise InputError.of_option(
                "--weights", "expected --weights as bone=w,… with finite w ≥ 0", f"found {item!r}"
            )
        out[name.strip()] = w
    return out


def _window_rows(seg: Segments) -> tuple[np.ndarray, np.ndarray]:
    """(N, Nb) rows of the last Nb frames of each segment and of the first Nb frames."""
    nb = seg.blend
    k = np.arange(nb)
    start = seg.seg_row_start
    stop = seg.seg_row_stop
    if np.any(stop - start < nb):
        bad = int(np.argmax(stop - start < nb))
        raise InputError(
            seg.path,
            None,
            f"expected every segment to have at least Nb={nb} frames",
            f"found segment {bad} with {int(stop[bad] - start[bad])}",
        )
    return (stop - nb)[:, None] + k, start[:, None] + k


def root_tilt(root_local: np.ndarray, root_axis: np.ndarray) -> np.ndarray:
    """Root rotation with the facing removed, as (…, 4) xyzw quaternions.

    ``G = C·M·Cᵀ`` is decomposed as ``G = R_y(θ)·R_rest`` with ``θ = atan2(G[0,2], G[2,2])``
    (the root facing of docs/design.md §1.5); ``R_rest`` (tilt and roll) is what is compared.
    """
    shape = root_local.shape[:-1]
    m = Rotation.from_quat(root_local.reshape(-1, 4)).as_matrix()
    if not np.allclose(root_axis, np.eye(3)):
        m = root_axis @ m @ root_axis.T
    rest = np.swapaxes(rot_y(root_facing(m)), -1, -2) @ m
    return Rotation.from_matrix(rest).as_quat().reshape(shape + (4,))


def _bone_weights(seg: Segments, rig: Rig, weights: Mapping[str, float]) -> np.ndarray:
    """(J,) weight per joint: 1 for bones with dofs (the root always counts), 0 for the rest."""
    w = np.array([1.0 if (j == 0 or rig.rot_dofs[j]) else 0.0 for j in range(rig.n_joints)])
    index = {n: j for j, n in enumerate(seg.joint_names)}
    for name, value in weights.items():
        if name not in index:
            raise InputError.of_option(
                "--weights", "expected --weights to name bones of the skeleton", f"found {name!r}"
            )
        j = index[name]
        if w[j] == 0.0 and value != 0.0:
            raise InputError.of_option(
                "--weights",
                "expected --weights only on bones with dofs (others never move)",
                f"found {name!r}",
            )
        w[j] = value
    if w.sum() <= 0:
        raise InputError.of_option(
            "--weights", "expected --weights with a positive sum", "found all zero"
        )
    return w


def _joint_weights(seg: Segments, weights: Mapping[str, float]) -> np.ndarray:
    """(J,) point weights for the point cloud: every joint 1 unless overridden."""
    w = np.ones(len(seg.joint_names))
    index = {n: j for j, n in enumerate(seg.joint_names)}
    for name, value in weights.items():
        if name not in index:
            raise InputError.of_option(
                "--weights", "expected --weights to name joints of the skeleton", f"found {name!r}"
            )
        w[index[name]] = value
    if w.sum() <= 0:
        raise InputError.of_option(
            "--weights", "expected --weights with a positive sum", "found all zero"
        )
    return w


class DistancePlan:
    """Features of both windows, prepared once, and the kernels: ``cross(rows, cols)`` (any
    rows against any start windows, ``block(a, b)`` for rows [a, b)), ``pairs`` for explicit
    pairs; ``iter_blocks`` runs ``block`` over all rows."""

    def __init__(self, seg: Segments, metric: str, weights: Mapping[str, float]) -> None:
        if metric not in METRICS:
            raise InputError.of_option(
                "--metric", f"expected --metric one of {', '.join(METRICS)}", f"found {metric!r}"
            )
        if seg.n == 0:
            raise InputError(seg.path, None, "expected at least one segment", "found none")
        self.metric = metric
        self.path = seg.path
        self.n = seg.n
        self.nb = seg.blend
        last, first = _window_rows(seg)
        if metric == "joint_angle":
            rig = seg.rig
            w = _bone_weights(seg, rig, weights)
            joints = np.flatnonzero(w > 0)
            q = seg.local_rotations
            ql = q[last[:, :, None], joints]  # (N, Nb, B, 4)
            qf = q[first[:, :, None], joints]
            if joints[0] == 0:  # root: compare tilt/roll only
                ql[:, :, 0] = root_tilt(ql[:, :, 0], rig.axes[0])
                qf[:, :, 0] = root_tilt(qf[:, :, 0], rig.axes[0])
            nb, b = ql.shape[1], ql.shape[2]
            # (K, N, 4) both, K = Nb·B (frame offset, bone) pairs; the right one is used transposed.
            self.left = np.ascontiguousarray(ql.reshape(self.n, nb * b, 4).transpose(1, 0, 2))
            self.right = np.ascontiguousarray(qf.reshape(self.n, nb * b, 4).transpose(1, 0, 2))
            self.k_weight = np.tile(w[joints], nb)
            self.unweighted = bool(np.all(self.k_weight == 1.0))
            self.scale = 1.0 / (nb * w[joints].sum())  # raw → mean degrees per bone per frame
            self.k_group = np.tile(np.arange(b), nb)  # (K,) bone of each (frame, bone) term
            self.units = UNITS[metric]
        else:
            w = _joint_weights(seg, weights)
            pw = np.broadcast_to(w, (self.nb, w.size)).ravel()
            pw = pw / pw.sum()  # Kovar: weights sum to 1
            mpu = seg.meters_per_unit
            pl = (seg.positions[last] * mpu).reshape(self.n, -1, 3)  # (N, P, 3), P = Nb·J
            pr = (seg.positions[first] * mpu).reshape(self.n, -1, 3)
            (lx, lz, ly), self.left_const = self._cloud(pl, pw)
            (rx, rz, ry), self.right_const = self._cloud(pr, pw)
            # Right-hand features stored (N, ·) so a column tile is a contiguous row slice.
            self.left_xz = np.ascontiguousarray(np.concatenate([lx, lz], axis=1))
            self.left_y = ly
            self.right_c = np.ascontiguousarray(np.concatenate([rx, rz], axis=1))
            self.right_s = np.ascontiguousarray(np.concatenate([rz, -rx], axis=1))
            self.right_y = ry
            self.units = UNITS[metric]

    @staticmethod
    def _cloud(p: np.ndarray, w: np.ndarray) -> tuple[tuple[np.ndarray, ...], np.ndarray]:
        """Centred ground coordinates (weights folded in) and Σw|p−p̄_xz|² per segment."""
        xbar = p[:, :, 0] @ w
        zbar = p[:, :, 2] @ w
        x = p[:, :, 0] - xbar[:, None]
        z = p[:, :, 2] - zbar[:, None]
        y = p[:, :, 1]
        sw = np.sqrt(w)
        const = (x * x + z * z + y * y) @ w
        return (x * sw, z * sw, y * sw), const

    def default_rows(self) -> int:
        """Rows per block: enough blocks for the threads, few enough that the right-hand
        features (read once per block) are not re-read from memory thousands of times."""
        cap = _ROWS_JOINT_ANGLE if self.metric == "joint_angle" else _ROWS_POINTCLOUD
        return max(8, min(cap, -(-self.n // 8)))

    def block(self, a: int, b: int) -> tuple[np.ndarray, np.ndarray | None]:
        """Rows [a, b) of the (normalised, raw) matrices, computed in column tiles."""
        return self.cross(slice(a, b), slice(0, self.n))

    def group_distances(self, pivot: int, left: str = "end") -> np.ndarray:
        """joint_angle: (N, B) each bone's share of d(window, start window of ``pivot``) — every
        share is itself a metric (a sum of geodesic angles), so per-bone pivot bounds add up."""
        lq = self.left if left == "end" else self.right
        dot = np.einsum("knc,kc->kn", lq, self.right[:, pivot])
        np.abs(dot, out=dot)
        np.minimum(dot, 1.0, out=dot)
        ang = np.arccos(dot, out=dot) * (self.k_weight * (360.0 / np.pi) * self.scale)[:, None]
        out = np.zeros((int(self.k_group.max()) + 1, self.n))
        np.add.at(out, self.k_group, ang)
        return out.T.copy()

    def pairs(self, i: np.ndarray, j: np.ndarray) -> np.ndarray:
        """(P,) normalised d_ij for explicit pairs (the same terms, summed in the same order as
        ``cross``; the 4-term dot products are rounded without BLAS, so entries may differ from
        the matrix's in the last bits)."""
        out = np.empty(i.size)
        step = 2048
        for a in range(0, i.size, step):
            b = min(a + step, i.size)
            if self.metric == "joint_angle":
                dot = np.einsum("kpc,kpc->kp", self.left[:, i[a:b]], self.right[:, j[a:b]])
                np.abs(dot, out=dot)
                np.minimum(dot, 1.0, out=dot)
                np.arccos(dot, out=dot)
                if not self.unweighted:
                    dot *= self.k_weight[:, None]
                out[a:b] = dot.sum(axis=0) * (360.0 / np.pi) * self.scale
            else:
                ii, jj = i[a:b], j[a:b]
                lxz = self.left_xz[ii]
                sc = np.einsum("pc,pc->p", lxz, self.right_c[jj])
                ss = np.einsum("pc,pc->p", lxz, self.right_s[jj])
                yy = np.einsum("pc,pc->p", self.left_y[ii], self.right_y[jj])
                d = -2.0 * (np.hypot(sc, ss) + yy) + self.left_const[ii] + self.right_const[jj]
                out[a:b] = np.maximum(d, 0.0)
        return out

    def cross(
        self, rows: slice | np.ndarray, cols: slice | np.ndarray, left: str = "end"
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """(normalised, raw) distances of windows ``rows`` against the start windows ``cols``.

        ``left="end"``: the rows' end windows (the transition distances); ``left="start"``: their
        start windows (pivot features compare start windows with each other). Row and column
        subsets (index arrays) go through the same tiles and products as whole blocks, so an
        entry does not depend on which block computed it.
        """
        if self.metric == "joint_angle":
            lq = (self.left if left == "end" else self.right)[:, rows]  # (K, r, 4)
            rq = self.right[:, cols]  # (K, c, 4)
            r, n = lq.shape[1], rq.shape[1]
            raw = np.empty((r, n))
            tile = max(256, _TILE_CELLS // max(r, 1))  # a tile of ~1 MB stays in cache
            acc = np.empty((r, min(tile, n)))
            tmp = np.empty_like(acc)
            for c0 in range(0, n, tile):
                c1 = min(c0 + tile, n)
                w = c1 - c0
                at, tt = acc[:, :w], tmp[:, :w]
                at[:] = 0.0
                for k in range(lq.shape[0]):
                    np.matmul(lq[k], rq[k, c0:c1].T, out=tt)
                    np.abs(tt, out=tt)
                    np.minimum(tt, 1.0, out=tt)
                    np.arccos(tt, out=tt)
                    if not self.unweighted:
                        tt *= self.k_weight[k]
                    at += tt
                raw[:, c0:c1] = at
            raw *= 360.0 / np.pi  # 2·arccos, in degrees
            return raw * self.scale, raw
        # Σw(a·b) and Σw(a×b) of the centred ground coordinates: the optimal rotation about Y
        # leaves Σw|a|² + Σw|b|² − 2·sqrt(Sc² + Ss²) in the plane (Kovar et al. 2002, closed form).
        if left == "end":
            l_xz, l_y, l_c = self.left_xz[rows], self.left_y[rows], self.left_const[rows]
        else:  # a start window as the left one: its features are the right ones (un-rotated)
            l_xz, l_y, l_c = self.right_c[rows], self.right_y[rows], self.right_const[rows]
        r_c, r_s = self.right_c[cols], self.right_s[cols]
        r_y, r_k = self.right_y[cols], self.right_const[cols]
        r, n = l_xz.shape[0], r_c.shape[0]
        d = np.empty((r, n))
        for c0 in range(0, n, _COLS_POINTCLOUD):
            c1 = min(c0 + _COLS_POINTCLOUD, n)
            sc = l_xz @ r_c[c0:c1].T
            ss = l_xz @ r_s[c0:c1].T
            dt = np.hypot(sc, ss, out=sc)
            dt += l_y @ r_y[c0:c1].T
            dt *= -2.0
            dt += l_c[:, None]
            dt += r_k[None, c0:c1]
            d[:, c0:c1] = dt
        np.maximum(d, 0.0, out=d)  # rounding can dip below zero at d ≈ 0
        return d, None


def default_threads() -> int:
    """Row threads when none are asked for: the CPUs this process may use, at most 4."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return min(cores or 1, 4)


def progress_bar(total: int, desc: str, progress: bool | None, n: int):
    """A tqdm bar on stderr, or None. ``progress=None``: only on a terminal and for N ≥ 3000
    (log files of workflow jobs stay free of bar redraws)."""
    if progress is None:
        progress = sys.stderr.isatty() and n >= 3000
    if not progress:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="row", desc=desc, file=sys.stderr)


def shard_label(shard: tuple[int, int] | None, rows: tuple[int, int] | None = None) -> str:
    """``""`` for a single run, ``", shard K/S (rows A:B)"`` for a shard (bars and messages)."""
    if shard is None or shard == (1, 1):
        return ""
    span = f" (rows {rows[0]}:{rows[1]})" if rows is not None else ""
    return f", shard {shard[0]}/{shard[1]}{span}"


def ordered_blocks(
    fn: Callable[[int, int], T],
    spans: list[tuple[int, int]],
    bar=None,
    threads: int | None = None,
) -> Iterator[tuple[int, int, T]]:
    """``fn(a, b)`` over row spans on a few threads, yielded in order with at most 2·workers
    results in flight (bounded memory). numpy releases the GIL in matmul and ufuncs, so two
    threads use both cores of a laptop."""
    workers = max(1, min(threads or default_threads(), len(spans)))
    with blas_one_thread(), ThreadPoolExecutor(max_workers=workers) as ex:
        queue: list = []
        for s in spans + [None] * (2 * workers):
            if s is not None:
                queue.append((s, ex.submit(fn, *s)))
            if queue and (len(queue) >= 2 * workers or s is None):
                (a, b), fut = queue.pop(0)
                out = fut.result()
                if bar is not None:
                    bar.update(b - a)
                yield a, b, out
    if bar is not None:
        bar.close()


def shard_slice(count: int, shard: tuple[int, int] | None) -> slice:
    """Shard ``(k, S)`` (k = 1…S) of ``count`` work units: the k-th of S nearly equal runs."""
    if shard is None:
        return slice(0, count)
    k, s = shard
    return slice((k - 1) * count // s, k * count // s)


def dense_spans(plan: DistancePlan, rows: int | None, shard: tuple[int, int] | None):
    """Row blocks of the whole matrix (one fixed partition, whatever the shard: every block has
    the same shape, so the same entries, in a shard as in a single run) and the shard's run."""
    rows = rows or plan.default_rows()
    spans = [(a, min(a + rows, plan.n)) for a in range(0, plan.n, rows)]
    return spans[shard_slice(len(spans), shard)]


def iter_blocks(
    plan: DistancePlan,
    rows: int | None,
    progress: bool | None,
    shard: tuple[int, int] | None = None,
    threads: int | None = None,
) -> Iterator[tuple[int, int, np.ndarray, np.ndarray | None]]:
    """Yield ``(a, b, distances[a:b], raw[a:b] or None)`` for the rows of ``shard`` (default
    all) in row order, computed on ``threads`` worker threads with at most 2·workers blocks in
    memory; each block is checked finite."""
    spans = dense_spans(plan, rows, shard)
    lo, hi = (spans[0][0], spans[-1][1]) if spans else (0, 0)
    bar = progress_bar(
        hi - lo, f"distances ({plan.metric}{shard_label(shard, (lo, hi))})", progress, plan.n
    )
    for a, b, (d, r) in ordered_blocks(plan.block, spans, bar, threads):
        check_distances(d, a, plan.path)
        yield a, b, d, r


def sample_rows(n: int) -> np.ndarray:
    """Rows whose off-diagonal entries make the quantile sample: all rows while N(N−1) ≤
    SAMPLE_VALUES, else every ``ceil(N(N−1)/SAMPLE_VALUES)``-th row from row 0 (the dense and
    the sparse stage read the same rows, so the auto threshold is the same)."""
    if n < 2:
        return np.zeros(0, dtype=np.int64)
    step = max(1, int(np.ceil(n * (n - 1) / SAMPLE_VALUES)))
    return np.arange(0, n, step, dtype=np.int64)


def parse_shard(text: str | None) -> tuple[int, int] | None:
    """``"K/S"`` (1 ≤ K ≤ S) → (K, S); ``None`` → None (a single run)."""
    if text is None:
        return None
    k, sep, s = text.partition("/")
    try:
        kk, ss = int(k), int(s)
    except ValueError:
        kk = ss = 0
    if not sep or not (1 <= kk <= ss):
        raise InputError.of_option(
            "--shard", "expected --shard K/S with 1 ≤ K ≤ S", f"found {text!r}"
        )
    return kk, ss


def check_distances(d: np.ndarray, a: int, path: str | None = None) -> None:
    """Raise naming the first entry of the row block starting at row ``a`` that is not a
    distance: not finite, or negative (both metrics are ≥ 0 by construction)."""
    bad = ~(np.isfinite(d) & (d >= 0))
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise InputError(
            path or None,
            None,
            "expected finite distances ≥ 0 (finite rotations and positions in segments)",
            f"found {d[i, j]} at ({a + i}, {j})",
        )


def chunk_rows(n: int) -> int:
    """Rows per stored chunk of an N×N matrix: a power of two (so the 64-row blocks fill whole
    chunks), ~1 MB per chunk, at least 1."""
    rows = 1
    while rows < 64 and 2 * rows * n * 8 <= 1 << 20:
        rows *= 2
    return min(rows, max(n, 1))


def compute_distances(
    seg: Segments,
    metric: str = "joint_angle",
    weights: Mapping[str, float] | None = None,
    *,
    rows: int | None = None,
    progress: bool | None = False,
) -> DistanceResult:
    """All N×N distances in memory (fine up to a few thousand segments)."""
    plan = DistancePlan(seg, metric, weights or {})
    dist = np.empty((plan.n, plan.n))
    raw = np.empty((plan.n, plan.n)) if metric == "joint_angle" else None
    for a, b, d, r in iter_blocks(plan, rows, progress):
        dist[a:b] = d
        if raw is not None:
            raw[a:b] = r
    return DistanceResult(dist, raw, metric, plan.units, seg.blend, seg.fingerprint)


def write_header(
    h5: h5py.File,
    plan: DistancePlan,
    seg: Segments,
    weights: Mapping[str, float],
    layout: str,
    shard: tuple[int, int] | None,
) -> None:
    """Attributes shared by both layouts (docs/formats.md, Distances)."""
    a_ = h5.attrs
    a_["format"] = DISTANCES_FORMAT
    a_["format_version"] = FORMAT_VERSION
    a_["layout"] = layout
    a_["metric"] = plan.metric
    a_["units"] = plan.units
    a_["blend"] = seg.blend
    a_["length"] = seg.length
    a_["segments"] = plan.n
    a_["shard"], a_["shards"] = shard or (1, 1)
    a_["segments_fingerprint"] = seg.fingerprint
    a_["weights"] = ",".join(f"{k}={v:g}" for k, v in sorted(weights.items()))


def write_distances(
    path: str | os.PathLike,
    seg: Segments,
    metric: str = "joint_angle",
    weights: Mapping[str, float] | None = None,
    *,
    rows: int | None = None,
    progress: bool | None = None,
    shard: tuple[int, int] | None = None,
    threads: int | None = None,
) -> dict:
    """Stream the matrices into ``path`` block by block (memory independent of N²), computing
    blocks on ``threads`` threads (default: :func:`default_threads`).

    ``shard=(k, S)`` writes only the k-th of S runs of row blocks (rows ``@row_start`` …
    ``@row_stop``−1); ``mgpipe merge-distances`` joins the S shards into the single run's file."""
    weights = dict(weights or {})
    plan = DistancePlan(seg, metric, weights)
    n = plan.n
    spans = dense_spans(plan, rows, shard)
    lo, hi = (spans[0][0], spans[-1][1]) if spans else (0, 0)
    dmin, dmax = np.inf, -np.inf
    matrices = 2 if metric == "joint_angle" else 1
    check_room(
        path, matrices * 8 * (hi - lo) * n + (1 << 20), f"{matrices} {hi - lo}×{n} float64 matrices"
    )
    chunks = (min(chunk_rows(n), max(hi - lo, 1)), max(n, 1))
    # on disk, not in memory (N² is large): the room is checked above; Ctrl-C waits for a block
    with atomic_path(path) as tmp, deferred_interrupt() as interrupt:
        with h5py.File(tmp, "w", rdcc_nbytes=64 << 20, rdcc_nslots=10007) as h5:
            write_header(h5, plan, seg, weights, "dense", shard)
            h5.attrs["row_start"], h5.attrs["row_stop"] = lo, hi
            kw = {"dtype": "f8", "track_times": False, "fletcher32": True, "chunks": chunks}
            ds = h5.create_dataset("distances", shape=(hi - lo, n), **kw)
            raw = h5.create_dataset("raw", shape=(hi - lo, n), **kw) if matrices == 2 else None
            if raw is not None:
                h5.attrs["raw_units"] = "deg (sum over bones and frames)"
                h5.attrs["raw_scale"] = 1.0 / plan.scale
            for a, b, d, r in iter_blocks(plan, rows, progress, shard, threads):
                ds[a - lo : b - lo] = d
                if raw is not None:
                    raw[a - lo : b - lo] = r
                dmin, dmax = min(dmin, float(d.min())), max(dmax, float(d.max()))
                interrupt.check()
    return {
        "segments": n,
        "rows": (lo, hi),
        "metric": metric,
        "units": plan.units,
        "min": dmin,
        "max": dmax,
        "layout": "dense",
    }


@dataclass
class DistanceFile:
    """An open distances file. ``distances``: a checked dataset (dense layout: slice rows to
    read; a corrupt chunk is an InputError) or a ``mgpipe.graph.sparse.SparseDistances``
    (csr layout, in memory)."""

    h5: H5Input
    distances: Any
    metric: str
    units: str
    blend: int
    segments_fingerprint: str
    path: str
    layout: str = "dense"

    def close(self) -> None:
        self.h5.close()

    def __enter__(self) -> DistanceFile:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def open_distances(path: str | os.PathLike) -> DistanceFile:
    """Open a complete distances file of either layout and check it (clear error otherwise)."""
    h5 = open_h5(path, DISTANCES_FORMAT, "distances", "mgpipe distances")
    try:
        a = h5.attrs
        layout = str(a.get("layout", "dense"))
        if int(a.get("shards", 1)) != 1:
            raise InputError(
                path,
                None,
                "expected a complete distances file (join shards with 'mgpipe merge-distances')",
                f"found shard {int(a['shard'])}/{int(a['shards'])}",
            )
        if layout == "csr":
            from .sparse import read_sparse

            dist: Any = read_sparse(h5, path)
        elif layout == "dense":
            dist = h5["distances"]  # missing or corrupt: the typed error with the rebuild hint
            if dist.ndim != 2 or dist.shape[0] != dist.shape[1]:
                raise InputError(
                    path, None, "expected a square distances matrix", f"found shape {dist.shape}"
                )
        else:
            raise InputError(path, None, "expected @layout 'dense' or 'csr'", f"found {layout!r}")
        return DistanceFile(
            h5,
            dist,
            str(a["metric"]),
            str(a["units"]),
            int(a["blend"]),
            str(a["segments_fingerprint"]),
            str(path),
            layout,
        )
    except BaseException:
        h5.close()
        raise
