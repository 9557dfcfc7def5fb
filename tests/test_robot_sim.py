"""The simulated cell: kinematics agree with the DH table, the arm holds, moves, stops."""

from __future__ import annotations

import math

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from timbertwin.errors import (  # noqa: E402
    ConfigurationError,
    ProtectiveStopError,
    RobotError,
    UnreachableError,
)
from timbertwin.robot import SimRobot  # noqa: E402
from timbertwin.robot.sim import SensorSpec, SimSceneSpec  # noqa: E402
from timbertwin.robot.sim.mjcf import cell_xml  # noqa: E402
from timbertwin.robot.ur10e import forward_kinematics  # noqa: E402
from timbertwin.spatial import Pose  # noqa: E402

pytestmark = pytest.mark.sim


@pytest.fixture
def robot() -> SimRobot:
    r = SimRobot(sensor=SensorSpec.ideal())
    r.connect()
    yield r
    r.disconnect()


def test_mujoco_flange_matches_dh_forward_kinematics() -> None:
    base = Pose([0.1, -0.2, 0.0], [math.cos(0.3), 0, 0, math.sin(0.3)])
    m = mujoco.MjModel.from_xml_string(cell_xml(SimSceneSpec(base_pose=base)))
    d = mujoco.MjData(m)
    rng = np.random.default_rng(3)
    site = m.site("flange").id
    for _ in range(20):
        q = rng.uniform(-3.0, 3.0, 6)
        d.qpos[:6] = q
        mujoco.mj_kinematics(m, d)
        T = base @ forward_kinematics(q)
        np.testing.assert_allclose(d.site_xpos[site], T.position, atol=1e-9)
        np.testing.assert_allclose(d.site_xmat[site].reshape(3, 3), T.rotation_matrix, atol=1e-9)


def test_arm_holds_still_under_gravity(robot: SimRobot) -> None:
    P0 = robot.get_tcp_pose()
    q0 = robot.get_joint_positions()
    robot.step_idle(1.0)
    d, a = robot.get_tcp_pose().distance(P0)
    assert d < 1e-5
    assert a < 1e-5
    np.testing.assert_allclose(robot.get_joint_positions(), q0, atol=1e-5)
    assert np.abs(robot.get_joint_velocities()).max() < 1e-4
    assert robot.get_time() == pytest.approx(1.01, abs=1e-9)


def test_tcp_pose_is_fk_of_measured_joints(robot: SimRobot) -> None:
    q = robot.get_joint_positions()
    T = robot.cell.base_pose @ forward_kinematics(q) @ robot.tcp_in_flange
    assert robot.get_tcp_pose().isclose(T, atol_m=1e-12, atol_rad=1e-7)
    np.testing.assert_allclose(robot.get_tcp_pose_vector()[:3], T.position, atol=1e-12)


def test_servo_tracks_a_line_and_move_linear_arrives(robot: SimRobot) -> None:
    P0 = robot.get_tcp_pose()
    errs = []
    for k in range(250):  # 0.5 s, 4 cm along world x
        target = Pose(P0.position + np.r_[0.08 * k * 0.002, 0.0, 0.0], P0.quat_wxyz)
        robot.servo_cartesian(target)
        errs.append(np.linalg.norm(robot.get_tcp_pose().position - target.position))
    assert max(errs[50:]) < 2e-3  # servo lag at 8 cm/s
    goal = Pose(P0.position + np.r_[0.05, 0.1, 0.1], P0.quat_wxyz)
    robot.move_linear(goal)
    d, a = robot.get_tcp_pose().distance(goal)
    assert d < 2e-4
    assert a < 1e-3
    q_goal = robot.get_joint_positions() + np.array([0.1, -0.1, 0.1, 0.0, 0.2, -0.3])
    robot.move_joints(q_goal)
    np.testing.assert_allclose(robot.get_joint_positions(), q_goal, atol=2e-4)


def test_servo_stays_smooth_through_the_wrist_singularity(robot: SimRobot) -> None:
    """q5 sweeps through 0 (sin q5 = 0): the joints move continuously, no jumps."""
    q_start = np.array([0.0, -1.2, 1.6, -1.9, 0.15, 0.0])
    robot.move_joints(q_start)
    robot._servo.stats.dls_blended = 0
    T_wf = [
        robot.cell.base_pose @ forward_kinematics(q_start + np.r_[0, 0, 0, 0, -0.3 * s, 0])
        for s in np.linspace(0.0, 1.0, 300)
    ]
    qs = []
    for T in T_wf:
        robot.servo_cartesian(T @ robot.tcp_in_flange)
        qs.append(robot._q_cmd.copy())
    steps = np.abs(np.diff(np.array(qs), axis=0))
    assert np.all(np.isfinite(qs))
    assert steps.max() < 0.01  # < 5 rad/s: no spin of q4 / q6
    assert robot._servo.stats.dls_blended > 0
    T_end = robot.get_tcp_pose()
    assert T_end.distance(T_wf[-1] @ robot.tcp_in_flange)[0] < 3e-3


def test_bad_input_is_refused_before_anything_moves(robot: SimRobot) -> None:
    t0, q0 = robot.get_time(), robot.get_joint_positions()
    with pytest.raises(UnreachableError, match="joint 3 limits"):
        robot.move_joints(np.array([0, -1.0, 3.5, 0, 0, 0]))
    with pytest.raises(UnreachableError, match="outside the UR10e workspace"):
        robot.move_linear(Pose([-2.5, 0.0, 0.3], robot.get_tcp_pose().quat_wxyz))
    with pytest.raises(UnreachableError, match="outside the UR10e workspace"):
        robot.servo_cartesian(Pose([3.0, 0.0, 0.3]))
    with pytest.raises(ConfigurationError, match="stud 'inserted' reaches"):
        robot.set_stud_pose("inserted", Pose([-0.75, -0.4, 0.0]))
    with pytest.raises(ConfigurationError, match="no stud 'nope'"):
        robot.stud_pose("nope")
    assert robot.get_time() == t0
    np.testing.assert_array_equal(robot.get_joint_positions(), q0)


def test_protective_stop_on_pushing_into_the_table(robot: SimRobot) -> None:
    P0 = robot.get_tcp_pose()
    # drive the tool 5 cm below the table top at 5 cm/s: contact, force, stop
    for k in range(2500):
        depth = min(0.05 * k * 0.002, 0.2)
        robot.servo_cartesian(Pose(P0.position - np.r_[0, 0, depth], P0.quat_wxyz))
        if robot.get_safety_status().protective_stop:
            break
    st = robot.get_safety_status()
    assert st.protective_stop
    assert "TCP wrench limit exceeded" in st.reason
    assert np.all(np.isfinite(robot.get_joint_positions()))
    with pytest.raises(ProtectiveStopError, match="reset_protective_stop"):
        robot.servo_cartesian(P0)
    robot.step_idle(0.1)  # stopped, holding: the contact relaxes
    assert np.linalg.norm(robot.true_wrench_ext()[:3]) < 10.0
    robot.reset_protective_stop()
    robot.move_linear(P0)
    assert robot.get_tcp_pose().distance(P0)[0] < 5e-4


def test_divergence_becomes_a_protective_stop(robot: SimRobot) -> None:
    q0 = robot.get_joint_positions()
    robot._data.qvel[0] = np.nan  # what a blow-up looks like to MuJoCo
    robot.step_idle(0.004)
    st = robot.get_safety_status()
    assert st.protective_stop
    assert "diverged" in st.reason
    np.testing.assert_allclose(robot.get_joint_positions(), q0, atol=1e-6)
    assert np.all(np.isfinite(robot.get_wrench_ext()))


def test_free_drive_follows_the_operator(robot: SimRobot) -> None:
    P0 = robot.get_tcp_pose()
    robot.apply_operator_wrench([15.0, 0, 0, 0, 0, 0])
    robot.step_idle(0.3)
    moved_servo = robot.get_tcp_pose().position[0] - P0.position[0]
    robot.set_free_drive(True)
    with pytest.raises(RobotError, match="free drive is on"):
        robot.servo_cartesian(P0)
    robot.step_idle(0.5)
    moved_free = robot.get_tcp_pose().position[0] - P0.position[0]
    robot.apply_operator_wrench(np.zeros(6))
    robot.set_free_drive(False)
    P1 = robot.get_tcp_pose()
    robot.step_idle(0.3)
    assert abs(moved_servo) < 2e-3
    assert moved_free > 0.02
    assert robot.get_tcp_pose().distance(P1)[0] < 2e-3  # holds where it was let go


def test_not_connected_is_a_clear_error() -> None:
    with pytest.raises(RobotError, match="not connected"):
        SimRobot().get_tcp_pose()
