"""Footskate cleanup: planted feet stay where they landed (docs/formats.md, "Footskate cleanup").

Input: a synthesised pose (root translation (N,3), local rotations (N,J,4)) and its contact labels
(N, 2 feet, 2 points: heel, toe; ``mgpipe.motion.contacts``). Per foot every contact interval is
pinned, the foot drawn onto its pins before and let go after, and the legs solved with
``mgpipe.motion.ik``. Everything is vectorised over frames.

- ``params``: ``CleanupParams`` (the scope ``all``/``seams`` and the options) and the
  ``foot_cleanup`` choices of a synthesis (``all|seams|off``, default ``all``)
- ``sources``: what comes from the sources — joint limits, the floor, contact labels
- ``plan``: contact plans (pins) and the eases around them
- ``solve``: one window's cleanup (``cleanup``, ``clean_columns``) and its ``CleanupReport``
- ``stream``: ``StreamCleanup``, the same frames for a motion that arrives in chunks
"""

from __future__ import annotations

from .params import (
    DEFAULT_FOOT_CLEANUP,
    EASE_SECONDS,
    FOOT_CLEANUP,
    KNEE_SIGMA,
    LEASH_M,
    MAX_LOWER_M,
    SCOPES,
    CleanupParams,
    cleanup_params,
)
from .plan import FootPlan, ease_targets, in_scope, leash, plan_contacts
from .solve import CleanupReport, clean_columns, cleanup, leg_joints
from .sources import cleanup_bounds, segment_labels, source_floor, source_limits, walk_labels
from .stream import CleanChunk, StreamCleanup

__all__ = [
    "DEFAULT_FOOT_CLEANUP",
    "EASE_SECONDS",
    "FOOT_CLEANUP",
    "KNEE_SIGMA",
    "LEASH_M",
    "MAX_LOWER_M",
    "SCOPES",
    "CleanChunk",
    "CleanupParams",
    "CleanupReport",
    "FootPlan",
    "StreamCleanup",
    "clean_columns",
    "cleanup",
    "cleanup_bounds",
    "cleanup_params",
    "ease_targets",
    "in_scope",
    "leash",
    "leg_joints",
    "plan_contacts",
    "segment_labels",
    "source_floor",
    "source_limits",
    "walk_labels",
]
