"""The simulated human of collaboration mode: a built stud moved by hand, a held stud guided
by hand, both with bounded force.

In the paper's collaboration mode the operator realigns the studs by hand and confirms.
In the simulated cell the stud is part of the structure (a fixed body): the hand moves
it towards where the step aims at hand speed (:data:`HAND_SPEED_M_S`,
:data:`HAND_TURN_RAD_S`), one control period at a time, while the physics runs; the
moment what it pushes against (the stud in the gripper, a stud still in the joint)
pushes back harder than a hand pushes (:data:`HAND_FORCE_N`), the hand yields to its
last pose and stops there. It never teleports the stud, and it may not get all the way.

A layered stud that would not drop into its slots is guided by hand
(:func:`guide_held_stud`): the robot is in free drive and follows the hand, so the
hand's path is servoed as the TCP's (the arm's own dynamics under the hand are not
modelled). The hand holds the stud itself, so the grasp's offset does not matter; the
human sees where the slots of the structure truly are and brings the stud over them
with the hand's own error (:data:`HAND_POSITION_SD_M`, :data:`HAND_TURN_SD_RAD`, one
draw per try), lowers it at hand speed and stops when the structure pushes back
harder than :data:`HAND_FORCE_N`. Resting on an edge instead of in its slots, it is
felt for them: lifted a millimetre and lowered again at points around the aim
(:data:`HAND_FEEL_PITCH_M` apart out to :data:`HAND_FEEL_RADIUS_M`, the slot's play),
as a fitter slides a notch over its slot until it drops. A stud that did not drop in
is lifted and tried again, at most :data:`HAND_TRIES` times in all; one that met
something it must not touch (a protective stop: a stud it is not joined to) is not
forced: the human stops there and does not confirm.

The constants are chosen a priori, not tuned: 50 N is a firm one-handed push (and the
force of the ground truth's pull test), 20 mm/s and 5°/s a careful hand's pace; a
fitter lining a notch up with the slot under it by eye, from close by, is within about
half a millimetre and a tenth of a degree (0.9 mm over the 0.5 m from a stud's centre
to its farthest joint, inside the slot's 2 mm of play); three tries before giving up;
the feel covers the slot's 2 mm of play at the eye's half millimetre, lifting a
millimetre (a notch edge is 30 mm deep: the stud clears it and stays on the slot).
The feel was added after the nominal-target ablation on tuning seeds 1-2 (BENCHMARKS.md,
"Two robots at once, the hand guiding a layered stud"); its constants are the
geometry's, not tuned.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from timbertwin.spatial import Pose, quat_slerp
from timbertwin.twin.sim.joint_cell import clear_protective_stop

__all__ = [
    "HAND_FEEL_PITCH_M",
    "HAND_FEEL_RADIUS_M",
    "HAND_FORCE_N",
    "HAND_POSITION_SD_M",
    "HAND_SPEED_M_S",
    "HAND_TRIES",
    "HAND_TURN_RAD_S",
    "HAND_TURN_SD_RAD",
    "Guide",
    "Push",
    "guide_held_stud",
    "push_fixed_stud",
]

HAND_FORCE_N = 50.0
HAND_SPEED_M_S = 0.02
HAND_TURN_RAD_S = math.radians(5.0)
HAND_POSITION_SD_M = 0.5e-3
HAND_TURN_SD_RAD = math.radians(0.1)
HAND_TRIES = 3
HAND_FEEL_RADIUS_M = 2.0e-3
HAND_FEEL_PITCH_M = 0.5e-3
HAND_FEEL_LIFT_M = 1.0e-3


@dataclass(frozen=True)
class Push:
    """What a push did: ``moved_mm`` / ``moved_deg`` from where the stud was,
    ``residual_mm`` / ``residual_deg`` from where it was to go, ``peak_force_n`` (the
    largest contact force on the stud felt during the push), ``stopped`` (the hand
    yielded before the end), ``duration_s`` of physics."""

    moved_mm: float
    moved_deg: float
    residual_mm: float
    residual_deg: float
    peak_force_n: float
    stopped: bool
    duration_s: float

    def to_dict(self) -> dict[str, Any]:
        return {
            "moved_mm": round(self.moved_mm, 3),
            "moved_deg": round(self.moved_deg, 3),
            "residual_mm": round(self.residual_mm, 3),
            "residual_deg": round(self.residual_deg, 3),
            "peak_force_n": round(self.peak_force_n, 2),
            "stopped": self.stopped,
            "duration_s": round(self.duration_s, 3),
        }


def push_fixed_stud(
    robot: Any,
    name: str,
    T_world_target: Pose,
    *,
    force_n: float = HAND_FORCE_N,
    speed_m_s: float = HAND_SPEED_M_S,
    turn_rad_s: float = HAND_TURN_RAD_S,
) -> Push:
    """Move the fixed stud ``name`` of a connected SimRobot's cell towards
    ``T_world_target`` as the hand does (module docstring)."""
    T0 = robot.stud_pose(name)
    dist, ang = T0.distance(T_world_target)
    dt = float(robot.control_period_s)
    duration = max(dist / speed_m_s, ang / turn_rad_s, dt)
    n = max(1, math.ceil(duration / dt))
    last = T0
    peak = 0.0
    stopped = False
    k_done = 0
    for k in range(1, n + 1):
        s = k / n
        T = Pose(
            (1.0 - s) * T0.position + s * T_world_target.position,
            quat_slerp(T0.quat_wxyz, T_world_target.quat_wxyz, s),
        )
        robot.set_stud_pose(name, T)
        robot.step_idle(dt)
        f = float(np.linalg.norm(robot.stud_contact_force(name)))
        peak = max(peak, f)
        if f > force_n:  # the hand yields to its last pose and stops
            robot.set_stud_pose(name, last)
            robot.step_idle(dt)
            stopped = True
            break
        last = T
        k_done = k
    moved_m, moved_rad = T0.distance(last)
    res_m, res_rad = last.distance(T_world_target)
    return Push(
        moved_m * 1e3,
        math.degrees(moved_rad),
        res_m * 1e3,
        math.degrees(res_rad),
        peak,
        stopped,
        (k_done + (1 if stopped else 0)) * dt,
    )


@dataclass(frozen=True)
class Guide:
    """What guiding a held stud by hand did: ``seated`` (as the human sees it, the
    physics' pose), ``tries``, per try the hand's aim error (``aim_mm``, ``aim_deg``)
    and what stopped the lowering (``stopped_by``: "" reached, "contact" the structure
    pushed back, or a protective stop), ``peak_force_n`` over all tries, ``probes``
    the feel's probes for the slots over all tries."""

    seated: bool
    tries: int
    aim_mm: tuple[float, ...]
    aim_deg: tuple[float, ...]
    stopped_by: tuple[str, ...]
    peak_force_n: float
    probes: int = 0  # the feel's probes for the slots (all tries)

    def to_dict(self) -> dict[str, Any]:
        return {
            "seated": self.seated,
            "probes": self.probes,
            "tries": self.tries,
            "aim_mm": [round(v, 3) for v in self.aim_mm],
            "aim_deg": [round(v, 3) for v in self.aim_deg],
            "stopped_by": list(self.stopped_by),
            "peak_force_n": round(self.peak_force_n, 2),
        }


def _hand_error(rng: np.random.Generator) -> Pose:
    """One draw of the hand's planar error (the base frame: z up)."""
    from timbertwin.spatial import quat_wxyz_from_axis_angle

    dx, dy = rng.normal(0.0, HAND_POSITION_SD_M, 2)
    yaw = float(rng.normal(0.0, HAND_TURN_SD_RAD))
    return Pose((float(dx), float(dy), 0.0), quat_wxyz_from_axis_angle((0.0, 0.0, 1.0), yaw))


def _feel_for_the_slots(
    robot: Any,
    name: str,
    T_tcp_aim: Pose,
    seated: Callable[[Pose], bool],
    speed_m_s: float,
    force_n: float,
) -> tuple[int, float]:
    """The stud rests on an edge near its slots: the hand lifts it a millimetre and
    lowers it again at points around the aim, on rings :data:`HAND_FEEL_PITCH_M` apart
    out to :data:`HAND_FEEL_RADIUS_M`, the points on a ring as far apart, until it drops
    in. Returns the probes made and the largest opposing force felt [N]."""
    from timbertwin.twin.sim.place_cell import lower_stud

    here = np.asarray(robot.get_tcp_pose().position, float)
    n = 0
    peak = 0.0
    rings = round(HAND_FEEL_RADIUS_M / HAND_FEEL_PITCH_M)
    for i in range(1, rings + 1):
        r = i * HAND_FEEL_PITCH_M
        m = max(6, math.ceil(2.0 * math.pi * r / HAND_FEEL_PITCH_M))
        for a in np.arange(m) * (2.0 * math.pi / m):
            d = np.array([r * math.cos(a), r * math.sin(a), 0.0])
            hover = Pose(here + d + (0.0, 0.0, HAND_FEEL_LIFT_M), T_tcp_aim.quat_wxyz)
            lower_stud(
                robot, hover, speed_m_s=speed_m_s, force_n=force_n, turn_speed_rad_s=HAND_TURN_RAD_S
            )
            probe = Pose(np.asarray(T_tcp_aim.position) + d, T_tcp_aim.quat_wxyz)
            out = lower_stud(
                robot, probe, speed_m_s=speed_m_s, force_n=force_n, turn_speed_rad_s=HAND_TURN_RAD_S
            )
            n += 1
            peak = max(peak, float(out["peak_force_n"]))
            if seated(robot.stud_pose(name)):
                return n, peak
            if robot.get_safety_status().protective_stop:
                # it met what it must not touch (a stud it is not joined to): the hand
                # stops feeling here rather than knock it again
                return n, peak
    return n, peak


def guide_held_stud(
    robot: Any,
    name: str,
    T_stud_goal: Pose,
    seated: Callable[[Pose], bool],
    rng: np.random.Generator,
    *,
    tries: int = HAND_TRIES,
    force_n: float = HAND_FORCE_N,
    speed_m_s: float = HAND_SPEED_M_S,
) -> Guide:
    """Guide the stud ``name`` held in a connected SimRobot's gripper by hand into its
    seat ``T_stud_goal`` (the robot's base frame, z up), from where the TCP is (above
    the seat); ``seated(T_stud)`` tells whether a stud pose is seated. The module
    docstring says how."""
    from timbertwin.twin.sim.place_cell import lift_out, lower_into

    T_tcp_up = robot.get_tcp_pose()
    aim_mm: list[float] = []
    aim_deg: list[float] = []
    stops: list[str] = []
    peak = 0.0
    probes = 0
    for k in range(1, tries + 1):
        clear_protective_stop(robot)
        err = _hand_error(rng)
        c = T_stud_goal.position
        aim = Pose(c) @ err @ Pose(-c) @ T_stud_goal  # turned about the stud's centre
        dp, da = aim.distance(T_stud_goal)
        aim_mm.append(dp * 1e3)
        aim_deg.append(math.degrees(da))
        T_stud_tcp = robot.stud_pose(name).inverse() @ robot.get_tcp_pose()
        T_tcp_goal = aim @ T_stud_tcp
        over = Pose(
            (
                float(T_tcp_goal.position[0]),
                float(T_tcp_goal.position[1]),
                float(T_tcp_up.position[2]),
            ),
            T_tcp_goal.quat_wxyz,
        )
        down = lower_into(
            robot,
            T_tcp_goal,
            speed_m_s=speed_m_s,
            force_n=force_n,
            turn_speed_rad_s=HAND_TURN_RAD_S,
        )
        peak = max(peak, float(down["peak_force_n"]))
        stops.append(str(down["stopped_by"]))
        if (
            not seated(robot.stud_pose(name))
            and down["stopped_by"] == "contact"
            and not robot.get_safety_status().protective_stop
        ):
            n, f = _feel_for_the_slots(robot, name, T_tcp_goal, seated, speed_m_s, force_n)
            probes += n
            peak = max(peak, f)
        if seated(robot.stud_pose(name)):
            return Guide(True, k, tuple(aim_mm), tuple(aim_deg), tuple(stops), peak, probes)
        if robot.get_safety_status().protective_stop:
            # it met a stud it is not joined to: the human does not force it (no try more)
            return Guide(False, k, tuple(aim_mm), tuple(aim_deg), tuple(stops), peak, probes)
        if k < tries:  # up out of the slots, then back over them for the next try
            lift_out(
                robot, over, speed_m_s=speed_m_s, force_n=force_n, turn_speed_rad_s=HAND_TURN_RAD_S
            )
    return Guide(False, tries, tuple(aim_mm), tuple(aim_deg), tuple(stops), peak, probes)
