"""Demonstrations (paper section 5.1): values, validation, preprocessing and files.

A :class:`Demonstration` holds eq. 1, the kinematics recorded in free drive,
``D = {p_i, q_i, joints_i, t_i}``, and optionally eq. 2, the wrench recorded while the
joint trajectory is replayed, ``F = {F_i, M_i, t_i}``, on the same time vector:

==============  ==========  ====================================================
field           shape       meaning
==============  ==========  ====================================================
``t``           ``(T,)``    time [s], finite, strictly increasing, ``T >= 3``
``position``    ``(T, 3)``  TCP position [m] in ``metadata.frame``
``quat_wxyz``   ``(T, 4)``  TCP orientation, unit, Hamilton, scalar first
``joints``      ``(T, 6)``  joint angles [rad], optional
``wrench``      ``(T, 6)``  ``wrench_ext`` [N, N·m] at the TCP, optional
==============  ==========  ====================================================

Validation: non-finite values, non-increasing time, mismatched lengths, fewer than
:data:`MIN_SAMPLES` samples and quaternions whose norm is off by more than
:data:`~timbertwin.spatial.UNIT_NORM_TOLERANCE` (1e-3) raise
:class:`~timbertwin.errors.DemonstrationError` naming the array and sample; closer
quaternions are renormalised, and sign flips (``q`` to ``-q``) are removed.

CSV format (version 1), written by :func:`save_demonstration` and read by
:func:`load_demonstration`; see ``docs/demonstration_format.md``::

    # format: timbertwin-demonstration 1
    # source: kinesthetic
    # robot: UR10e
    # frame: world
    # extra.operator: "anna"
    t_s,x_m,y_m,z_m,qw,qx,qy,qz,j1_rad,j2_rad,j3_rad,j4_rad,j5_rad,j6_rad,fx_n,fy_n,fz_n,mx_nm,my_nm,mz_nm
    0.0,0.55,-0.25,0.35,0.0,1.0,0.0,0.0,...

``#`` lines come before the header and read ``# key: value`` (keys ``format``,
``source``, ``robot``, ``frame``, ``extra.<name>`` with a JSON value). The header
names the columns with their unit; the joint and wrench columns are optional (all
six or none), columns may come in any order, blank lines are ignored. NPZ files hold
the arrays ``t``, ``position``, ``quat_wxyz``, optional ``joints``, ``wrench``, plus
``format`` and ``metadata`` (a JSON string).
"""

from timbertwin.demo.demonstration import (
    FORMAT_NAME,
    FORMAT_VERSION,
    MIN_SAMPLES,
    DemoMetadata,
    Demonstration,
    SampleError,
)
from timbertwin.demo.files import COLUMNS, load_demonstration, save_demonstration
from timbertwin.demo.preprocess import interval_speeds, lowpass, resample, trim
from timbertwin.demo.synthetic import minimum_jerk, minimum_jerk_demo

__all__ = [
    "COLUMNS",
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "MIN_SAMPLES",
    "DemoMetadata",
    "Demonstration",
    "SampleError",
    "interval_speeds",
    "load_demonstration",
    "lowpass",
    "minimum_jerk",
    "minimum_jerk_demo",
    "resample",
    "save_demonstration",
    "trim",
]
