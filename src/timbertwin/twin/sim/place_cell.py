"""A place step in physics: the plan's stud laid onto its supports or the layer below.

The cell is the execution cell as built at that step
(:mod:`timbertwin.twin.sim.execution_cell`: the tables, the supports, the other robot
parked, every stud built so far fixed where it truly lies), in the assigned robot's
base frame; every built stud has the plan's notches (its layered slots, 2 mm of play a
side: :func:`~timbertwin.design.table_check.plan_stud_geometries`). The stud to place
is the plan's own, notched as designed, its mass that of pine (500 kg/m³) of its
volume, handed into the gripper at the step's path start (the stock feed's hand-over)
with one draw of the profile's grasp offset.

:func:`lower_stud` takes it down the step's path (straight down onto its seat) at
:data:`LOWER_SPEED_M_S`, and stops when the seat pushes back (:data:`SEAT_FORCE_N` along
the path) or at the path's end: a stud that meets the top of a partner instead of its
slot stops there, 30 mm high. Whether it is seated is then judged by its pose: its
height within :data:`SEAT_HEIGHT_TOL_M` and its tilt within :data:`SEAT_TILT_TOL_RAD` of
the design's (the twin on its localization, the ground truth on the physics).

The constants are chosen a priori from the geometry, not tuned: the slot is 30 mm deep,
so a stud on top of a partner is 30 mm high; 3 mm and 1° separate the two with margin
over the localization's noise (0.3 mm / 0.1°); 20 N is a quarter of the stud's weight
(1-2 kg) plus the sensor's noise band, 20 mm/s a careful placing speed.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from timbertwin.design.geometry import Box, ConvexPiece
from timbertwin.robot.sim.cell import SceneStud
from timbertwin.spatial import FloatArray, Pose, quat_slerp

__all__ = [
    "LOWER_SPEED_M_S",
    "SEAT_FORCE_N",
    "SEAT_HEIGHT_TOL_M",
    "SEAT_TILT_TOL_RAD",
    "is_seated",
    "lift_out",
    "lower_into",
    "lower_stud",
    "notched_scene_stud",
    "plan_grasp_offset",
    "seat_deviation",
    "stud_mass_kg",
]

LOWER_SPEED_M_S = 0.02
#: The fastest the held stud is turned on a :func:`lower_stud` move [rad/s]: 0.1 rad/s
#: moves a stud's end 0.5 m away at 0.05 m/s, of the order of the lowering speed.
#: Chosen a priori, not tuned.
LOWER_TURN_SPEED_RAD_S = 0.1
SEAT_FORCE_N = 20.0
SEAT_HEIGHT_TOL_M = 0.003
SEAT_TILT_TOL_RAD = math.radians(1.0)
PINE_KG_M3 = 500.0


def _volume(p: ConvexPiece) -> float:
    if isinstance(p, Box):
        return float(8.0 * np.prod(p.half_extents_m))
    from scipy.spatial import ConvexHull

    return float(ConvexHull(p.vertices_m).volume)


def stud_mass_kg(pieces: tuple[ConvexPiece, ...]) -> float:
    """Pine (500 kg/m³) of the pieces' volume [kg]."""
    return PINE_KG_M3 * sum(_volume(p) for p in pieces)


def notched_scene_stud(
    name: str, pieces: tuple[ConvexPiece, ...], pose: Pose, *, fixed: bool, **kw: Any
) -> SceneStud:
    """A stud of the plan with its notches (collision pieces, stud frame)."""
    if not fixed:
        kw.setdefault("mass_kg", stud_mass_kg(pieces))
    return SceneStud(name, tuple(pieces), pose, fixed=fixed, **kw)


def plan_grasp_offset(grasp_offset: Pose) -> Pose:
    """The profile's grasp offset (drawn for the taught stud, whose axis is its y) as an
    offset of a plan stud (whose axis is its x): along the stud, across it, the yaw."""
    p = grasp_offset.position
    return Pose((float(p[1]), float(p[0]), float(p[2])), grasp_offset.quat_wxyz)


def seat_deviation(T_stud: Pose, T_design: Pose) -> tuple[float, float]:
    """``(height [m], tilt [rad])`` of a stud against its design pose: how far its origin
    is above the design's, and the angle between their vertical axes."""
    dz = float(T_stud.position[2] - T_design.position[2])
    z1, z2 = T_stud.rotation_matrix[:, 2], T_design.rotation_matrix[:, 2]
    tilt = float(math.acos(max(-1.0, min(1.0, float(z1 @ z2)))))
    return dz, tilt


def is_seated(T_stud: Pose, T_design: Pose) -> bool:
    """The stud sits in its seat: height and tilt within the module's tolerances."""
    dz, tilt = seat_deviation(T_stud, T_design)
    return abs(dz) <= SEAT_HEIGHT_TOL_M and tilt <= SEAT_TILT_TOL_RAD


def lower_stud(
    robot: Any,
    T_tcp_goal: Pose,
    *,
    speed_m_s: float = LOWER_SPEED_M_S,
    force_n: float = SEAT_FORCE_N,
    turn_speed_rad_s: float = LOWER_TURN_SPEED_RAD_S,
) -> dict[str, Any]:
    """Take the TCP from where it is to ``T_tcp_goal`` in a straight line at ``speed_m_s``
    (servo, one pose per control period), turning it no faster than
    ``turn_speed_rad_s``, stopping once the measured force along the motion opposes it
    by more than ``force_n`` (:data:`SEAT_FORCE_N`), or at a protective stop.

    The turn is spread over the whole move: a stud lowered into slots should be turned
    above them first (:func:`lower_into`), or its notches meet their partners part-way
    through the turn.

    Returns ``reached`` (the goal, without the seat pushing back), ``stopped_by`` (""
    , ``"contact"`` or the protective stop's reason), ``travel_m`` and ``peak_force_n``
    (the largest opposing force measured).
    """
    from timbertwin.errors import TimbertwinError

    T0 = robot.get_tcp_pose()
    d = T_tcp_goal.position - T0.position
    dist = float(np.linalg.norm(d))
    dt = float(robot.control_period_s)
    turn = T0.distance(T_tcp_goal)[1]
    n = max(1, math.ceil(dist / speed_m_s / dt), math.ceil(turn / turn_speed_rad_s / dt))
    u = d / dist if dist > 0 else np.zeros(3)
    peak = 0.0
    stopped_by = ""
    k = 0
    for k in range(1, n + 1):
        s = k / n
        T = Pose(T0.position + s * d, quat_slerp(T0.quat_wxyz, T_tcp_goal.quat_wxyz, s))
        try:
            robot.servo_cartesian(T)
        except TimbertwinError as e:
            stopped_by = str(e)
            break
        if robot.get_safety_status().protective_stop:
            stopped_by = robot.get_safety_status().reason
            break
        f: FloatArray = np.asarray(robot.get_wrench_ext()[:3], dtype=np.float64)
        opposing = float(-(f @ u))
        peak = max(peak, opposing)
        if opposing > force_n:
            stopped_by = "contact"
            break
    robot.step_idle(0.05)
    travel = float(np.linalg.norm(robot.get_tcp_pose().position - T0.position))
    return {
        "reached": not stopped_by,
        "stopped_by": stopped_by,
        "travel_m": travel,
        "planned_m": dist,
        "peak_force_n": peak,
        "steps": k,
    }


def lower_into(robot: Any, T_tcp_goal: Pose, **kw: Any) -> dict[str, Any]:
    """Lower the held stud into its seat ``T_tcp_goal`` (the robot's base frame, z up):
    first over it, at the height the TCP is at, turned as it will sit (a move in free
    air), then straight down (:func:`lower_stud`, ``kw`` passed on). A stud turned on the
    way down would meet its slots with part of the turn still to come: 0.1° is 0.6 mm
    at a crossing 0.35 m from the stud's centre, a third of the slot's play. The
    returned ``travel_m`` and ``planned_m`` are the way down's, ``peak_force_n`` the
    larger of the two moves'; a move over the seat that stopped is not followed by the
    way down."""
    here = robot.get_tcp_pose()
    g = np.asarray(T_tcp_goal.position, float)
    over = Pose((float(g[0]), float(g[1]), float(here.position[2])), T_tcp_goal.quat_wxyz)
    moved = lower_stud(robot, over, **kw)
    if moved["stopped_by"]:
        return {**moved, "reached": False, "stopped_by": f"over the seat: {moved['stopped_by']}"}
    down = lower_stud(robot, T_tcp_goal, **kw)
    down["peak_force_n"] = max(float(moved["peak_force_n"]), float(down["peak_force_n"]))
    return down


def lift_out(robot: Any, T_tcp_goal: Pose, **kw: Any) -> dict[str, Any]:
    """The reverse of :func:`lower_into`: the held stud straight up out of its slots to
    the height of ``T_tcp_goal``, then over to it, turned there (free air)."""
    here = robot.get_tcp_pose()
    p = np.asarray(here.position, float)
    up = Pose((float(p[0]), float(p[1]), float(T_tcp_goal.position[2])), here.quat_wxyz)
    out = lower_stud(robot, up, **kw)
    if out["stopped_by"]:
        return out
    return lower_stud(robot, T_tcp_goal, **kw)
