"""One converted clip as data: skeleton, raw AMC channels and the derived poses (the HDF5
layout that holds it is ``mgpipe.io.store``'s)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .skeleton import Motion, Skeleton


@dataclass
class Clip:
    """A clip read back from HDF5."""

    name: str
    skeleton: Skeleton
    motion: Motion
    positions: np.ndarray  # (F, J, 3) global joint positions (bone ends), ASF units
    root_translation: np.ndarray  # (F, 3)
    local_rotations: np.ndarray  # (F, J, 4) xyzw, joint order = joint_names
    joint_names: list[str]
    fps: float
    source_sha256: str
    skeleton_sha256: str
    path: str = ""
    subject: str = ""  # who was recorded (CMU subject number, else the recorded ASF's stem)
    recorded_asf_sha256: str = ""  # the ASF the AMC was recorded on (≠ skeleton: retargeted)
    root_scale: float = 1.0  # root translation factor applied by retargeting

    @property
    def n_frames(self) -> int:
        return int(self.positions.shape[0])
