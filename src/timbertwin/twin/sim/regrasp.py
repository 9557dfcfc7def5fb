"""The re-grasp of a retry in physics: the stud taken back to the stock feed, put down,
aligned by the feed's jig, and picked up again.

After a rejected insertion and the back-out, the robot lifts the stud up to
:data:`LIFT_M` (less where the arm cannot reach so high), carries it in a straight
line over its stock feed (servo, on the arm's configuration, through the cell as built:
a contact is a protective stop), lowers the
stud onto the feed's shelf and opens the gripper. The feed's jig then aligns the stud
against its stops; what it leaves is the feed's pick variation, one draw of the
profile's grasp offset (the jig's push itself is not simulated: the stud is set at the
jig's pose). The robot closes the gripper on the stud where it lies, lifts it, carries
it back and lowers it to where it started (or to the skill's start, for a retry), and
the wrist sensor is zeroed there.

The lift (0.15 m, over the built studs' tops and the feed) and the transfer speed
(:data:`TRANSFER_M_S`, 0.25 m/s, the UR's default linear speed) were chosen a priori;
the slow last 2 cm (:data:`APPROACH_M`, :data:`SLOW_M_S`) after the gripper's housings
met the stud's top on tuning seed 1.
A joint move was tried first: from a stretched arm the nearest IK solution over the
feed is another configuration, and the swing took the held stud through the forearm.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from timbertwin.errors import TimbertwinError
from timbertwin.spatial import Pose, quat_slerp
from timbertwin.twin.sim.joint_cell import (
    START_HOLD_TOLERANCE_M,
    START_HOLD_TOLERANCE_RAD,
    clear_protective_stop,
)

__all__ = [
    "APPROACH_M",
    "AXIS_CLEARANCE_M",
    "LIFT_M",
    "SLOW_M_S",
    "TRANSFER_M_S",
    "pick_at_feed",
    "regrasp_at_feed",
]

LIFT_M = 0.15
TRANSFER_M_S = 0.25
#: the last 2 cm down to the feed, slowly (a servo line stopped at 0.1 m/s overshoots
#: by a few mm: the gripper's housings met the stud's top)
APPROACH_M = 0.02
SLOW_M_S = 0.02


def _up(T: Pose, dz: float) -> Pose:
    return Pose(T.position + np.array([0.0, 0.0, dz]), T.quat_wxyz)


def _reachable(robot: Any, T: Pose, q_near: Any = None) -> bool:
    """``T`` has an IK solution; with ``q_near``, on that configuration's branch (the
    solution nearest it within :data:`~timbertwin.twin.sim.carry.SAME_BRANCH_RAD` in every
    joint): a start at the
    edge of the arm's reach lifted straight up may leave its own branch, where only a
    configuration reaching back over the arm gets there."""
    if q_near is None:
        try:
            robot.inverse_kinematics(T)
        except TimbertwinError:
            return False
        return True
    from timbertwin.robot.ur10e import inverse_kinematics_all
    from timbertwin.twin.sim.carry import SAME_BRANCH_RAD

    sols = inverse_kinematics_all(T @ robot.tcp_in_flange.inverse(), np.asarray(q_near))
    return bool(len(sols)) and float(np.max(np.abs(sols[0] - q_near))) < SAME_BRANCH_RAD


def _line(robot: Any, T_goal: Pose, speed_m_s: float = 0.1) -> None:
    """A straight TCP line to ``T_goal`` in servo (one pose per control period)."""
    T0 = robot.get_tcp_pose()
    d = T_goal.position - T0.position
    n = max(1, int(np.ceil(float(np.linalg.norm(d)) / speed_m_s / robot.control_period_s)))
    for k in range(1, n + 1):
        s = k / n
        robot.servo_cartesian(
            Pose(T0.position + s * d, quat_slerp(T0.quat_wxyz, T_goal.quat_wxyz, s))
        )
    robot.step_idle(0.1)


#: The transfer keeps the TCP this far from the robot's base axis [m]: a straight line
#: that passes closer goes round through a waypoint (the UR10e cannot put its flange
#: within about 0.2 m of its base axis). Chosen from that limit with a margin, after a
#: transfer stopped there on report seed 54 (so the seeds reported after it are 61-70).
AXIS_CLEARANCE_M = 0.35


def _transfer(robot: Any, T_a: Pose, T_b: Pose) -> None:
    """From the TCP at ``T_a`` to ``T_b`` (robot base frame = cell frame here): a
    straight line, or two through a waypoint on the bisector of their directions from
    the base axis where the line would pass within :data:`AXIS_CLEARANCE_M` of it."""
    a, b = T_a.position[:2], T_b.position[:2]
    ab = b - a
    u = float(np.clip(-(a @ ab) / max(float(ab @ ab), 1e-12), 0.0, 1.0))
    closest = a + u * ab
    if float(np.linalg.norm(closest)) >= AXIS_CLEARANCE_M:
        _line(robot, T_b, TRANSFER_M_S)
        return
    ra, rb = float(np.linalg.norm(a)), float(np.linalg.norm(b))
    mid = a / max(ra, 1e-9) + b / max(rb, 1e-9)
    if float(np.linalg.norm(mid)) < 1e-6:  # opposite: go round on the closest point's side
        mid = closest if float(np.linalg.norm(closest)) > 1e-9 else np.array([-a[1], a[0]])
    r = max(0.5 * (ra + rb), AXIS_CLEARANCE_M)
    w = r * mid / float(np.linalg.norm(mid))
    z = max(float(T_a.position[2]), float(T_b.position[2]))
    T_w = Pose((float(w[0]), float(w[1]), z), quat_slerp(T_a.quat_wxyz, T_b.quat_wxyz, 0.5))
    _line(robot, T_w, TRANSFER_M_S)
    _line(robot, T_b, TRANSFER_M_S)


def _carry(
    robot: Any,
    T_a: Pose,
    T_b: Pose,
    planner: Any,
    loaded: bool,
    branch: Any = None,
    only: bool = False,
) -> None:
    """From ``T_a`` (where the TCP is) to ``T_b``: on the planner's checked joint move
    (:meth:`~timbertwin.twin.sim.carry.CarryPlanner.carry`: the IK branches nearest
    ``branch`` first, that one alone with ``only``) if it has one, else
    :func:`_transfer`'s straight line."""
    if planner is not None and planner.carry(
        robot, T_b, loaded, lambda r, T: _line(r, T, TRANSFER_M_S), branch, only
    ):
        return
    _transfer(robot, T_a, T_b)


def regrasp_at_feed(
    robot: Any,
    stud: str,
    T_tcp_feed: Pose,
    T_stud_jig: Pose,
    T_tcp_return: Pose | None = None,
    planner: Any = None,
) -> str:
    """Take the held ``stud`` to the feed and back (module docstring); "" or why not.

    Args:
        robot: a connected SimRobot holding ``stud``.
        T_tcp_feed: the TCP on the stud's top face as it lies in the feed (cell frame).
        T_stud_jig: where the feed's jig leaves the stud (cell frame).
        T_tcp_return: where to bring the stud back to (default: where the TCP was); a
            retry passes the skill's start, so that a back-out that stopped short does
            not leave the next attempt unable to start.
        planner: the carries' checked joint moves
            (:class:`~timbertwin.twin.sim.carry.CarryPlanner`), or None (straight lines).
    """
    clear_protective_stop(robot)  # left by the attempt: reset it first
    T_from = robot.get_tcp_pose()
    q_from = np.asarray(robot.get_joint_positions())  # back on this configuration
    q_ref = q_from if planner is not None else None  # the planned carries keep it
    T_start = T_from if T_tcp_return is None else T_tcp_return
    lift = next(
        (
            h
            for h in (LIFT_M, 0.10, 0.05)
            if _reachable(robot, _up(T_from, h), q_ref)
            and _reachable(robot, _up(T_start, h), q_ref)
        ),
        0.0,
    )

    def moves() -> str:
        _line(robot, _up(T_from, lift))
        _carry(robot, _up(T_from, lift), _up(T_tcp_feed, LIFT_M), planner, True, q_from)
        _line(robot, _up(T_tcp_feed, APPROACH_M))
        _line(robot, _up(T_tcp_feed, 0.002), SLOW_M_S)
        robot.set_gripper(False)
        robot.step_idle(0.3)
        _line(robot, _up(T_tcp_feed, 0.05))
        robot.set_stud_pose(stud, T_stud_jig)  # the jig's alignment (not simulated)
        robot.step_idle(0.2)
        return _take_and_carry(robot, stud, T_tcp_feed, T_start, lift, planner, q_from)

    return _guarded(robot, moves)


def _guarded(robot: Any, moves: Any) -> str:
    """``moves()`` ("" or why not), with an error it raised or a protective stop it left
    as the why not."""
    try:
        why = str(moves())
    except TimbertwinError as e:
        return str(e)
    if why:
        return why
    status = robot.get_safety_status()
    return str(status.reason) if status.protective_stop else ""


def _take_and_carry(
    robot: Any,
    stud: str,
    T_tcp_feed: Pose,
    T_start: Pose,
    lift: float,
    planner: Any,
    branch: Any = None,
) -> str:
    """From over the feed: down onto the stud, close, up, across and down to ``T_start``,
    the wrist sensor zeroed there; "" or why the gripper did not take it."""
    _line(robot, _up(T_tcp_feed, APPROACH_M))
    _line(robot, T_tcp_feed, SLOW_M_S)  # the TCP on the stud's top face, as taught
    robot.set_gripper(True)
    if robot.grasped_stud() != stud:
        return "the gripper did not take the stud in the feed"
    _line(robot, _up(T_tcp_feed, LIFT_M))
    _carry(robot, _up(T_tcp_feed, LIFT_M), _up(T_start, lift), planner, True, branch, True)
    _line(robot, T_start)
    robot.zero_ft_sensor()
    return ""


def pick_at_feed(
    robot: Any, stud: str, T_tcp_feed: Pose, T_stud_feed: Pose, planner: Any = None
) -> str:
    """A step's pick in physics; "" or why not. The step begins with the robot at the
    step's start and its stud lying in the stock feed at ``T_stud_feed`` (the feed's
    pick variation in it): the gripper opens, the robot lifts, goes over the feed, takes
    the stud with the TCP at ``T_tcp_feed``, carries it back to the start and zeroes the
    wrist sensor there. Through the cell as built: a contact is a protective stop.
    """
    T_start = robot.get_tcp_pose()
    q_start = np.asarray(robot.get_joint_positions())  # the start branch, chosen clear
    robot.release_stud_to(T_stud_feed)
    lift = next(
        (h for h in (LIFT_M, 0.10, 0.05) if _reachable(robot, _up(T_start, h), q_start)), 0.0
    )

    def moves() -> str:
        _line(robot, _up(T_start, lift))
        _carry(robot, _up(T_start, lift), _up(T_tcp_feed, LIFT_M), planner, False, q_start)
        return _take_and_carry(robot, stud, T_tcp_feed, T_start, lift, planner, q_start)

    why = _guarded(robot, moves)
    if why:
        return why
    dp, da = robot.get_tcp_pose().distance(T_start)
    if dp > START_HOLD_TOLERANCE_M or da > START_HOLD_TOLERANCE_RAD:  # the cell's start
        # a straight carry the arm could not follow (no planned one was clear)
        return f"the carry ended {1e3 * dp:.0f} mm / {math.degrees(da):.1f}° from the step's start"
    return ""
