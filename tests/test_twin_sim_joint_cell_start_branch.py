"""The joint cell's start branch: the arm does not start through a stud (issue 12).

The crossing of step 14 of the default design lies 0.27 m from its robot's base axis;
the arm's IK solution nearest the ready pose then folds through the receiving stud.
"""

from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("mujoco")

from timbertwin.design.joint import CrossLapJoint
from timbertwin.errors import DesignError
from timbertwin.spatial import Pose
from timbertwin.twin.sim.assembly import receiving_as_planned
from timbertwin.twin.sim.joint_cell import (
    INSERTED_STUD,
    joint_cell_spec,
    open_joint_cell,
    start_branches,
    weight_support_wrench,
)

pytestmark = pytest.mark.sim

#: Step 14's joint in its robot's base frame (the default design, `timbertwin design`),
#: and its receiving stud (S11: 0.687 m, the crossing 0.259 m from its centre).
T_NEAR_BASE = Pose([0.0531, 0.2663, 0.13], [-0.81285, 0.0, 0.0, -0.58248])
RECEIVING = {"receiving_length_m": 0.687, "receiving_offset_m": -0.2586}


def _near_base_spec():
    return joint_cell_spec(replace(CrossLapJoint(), **RECEIVING), T_NEAR_BASE)


def test_the_nearest_branch_starts_through_the_studs_and_another_is_clear():
    spec = _near_base_spec()
    branches = start_branches(spec)
    assert np.allclose(branches[0], spec.start_joints)
    assert len(branches) >= 2
    with open_joint_cell(replace(spec.cell, initial_joints=branches[0])) as robot:
        hit = robot.arm_contacts(grasp_stud=INSERTED_STUD)
    assert any(a.startswith("link") for a, _ in hit), hit
    with open_joint_cell(spec) as robot:
        q = robot.get_joint_positions()
        assert robot.arm_contacts(grasp_stud=INSERTED_STUD) == []
        # the chosen branch holds the path's start with the stud in the gripper
        assert robot.grasped_stud() == INSERTED_STUD
    assert float(np.max(np.abs(q - branches[0]))) > 0.5  # another arm configuration


def test_only_the_grasp_is_left_out_of_the_arm_contacts():
    spec = joint_cell_spec(CrossLapJoint(), Pose([-0.75, 0.0, 0.15]))
    with open_joint_cell(spec) as robot:
        assert robot.arm_contacts(grasp_stud=INSERTED_STUD) == []
        everything = robot.arm_contacts()
    assert set(everything) <= {("tool", f"stud_{INSERTED_STUD}")}


def test_a_clear_nearest_branch_is_kept():
    spec = joint_cell_spec(CrossLapJoint(), Pose([-0.75, 0.0, 0.15]))
    with open_joint_cell(spec) as robot:
        q = robot.get_joint_positions()
    assert float(np.max(np.abs(q - spec.start_joints))) < 0.05


def _step(T_world_stud: Pose):
    T_joint = Pose([1.0, 0.5, 0.1])
    plan = SimpleNamespace(
        studs=(SimpleNamespace(name="R", length_m=0.9, T_world_stud=T_world_stud),)
    )
    step = SimpleNamespace(
        index=3,
        stud="I",
        joints=("J0",),
        receiving=("R",),
        primary_joint="J0",
        T_world_joints=(T_joint,),
    )
    return plan, step, T_joint


def test_the_receiving_stud_takes_the_plans_length_and_crossing():
    T_joint = Pose([1.0, 0.5, 0.1])
    plan, step, _ = _step(T_joint @ Pose([0.3, 0.0, 0.0]))
    j = receiving_as_planned(CrossLapJoint(), plan, step)
    assert j.receiving_length_m == pytest.approx(0.9)
    assert j.receiving_offset_m == pytest.approx(-0.3)
    # the joint's receiving frame is the plan's stud
    assert np.allclose((T_joint @ j.T_joint_receiving).position, [1.3, 0.5, 0.1])


def test_a_receiving_stud_off_the_joint_axis_is_refused():
    T_joint = Pose([1.0, 0.5, 0.1])
    plan, step, _ = _step(T_joint @ Pose([0.3, 0.05, 0.0]))
    with pytest.raises(DesignError, match="does not lie along the x axis"):
        receiving_as_planned(CrossLapJoint(), plan, step)


def test_the_fingers_opening_from_their_stud_are_not_an_arm_contact():
    """A re-grasp (open, the stud put back, close) with the arm's contacts read at 25 Hz,
    each a protective stop, while the released stud is pushed up against the tool (seed
    31's collaboration re-grasp): the fingers on the stud they let go of are the grasp."""
    spec = joint_cell_spec(CrossLapJoint(), Pose([-0.75, 0.0, 0.15]))
    with open_joint_cell(spec, arm_contact_hz=25.0, stop_on_arm_contact=True) as robot:
        held = robot.stud_pose(INSERTED_STUD)
        up = weight_support_wrench(robot, INSERTED_STUD) + np.array([0, 0, 30.0, 0, 0, 0])
        robot.apply_stud_wrench(INSERTED_STUD, up)
        robot.set_gripper(False)
        assert robot.grasped_stud() is None
        robot.set_stud_pose(INSERTED_STUD, held)
        robot.apply_stud_wrench(INSERTED_STUD, weight_support_wrench(robot, INSERTED_STUD))
        robot.set_gripper(True)
        robot.apply_stud_wrench(INSERTED_STUD, np.zeros(6))
        assert robot.grasped_stud() == INSERTED_STUD
        assert robot.arm_contact_log == []
        assert not robot.get_safety_status().protective_stop
