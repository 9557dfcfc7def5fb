"""The execution cell in an interlocking step's physics: the tables, the other robot
parked, the studs built so far, and what touching them is (issue 12)."""

from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("mujoco")

from timbertwin.design.cell import ExecutionCellSpec, RobotSpec
from timbertwin.design.geometry import Box
from timbertwin.design.joint import CrossLapJoint
from timbertwin.errors import ConfigurationError
from timbertwin.robot.sim import Fixture, SimRobot, SimSceneSpec, WrenchLimit, box_stud
from timbertwin.robot.sim.cell import ToolSpec
from timbertwin.robot.ur10e import READY_JOINTS_RAD, forward_kinematics
from timbertwin.spatial import Pose, quat_wxyz_from_axis_angle
from timbertwin.twin.sim.assembly import BuiltStud, KinematicCheckRequest, SimAssemblyCell
from timbertwin.twin.sim.execution_cell import (
    built_stud_scene_studs,
    parked_robot_obstacles,
    step_fixtures,
)
from timbertwin.twin.sim.joint_cell import (
    INSERTED_STUD,
    RECEIVING_STUD,
    joint_cell_spec,
    open_joint_cell,
)

pytestmark = pytest.mark.sim

#: The ready pose's TCP (base frame): reachable, tool down.
T_TCP = forward_kinematics(READY_JOINTS_RAD) @ ToolSpec().tcp_in_flange
YAW_180 = quat_wxyz_from_axis_angle((0.0, 0.0, 1.0), np.pi)


def _plan(second_base: Pose) -> SimpleNamespace:
    cell = ExecutionCellSpec(
        robots=(
            RobotSpec("a", Pose((2.0, -0.05, 0.0)), Pose((1.5, -0.5, 0.03))),
            RobotSpec("b", second_base, Pose((2.5, 2.5, 0.03))),
        ),
        tables_m=((0.0, 0.0, 2.0, 2.0), (2.0, 0.0, 4.0, 2.0)),
        table_height_m=0.0,
    )
    studs = (SimpleNamespace(name="S0", length_m=0.8, width_m=0.06, height_m=0.06),)
    return SimpleNamespace(cell=cell, studs=studs)


def test_the_tables_and_the_parked_robot_are_in_the_step_robots_frame():
    plan = _plan(Pose((2.0, 2.05, 0.0), YAW_180))
    T_base_world = plan.cell.robots[1].T_world_base.inverse()  # robot b works
    tables, parked = step_fixtures(plan, "b", T_base_world)
    assert tables.name == "tables" and len(tables.boxes) == 2
    for box in tables.boxes:  # the tops at the base's height, under robot b's work space
        top = box.pose.position[2] + box.half_extents_m[2]
        assert abs(top) < 1e-9
    # table 1 spans world x 0..2, y 0..2: in b's frame (turned 180°) x 0..2, y 0.05..2.05
    c = tables.boxes[0].pose.position
    assert np.allclose(c[:2], [1.0, 1.05], atol=1e-9)
    assert parked.name == "robot_a"
    ends = np.array([p for p0, p1, _ in parked.cylinders for p in (p0, p1)])
    # upright over its base, which lies 2.1 m in front of b (b's -y is a's side)
    assert np.allclose(ends[0, :2], [0.0, 2.1], atol=1e-9)
    assert 1.3 < ends[:, 2].max() < 1.8
    assert np.max(np.linalg.norm(ends[:, :2] - ends[0, :2], axis=1)) < 0.5


def test_a_fixture_is_checked():
    with pytest.raises(ConfigurationError, match="no geometry"):
        Fixture("empty")
    with pytest.raises(ConfigurationError, match="letters"):
        Fixture("1bad", boxes=(Box(np.ones(3)),))
    f = Fixture("f", boxes=(Box(np.ones(3)),))
    with pytest.raises(ConfigurationError, match="unique"):
        SimSceneSpec(table=None, fixtures=(f, f))


def test_built_studs_are_fixed_where_they_truly_lie_and_the_excluded_are_left_out():
    plan = _plan(Pose((2.0, 2.05, 0.0), YAW_180))
    T_true = Pose((1.0, 1.0, 0.13))
    built = {
        "S0": BuiltStud("S0", 0, "drawn", T_true, Pose((1.0, 1.001, 0.13))),
        "S9": BuiltStud("S9", 1, "drawn", T_true, T_true),  # not a plan stud: left out
    }
    T_base_world = Pose((-2.0, 0.05, 0.0))
    (s,) = built_stud_scene_studs(plan, built, (), T_base_world)
    assert s.name == "built_S0" and s.fixed
    assert np.allclose(s.pose.position, (T_base_world @ T_true).position)
    assert built_stud_scene_studs(plan, built, ("S0",), T_base_world) == ()


def test_a_parked_robot_in_the_way_of_a_place_step_is_a_protective_stop():
    # robot b parked upright right under robot a's tool at the ready pose
    T_tcp_world = Pose((2.0, -0.05, 0.0)) @ T_TCP
    plan = _plan(Pose((T_tcp_world.position[0], T_tcp_world.position[1], 0.0)))
    cell = SimAssemblyCell.__new__(SimAssemblyCell)
    cell.plan, cell.built, cell._link_spheres, cell._blocks = plan, {}, None, {}
    cell._bases = {r.name: r.T_world_base for r in plan.cell.robots}
    above = Pose((0.0, 0.0, 0.1)) @ T_TCP
    req = KinematicCheckRequest(
        poses_base=(above, T_TCP, T_TCP), labels=("pick", "approach", "target")
    )
    step = SimpleNamespace(index=1, stud="S0", robot="a")
    cell.structure = False
    assert cell._place_arm_contact(step, req) is None
    cell.structure = True
    hit = cell._place_arm_contact(step, req)
    assert hit is not None and hit.obstacle.startswith("robot b")
    assert parked_robot_obstacles(plan, "a") is not None


def _cell_with(extra: tuple, fixtures: tuple = ()) -> SimSceneSpec:
    spec = joint_cell_spec(CrossLapJoint(), Pose([-0.75, 0.0, 0.15]))
    return replace(spec.cell, studs=spec.cell.studs + extra, fixtures=fixtures)


def _block_away() -> tuple:
    """A fixed stud on the table, clear of everything (moved in by :func:`_block_in`)."""
    return (box_stud("block", Pose((-0.75, 0.8, 0.03)), fixed=True),)


def _block_in(robot) -> None:
    """Put the block across the held stud (which runs along its y), 0.2 m from its
    centre, and take one control period of physics."""
    T_i = robot.stud_pose(INSERTED_STUD)
    turn = quat_wxyz_from_axis_angle((0.0, 0.0, 1.0), 1.2)
    robot.set_stud_pose("block", T_i @ Pose((0.0, 0.2, 0.0), turn))
    robot.step_idle(robot.control_period_s)


def test_the_held_stud_touching_a_built_stud_is_an_arm_contact_only_when_asked():
    cell = _cell_with(_block_away())
    hit = (f"stud_{INSERTED_STUD}", "stud_block")
    with open_joint_cell(cell) as robot:  # the older cell: the held stud is left out
        _block_in(robot)
        assert robot.arm_contacts(grasp_stud=INSERTED_STUD) == []
    with open_joint_cell(cell, held_stud_may_touch=(RECEIVING_STUD,)) as robot:
        assert robot.arm_contacts(grasp_stud=INSERTED_STUD) == []
        _block_in(robot)
        assert hit in robot.arm_contacts(grasp_stud=INSERTED_STUD)
    with open_joint_cell(cell, held_stud_may_touch=(RECEIVING_STUD, "block")) as robot:
        _block_in(robot)
        assert robot.arm_contacts(grasp_stud=INSERTED_STUD) == []


def test_the_held_stud_touching_a_built_stud_is_a_protective_stop():
    cell = _cell_with(_block_away())
    with open_joint_cell(
        cell,
        held_stud_may_touch=(RECEIVING_STUD,),
        # read at every control period: the block is put in at once, its push throws
        # the arm out within 10 ms (and is far above the wrench limit, which is not what
        # this test is about)
        arm_contact_hz=500.0,
        stop_on_arm_contact=True,
        wrench_limit=WrenchLimit(force_n=1e6, torque_nm=1e6),
    ) as robot:
        robot.step_idle(0.1)
        assert not robot.get_safety_status().protective_stop
        _block_in(robot)
        robot.step_idle(0.1)
        status = robot.get_safety_status()
        assert status.protective_stop and "stud_block" in status.reason
        assert any(o == "stud_block" for _, _, o in robot.arm_contact_log)


def test_the_tool_touching_a_fixture_is_an_arm_contact_named_by_the_fixture():
    spec = joint_cell_spec(CrossLapJoint(), Pose([-0.75, 0.0, 0.15]))
    T_tcp = spec.start_tcp
    block = Fixture(
        "robot_x", boxes=(Box(np.array([0.05, 0.05, 0.05]), T_tcp @ Pose((0.0, 0.0, -0.15))),)
    )
    cell = _cell_with((), (block,))
    with open_joint_cell(cell) as robot:
        assert ("tool", "fixture_robot_x") in robot.arm_contacts(grasp_stud=INSERTED_STUD)


def test_an_unknown_stud_the_held_one_may_touch_is_refused():
    with pytest.raises(ConfigurationError, match="not in the cell"):
        SimRobot(cell=SimSceneSpec(), held_stud_may_touch=("nope",))


def test_a_proposed_cells_names_become_scene_names_that_stay_apart():
    from timbertwin.robot.sim.cell import SceneStud
    from timbertwin.twin.sim.execution_cell import (
        built_scene_name,
        feed_scene_name,
        scene_name,
        support_scene_name,
    )

    assert support_scene_name("support A") == "support_A"  # as before
    assert built_scene_name("S05") == "built_S05" and feed_scene_name("ur10e_a") == "feed_ur10e_a"
    odd = [support_scene_name("-1,1"), support_scene_name("-1.1"), feed_scene_name("robot a")]
    assert len(set(odd)) == 3
    from timbertwin.design.geometry import Box

    for name in [*odd, scene_name("", "2nd")]:
        SceneStud(name, (Box((0.1, 0.1, 0.1)),), Pose(), fixed=True)  # a valid scene name
