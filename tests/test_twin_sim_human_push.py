"""The simulated human of collaboration mode pushes a built stud with bounded force; it
does not teleport it (issue 12)."""

import numpy as np
import pytest

pytest.importorskip("mujoco")

from timbertwin.design.joint import CrossLapJoint
from timbertwin.spatial import Pose
from timbertwin.twin.sim.human_push import HAND_FORCE_N, HAND_SPEED_M_S, push_fixed_stud
from timbertwin.twin.sim.joint_cell import RECEIVING_STUD, joint_cell_spec, open_joint_cell

pytestmark = pytest.mark.sim

T_JOINT = Pose([-0.75, 0.0, 0.15])


def test_a_free_push_reaches_the_target_at_hand_speed():
    spec = joint_cell_spec(CrossLapJoint(), T_JOINT, placement_error=Pose((0.004, 0.0, 0.0)))
    target = T_JOINT @ spec.joint.T_joint_receiving
    with open_joint_cell(spec) as robot:
        t0 = robot.get_time()
        push = push_fixed_stud(robot, RECEIVING_STUD, target)
        assert not push.stopped
        assert push.moved_mm == pytest.approx(4.0, abs=1e-6)
        assert push.residual_mm < 1e-6
        # it took the physics the hand's time: 4 mm at 20 mm/s
        assert robot.get_time() - t0 == pytest.approx(0.004 / HAND_SPEED_M_S, abs=0.01)
        assert robot.stud_pose(RECEIVING_STUD).isclose(target, atol_m=1e-9, atol_rad=1e-9)


def test_a_push_into_the_held_stud_stops_at_the_hands_force():
    spec = joint_cell_spec(CrossLapJoint(), T_JOINT)
    with open_joint_cell(spec) as robot:
        T_r = robot.stud_pose(RECEIVING_STUD)
        up = Pose((0.0, 0.0, 0.25)) @ T_r  # through the stud held over the joint
        push = push_fixed_stud(robot, RECEIVING_STUD, up)
        assert push.stopped and push.peak_force_n > HAND_FORCE_N
        assert 1.0 < push.moved_mm < 250.0 and push.residual_mm > 1.0
        # it stays where the hand yielded, clear of the held stud's push
        f = np.linalg.norm(robot.stud_contact_force(RECEIVING_STUD))
        assert f <= HAND_FORCE_N
        assert robot.stud_pose(RECEIVING_STUD).distance(up)[0] * 1e3 == pytest.approx(
            push.residual_mm, abs=1e-6
        )
