"""What the footskate cleanup takes from the sources: how far a solve may bend a joint, how low a
planted foot may go, and the contact labels of the segments and of a walk."""

from __future__ import annotations

import numpy as np

from ...graph.segments import Segments
from ...motion.contacts import clip_contacts, contact_points, walk_contacts
from ...motion.ik import dof_limits, find_legs
from ...motion.kinematics import Rig
from ...motion.rotations import euler_angles, quat_to_matrix
from ..walk import Walk


def source_floor(positions: np.ndarray, labels: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """(2,) lowest height of a planted heel and of a planted toe over the sources (positions
    (T,J,3), labels (T,2,2), ``contacts.contact_points`` indices); −inf where never planted."""
    out = np.full(2, -np.inf)
    for p in range(2):
        h = positions[:, idx[:, p], 1][labels[:, :, p]]
        if h.size:
            out[p] = h.min()
    return out


def source_limits(
    rig: Rig, limits: list[np.ndarray], local_rotations: np.ndarray
) -> list[np.ndarray]:
    """``limits`` (``ik.dof_limits``) of the joints the cleanup writes (femur, tibia, foot)
    widened to the range the sources' own values take (``local_rotations`` (T,J,4)): a solve may
    then go as far as some captured frame went, never further. Captured CMU clips stretch the hip
    past its ASF limit (femur ``rx`` to 25–31° against 20°) in up to 10 % of their frames, and
    held to the limit a pin behind the body cannot be reached (the foot slides)."""
    out = [lim.copy() for lim in limits]
    for leg in find_legs(rig) or []:
        for j in (leg.femur, leg.tibia, leg.foot):
            ang = euler_angles(quat_to_matrix(local_rotations[:, j]), rig.rot_dofs[j])
            if ang.size:
                out[j][:, 0] = np.minimum(out[j][:, 0], ang.min(axis=0))
                out[j][:, 1] = np.maximum(out[j][:, 1], ang.max(axis=0))
    return out


def cleanup_bounds(segments: Segments) -> tuple[list[np.ndarray], np.ndarray | None]:
    """The limits and floor a synthesis from ``segments`` is cleaned with: the ASF limits widened
    to the sources' range (``source_limits``) and the sources' lowest planted heel and toe
    (``source_floor``; None for a skeleton without contact points)."""
    rig = segments.rig
    limits = source_limits(rig, dof_limits(segments.skeleton, rig), segments.local_rotations)
    idx = contact_points(rig.names, rig.parents, rig.feet)
    floor = None if idx is None else source_floor(segments.positions, segment_labels(segments), idx)
    return limits, floor


def segment_labels(segments: Segments) -> np.ndarray:
    """(T, 2, 2) the segments' contact labels; for an older segments file without them, made now
    clip by clip by the same rule (``contacts.clip_contacts``)."""
    if segments.contacts is not None:
        return segments.contacts
    off = segments.clip_offset.tolist()
    return np.concatenate(
        [
            clip_contacts(
                segments.positions[a:b],
                segments.joint_names,
                segments.parents,
                segments.fps,
                segments.meters_per_unit,
                feet=segments.rig.feet,
            )
            for a, b in zip(off[:-1], off[1:])
        ]
    )


def walk_labels(segments: Segments, walk: Walk) -> np.ndarray:
    """(N, 2, 2) contact labels of a walk's output from the segments' labels
    (``contacts.walk_contacts``)."""
    nodes = walk.nodes
    return walk_contacts(
        segment_labels(segments),
        segments.seg_row_start[nodes],
        segments.seg_row_stop[nodes],
        walk.output_start,
        walk.n_frames,
        segments.fps,
    )
