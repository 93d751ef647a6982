"""The footskate cleanup's settings: which contacts it pins and how softly (docs/formats.md,
"Footskate cleanup"). ``CleanupParams`` holds the ones a caller may choose, checked once when
made; the constants below are the method's own."""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Real

import numpy as np

from ...core.errors import InputError

SCOPES = ("all", "seams")  # every contact, or only the contacts near a blend
FOOT_CLEANUP = (*SCOPES, "off")  # a synthesis' choice (``foot_cleanup``): a scope, or no cleanup
DEFAULT_FOOT_CLEANUP = "all"

EASE_SECONDS = 0.1  # a foot's turn-in after a both-planted phase; the lowering's filters
SWING_SECONDS = 0.3  # the longest a foot is eased onto or off its pins through a swing
PACE_MPS = 0.1  # the ease's progress per second beside the foot's own travel (m/s)
LEASH_M = np.inf  # optional leash: a pin kept within this of the synthesised point (none:
# where a pin is out of reach the leg gives instead, measured better: docs/formats.md)
MAX_LOWER_M = 0.06  # the root may be lowered this much where a pin is out of easy reach
KNEE_SIGMA = 2.0  # frames: Gaussian smoothing of the knee changes
TIDY_MARGIN = 16  # frames a streamed window reaches before a contact (label gaps, bridges)
SINK_M = 0.005  # an ankle held up by a hip limit may end this far below its target, no further


@dataclass(frozen=True)
class CleanupParams:
    """The cleanup's options (seconds, metres, frames), valid once made.

    ``scope="seams"`` pins only the contacts that come within the ease of a blended frame — the
    sliding blending adds — so every other frame stays the source bit for bit; ``"all"`` also
    pins the capture's own small slides."""

    scope: str = DEFAULT_FOOT_CLEANUP
    ease_seconds: float = EASE_SECONDS  # turn-in after a both-planted phase, lowering filters
    swing_seconds: float = SWING_SECONDS  # longest ease onto or off the pins (each end of a gap)
    leash: float = LEASH_M  # metres a pin may be from the synthesised point (inf: no leash)
    max_lower: float = MAX_LOWER_M  # metres the root may be lowered towards an out-of-reach pin
    knee_sigma: float = KNEE_SIGMA  # frames: smoothing of the knee changes (0: none)

    def __post_init__(self) -> None:
        if self.scope not in SCOPES:
            raise InputError.of_param(
                "scope", f"expected one of {', '.join(SCOPES)}", f"found {self.scope!r}"
            )
        _check_number("ease_seconds", self.ease_seconds, "expected seconds ≥ 0")
        _check_number("swing_seconds", self.swing_seconds, "expected seconds ≥ 0")
        _check_number("max_lower", self.max_lower, "expected metres ≥ 0 (inf: no cap)", inf=True)
        _check_number("knee_sigma", self.knee_sigma, "expected frames ≥ 0")
        _check_number("leash", self.leash, "expected metres > 0 (inf: none)", inf=True)
        if self.leash == 0:
            raise InputError.of_param("leash", "expected metres > 0 (inf: none)", "found 0")

    def ease(self, fps: float) -> int:
        """The ease in frames at ``fps``."""
        return int(round(self.ease_seconds * fps))

    def swing(self, fps: float) -> int:
        """The longest ease through a swing, in frames at ``fps``."""
        return int(round(self.swing_seconds * fps))


def cleanup_params(foot_cleanup: str) -> CleanupParams | None:
    """The cleanup a synthesis' ``foot_cleanup`` (one of FOOT_CLEANUP) asks for; None: off."""
    if foot_cleanup not in FOOT_CLEANUP:
        raise InputError.of_param(
            "foot_cleanup", f"expected one of {', '.join(FOOT_CLEANUP)}", f"found {foot_cleanup!r}"
        )
    return None if foot_cleanup == "off" else CleanupParams(scope=foot_cleanup)


def _check_number(name: str, value: object, expected: str, inf: bool = False) -> None:
    """``value`` a real number ≥ 0 (and finite unless ``inf``)."""
    ok = isinstance(value, Real) and not isinstance(value, bool) and value >= 0
    if not ok or not (inf or math.isfinite(value)):
        raise InputError.of_param(name, expected, f"found {value!r}")
