"""Feet as the motion-generation literature measures them (docs/design.md §6), on joints.

These figures use no contact label of ours: they judge the cleanup instead of repeating its rule.
Everything runs on global joint positions in metres resampled to 20 fps (``resample``), the rate
the GMD and PhysDiff thresholds were set at, with one ground height taken from the sources
(``ground_height``).

Joints (the SMPL-22 foot joints these papers use, by the BVH names of docs/design.md §4): the
*toe base* is the end of ``lfoot``/``rfoot`` (BVH ``LeftToeBase``, SMPL ``L_Foot``), the *ankle*
the end of ``ltibia``/``rtibia`` (``LeftFoot``, ``L_Ankle``). The toe tips (end of ``ltoes``) are
not used: SMPL-22 has no such joint and they are the noisiest markers.

- ``skating_ratio`` (GMD, Karunratanakul et al. 2023): per foot (toe base) and pair of adjacent
  frames, *contact* = both heights under ground + 5 cm; *skating* = contact and horizontal speed
  over the pair > 0.5 m/s and its 5-pair centred mean > 0.5 m/s (zero-padded at the motion's ends,
  as in GMD's code); the share of pairs where either foot skates.
- ``skate_mm`` (PhysDiff, Yuan et al. 2023): mean horizontal displacement per pair (mm) of the toe
  bases over the (foot, pair)s in contact (the rule above). The mean is over those contacts
  only; UHC's code averages per frame pair with 0 for pairs without contact.
- ``penetrate_mm``: per frame, the depth of the lowest foot joint (ankles and toe bases) under
  the ground, 0 when it is above; mean over all frames.
- ``float_mm``: per frame, the height of that lowest joint above the ground where it is over
  5 mm (else 0); mean over all frames (UHC: frames within the tolerance count as 0).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields

import numpy as np
from scipy.ndimage import uniform_filter1d

from ..motion.contacts import FEET, contact_points

RATE = 20.0  # fps of every figure here
CONTACT_HEIGHT_M = 0.05
SKATE_SPEED_MPS = 0.5
SKATE_WINDOW = 5  # pairs
FLOAT_TOLERANCE_M = 0.005
GROUND_PERCENTILE = 5.0


def resample(
    positions: np.ndarray, fps: float, meters_per_unit: float, rate: float = RATE
) -> np.ndarray:
    """(F', J, 3) positions in metres at ``rate``: linear interpolation at t = k / rate, which
    at an integer ratio (120 → 20 fps) is every 6th frame, exactly."""
    p = np.asarray(positions, dtype=float) * meters_per_unit
    f = p.shape[0]
    if f < 2:
        return p.copy()
    n = int(np.floor((f - 1) / fps * rate + 1e-9)) + 1
    x = np.arange(n) * (fps / rate)
    i0 = np.minimum(np.floor(x + 1e-9).astype(np.int64), f - 1)
    w = np.clip(x - i0, 0.0, 1.0)[:, None, None]
    i1 = np.minimum(i0 + 1, f - 1)
    return p[i0] * (1.0 - w) + p[i1] * w


def foot_joints(
    joint_names: Sequence[str], parents: np.ndarray, feet: Sequence[str] | None = FEET
) -> np.ndarray | None:
    """(2, 2) joint indices [[l ankle, l toe base], [r ankle, r toe base]], or None without
    the foot bones ``feet`` (the contact points of ``mgpipe.motion.contacts``)."""
    return contact_points(joint_names, parents, feet)


def lowest_foot(p: np.ndarray, feet: np.ndarray) -> np.ndarray:
    """(F,) height of the lowest foot joint per frame (metres)."""
    return p[:, feet.reshape(-1), 1].min(axis=1)


def ground_height(sources: Sequence[np.ndarray], feet: np.ndarray) -> float:
    """The floor: the ``GROUND_PERCENTILE`` of the lowest foot joint per frame, pooled over the
    sources (20-fps metres). In locomotion a foot is down in nearly every frame, so this sits just
    under where planted feet rest; a percentile, not the minimum, so a glitched frame (CMU 09_10
    starts at the origin) does not move it."""
    low = np.concatenate([lowest_foot(p, feet) for p in sources if len(p)])
    return float(np.percentile(low, GROUND_PERCENTILE))


@dataclass
class FootCounts:
    """Sums behind the foot figures, so clips pool exactly (sum the counts, then divide)."""

    pairs: int = 0
    skating_pairs: int = 0
    contacts: int = 0  # (foot, pair)s in contact
    contact_disp_m: float = 0.0  # their summed horizontal displacement
    frames: int = 0
    penetrate_m: float = 0.0  # summed per-frame depth
    float_m: float = 0.0  # summed per-frame float

    def __add__(self, other: FootCounts) -> FootCounts:
        return FootCounts(*(getattr(self, f.name) + getattr(other, f.name) for f in fields(self)))

    def figures(self) -> dict[str, float]:
        nan = float("nan")
        return {
            "skating_ratio": self.skating_pairs / self.pairs if self.pairs else nan,
            "skate_mm": 1000 * self.contact_disp_m / self.contacts if self.contacts else nan,
            "contact_share": self.contacts / (2 * self.pairs) if self.pairs else nan,
            "penetrate_mm": 1000 * self.penetrate_m / self.frames if self.frames else nan,
            "float_mm": 1000 * self.float_m / self.frames if self.frames else nan,
        }


def foot_counts(p: np.ndarray, feet: np.ndarray, ground: float, rate: float = RATE) -> FootCounts:
    """The GMD and PhysDiff sums of one motion (20-fps metres, ``feet`` from ``foot_joints``)."""
    f = p.shape[0]
    if f == 0:
        return FootCounts()
    low = lowest_foot(p, feet) - ground
    out = FootCounts(
        frames=f,
        penetrate_m=float(np.maximum(-low, 0.0).sum()),
        float_m=float(np.where(low > FLOAT_TOLERANCE_M, low, 0.0).sum()),
    )
    if f < 2:
        return out
    toe = p[:, feet[:, 1]]  # (F, 2, 3)
    disp = np.linalg.norm(np.diff(toe[..., [0, 2]], axis=0), axis=-1)  # (F-1, 2) metres
    speed = disp * rate
    mean = uniform_filter1d(speed, SKATE_WINDOW, axis=0, mode="constant", origin=0)
    low_toe = toe[..., 1] - ground < CONTACT_HEIGHT_M
    contact = low_toe[:-1] & low_toe[1:]
    skating = contact & (speed > SKATE_SPEED_MPS) & (mean > SKATE_SPEED_MPS)
    out.pairs = f - 1
    out.skating_pairs = int(skating.any(axis=1).sum())
    out.contacts = int(contact.sum())
    out.contact_disp_m = float(disp[contact].sum())
    return out


def low_and_slow(p: np.ndarray, feet: np.ndarray, ground: float, rate: float = RATE) -> np.ndarray:
    """(F, 2) the literature's stance rule per foot (toe base) and frame: under ground + 5 cm and
    horizontal speed (central difference) under 0.5 m/s — what contact labels are checked
    against."""
    toe = p[:, feet[:, 1]]
    v = np.gradient(toe[..., [0, 2]], axis=0) * rate if len(p) > 1 else np.zeros(toe[..., :2].shape)
    speed = np.linalg.norm(v, axis=-1)
    return (toe[..., 1] - ground < CONTACT_HEIGHT_M) & (speed < SKATE_SPEED_MPS)
