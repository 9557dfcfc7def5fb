"""The simulated human of collaboration mode moving a built stud by hand, with bounded force.

In the paper's collaboration mode the operator realigns the studs by hand and confirms.
In the simulated cell the stud is part of the structure (a fixed body): the hand moves
it towards where the step aims at hand speed (:data:`HAND_SPEED_M_S`,
:data:`HAND_TURN_RAD_S`), one control period at a time, while the physics runs; the
moment what it pushes against (the stud in the gripper, a stud still in the joint)
pushes back harder than a hand pushes (:data:`HAND_FORCE_N`), the hand yields to its
last pose and stops there. It never teleports the stud, and it may not get all the way.

The constants are chosen a priori, not tuned: 50 N is a firm one-handed push (and the
force of the ground truth's pull test), 20 mm/s and 5°/s a careful hand's pace.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from timbertwin.spatial import Pose, quat_slerp

__all__ = ["HAND_FORCE_N", "HAND_SPEED_M_S", "HAND_TURN_RAD_S", "Push", "push_fixed_stud"]

HAND_FORCE_N = 50.0
HAND_SPEED_M_S = 0.02
HAND_TURN_RAD_S = math.radians(5.0)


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
