"""Operations on poses. Pure functions on numpy arrays; imports only ``mgpipe.core``.

- ``rotations``: every hand-written rotation kernel (Euler matrices and angles, quaternion product
  and slerp, facing), each saying why it is not scipy's;
- ``kinematics``: the rig, forward kinematics, AMC channels ↔ poses;
- ``ik`` (analytic two-bone leg IK), ``contacts`` (foot contacts), ``blend`` (aligning and
  blending across a transition), ``mirror`` (left–right), ``retarget`` (onto another ASF).
"""
