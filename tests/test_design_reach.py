"""Reachability of what will really run: each step's motion on one UR10e IK branch with
a joint margin, the support blocks as obstacles, and the truss placed by the planner."""

from __future__ import annotations

import math

import numpy as np
import pytest

from timbertwin.cli import build_parser
from timbertwin.cli.design import JOINT_MARGIN_RAD, build, ur10e_motion, ur10e_reach
from timbertwin.design.cell import ExecutionCellSpec, RobotSpec, paper_cell
from timbertwin.design.collision import prepare
from timbertwin.design.planner import PlannedDesign, plan_design
from timbertwin.design.table_check import check_supports, support_blocks
from timbertwin.design.truss_pose import Placement, placement_pose
from timbertwin.errors import DesignError
from timbertwin.robot.ur10e import forward_kinematics
from timbertwin.spatial import Pose

_DOWN = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])


@pytest.fixture(scope="module")
def default_design() -> PlannedDesign:
    return build(build_parser().parse_args(["design"]))


def test_every_step_of_the_default_is_followed_on_one_branch_at_every_path_sample(
    default_design: PlannedDesign,
) -> None:
    # all 24 path samples and a fine retreat, not only the ones the planner samples
    follow = ur10e_motion(0.20)
    plan = default_design.plan
    for step in plan.steps:
        assert step.robot is not None
        T_base_world = plan.cell.robot(step.robot).T_world_base.inverse()
        target = step.T_world_tcp_path[-1]
        retreat = [Pose((0.0, 0.0, 0.01 * k)) @ target for k in range(1, 11)]
        poses = [T_base_world @ T for T in (*step.T_world_tcp_path, *retreat)]
        assert follow(poses) == (-1, ""), step.label


def test_the_motion_check_refuses_a_branch_change_and_names_the_joint() -> None:
    follow = ur10e_motion(0.20)
    a = Pose.from_rotation_matrix((0.7, 0.2, 0.1), _DOWN)
    # the same position, the tool turned by 180 deg about its axis: the wrist must spin
    turned = a @ Pose.from_rotation_matrix((0, 0, 0), np.diag([-1.0, -1.0, 1.0]))
    assert follow([a, a]) == (-1, "")
    k, why = follow([a, turned])
    assert k == 1 and "joint 6 would move 180 deg" in why and "branch change" in why


def test_the_motion_check_keeps_the_joint_margin_where_the_plain_ik_does_not() -> None:
    # an elbow 2 deg from straight: inside the limits, but inside the 5 deg margin
    q = np.array([0.0, -1.2, math.radians(2.0), -1.5, -1.57, 0.0])
    T_base_tcp = forward_kinematics(q) @ Pose((0.0, 0.0, 0.20))
    assert ur10e_reach(0.20)(T_base_tcp)
    k, why = ur10e_motion(0.20)([T_base_tcp])
    assert k == 0 and f"{math.degrees(JOINT_MARGIN_RAD):.0f} deg inside the joint limits" in why
    assert ur10e_motion(0.20, margin_rad=math.radians(1.0))([T_base_tcp]) == (-1, "")


def test_a_path_through_a_support_block_is_refused_naming_stud_and_support(
    default_design: PlannedDesign,
) -> None:
    pd = default_design
    cell = pd.plan.cell
    blocks = support_blocks(pd.structure, cell)
    assert len(blocks) == len(pd.structure.hub_radius_m) > 0
    for b in blocks:  # from the table top to the slab's underside (truss z = 0)
        z = b.vertices()[:, 2]
        assert z.min() == pytest.approx(-cell.support_height_m) and z.max() == pytest.approx(0)
    # every planned path is clear ...
    solids = [prepare(g.collision_pieces, g.collision_tags) for g in pd.geometries]
    paths = dict(enumerate(pd.paths))
    primary = dict.fromkeys(range(len(paths)))
    assert check_supports(pd.structure, solids, paths, primary, cell) > 0
    # ... and a stud on a support lowered 5 cm through its block is not
    i = next(k for k, s in enumerate(pd.structure.studs) if max(s.on_support) >= 0)
    low = pd.paths[i].copy()
    low[:, 2, 3] -= 0.05
    with pytest.raises(DesignError, match=rf"stud {pd.structure.studs[i].name} .* support block "):
        check_supports(pd.structure, solids, {**paths, i: low}, primary, cell)


def _cell_with_robots_at(x_m: float) -> ExecutionCellSpec:
    """The paper cell with both robots moved to ``x_m`` along the tables."""
    c = paper_cell()
    robots = tuple(
        RobotSpec(
            r.name,
            Pose((x_m, r.T_world_base.position[1], 0.0), r.T_world_base.quat_wxyz),
            Pose((x_m - 0.7 * (1 if r.name.endswith("a") else -1), *r.T_world_feed.position[1:]))
            @ Pose((0, 0, 0), r.T_world_feed.quat_wxyz),
        )
        for r in c.robots
    )
    return ExecutionCellSpec(robots, c.tables_m, c.table_height_m, c.support_height_m)


def test_auto_placement_finds_a_reachable_place_where_the_centred_one_is_not(
    default_design: PlannedDesign,
) -> None:
    cell = _cell_with_robots_at(1.6)  # robots 0.7 m off the tables' middle
    st = default_design.structure
    motion = ur10e_motion(0.20)
    centred = plan_design(st, cell=cell, motion=motion)
    assert centred.plan.unreachable_steps  # the default place does not work here
    auto = plan_design(st, cell=cell, motion=motion, place="auto")
    assert auto.plan.unreachable_steps == []
    pl = auto.plan.design["placement"]
    assert pl["mode"] == "auto" and pl["unreachable_steps"] == 0 and pl["screened"] > 100
    # the recorded placement is the plan's truss frame, slab on the supports
    T = placement_pose(st, cell, Placement(pl["x_m"], pl["y_m"], math.radians(pl["yaw_deg"])))
    assert np.allclose(T.as_matrix(), auto.plan.T_world_truss.as_matrix(), atol=1e-12)
    assert auto.plan.T_world_truss.position[2] == pytest.approx(cell.slab_bottom_m)
    # same structure, joints and order: only where it lies changed
    assert auto.plan.order == centred.plan.order
    assert auto.plan.precedence == centred.plan.precedence
    with pytest.raises(DesignError, match="place='auto'"):
        plan_design(st, cell=cell, place="auto", T_world_truss=centred.plan.T_world_truss)
