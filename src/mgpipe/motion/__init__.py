"""Operations on poses: forward kinematics, rotations, leg IK, blending, foot contacts,
mirroring, retargeting. Pure functions on numpy arrays; imports only ``mgpipe.core``."""
