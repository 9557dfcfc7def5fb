"""A place step's arm against the structure as built (kinematic robot contacts)."""

from types import SimpleNamespace

import numpy as np

from timbertwin.design.cell import ExecutionCellSpec, RobotSpec
from timbertwin.robot.sim.cell import ToolSpec
from timbertwin.robot.ur10e import READY_JOINTS_RAD, forward_kinematics
from timbertwin.spatial import Pose
from timbertwin.twin.services import ServiceContext
from timbertwin.twin.sim.assembly import BuiltStud, KinematicCheckRequest, SimAssemblyCell

#: A reachable TCP pose in the base frame: the ready pose's.
T_TCP = forward_kinematics(READY_JOINTS_RAD) @ ToolSpec().tcp_in_flange


def _cell(built: dict[str, BuiltStud], size_m: float) -> SimAssemblyCell:
    cell = SimAssemblyCell.__new__(SimAssemblyCell)
    spec = ExecutionCellSpec(
        robots=(RobotSpec("r", Pose(), Pose((0.5, -0.5, 0.0))),),
        tables_m=((-1.0, -1.0, 1.0, 1.0),),
        table_height_m=0.0,
    )
    studs = (
        SimpleNamespace(name="S0", length_m=size_m, width_m=size_m, height_m=size_m),
        SimpleNamespace(name="S1", length_m=0.8, width_m=0.06, height_m=0.06),
    )
    cell.plan = SimpleNamespace(cell=spec, studs=studs)
    cell.built = built
    cell._bases = {"r": Pose()}
    cell._link_spheres = None
    cell.structure = True  # one robot: no other robot is parked
    cell._blocks = {}  # no supports
    return cell


def _request():
    above = Pose((0.0, 0.0, 0.1)) @ T_TCP
    return KinematicCheckRequest(
        poses_base=(above, T_TCP, T_TCP), labels=("pick", "approach", "target")
    )


def test_a_clear_place_is_no_contact():
    step = SimpleNamespace(index=1, stud="S1", robot="r")
    assert _cell({}, 0.1)._place_arm_contact(step, _request()) is None


def test_a_built_stud_through_the_arm_is_a_contact_named_by_link_and_stud():
    # a block over the robot's shoulder and upper arm (0.6 m cube above the base)
    T = Pose((0.0, 0.0, 0.45))
    built = {"S0": BuiltStud("S0", 0, "drawn", T, T)}
    step = SimpleNamespace(index=1, stud="S1", robot="r")
    hit = _cell(built, 0.6)._place_arm_contact(step, _request())
    assert hit is not None and hit.obstacle == "stud S0" and hit.gap_m < 0
    assert hit.link  # the link is named


def test_the_stud_being_placed_is_not_its_own_obstacle():
    T = Pose((0.0, 0.0, 0.45))
    built = {"S1": BuiltStud("S1", 1, "drawn", T, T)}
    step = SimpleNamespace(index=1, stud="S1", robot="r")
    assert _cell(built, 0.6)._place_arm_contact(step, _request()) is None


def test_the_contact_fails_the_place_step_and_is_counted():
    T = Pose((0.0, 0.0, 0.45))
    cell = _cell({"S0": BuiltStud("S0", 0, "drawn", T, T)}, 0.6)
    step = SimpleNamespace(index=1, stud="S1", robot="r", T_world_stud_target=Pose())
    cell._current = step
    cell.robot_contacts = {}
    cell._kinematic = lambda ctx, req: SimpleNamespace(ok=True, message="")
    resp = cell._place(ServiceContext(robot=None), _request())
    assert not resp.ok and "protective stop" in resp.message and "stud S0" in resp.message
    assert cell.robot_contacts[1][0]["kinematic"] and np.isnan(cell.robot_contacts[1][0]["t"])
