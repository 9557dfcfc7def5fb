"""The Robot interface declares its optional capabilities; nothing probes a backend."""

from __future__ import annotations

import numpy as np
import pytest

from support.fake_robot import FakeRobot
from timbertwin.errors import NotSupportedError
from timbertwin.robot.base import Robot
from timbertwin.spatial import Pose
from timbertwin.twin.services import (
    GripperRequest,
    GripperService,
    MovePTPRequest,
    MovePTPService,
    ServiceContext,
)

OPTIONAL = {
    "inverse_kinematics": (Pose(),),
    "servo_joints": (np.zeros(6),),
    "grasped_stud": (),
    "step_idle": (0.1,),
    "true_wrench_ext": (),
    "apply_operator_wrench": (np.zeros(6),),
}


class Minimal(FakeRobot):
    """A backend with only what Robot requires: every optional capability is the default."""

    true_wrench_ext = Robot.true_wrench_ext
    apply_operator_wrench = Robot.apply_operator_wrench
    step_idle = Robot.step_idle


@pytest.mark.parametrize("name", sorted(OPTIONAL))
def test_a_missing_capability_raises_a_named_error(name: str) -> None:
    with Minimal(Pose()) as robot, pytest.raises(NotSupportedError, match=name):
        getattr(robot, name)(*OPTIONAL[name])


def test_the_control_rate_forms_default_to_the_pose_forms() -> None:
    q = np.array([0.9, 0.1, -0.3, 0.2])
    start = Pose([0.3, -0.2, 0.4], q / np.linalg.norm(q))
    with Minimal(start) as robot:
        np.testing.assert_allclose(robot.get_tcp_matrix(), start.as_matrix(), atol=1e-12)
        target = Pose([0.31, -0.2, 0.4], start.quat_wxyz)
        robot.servo_cartesian_pq(target.position, target.quat_wxyz)
        ref = Minimal(start)
        with ref:
            ref.servo_cartesian(target)
            np.testing.assert_array_equal(robot.get_tcp_matrix(), ref.get_tcp_matrix())


def test_services_report_a_missing_capability_instead_of_probing() -> None:
    with Minimal(Pose()) as robot:
        ctx = ServiceContext(robot)
        resp = MovePTPService()(ctx, MovePTPRequest(T_world_tcp=Pose([0.5, 0.0, 0.3])))
        assert not resp.ok and "inverse_kinematics" in resp.message
        # no grip sensor: the command is trusted
        assert GripperService()(ctx, GripperRequest(closed=True)).ok


@pytest.mark.sim
def test_sim_robot_solves_ik_for_a_cartesian_ptp_target() -> None:
    pytest.importorskip("mujoco", reason="the simulated cell needs MuJoCo (extra 'sim')")
    from timbertwin.robot.sim import SimRobot

    with SimRobot() as robot:
        here = robot.get_tcp_pose()
        target = Pose(here.position + np.array([0.05, -0.03, 0.02]), here.quat_wxyz)
        resp = MovePTPService()(ServiceContext(robot), MovePTPRequest(T_world_tcp=target))
        assert resp.ok, resp.message
        d_m, d_rad = robot.get_tcp_pose().distance(target)
        assert d_m < 1e-3 and d_rad < 1e-3
