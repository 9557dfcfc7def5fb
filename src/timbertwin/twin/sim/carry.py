"""A carry through the cell as built on a checked joint move: how the robot takes a stud
between its stock feed and a step's start (:mod:`timbertwin.twin.sim.regrasp`).

A straight TCP line at a fixed lift swings the arm where the line's inverse kinematics
takes it; from a start inside the structure, the shoulder and the upper arm then meet
built studs (what was found on the tuning seeds: BENCHMARKS.md, "The feed pick"). So the
carry is planned, as a robot programmer would teach a
``moveJ`` via point: at the lift and then higher (:data:`EXTRA_LIFTS_M`), each IK branch
of the goal is tried, and the straight joint-space path from the arm's joints to it
(what ``moveJ`` runs) is checked with the arm's link spheres
(:mod:`timbertwin.robot.ur10e_links`, the planner's model) and, when loaded, the held
stud as a cylinder round it, against the cell as built, and the held stud against the
arm's own links up to the forearm (:func:`held_stud_meets_arm`: a joint move clear of
the cell can swing the stud into the forearm), keeping
:data:`~timbertwin.robot.link_clearance.LINK_CLEARANCE_M`. The first clear one is run;
if none is, the arm is folded up and turned about its base (:meth:`CarryPlanner.tucked_via`),
checked the same way; if that is not clear either, the straight line is run (the physics
then says what it meets: a contact is a protective stop).

The constants were chosen a priori: the samples every 0.01 rad (about 13 mm at the
UR10e's reach), 0.8 rad/s and 1.0 rad/s^2 (under the UR's moveJ defaults, 1.05 and
1.4), the extra lifts of 0.15 and 0.30 m.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from timbertwin.spatial import Pose

__all__ = [
    "EXTRA_LIFTS_M",
    "SAME_BRANCH_RAD",
    "CarryPlanner",
    "held_stud_meets_arm",
    "held_stud_spheres",
]

EXTRA_LIFTS_M = (0.0, 0.15, 0.30)
_SAMPLE_RAD = 0.01
#: how far [rad] a joint may turn between two poses of one branch (a priori: a lift of
#: 0.15 m turns none by more than about 0.4 rad inside the reach)
SAME_BRANCH_RAD = 1.0
_SPEED_RAD_S = 0.8
_ACCEL_RAD_S2 = 1.0
#: the folds of a tucked transfer (shoulder, elbow) [rad]: the upper arm about upright
#: and the elbow bent by 70-115° (the forearm level or raised)
_TUCKS = ((-1.6, 1.2), (-1.9, 2.0), (-1.3, 1.6))


def held_stud_spheres(T_flange_stud: Pose, length_m: float, width_m: float, height_m: float) -> Any:
    """The arm's link spheres with a held stud added: a cylinder along the stud's long
    axis (its y, the taught stud's) through its centre, round its cross-section, fixed
    in the flange frame."""
    from timbertwin.robot.ur10e_links import (
        UR10E_LINK_CYLINDERS,
        LinkCylinder,
        LinkSpheres,
        tool_cylinders,
    )

    c = np.asarray(T_flange_stud.position)
    a = np.asarray(T_flange_stud.rotation_matrix[:, 1]) * 0.5 * length_m
    b0, b1 = c - a, c + a
    p0 = (float(b0[0]), float(b0[1]), float(b0[2]))
    p1 = (float(b1[0]), float(b1[1]), float(b1[2]))
    held = LinkCylinder("held stud", 6, p0, p1, math.hypot(0.5 * width_m, 0.5 * height_m))
    return LinkSpheres.from_cylinders(UR10E_LINK_CYLINDERS + tool_cylinders() + (held,))


def held_stud_meets_arm(spheres: Any, path: np.ndarray, clearance_m: float) -> bool:
    """Whether the held stud's spheres (link ``"held stud"``) come within ``clearance_m``
    of the arm's links up to the forearm and wrist 1 (DH frames 0-3) anywhere on
    ``path`` (K, 6) [rad]: the stud swung into its own arm, which the check against the
    cell does not see."""
    link = np.array(spheres.link)
    held = link == "held stud"
    arm = np.asarray(spheres.frame) <= 3
    if not held.any():
        return False
    C = spheres.centres_base(path)  # (K, S, 3)
    r = np.asarray(spheres.radius_m)
    d = np.linalg.norm(C[:, held][:, :, None, :] - C[:, arm][:, None, :, :], axis=-1)
    need = r[held][:, None] + r[arm][None, :] + clearance_m
    return bool(np.any(d < need[None]))


@dataclass(frozen=True, eq=False)
class CarryPlanner:
    """The checked joint moves of a carry in one step's cell (module docstring).

    Attributes:
        obstacles: the cell as built, in the robot's base frame (a ``BoxObstacles``).
        empty, loaded: the link spheres without and with the held stud.
        T_tcp_flange: the tool's TCP to its flange.
    """

    obstacles: Any
    empty: Any
    loaded: Any
    T_tcp_flange: Pose

    def _goals(
        self, q0: np.ndarray, T_goal_tcp: Pose, branch: np.ndarray | None, only: bool
    ) -> np.ndarray:
        """The IK branches of ``T_goal_tcp``, nearest ``branch`` (else ``q0``) first; only
        that nearest one if ``only``, and none if it turns a joint by
        :data:`SAME_BRANCH_RAD` or more from ``branch`` (another branch)."""
        from timbertwin.robot.ur10e import inverse_kinematics_all

        ref = q0 if branch is None else branch
        goals = inverse_kinematics_all(T_goal_tcp @ self.T_tcp_flange, ref)
        if not only:
            return goals
        # that branch alone: the nearest solution, if it is one (not another branch)
        near = goals[:1]
        if len(near) and float(np.max(np.abs(near[0] - ref))) >= SAME_BRANCH_RAD:
            return goals[:0]
        return near

    def clear_branch(
        self,
        q0: np.ndarray,
        T_goal_tcp: Pose,
        loaded: bool,
        branch: np.ndarray | None = None,
        only: bool = False,
    ) -> np.ndarray | None:
        """The first IK branch of ``T_goal_tcp`` (:meth:`_goals`) whose straight joint
        path from ``q0`` keeps clear (:meth:`_path_clear`), or None."""
        for q1 in self._goals(q0, T_goal_tcp, branch, only):
            if self._path_clear([np.asarray(q0), np.asarray(q1)], loaded):
                return np.asarray(q1)
        return None

    def _path_clear(self, waypoints: list[np.ndarray], loaded: bool) -> bool:
        """The straight joint paths through ``waypoints`` keep clear (the cell, and the
        held stud against the arm when ``loaded``)."""
        from timbertwin.robot.link_clearance import LINK_CLEARANCE_M, first_link_hit

        spheres = self.loaded if loaded else self.empty
        parts = []
        for q0, q1 in itertools.pairwise(waypoints):
            n = max(2, int(np.ceil(float(np.max(np.abs(q1 - q0))) / _SAMPLE_RAD)) + 1)
            parts.append(q0[None] + np.linspace(0.0, 1.0, n)[:, None] * (q1 - q0)[None])
        path = np.concatenate(parts)
        if first_link_hit(spheres, path, self.obstacles, LINK_CLEARANCE_M) is not None:
            return False
        return not (loaded and held_stud_meets_arm(spheres, path, LINK_CLEARANCE_M))

    def tucked_via(
        self,
        q_a: np.ndarray,
        T_goal_tcp: Pose,
        loaded: bool,
        branch: np.ndarray | None,
        only: bool = False,
    ) -> list[np.ndarray] | None:
        """Waypoints ``[tuck at q_a's base angle, tuck at the goal's, goal]`` that keep
        clear, or None: the arm folded up (the upper arm raised, the elbow bent, the
        tool's pitch kept) turns about its base above the structure, then unfolds onto
        the goal, as a robot programmer teaches a transfer round an obstacle. The fold is
        one of :data:`_TUCKS` (shoulder, elbow) [rad], on the elbow's side of each end."""
        goals = self._goals(q_a, T_goal_tcp, branch, only)

        def tuck(q: np.ndarray, shoulder: float, elbow: float) -> np.ndarray:
            e = math.copysign(elbow, q[2]) if q[2] != 0 else elbow
            t = q.copy()
            t[1], t[2] = shoulder, e
            t[3] = q[3] + (q[1] + q[2]) - (shoulder + e)  # the tool's pitch kept
            return t

        for q_b in goals:
            for shoulder, elbow in _TUCKS:
                ways = [q_a, tuck(q_a, shoulder, elbow), tuck(q_b, shoulder, elbow), q_b]
                if self._path_clear(ways, loaded):
                    return ways[1:]
        return None

    def carry(
        self,
        robot: Any,
        T_goal_tcp: Pose,
        loaded: bool,
        line: Any,
        branch: np.ndarray | None = None,
        only: bool = False,
    ) -> bool:
        """From where the TCP is to ``T_goal_tcp`` (both at the carry's lift) on a checked
        joint move, going higher first if need be (``line(robot, T)``: a straight TCP
        line, for the ups and the down); False if no lift gives a clear move (nothing
        was moved). ``branch``: try the IK branches nearest these joints first (the
        step's start branch, chosen clear of the cell with the stud held), and with
        ``only`` that nearest one alone (the way back to the start: the start's own
        configuration)."""
        from timbertwin.errors import TimbertwinError
        from timbertwin.robot.ur10e import inverse_kinematics

        T_a = robot.get_tcp_pose()
        q_now = np.asarray(robot.get_joint_positions())
        for extra in EXTRA_LIFTS_M:
            up_a = Pose(T_a.position + np.array([0.0, 0.0, extra]), T_a.quat_wxyz)
            up_b = Pose(T_goal_tcp.position + np.array([0.0, 0.0, extra]), T_goal_tcp.quat_wxyz)
            try:
                q_a = q_now if extra == 0.0 else inverse_kinematics(up_a @ self.T_tcp_flange, q_now)
            except TimbertwinError:
                continue
            q_b = self.clear_branch(np.asarray(q_a), up_b, loaded, branch, only)
            if q_b is None:
                continue
            if extra:
                line(robot, up_a)
            robot.move_joints(q_b, speed_rad_s=_SPEED_RAD_S, acceleration_rad_s2=_ACCEL_RAD_S2)
            if extra:
                line(robot, T_goal_tcp)
            return True
        ways = self.tucked_via(q_now, T_goal_tcp, loaded, branch, only)
        if ways is None:
            return False
        for q in ways:
            robot.move_joints(q, speed_rad_s=_SPEED_RAD_S, acceleration_rad_s2=_ACCEL_RAD_S2)
        return True
