"""The UR10e: DH table, dynamics, limits, forward and inverse kinematics.

Source: Universal Robots, "DH parameters for calculations of kinematics and dynamics"
(standard DH, masses, centres of mass), and the UR10e datasheet (limits). The
published link inertias are not used (UR's link-6 inertia violates the triangle
inequality); :data:`LINK_INERTIA_DIAG` approximates each link as a solid cylinder
along its main axis with the published mass (documented estimate).

Frames: ``base`` is the DH frame 0 of the robot (z up through joint 1); ``flange`` is
DH frame 6 (z out of the tool flange). Joint angles are the DH angles (UR has no
offsets), in rad.

Checks (``tests/test_robot_kinematics.py``): ``q = 0`` puts the flange at
(-1.18425, -0.2907, 0.06085); the home pose (0, -90°, 0, -90°, 0, 0) at
(0, -0.2907, 1.4848).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from timbertwin.errors import ConfigurationError, UnreachableError
from timbertwin.robot import ik as _ik
from timbertwin.spatial import FloatArray, Pose, format_position

#: The UR10e DH lengths [m].
UR10E_GEOMETRY = _ik.URGeometry(
    d1=0.1807, a2=-0.6127, a3=-0.57155, d4=0.17415, d5=0.11985, d6=0.11655
)
#: DH ``a`` (6,) [m], ``d`` (6,) [m], ``alpha`` (6,) [rad].
DH_A_M = np.array(UR10E_GEOMETRY.a)
DH_D_M = np.array(UR10E_GEOMETRY.d)
DH_ALPHA_RAD = np.array(UR10E_GEOMETRY.alpha)

#: Link masses [kg] (UR table), shape (6,).
LINK_MASS_KG = np.array([7.369, 13.051, 3.989, 2.1, 1.98, 0.615])
#: Centre of mass of link i in DH frame i [m], shape (6, 3) (UR table).
LINK_COM_M = np.array(
    [
        [0.021, 0.0, 0.027],
        [0.38, 0.0, 0.158],
        [0.24, 0.0, 0.068],
        [0.0, 0.007, 0.018],
        [0.0, 0.007, 0.018],
        [0.0, 0.0, -0.026],
    ]
)


def _cylinder_inertia(m: float, r: float, length: float, axis: int) -> list[float]:
    """Principal inertia [kg m^2] of a solid cylinder of mass m, radius r, along ``axis``."""
    across = m * (3.0 * r * r + length * length) / 12.0
    out = [across, across, across]
    out[axis] = 0.5 * m * r * r
    return out


#: Principal inertia of each link about its centre of mass, axes of DH frame i
#: [kg m^2], shape (6, 3): estimates from solid cylinders (radius, length, axis) sized
#: like the UR10e links (base/shoulder along z, upper arm and forearm along x).
LINK_INERTIA_DIAG = np.array(
    [
        _cylinder_inertia(7.369, 0.075, 0.18, 1),
        _cylinder_inertia(13.051, 0.06, 0.6127, 0),
        _cylinder_inertia(3.989, 0.045, 0.57155, 0),
        _cylinder_inertia(2.1, 0.045, 0.12, 1),
        _cylinder_inertia(1.98, 0.045, 0.12, 1),
        _cylinder_inertia(0.615, 0.045, 0.05, 2),
    ]
)

#: Joint limits [rad], shape (6, 2) rows ``[lower, upper]``: ±360° except the elbow ±180°.
JOINT_LIMITS_RAD = np.array(
    [[-2 * math.pi, 2 * math.pi]] * 2 + [[-math.pi, math.pi]] + [[-2 * math.pi, 2 * math.pi]] * 3
)
#: Joint speed limits [rad/s], shape (6,): 120°/s base and shoulder, 180°/s others.
MAX_JOINT_SPEED_RAD_S = np.radians([120.0, 120.0, 180.0, 180.0, 180.0, 180.0])
#: Joint torque limits [N·m], shape (6,).
MAX_JOINT_TORQUE_NM = np.array([330.0, 330.0, 150.0, 56.0, 56.0, 56.0])
#: Payload [kg], reach [m], controller rate [Hz] (datasheet).
MAX_PAYLOAD_KG = 12.5
REACH_M = 1.3
CONTROL_RATE_HZ = 500.0

#: UR home pose (0, -90°, 0, -90°, 0, 0): the arm straight up [rad], shape (6,).
HOME_JOINTS_RAD = np.array([0.0, -math.pi / 2, 0.0, -math.pi / 2, 0.0, 0.0])
#: A working pose with the tool pointing down (q5 = -90°, q6 = 0) in front of the base.
READY_JOINTS_RAD = np.array(
    [0.0, -math.radians(70), math.radians(100), -math.radians(120), -math.pi / 2, 0.0]
)

for _a in (
    LINK_MASS_KG,
    LINK_COM_M,
    LINK_INERTIA_DIAG,
    JOINT_LIMITS_RAD,
    MAX_JOINT_SPEED_RAD_S,
    MAX_JOINT_TORQUE_NM,
    HOME_JOINTS_RAD,
    READY_JOINTS_RAD,
    DH_A_M,
    DH_D_M,
    DH_ALPHA_RAD,
):
    _a.setflags(write=False)

_LOWER = np.ascontiguousarray(JOINT_LIMITS_RAD[:, 0])
_UPPER = np.ascontiguousarray(JOINT_LIMITS_RAD[:, 1])
_LOWER_L: list[float] = _LOWER.tolist()
_UPPER_L: list[float] = _UPPER.tolist()

#: The FK check's tolerances: position [m], rotation [rad].
_FK_TOL_M, _FK_TOL_RAD = 1e-7, 1e-6
#: Half-width of the band about each tolerance in which the float FK check
#: (:func:`~timbertwin.robot.ik.flange_fast`, differing from the matrix product by
#: about 1e-15) defers to the matrix one, so that both decide alike.
_FK_BAND = 1e-10


def _fk_matches(w: list[float], rows: list[list[float]], T: FloatArray) -> bool:
    """Does the FK of joints ``w`` match ``T`` to 1e-7 m and 1e-6 rad (matrix FK)?

    Decided on floats, unless an error lies within :data:`_FK_BAND` of its tolerance:
    then by :func:`~timbertwin.robot.ik.fk_matrix` and
    :func:`~timbertwin.robot.ik.pose_error`, the reference, as before the fast path.
    """
    dp, da = _ik.pose_error_frame12(_ik.flange_fast(UR10E_GEOMETRY, w), rows)
    if dp < _FK_TOL_M - _FK_BAND and da < _FK_TOL_RAD - _FK_BAND:
        return True
    if dp >= _FK_TOL_M + _FK_BAND or da >= _FK_TOL_RAD + _FK_BAND:
        return False
    dp, da = _ik.pose_error(_ik.fk_matrix(UR10E_GEOMETRY, np.array(w)), T)
    return dp < _FK_TOL_M and da < _FK_TOL_RAD


def check_joints(joints: ArrayLike, name: str = "joints", limits: bool = True) -> FloatArray:
    """Joints as float64 (6,), finite, and (with ``limits``) inside :data:`JOINT_LIMITS_RAD`.

    Raises:
        ConfigurationError: wrong shape or non-finite values.
        UnreachableError: a joint outside its limit (names the joint, value and range).
    """
    q = np.array(joints, dtype=np.float64)
    if q.shape != (6,):
        raise ConfigurationError(f"{name} must have shape (6,) [rad], got {q.shape}")
    if not np.all(np.isfinite(q)):
        raise ConfigurationError(f"{name} must be finite, got {q.tolist()}")
    if limits:
        for j in range(6):
            if not _LOWER[j] - 1e-9 <= q[j] <= _UPPER[j] + 1e-9:
                raise UnreachableError(
                    f"{name}[{j}] = {q[j]:.6g} rad ({math.degrees(q[j]):.1f}°) is outside "
                    f"the UR10e joint {j + 1} limits [{_LOWER[j]:.4g}, {_UPPER[j]:.4g}] rad"
                )
    return q


def forward_kinematics(joints: ArrayLike) -> Pose:
    """``T_base_flange``: the flange (DH frame 6) in the base frame for ``joints`` (6,) [rad].

    Product of the standard DH link transforms ``A_1 ... A_6`` (see :mod:`.ik`). Joint
    limits are not checked here.
    """
    q = check_joints(joints, limits=False)
    return Pose.from_matrix(_ik.fk_matrix(UR10E_GEOMETRY, q))


def forward_kinematics_matrix(joints: ArrayLike) -> FloatArray:
    """Like :func:`forward_kinematics` but returns the 4x4 matrix (no Pose overhead)."""
    return _ik.fk_matrix(UR10E_GEOMETRY, np.asarray(joints, dtype=np.float64))


def jacobian(joints: ArrayLike, point_in_flange: ArrayLike | None = None) -> FloatArray:
    """Geometric Jacobian (6, 6) in the base frame, rows ``[v (m/s); omega (rad/s)]``.

    Args:
        joints: (6,) [rad].
        point_in_flange: (3,) [m] point whose linear velocity ``v`` is given (e.g. the
            TCP); default the flange origin.
    """
    q = check_joints(joints, limits=False)
    p = None if point_in_flange is None else np.asarray(point_in_flange, dtype=np.float64)
    if p is not None and p.shape != (3,):
        raise ConfigurationError(f"point_in_flange must have shape (3,) [m], got {p.shape}")
    return _ik.geometric_jacobian(UR10E_GEOMETRY, q, p)


def inverse_kinematics_all(T_base_flange: Pose, q_near: ArrayLike | None = None) -> FloatArray:
    """All FK-checked closed-form solutions inside the joint limits, nearest first.

    Returns:
        (n, 6) [rad], ``n`` in 0..8, sorted by distance to ``q_near`` (each angle shifted
        by 2 pi to be nearest ``q_near``). Near the wrist singularity (``sin q5 = 0``)
        ``q6`` is taken from ``q_near``.
    """
    qn = HOME_JOINTS_RAD if q_near is None else check_joints(q_near, "q_near", limits=False)
    T = T_base_flange.as_matrix()
    rows = T.tolist()
    sols = _ik.ik_all(UR10E_GEOMETRY, rows, q6_if_singular=float(qn[5]), singular_eps=1e-7)
    qn_l = qn.tolist()
    out: list[list[float]] = []
    for s in sols:
        w = _ik.wrap_near(s, qn_l, _LOWER_L, _UPPER_L)
        if w is not None and _fk_matches(w, rows, T):
            out.append(w)
    out.sort(key=lambda w: _squared_distance(w, qn_l))
    return np.array(out, dtype=np.float64).reshape(-1, 6)


def inverse_kinematics_nearest(
    T_base_flange: Pose,
    q_near: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
    min_abs_sin_elbow: float = 0.0,
) -> FloatArray | None:
    """The first row of :func:`inverse_kinematics_all` (``T_base_flange``, ``q_near``)
    that lies inside ``[lower, upper]`` (6,) [rad] with ``|sin q3| >= min_abs_sin_elbow``,
    or None if no row does.

    The same answer with fewer forward-kinematics checks: the candidates are wrapped
    and sorted as there (a stable sort by the distance to ``q_near``), filtered by the
    bounds, then FK-checked nearest first until one passes.
    """
    qn = check_joints(q_near, "q_near", limits=False)
    T = T_base_flange.as_matrix()
    rows = T.tolist()
    sols = _ik.ik_all(UR10E_GEOMETRY, rows, q6_if_singular=float(qn[5]), singular_eps=1e-7)
    qn_l = qn.tolist()
    lo_l, hi_l = np.asarray(lower).tolist(), np.asarray(upper).tolist()
    cands: list[list[float]] = []
    for sol in sols:
        w = _ik.wrap_near(sol, qn_l, _LOWER_L, _UPPER_L)
        if w is not None:
            cands.append(w)
    cands.sort(key=lambda w: _squared_distance(w, qn_l))
    for w in cands:
        if not all(lo_l[j] <= w[j] <= hi_l[j] for j in range(6)):
            continue
        if abs(math.sin(w[2])) < min_abs_sin_elbow:
            continue
        if _fk_matches(w, rows, T):
            return np.array(w, dtype=np.float64)
    return None


def _squared_distance(w: list[float], q: list[float]) -> float:
    """``sum((w - q) ** 2)`` over 6 joints, summed in order as ``numpy.sum`` does them."""
    d0, d1, d2 = w[0] - q[0], w[1] - q[1], w[2] - q[2]
    d3, d4, d5 = w[3] - q[3], w[4] - q[4], w[5] - q[5]
    return d0 * d0 + d1 * d1 + d2 * d2 + d3 * d3 + d4 * d4 + d5 * d5


def inverse_kinematics(
    T_base_flange: Pose,
    q_near: ArrayLike | None = None,
    max_joint_jump_rad: float | None = None,
) -> FloatArray:
    """The closed-form IK solution nearest ``q_near``, checked by forward kinematics.

    Args:
        T_base_flange: flange pose in the base frame.
        q_near: (6,) [rad] joints to stay near (default :data:`HOME_JOINTS_RAD`); the
            solution minimises ``|q - q_near|^2`` over all branches and 2 pi shifts.
        max_joint_jump_rad: if given, refuse a solution whose largest joint change from
            ``q_near`` exceeds it (a branch flip is never silently accepted).

    Returns:
        Joints (6,) [rad] inside :data:`JOINT_LIMITS_RAD` whose FK matches the target to
        1e-7 m / 1e-6 rad.

    Raises:
        UnreachableError: outside the workspace, only outside the joint limits, or
            farther than ``max_joint_jump_rad`` from ``q_near``; the message says which.
    """
    if not isinstance(T_base_flange, Pose):
        raise ConfigurationError(
            f"T_base_flange must be a Pose, got {type(T_base_flange).__name__}"
        )
    qn = HOME_JOINTS_RAD if q_near is None else check_joints(q_near, "q_near", limits=False)
    sols = inverse_kinematics_all(T_base_flange, qn)
    if sols.shape[0] == 0:
        raw = _ik.ik_all(UR10E_GEOMETRY, T_base_flange.as_matrix())
        p = T_base_flange.position
        if not raw:
            raise UnreachableError(
                f"flange pose at {format_position(p, 'robot base', digits=4)} (distance "
                f"{float(np.linalg.norm(p)):.3f} m from the base) is outside the UR10e "
                f"workspace (reach about {REACH_M} m; the wrist centre must also stay "
                f"outside the {UR10E_GEOMETRY.d4:.3f} m shoulder cylinder)"
            )
        raise UnreachableError(
            f"flange pose at {format_position(p, 'robot base', digits=4)} has {len(raw)} IK "
            "solutions but "
            f"none inside the joint limits (elbow within ±180°, others ±360°)"
        )
    best = sols[0]
    if max_joint_jump_rad is not None:
        jump = float(np.max(np.abs(best - qn)))
        if jump > max_joint_jump_rad:
            raise UnreachableError(
                f"the nearest IK solution is {jump:.3f} rad from q_near in joint "
                f"{int(np.argmax(np.abs(best - qn))) + 1}; allowed {max_joint_jump_rad:.3f} rad"
            )
    return np.asarray(best, dtype=np.float64)
