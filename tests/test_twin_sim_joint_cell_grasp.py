"""The joint cell hands I into the gripper exactly at its grasp, also for a stud whose
crossing (and so its notch and centre of mass) is off its centre."""

import numpy as np
import pytest

pytest.importorskip("mujoco")

from timbertwin.design.joint import CrossLapJoint
from timbertwin.spatial import Pose
from timbertwin.twin.sim.joint_cell import (
    INSERTED_STUD,
    joint_cell_spec,
    open_joint_cell,
    weight_support_wrench,
)

T_JOINT = Pose([-0.75, 0.0, 0.15])


def _crossing_in_gripper_error(joint: CrossLapJoint) -> tuple[float, float]:
    """(distance [m], angle [rad]) of I's crossing in the gripper from its design place."""
    spec = joint_cell_spec(joint, T_JOINT)
    with open_joint_cell(spec) as robot:
        robot.step_idle(0.2)
        T_tcp_i = robot.get_tcp_pose().inverse() @ robot.stud_pose(INSERTED_STUD)
    crossing = Pose((0.0, joint.inserted_offset_m, 0.0))
    held = T_tcp_i @ crossing
    design = joint.T_inserted_tcp.inverse() @ crossing
    return held.distance(design)


def test_a_stud_crossed_off_its_centre_is_not_turned_while_the_fingers_close():
    # the notch 0.3 m off the centre moves I's centre of mass ~4 mm along it: held by a
    # force at its origin, I turned by ~0.4 deg before the weld (the crossing ~2 mm off)
    joint = CrossLapJoint(inserted_length_m=1.0, inserted_offset_m=-0.3)
    d_m, d_rad = _crossing_in_gripper_error(joint)
    assert d_m < 0.02e-3
    assert np.degrees(d_rad) < 0.005


def test_the_weight_support_acts_at_the_centre_of_mass():
    joint = CrossLapJoint(inserted_length_m=1.0, inserted_offset_m=-0.3)
    with open_joint_cell(joint_cell_spec(joint, T_JOINT)) as robot:
        w = weight_support_wrench(robot, INSERTED_STUD)
        c = robot.stud_center_of_mass(INSERTED_STUD)
        o = robot.stud_pose(INSERTED_STUD).position
    m_g = robot.cell.stud(INSERTED_STUD).mass_kg * 9.81
    np.testing.assert_allclose(w[:3], [0.0, 0.0, m_g], rtol=1e-3)
    # the moment about the origin of m g at c: zero about the COM itself
    np.testing.assert_allclose(w[3:], np.cross(c - o, w[:3]), atol=1e-12)
    assert np.linalg.norm(c - o) > 2e-3  # the notch moved the centre of mass
