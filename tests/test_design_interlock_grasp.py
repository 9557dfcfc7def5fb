"""The planner's grasp of interlocking studs over their crossing (issue 12: the plan's
studs held where the skill was taught to hold them)."""

import math

import pytest

from timbertwin.design.options import PlanOptions
from timbertwin.errors import ConfigurationError


def _plan(interlock_grasp):
    from timbertwin.design.cell import paper_cell
    from timbertwin.design.michell import hencky_net
    from timbertwin.design.planner import plan_design
    from timbertwin.design.reciprocal import reciprocal_structure

    st = reciprocal_structure(
        hencky_net(1.8, math.radians(35.0), 2), offset_m=0.065, overhang_m=0.15
    )
    return plan_design(
        st,
        cell=paper_cell(support_height_m=0.1),
        options=PlanOptions(interlock_grasp=interlock_grasp),
    ).plan


def test_interlocking_studs_are_grasped_over_their_crossing_the_others_at_their_centre():
    centre, crossing = _plan("centre"), _plan("crossing")
    joints = {j.name: j for j in crossing.joints}
    n_insert = 0
    for a, b in zip(centre.steps, crossing.steps, strict=True):
        assert a.stud == b.stud
        if b.mode != "insert_skill":
            assert b.T_stud_tcp.isclose(a.T_stud_tcp)
            continue
        n_insert += 1
        # the TCP over the crossing: the joint's position in the stud frame, on top
        T_stud_joint = b.T_world_stud_target.inverse() @ joints[b.primary_joint].T_world_joint
        assert b.T_stud_tcp.position[0] == pytest.approx(T_stud_joint.position[0], abs=1e-9)
        assert b.T_stud_tcp.position[2] == pytest.approx(a.T_stud_tcp.position[2])
        assert abs(b.T_stud_tcp.position[0]) > 0.15  # the crossings lie off the centre
        # the plan's TCP path is the stud's path at that grasp
        assert b.T_world_tcp_target.isclose(b.T_world_stud_target @ b.T_stud_tcp, atol_m=1e-9)
        assert b.robot is not None
    assert n_insert >= 4


def test_an_unknown_grasp_is_refused():
    with pytest.raises(ConfigurationError, match="interlock_grasp"):
        PlanOptions(interlock_grasp="middle")


def test_every_stud_of_a_robot_is_picked_at_its_feed_s_point_whatever_its_grasp():
    # the feed's jig sets a stud by where it is grasped (as the simulated re-grasp puts
    # it down): a stud held over its crossing, 0.2-0.5 m off its centre, is picked where
    # the others are, not that far along the feed
    import numpy as np

    plan = _plan("crossing")
    feeds = {r.name: r.T_world_feed for r in plan.cell.robots}
    by_robot: dict[str, list] = {}
    for step in plan.steps:
        by_robot.setdefault(step.robot, []).append(step.T_world_tcp_pick.position)
        # over the feed's point, on the stud's top face
        rel = feeds[step.robot].inverse() @ step.T_world_tcp_pick
        assert rel.position[:2] == pytest.approx([0.0, 0.0], abs=1e-9)
    for picks in by_robot.values():
        assert np.ptp(np.array(picks), axis=0).max() < 1e-9
