"""The plan's support blocks, rebuilt from its design, and in every interlocking step's
physics with the structure built so far (issue 12)."""

from dataclasses import replace

import numpy as np
import pytest

from support.truss_cell import DESIGN, assembly_cell, plan_default_truss
from timbertwin.design.table_check import plan_support_blocks, support_blocks
from timbertwin.errors import DesignError


@pytest.fixture(scope="module")
def planned():
    return plan_default_truss()


def test_the_plans_support_blocks_are_the_designs(planned):
    plan = planned.plan
    blocks = plan_support_blocks(plan)
    assert set(blocks) == {"support A", "support B"}
    design = support_blocks(planned.structure, plan.cell)
    for box in design:
        name = "support " + box.name.removeprefix("support block ")
        np.testing.assert_allclose(blocks[name].half_extents_m, box.half_extents_m)
        assert blocks[name].pose.isclose(plan.T_world_truss @ box.pose, atol_m=1e-12)
        # from the table top to the slab's underside
        z = blocks[name].vertices()[:, 2]
        assert z.min() == pytest.approx(plan.cell.table_height_m, abs=1e-9)
        assert z.max() == pytest.approx(plan.T_world_truss.position[2], abs=1e-9)


def test_a_plan_that_cannot_be_rebuilt_does_not_guess_its_supports(planned):
    plan = planned.plan
    with pytest.raises(DesignError, match="cannot be rebuilt"):
        plan_support_blocks(replace(plan, design={}))
    wrong = dict(DESIGN, overhang_m=0.2)  # other studs than the plan's
    with pytest.raises(DesignError, match="do not rebuild its studs"):
        plan_support_blocks(replace(plan, design=wrong))


@pytest.mark.sim
def test_an_interlocking_steps_cell_holds_the_supports_and_the_structure_as_built(planned):
    pytest.importorskip("mujoco")
    from timbertwin.twin.sim.assembly import BuiltStud

    plan = planned.plan
    cell = assembly_cell(plan)
    step = next(s for s in plan.steps if s.mode == "insert_skill")  # S03 into S00
    assert step.stud == "S03" and step.receiving[0] == "S00"
    for s in plan.steps[: step.index]:
        T = s.T_world_stud_target
        cell.built[s.stud] = BuiltStud(s.stud, s.index, "drawn", T, T)
    robot = cell.begin_step(step).robot
    try:
        names = set(robot.stud_names())
        assert {"support_A", "support_B"} <= names
        # every stud built before the step but the receiving one (the joint's own) is in
        assert {f"built_{s.stud}" for s in plan.steps[: step.index]} - names == {"built_S00"}
        # S03 is screwed to support B: it may rest on it, on nothing else but S00
        # and its robot's feed shelf, where a re-grasp puts it down
        assert set(robot._held_may_touch) == {"receiving", "support_B", f"feed_{step.robot}"}
        assert robot.arm_contacts(grasp_stud="inserted") == []
    finally:
        cell.end_step(step)


@pytest.mark.sim
def test_the_humans_push_moves_the_receiving_stud_in_the_twins_account(planned):
    pytest.importorskip("mujoco")
    from timbertwin.spatial import Pose
    from timbertwin.twin.sim.assembly import BuiltStud
    from timbertwin.twin.sim.joint_cell import RECEIVING_STUD

    plan = planned.plan
    cell = assembly_cell(plan, targets="nominal")  # the step aims at the design
    step = next(s for s in plan.steps if s.mode == "insert_skill")  # S03 into S00
    for s in plan.steps[: step.index]:
        T = s.T_world_stud_target
        cell.built[s.stud] = BuiltStud(s.stud, s.index, "drawn", T, T)
    design = cell.built["S00"].T_world_true
    off = Pose((0.004, 0.0, 0.0)) @ design  # S00 was built 4 mm off along world x
    cell.built["S00"] = BuiltStud("S00", 0, "drawn", off, off)
    ctx = cell.begin_step(step)
    try:
        before = ctx.robot.stud_pose(RECEIVING_STUD)
        assert cell.realign_receiving(ctx)
        push = cell.human_pushes[-1]
        assert push["step"] == step.index and not push["stopped"]
        assert push["moved_mm"] == pytest.approx(4.0, abs=1e-3)
        assert ctx.robot.stud_pose(RECEIVING_STUD).distance(before)[0] == pytest.approx(0.004)
        # the twin's account follows the stud: where it truly lies now, measured again
        assert cell.built["S00"].T_world_true.isclose(design, atol_m=1e-6, atol_rad=1e-6)
        assert cell.built["S00"].T_world_measured.distance(design)[0] < 0.002
    finally:
        cell.end_step(step)


def test_the_plans_studs_are_notched_as_designed(planned):
    from timbertwin.design.table_check import plan_stud_geometries

    plan = planned.plan
    geoms = plan_stud_geometries(plan)
    assert set(geoms) == {s.name for s in plan.studs}
    by_index = {planned.structure.studs[g.stud].name: g for g in planned.geometries}
    for name, g in geoms.items():  # the planner's own notches, where it cut them
        want = by_index[name]
        assert [(f.kind, round(f.x0_m, 9)) for f in g.features] == [
            (f.kind, round(f.x0_m, 9)) for f in want.features
        ]
        assert len(g.collision_pieces) == len(want.collision_pieces)
