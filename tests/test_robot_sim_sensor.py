"""The wrist F/T sensor of the simulated cell, the grasp weld and what the sensor sees."""

from __future__ import annotations

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from timbertwin.errors import RobotError  # noqa: E402
from timbertwin.robot import SimRobot  # noqa: E402
from timbertwin.robot.sim import SensorSpec, top_grasp_in_stud  # noqa: E402
from timbertwin.spatial import Pose  # noqa: E402

pytestmark = pytest.mark.sim
G = 9.81


def _grasp(robot: SimRobot, name: str = "inserted") -> Pose:
    """Move onto the stud's top face and close the gripper; returns the grasp TCP pose."""
    T = robot.stud_pose(name) @ top_grasp_in_stud(robot.cell.stud(name))
    robot.move_linear(Pose(T.position + np.r_[0, 0, 0.05], T.quat_wxyz), speed_m_s=0.5)
    robot.move_linear(T, speed_m_s=0.1)
    robot.set_gripper(True)
    return T


def test_sensor_reads_tool_weight_before_zeroing_and_nothing_after() -> None:
    m_tool = 2.0
    with SimRobot(sensor=SensorSpec.ideal()) as robot:
        w = robot.get_wrench_ext()
        # the tool's weight looks like an external force pulling the tool down
        np.testing.assert_allclose(w[:3], [0, 0, -m_tool * G], atol=1e-6)
        robot.zero_ft_sensor()
        robot.step_idle(0.1)
        np.testing.assert_allclose(robot.get_wrench_ext(), 0.0, atol=1e-6)
    rng = np.random.default_rng(7)
    spec = SensorSpec(bias_force_n=(4.0, -3.0, 2.0), bias_torque_nm=(0.1, 0.0, -0.2))
    with SimRobot(rng=rng, sensor=spec) as robot:
        samples = []
        for _ in range(200):
            robot.step_idle(0.002)
            samples.append(robot.get_wrench_ext())
        mean = np.mean(samples, axis=0)
        # weight visible; the sensor z axis points down, so bias_z = +2 N reads as +2 N
        assert abs(mean[2] - (-m_tool * G + 2.0)) < 0.5
        robot.zero_ft_sensor()
        after = []
        for _ in range(500):
            robot.step_idle(0.002)
            after.append(robot.get_wrench_ext())
        after_a = np.array(after)
        assert np.all(np.abs(after_a.mean(axis=0)[:3]) < 0.5)  # about nothing
        std = after_a.std(axis=0)
        assert 0.2 < std[0] < 2.5  # filtered datasheet-like noise, not zero, not raw
        assert std[3] < 0.3  # includes the force noise times the 0.2 m lever to the TCP


def test_external_force_at_tcp_is_reported_as_wrench_ext() -> None:
    with SimRobot(sensor=SensorSpec.ideal()) as robot:
        robot.zero_ft_sensor()
        w_op = np.array([5.0, -8.0, 20.0, 0.3, 0.0, -0.2])
        robot.apply_operator_wrench(w_op)
        robot.step_idle(0.5)
        np.testing.assert_allclose(robot.true_wrench_ext(), w_op, atol=1e-5)
        # the arm is held still, so the zeroed sensor shows the same wrench
        np.testing.assert_allclose(robot.get_wrench_ext(), w_op, atol=0.05)


def test_grasped_stud_weight_and_contacts_reach_the_flange_sensor() -> None:
    """The weld equality between tool and stud is seen by MuJoCo's force/torque sensor."""
    with SimRobot(sensor=SensorSpec.ideal()) as robot:
        m_stud = robot.cell.stud("inserted").mass_kg
        T = robot.stud_pose("inserted") @ top_grasp_in_stud(robot.cell.stud("inserted"))
        robot.move_linear(Pose(T.position + np.r_[0, 0, 0.05], T.quat_wxyz), speed_m_s=0.5)
        robot.move_linear(T, speed_m_s=0.1)
        robot.zero_ft_sensor()  # tool only
        robot.set_gripper(True)
        assert robot.grasped_stud() == "inserted"
        robot.move_linear(Pose(T.position + np.r_[0, 0, 0.10], T.quat_wxyz), speed_m_s=0.1)
        robot.step_idle(0.2)
        w = robot.get_wrench_ext()
        # the stud hangs from the gripper: its weight at the TCP (above its centre)
        np.testing.assert_allclose(w[:3], [0, 0, -m_stud * G], atol=0.02)
        np.testing.assert_allclose(w[3:], 0.0, atol=0.01)
        np.testing.assert_allclose(robot.true_wrench_ext(), 0.0, atol=1e-6)  # no contact
        # the stud moves with the tool
        assert robot.stud_pose("inserted").position[2] == pytest.approx(0.13, abs=5e-4)
        # set the stud down on the table
        robot.zero_ft_sensor()
        robot.move_linear(Pose(T.position + np.r_[0, 0, 0.001], T.quat_wxyz), speed_m_s=0.05)
        for k in range(1500):  # lower at 2 mm/s until the table carries 20 N
            z = 0.001 - 0.004 * k * 0.002
            robot.servo_cartesian(Pose(T.position + np.r_[0, 0, z], T.quat_wxyz))
            if robot.true_wrench_ext()[2] > 20.0:
                break
        robot.step_idle(0.3)  # hold: the contact settles, the 20 Hz sensor filter catches up
        truth = robot.true_wrench_ext()
        assert truth[2] > 2.0
        # compare with MuJoCo's contact forces on the stud summed independently
        m, d = robot._model, robot._data
        sb = m.body("stud_inserted").id
        F = np.zeros(3)
        for i in range(d.ncon):
            c = d.contact[i]
            b1, b2 = m.geom_bodyid[c.geom1], m.geom_bodyid[c.geom2]
            if sb not in (b1, b2) or m.body("tool").id in (b1, b2):
                continue
            f6 = np.zeros(6)
            mujoco.mj_contactForce(m, d, i, f6)
            f_world = c.frame.reshape(3, 3).T @ f6[:3]  # force on geom2 from geom1
            F += f_world if b2 == sb else -f_world
        np.testing.assert_allclose(truth[:3], F, rtol=1e-6, atol=1e-6)
        # and the flange sensor (zeroed with the stud hanging) sees the contact force
        w = robot.get_wrench_ext()
        np.testing.assert_allclose(w, truth, atol=1.0)


def test_release_leaves_the_stud_where_it_is() -> None:
    with SimRobot(sensor=SensorSpec.ideal()) as robot:
        T = _grasp(robot)
        target = Pose(T.position + np.r_[0.05, 0.03, 0.0005], T.quat_wxyz)
        robot.move_linear(Pose(T.position + np.r_[0, 0, 0.03], T.quat_wxyz), speed_m_s=0.1)
        robot.move_linear(target, speed_m_s=0.1)
        robot.set_gripper(False)
        assert robot.grasped_stud() is None
        before = robot.stud_pose("inserted")
        up = Pose(target.position + np.r_[0, 0, 0.1], target.quat_wxyz)
        robot.move_linear(up, speed_m_s=0.2)
        robot.step_idle(0.2)
        d, a = robot.stud_pose("inserted").distance(before)
        assert d < 1e-3
        assert a < 2e-3
        # teleporting is refused while grasped, fine when released
        robot.set_stud_pose("inserted", Pose([-0.7, -0.5, 0.03]))
        assert robot.stud_pose("inserted").isclose(Pose([-0.7, -0.5, 0.03]), atol_m=1e-12)


def test_gripper_closes_on_nothing_and_teleport_refused_while_grasped() -> None:
    with SimRobot(sensor=SensorSpec.ideal()) as robot:
        robot.set_gripper(True)
        assert robot.grasped_stud() is None
        robot.set_gripper(False)
        _grasp(robot)
        with pytest.raises(RobotError, match="is grasped"):
            robot.set_stud_pose("inserted", Pose([-0.7, -0.5, 0.03]))


def test_stud_wrench_pulls_a_free_stud() -> None:
    with SimRobot(sensor=SensorSpec.ideal()) as robot:
        p0 = robot.stud_pose("inserted").position
        robot.apply_stud_wrench("inserted", [0, 0, 20.0, 0, 0, 0])  # more than its weight
        robot.step_idle(0.1)
        assert robot.stud_pose("inserted").position[2] > p0[2] + 0.01


def test_bias_drift_grows_linearly_after_zeroing() -> None:
    spec = SensorSpec(
        noise_force_n=0.0,
        noise_torque_nm=0.0,
        cutoff_hz=None,
        bias_drift_force_n_s=(0.0, 0.0, 0.5),
        bias_drift_torque_nm_s=(0.0, 0.0, 0.0),
    )
    with SimRobot(sensor=spec) as robot:
        robot.zero_ft_sensor()
        robot.step_idle(1.0)
        w1 = robot.get_wrench_ext()
        robot.step_idle(1.0)
        w2 = robot.get_wrench_ext()
    # the sensor z axis points down (see above): +0.5 N/s of bias reads as +0.5 N/s in z
    assert w1[2] == pytest.approx(0.5, abs=0.02)
    assert w2[2] == pytest.approx(1.0, abs=0.02)
    np.testing.assert_allclose(w2[:2], 0.0, atol=1e-6)
