"""A robot controlled at another point of its tool (issue 12: the plan's grasp)."""

import numpy as np
import pytest

from timbertwin.robot.control_point import ControlPoint
from timbertwin.spatial import Pose, quat_wxyz_from_axis_angle


class _Arm:
    """A robot stand-in: its TCP where it was last told, a wrench set by hand."""

    def __init__(self):
        self.T = Pose((1.0, 0.0, 0.5), quat_wxyz_from_axis_angle((0.0, 0.0, 1.0), 0.3))
        self.wrench = np.zeros(6)
        self.extra = "passed through"

    def get_tcp_pose(self):
        return self.T

    def get_tcp_matrix(self):
        return np.asarray(self.T.as_matrix())

    def servo_cartesian(self, T):
        self.T = T

    def servo_cartesian_pq(self, p, q):
        self.T = Pose(p, q)

    def get_wrench_ext(self):
        return self.wrench.copy()

    @property
    def tcp_in_flange(self):
        return Pose((0.0, 0.0, 0.2))


def test_poses_and_commands_are_the_points():
    arm = _Arm()
    X = Pose((0.4, 0.0, 0.0), quat_wxyz_from_axis_angle((0.0, 0.0, 1.0), np.pi))
    cp = ControlPoint(arm, X)
    assert cp.get_tcp_pose().isclose(arm.T @ X)
    assert np.allclose(cp.get_tcp_matrix(), (arm.T @ X).as_matrix())
    goal = Pose((0.2, 0.3, 0.4), quat_wxyz_from_axis_angle((1.0, 0.0, 0.0), 0.2))
    cp.servo_cartesian(goal)
    assert cp.get_tcp_pose().isclose(goal, atol_m=1e-12, atol_rad=1e-12)
    cp.servo_cartesian_pq(np.array([0.1, 0.1, 0.1]), goal.quat_wxyz)
    assert np.allclose(cp.get_tcp_pose().position, [0.1, 0.1, 0.1])
    assert cp.tcp_in_flange.isclose(Pose((0.0, 0.0, 0.2)) @ X)
    assert cp.extra == "passed through"


def test_a_force_at_the_tcp_is_a_torque_about_the_point():
    arm = _Arm()
    arm.T = Pose()  # TCP at the origin, world-aligned
    cp = ControlPoint(arm, Pose((0.4, 0.0, 0.0)))  # the point 0.4 m along x
    arm.wrench = np.array([0.0, 0.0, -10.0, 0.0, 0.0, 0.0])  # 10 N down at the TCP
    w = cp.get_wrench_ext()
    assert np.allclose(w[:3], [0.0, 0.0, -10.0])
    # about the point, the force acts 0.4 m in -x: M = r x F, r = (-0.4, 0, 0)
    assert np.allclose(w[3:], np.cross([-0.4, 0.0, 0.0], [0.0, 0.0, -10.0]))
    assert w[4] == pytest.approx(-4.0)
