"""Why mirrored segments sit far from plain ones (issue 21, investigation b).

Run: nice -n 10 python benchmarks/mirror_gap.py [--datasets walk,walker_back_side]
     [--work /tmp/mirror_gap]

Per dataset, segments with ``segment.mirror`` (L=30, Nb=10) and their joint-angle distances are
built (cached in ``--work``), then it prints:

- the mapping checks: dofs mapped exactly (``MirrorPlan.exact``) and the largest projection
  loss; the mirrored clips' FK positions against the reflected positions of their sources on
  the reflected skeleton (must be ~0 if the rotations are mapped right) and on the skeleton
  itself (the skeleton's left-right asymmetry); the root facing of a mirror against minus the
  source's; mirrored-to-mirrored distances against the plain-to-plain ones (the joint-angle
  metric is invariant under an exact mirror, so they must agree);
- nearest-neighbour distances (deg/bone/frame, the graph's d_ij): plain → nearest plain of
  another clip, mirrored → nearest plain (any clip), and the auto threshold's value;
- which bones carry the gap: per bone, the mean geodesic angle of the blend windows of each
  mirrored segment against its nearest plain one, minus the same for each plain segment against
  its nearest plain one of another clip;
- the actor's asymmetry in the plain clips, by mean posture: the geodesic angle between each
  bone's mean local rotation and the mirror of its partner's (a midline bone: of its own; 0 for
  a symmetric actor, whatever the gait phase).
"""

from __future__ import annotations

import argparse
import glob
import sys
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from mgpipe.graph.build import build_graph
from mgpipe.graph.distance import write_distances
from mgpipe.graph.distances_file import open_distances
from mgpipe.graph.metrics.joint_angle import root_tilt
from mgpipe.graph.segments import read_segments, write_segments
from mgpipe.io.store import convert
from mgpipe.motion.blend import root_global
from mgpipe.motion.kinematics import forward_kinematics
from mgpipe.motion.mirror import mirror_plan, mirror_pose, mirror_residual, mirrored_rig
from mgpipe.motion.rotations import root_facing

REPO = Path(__file__).resolve().parents[1]
DATA = REPO.parent / "shared" / "data"
SETS = {
    "walk": (REPO / "data/walk", "16.asf", "*.amc"),
    "walker_fwd3": (DATA / "walker_fwd3", "walker.ASF", "*.AMC"),
    "walker_back_side": (DATA / "walker_back_side", "walker.ASF", "*.AMC"),
}


def build(name: str, work: Path):
    root, asf, pattern = SETS[name]
    out = work / name
    (out / "clips").mkdir(parents=True, exist_ok=True)
    clips = []
    for a in sorted(glob.glob(str(root / pattern))):
        h = out / "clips" / (Path(a).stem + ".h5")
        if not h.exists():
            convert(root / asf, a, h)
        clips.append(h)
    if not (out / "segments.h5").exists():
        write_segments(out / "segments.h5", clips, 30, 10, mirror=True)
    seg = read_segments(out / "segments.h5")
    if not (out / "distances.h5").exists():
        write_distances(out / "distances.h5", seg, "joint_angle", None, progress=False)
    with open_distances(out / "distances.h5") as df:
        d = df.distances[()]
    return seg, d


def window_angles(seg, rows_a: np.ndarray, rows_b: np.ndarray) -> np.ndarray:
    """(pairs, J) mean geodesic angle (deg) per bone between frame rows a and b (pairs, Nb);
    the root by its facing-free tilt, as the metric compares it."""
    q = seg.local_rotations
    qa, qb = q[rows_a].copy(), q[rows_b].copy()
    axis = seg.rig.axes[0]
    qa[..., 0, :], qb[..., 0, :] = root_tilt(qa[..., 0, :], axis), root_tilt(qb[..., 0, :], axis)
    dot = np.abs(np.sum(qa * qb, axis=-1)).clip(0, 1)
    return np.degrees(2 * np.arccos(dot)).mean(axis=1)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--datasets", default="walk,walker_back_side")
    ap.add_argument("--work", default="/tmp/mirror_gap")
    args = ap.parse_args()
    for name in args.datasets.split(","):
        root = SETS[name][0]
        if not root.exists():
            print(f"{name}: skipped, {root} not present")
            continue
        seg, d = build(name, Path(args.work))
        rig = seg.rig
        plan = mirror_plan(rig)
        mir_clip = seg.clip_mirrored
        n_plain = int((~mir_clip).sum())
        print(f"\n{name}: {n_plain} clips + mirrors, {seg.n} segments; plane normal {plan.normal}")
        inexact = [rig.names[j] for j in range(rig.n_joints) if not plan.exact[j]]
        # mapping checks, per plain clip against its mirror (clip k + n_plain)
        off = seg.clip_offset
        res_refl, res_same, facing_err, loss = [], [], [], np.zeros(rig.n_joints)
        refl = mirrored_rig(rig, plan)
        for c in range(n_plain):
            a, b = off[c], off[c + 1]
            t, q = seg.root_translation[a:b], seg.local_rotations[a:b]
            tm, qm, lo = mirror_pose(plan, rig, t, q)
            loss = np.maximum(loss, lo)
            p = seg.positions[a:b]
            on_refl = forward_kinematics(refl, tm, qm, rotations=False)[0]
            res_refl.append(mirror_residual(plan, rig, p, on_refl).max())
            stored = seg.positions[off[c + n_plain] : off[c + n_plain + 1]]
            res_same.append(mirror_residual(plan, rig, p, stored).max())
            f0 = root_facing(root_global(q[:, 0], rig.axes[0]))
            f1 = root_facing(
                root_global(
                    seg.local_rotations[off[c + n_plain] : off[c + n_plain + 1], 0], rig.axes[0]
                )
            )
            facing_err.append(np.degrees(np.abs(np.angle(np.exp(1j * (f1 + f0))))).max())
        mpu = seg.meters_per_unit * 100
        print(
            f"  mapping: inexact dofs {inexact or 'none'}, projection loss max {loss.max():.2g}°;"
            f" mirrored FK vs reflected source: on the reflected skeleton max "
            f"{max(res_refl) * mpu:.2g} cm, on the skeleton itself max "
            f"{max(res_same) * mpu:.2f} cm;"
            f" facing(mirror) + facing(source) max {max(facing_err):.2g}°"
        )
        seg_m = mir_clip[seg.seg_clip]
        plain, mirr = np.flatnonzero(~seg_m), np.flatnonzero(seg_m)
        # metric invariance: mirrored i → mirrored j equals plain i → plain j
        dpp = d[np.ix_(plain, plain)]
        dmm = d[np.ix_(mirr, mirr)]
        print(
            f"  d(mirror i, mirror j) − d(plain i, plain j): max |Δ| {np.abs(dmm - dpp).max():.2g}"
        )
        same_clip = seg.seg_clip[plain][:, None] == seg.seg_clip[plain][None, :]
        pp_other = np.where(same_clip, np.inf, dpp).min(axis=1)
        nat = seg.natural_next()
        dp_any = dpp.copy()
        np.fill_diagonal(dp_any, np.inf)
        for k, i in enumerate(plain):
            if nat[i] >= 0:
                dp_any[k, np.searchsorted(plain, nat[i])] = np.inf
        pp_any = dp_any.min(axis=1)
        mp = d[np.ix_(mirr, plain)]
        mp_min = mp.min(axis=1)
        g = build_graph(d, seg, threshold="auto").summary
        g0 = build_graph(dpp, natural_next=_renumber(nat, plain), seg_clip=seg.seg_clip[plain])
        cross = int(
            (d[np.ix_(mirr, plain)] < g["threshold"]).sum()
            + (d[np.ix_(plain, mirr)] < g["threshold"]).sum()
        )
        print(
            "  nearest (deg/bone/frame, median [p10–p90]): "
            f"plain→plain other clip {_q(pp_other)}, plain→plain any {_q(pp_any)}, "
            f"mirrored→plain {_q(mp_min)}"
        )
        print(
            f"  auto threshold: plain only {g0.threshold:.2f}; with mirrors {g['threshold']:.2f} "
            f"({g['transitions']} transitions, {g['transitions'] / g['nodes']:.1f}/segment); "
            f"pairs mirror↔plain under it: {cross}; share of mirrored segments whose nearest "
            f"plain is under the plain-only threshold: {(mp_min < g0.threshold).mean():.1%}"
        )
        # which bones: windows of the nearest pairs
        nb = seg.blend
        k = np.arange(nb)
        last = (seg.seg_row_stop - nb)[:, None] + k
        first = seg.seg_row_start[:, None] + k
        jm = plain[mp.argmin(axis=1)]
        ang_m = window_angles(seg, last[mirr], first[jm])
        jp = plain[np.where(same_clip, np.inf, dpp).argmin(axis=1)]
        ang_p = window_angles(seg, last[plain], first[jp])
        excess = ang_m.mean(axis=0) - ang_p.mean(axis=0)
        top = np.argsort(-excess)[:8]
        print(
            "  bones carrying the gap (mean angle mirrored→nearest plain minus plain→nearest "
            "plain of another clip, deg): "
            + ", ".join(f"{rig.names[j]} {excess[j]:+.1f} ({ang_m.mean(0)[j]:.1f})" for j in top)
        )
        # posture asymmetry of the actor: mean local rotation of each bone vs its partner's mirror
        rows = np.concatenate([np.arange(off[c], off[c + 1]) for c in range(n_plain)])
        q = seg.local_rotations[rows]
        _, qm, _ = mirror_pose(plan, rig, seg.root_translation[rows], q)
        asym = []
        for j in range(rig.n_joints):
            pj = int(plan.partner[j])
            if pj < j or j == 0 or not rig.rot_dofs[j]:  # each pair once; midline bones too
                continue
            a = Rotation.from_quat(q[:, j]).mean()
            b = Rotation.from_quat(qm[:, j]).mean()  # partner's rotations, mirrored onto j
            asym.append((np.degrees((a.inv() * b).magnitude()), rig.names[j], rig.names[pj]))
        asym.sort(reverse=True)
        print(
            "  actor's mean-posture asymmetry (angle between a bone's mean rotation and its "
            "partner's mirrored, deg): " + ", ".join(f"{a}/{b} {x:.1f}" for x, a, b in asym[:8])
        )
        remedies(seg, plan, q, qm, last, first, plain, mirr, pp_other, mp_min, n_plain)
    return 0


def remedies(seg, plan, q, qm, last, first, plain, mirr, pp_other, mp_min, n_plain) -> None:
    """What two remedies would leave of the gap: (1) the hand bones (hand, fingers, thumb)
    weighted 0 in the metric; (2) a mirror of each bone's motion about the actor's own mean
    posture, ``q'_k = q̄_k · m̄_k⁻¹ · mirror(q_j)`` (k the partner of j, m̄_k the mean of the
    mirrored rotations), so a constant left-right offset of the actor is kept, not flipped."""
    rig = seg.rig
    nj = rig.n_joints
    fixed = qm.copy()
    for k in range(1, nj):
        if rig.rot_dofs[k]:
            mk = Rotation.from_quat(qm[:, k])
            own = Rotation.from_quat(q[:, k]).mean()
            fixed[:, k] = (own * mk.mean().inv() * mk).as_quat()
    lq = seg.local_rotations.copy()  # the corrected mirrors in place of the stored ones
    off = seg.clip_offset
    at = 0
    for c in range(n_plain):
        n = off[c + 1] - off[c]
        lq[off[c + n_plain] : off[c + n_plain] + n, 1:] = fixed[at : at + n, 1:]
        at += n
    w = np.array([1.0 if (j == 0 or rig.rot_dofs[j]) else 0.0 for j in range(nj)])
    hands = np.array([any(h in n for h in ("hand", "finger", "thumb")) for n in rig.names])
    w_nohand = np.where(hands, 0.0, w)
    axis = rig.axes[0]

    def angles(qq, ra, rb):  # (len(ra), len(rb), J) mean angle over the window, deg
        a, b = qq[ra].copy(), qq[rb].copy()
        a[..., 0, :], b[..., 0, :] = root_tilt(a[..., 0, :], axis), root_tilt(b[..., 0, :], axis)
        dot = np.abs(np.einsum("iwjc,kwjc->ikwj", a, b)).clip(0, 1)
        return np.degrees(2 * np.arccos(dot)).mean(axis=2)

    out = {"check": [], "no hands": [], "posture-kept mirror": [], "both": []}
    for a in range(0, len(mirr), 16):
        mi = mirr[a : a + 16]
        orig = angles(seg.local_rotations, last[mi], first[plain])
        new = angles(lq, last[mi], first[plain])
        out["check"].append((orig @ w / w.sum()).min(axis=1))
        out["no hands"].append((orig @ w_nohand / w_nohand.sum()).min(axis=1))
        out["posture-kept mirror"].append((new @ w / w.sum()).min(axis=1))
        out["both"].append((new @ w_nohand / w_nohand.sum()).min(axis=1))
    same = seg.seg_clip[plain][:, None] == seg.seg_clip[plain][None, :]
    pp = []
    for a in range(0, len(plain), 16):
        d = angles(seg.local_rotations, last[plain[a : a + 16]], first[plain]) @ w_nohand
        pp.append(np.where(same[a : a + 16], np.inf, d / w_nohand.sum()).min(axis=1))
    chk = np.concatenate(out.pop("check"))
    print(
        "  remedies, mirrored → nearest plain (median [p10–p90]; recomputed metric within "
        f"{np.abs(chk - mp_min).max():.1g} of the stored): as built {_q(mp_min)}; "
        + "; ".join(f"{k} {_q(np.concatenate(v))}" for k, v in out.items())
        + f"; plain → plain other clip {_q(pp_other)}, without hands {_q(np.concatenate(pp))}"
    )


def _renumber(nat: np.ndarray, keep: np.ndarray) -> np.ndarray:
    pos = -np.ones(nat.size, dtype=np.int64)
    pos[keep] = np.arange(keep.size)
    out = nat[keep].copy()
    ok = out >= 0
    out[ok] = pos[out[ok]]
    return out


def _q(x: np.ndarray) -> str:
    x = x[np.isfinite(x)]
    return f"{np.median(x):.2f} [{np.percentile(x, 10):.2f}–{np.percentile(x, 90):.2f}]"


if __name__ == "__main__":
    sys.exit(main())
