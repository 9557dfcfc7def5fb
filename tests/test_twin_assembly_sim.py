"""The sequencer on the simulated cell: a plan end to end, retry, collaboration, resume."""

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import pytest

pytest.importorskip("mujoco")
pytest.importorskip("sqlalchemy")

from timbertwin.design.joint import CrossLapJoint
from timbertwin.dmp import CartesianDMP
from timbertwin.spatial import Pose, quat_wxyz_from_axis_angle
from timbertwin.store import open_store
from timbertwin.twin.sequencer import RetryPolicy, Sequencer, StepStatus
from timbertwin.twin.sim.assembly import SimAssemblyCell, SimulatedHuman
from timbertwin.twin.sim.joint_cell import joint_cell_spec
from timbertwin.twin.sim.profiles import NONE
from timbertwin.twin.sim.teach import teach_demonstration
from timbertwin.twin.skill import Skill, joint_params, tcp_goal_for_joint

pytestmark = [pytest.mark.sim, pytest.mark.slow]

T_TEACH = Pose([-0.75, 0.0, 0.15])


@dataclass(frozen=True)
class Robot_:
    name: str
    T_world_base: Pose


@dataclass(frozen=True)
class Cell_:
    robots: tuple[Robot_, ...]
    tables_m: tuple[tuple[float, float, float, float], ...] = ()
    table_height_m: float = 0.0


@dataclass(frozen=True)
class Stud_:
    name: str
    width_m: float = 0.06
    height_m: float = 0.06
    T_world_stud: Pose = field(default_factory=Pose)
    length_m: float = 0.5


@dataclass(frozen=True)
class Plan_:
    cell: Cell_
    studs: tuple[Stud_, ...]
    design: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class Step_:
    index: int
    stud: str
    mode: str
    services: tuple[str, ...]
    robot: str | None = "r1"
    joints: tuple[str, ...] = ()
    receiving: tuple[str, ...] = ()
    primary_joint: str | None = None
    T_world_joints: tuple[Pose, ...] = ()
    T_world_tcp_pick: Pose = field(default_factory=Pose)
    T_world_tcp_approach: Pose = field(default_factory=Pose)
    T_world_tcp_target: Pose = field(default_factory=Pose)
    T_world_stud_target: Pose = field(default_factory=Pose)
    unreachable: str = ""


@pytest.fixture(scope="module")
def skill() -> Skill:
    joint = CrossLapJoint()
    demo = teach_demonstration(
        joint_cell_spec(joint, T_TEACH), joint, T_TEACH, rng=np.random.default_rng(0)
    )
    dmp = CartesianDMP.fit(demo.t, demo.position, demo.quat_wxyz, n_basis=50)
    assert demo.wrench is not None
    f = float(np.mean(np.linalg.norm(demo.wrench[:, :3], axis=1)))
    m = float(np.mean(np.linalg.norm(demo.wrench[:, 3:], axis=1)))
    return Skill(dmp, joint_params(joint), T_TEACH, f, m)


def _plan_and_steps(T_joint: Pose) -> tuple[Plan_, list[Step_]]:
    joint = CrossLapJoint()
    goal = tcp_goal_for_joint(joint, T_joint)
    above = Pose(goal.position + np.array([0.0, 0.0, 0.2]), goal.quat_wxyz)
    # the receiving stud lies along the joint frame's x axis, centred on the crossing
    S0 = Stud_("S0", T_world_stud=T_joint @ joint.T_joint_receiving)
    plan = Plan_(Cell_((Robot_("r1", Pose()),)), (S0, Stud_("S1")))
    place = Step_(
        0,
        "S0",
        "place",
        ("pick", "place", "release"),
        T_world_tcp_pick=above,
        T_world_tcp_approach=above,
        T_world_tcp_target=goal,
        T_world_stud_target=S0.T_world_stud,
    )
    insert = Step_(
        1,
        "S1",
        "insert_skill",
        ("pick", "approach", "insert_skill", "release", "screw"),
        joints=("J0",),
        receiving=("S0",),
        primary_joint="J0",
        T_world_joints=(T_joint,),
    )
    return plan, [place, insert]


def test_a_plan_executes_end_to_end(skill, tmp_path):
    T_joint = Pose([-0.65, -0.35, 0.15], quat_wxyz_from_axis_angle([0, 0, 1], 2.0))
    plan, steps = _plan_and_steps(T_joint)
    cell = SimAssemblyCell(plan, skill, profile=NONE, rng=np.random.default_rng(1))
    store = open_store(tmp_path / "a.db")
    aid = store.create_assembly(store.add_design("d", {}, {}), "a", {})
    results = Sequencer(cell, human=SimulatedHuman(cell), store=store, assembly_id=aid).run(steps)
    assert [r.status for r in results] == [StepStatus.DONE, StepStatus.DONE]
    (attempt,) = results[1].attempts
    assert attempt.ok and attempt.classification == "true_accept"
    assert attempt.ground_truth["placed"]
    assert store.completed_steps(aid) == {0, 1}
    # the stud was pressed into its seat and handed over before the gripper opened
    last = cell.insert.last_result
    assert last is not None and np.isfinite(last.press_start_s)
    assert last.t[-1] > skill.dmp.tau + 0.5 + 0.4
    assert set(cell.released) == {1}
    truth = cell.released[1]
    assert {k: truth[k] for k in ("seated", "locked", "placed")} == {
        "seated": True,
        "locked": True,
        "placed": True,
    }
    # the continuous deviations are kept beside the booleans (a tolerance can change later)
    assert all(np.isfinite(truth[k]) for k in ("position_error_mm", "roll_after_release_deg"))


def test_forced_failure_goes_through_retry_then_collaboration_and_resumes(skill, tmp_path):
    T_joint = Pose([-0.8, 0.1, 0.15], quat_wxyz_from_axis_angle([0, 0, 1], -0.5))
    plan, steps = _plan_and_steps(T_joint)
    # the receiving stud lies 8 mm off: beyond what the lead-in and compliance absorb
    misplaced = replace(NONE, name="misplaced", placement_xy_m=8e-3)
    cell = SimAssemblyCell(plan, skill, profile=misplaced, rng=np.random.default_rng(3))
    human = SimulatedHuman(cell)
    store = open_store(tmp_path / "b.db")
    aid = store.create_assembly(store.add_design("d", {}, {}), "b", {})
    seq = Sequencer(
        cell, policy=RetryPolicy(max_retries=1), human=human, store=store, assembly_id=aid
    )
    results = seq.run(steps[1:])  # the place step was "done" before an interruption
    (r,) = results
    modes = [a.mode for a in r.attempts]
    assert modes == ["first", "retry", "collaboration"], modes
    assert not r.attempts[0].ok and not r.attempts[1].ok
    assert r.attempts[2].ok and r.attempts[2].ground_truth["placed"]
    assert r.status is StepStatus.ASSISTED and human.assisted == [1]
    # resume: nothing is run again for completed steps; the remaining step runs
    cell2 = SimAssemblyCell(plan, skill, profile=NONE, rng=np.random.default_rng(4))
    again = Sequencer(cell2, human=SimulatedHuman(cell2), store=store, assembly_id=aid).run(steps)
    assert [x.index for x in again] == [0]


def test_teach_and_learn_are_services():
    from timbertwin.twin.services import ServiceContext
    from timbertwin.twin.sim.joint_cell import open_joint_cell
    from timbertwin.twin.sim.teach import TeachRequest, TeachService
    from timbertwin.twin.skill_services import LearnRequest, LearnService

    joint = CrossLapJoint()
    with open_joint_cell(joint_cell_spec(joint, T_TEACH), rng=np.random.default_rng(5)) as robot:
        ctx = ServiceContext(robot=robot)
        taught = TeachService()(ctx, TeachRequest(joint=joint_params(joint), T_world_joint=T_TEACH))
    assert taught.ok and taught.demonstration.wrench is not None
    learned = LearnService()(
        ServiceContext(robot=None),
        LearnRequest(
            demonstration=taught.demonstration, joint=joint_params(joint), T_world_joint=T_TEACH
        ),
    )
    assert learned.ok and learned.skill is not None
    goal = tcp_goal_for_joint(joint, T_TEACH)
    end = learned.skill.dmp.rollout(dt=0.01).position[-1]
    assert np.linalg.norm(end - goal.position) < 2e-3  # the taught skill ends at the joint
