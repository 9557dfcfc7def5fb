"""The screw service in the simulated cell: a screw is driven only where both layers are
under it and the screwdriver reaches it (issue 12)."""

import math

import numpy as np
import pytest

from support.truss_cell import assembly_cell, plan_default_truss
from timbertwin.spatial import Pose
from timbertwin.twin.sim.execution_cell import support_blocks_of
from timbertwin.twin.sim.screwing import (
    GAP_TOL_M,
    ScrewdriverSpec,
    layers_under,
    screw_site,
    screwdriver_flange_poses,
)


@pytest.fixture(scope="module")
def planned():
    return plan_default_truss()


def _step(plan, stud):
    return next(s for s in plan.steps if s.stud == stud)


def _design(plan):
    return {s.name: s.T_world_stud for s in plan.studs}


def test_a_layered_screw_sits_on_the_crossing_on_the_studs_top(planned):
    plan = planned.plan
    step = _step(plan, "S06")  # screws J01 (over S00) and J10 (over S01)
    studs = {s.name: s for s in plan.studs}
    joints = {j.name: j for j in plan.joints}
    other, p = screw_site(plan, "S06", "J01", {})
    assert other == "S00" and "J01" in step.screws
    q = studs["S06"].T_world_stud.inverse().transform_points(p[None])[0]
    assert q[2] == pytest.approx(0.5 * studs["S06"].height_m)
    assert np.allclose(p[:2], joints["J01"].T_world_joint.position[:2], atol=1e-9)


def test_a_support_screw_lies_over_the_block_within_the_stud(planned):
    plan = planned.plan
    blocks = support_blocks_of(plan)
    s = next(x for x in plan.studs if x.name == "S00")
    other, p = screw_site(plan, "S00", "support A", blocks)
    q = s.T_world_stud.inverse().transform_points(p[None])[0]
    b = blocks["support A"].pose.inverse().transform_points(p[None])[0]
    h = blocks["support A"].half_extents_m
    assert other == "support A"
    assert abs(q[0]) <= 0.5 * s.length_m and abs(b[0]) <= h[0] and abs(b[1]) <= h[1]


def test_the_layers_are_judged_as_they_lie(planned):
    plan = planned.plan
    design = _design(plan)
    # at the design both layers are under it, no gap
    c = layers_under(plan, "S06", "J01", design["S06"], design, {})
    assert c.layers_ok and c.gap_m == pytest.approx(0.0, abs=1e-9)
    assert c.inside_m > 0.02  # the crossing is in the middle of S00's 60 mm width
    # the stud 5 mm high there: a gap the screw bridges
    high = Pose((0.0, 0.0, 0.005)) @ design["S06"]
    assert layers_under(plan, "S06", "J01", high, design, {}).layers_ok
    # on top of its partner, 30 mm high: not under it
    top = Pose((0.0, 0.0, 0.030)) @ design["S06"]
    c = layers_under(plan, "S06", "J01", top, design, {})
    assert not c.layers_ok and c.gap_m == pytest.approx(0.030, abs=1e-6) and GAP_TOL_M < 0.030
    assert "30.0 mm from S00" in c.why()
    # both layers 30 mm high together: they still meet
    both = dict(design, S00=Pose((0.0, 0.0, 0.030)) @ design["S00"])
    assert layers_under(plan, "S06", "J01", top, both, {}).layers_ok
    # the partner not built: no layer under the screw
    c = layers_under(plan, "S06", "J01", design["S06"], {}, {})
    assert not c.layers_ok and c.inside_m == -math.inf and "S00 is not there" in c.why()


def test_a_screw_off_the_partners_outline_is_not_driven(planned):
    plan = planned.plan
    design = _design(plan)
    joints = {j.name: j for j in plan.joints}
    # S06 moved 40 mm along S00's width (across it): the crossing leaves S00's outline
    axis = np.asarray(design["S00"].rotation_matrix[:, 1])
    off = Pose(tuple(0.040 * axis)) @ design["S06"]
    c = layers_under(plan, "S06", "J01", off, design, {})
    assert c.inside_m < 0.0 and not c.layers_ok and "outline" in c.why()
    assert joints["J01"].receiving == "S00" or joints["J01"].inserted == "S00"


def test_the_screwdrivers_tip_lands_on_the_screw_along_its_axis():
    spec = ScrewdriverSpec()
    T_screw = Pose((1.0, 0.5, 0.2)) @ Pose.from_matrix(np.diag([1.0, -1.0, -1.0, 1.0]))
    poses = screwdriver_flange_poses(T_screw, spec)
    assert len(poses) == 8
    for F in poses:
        tip = F @ spec.tip_in_flange
        assert np.allclose(tip.position, T_screw.position, atol=1e-12)
        assert np.allclose(tip.rotation_matrix[:, 2], [0.0, 0.0, -1.0], atol=1e-12)
        # at 90° to the gripper: the flange's z (the gripper's axis) is horizontal
        assert abs(F.rotation_matrix[2, 2]) < 1e-12


def test_the_cell_drives_the_default_plans_screws_but_one_no_robot_reaches(planned):
    """At the design poses every screw of the default plan is driven by its step's robot,
    except S17's at J24 (1.5 m from both bases): no robot's screwdriver reaches it. It is
    the human's in collaboration mode; without the human it is left (not a failed step),
    as no retry can drive it."""
    from timbertwin.twin.services import ServiceContext
    from timbertwin.twin.sim.assembly import BuiltStud

    plan = planned.plan
    cell = assembly_cell(plan)
    for s in plan.steps:
        T = s.T_world_stud_target
        cell.built[s.stud] = BuiltStud(s.stud, s.index, "drawn", T, T)
    bad = {}
    for s in plan.steps:
        for c in cell.check_screws(s, s.T_world_stud_target):
            assert c.layers_ok, c.why()
            if not c.ok:
                bad[(s.stud, c.screw)] = c
    assert set(bad) == {("S17", "J24")}
    c = bad[("S17", "J24")]
    assert c.no_robot and c.left_for_hand and "no robot" in c.why()

    step = _step(plan, "S17")
    events = []
    ctx = ServiceContext(robot=None, emit=lambda *a: events.append(a))
    resp = cell.screws_response(ctx, step, cell.check_screws(step, step.T_world_stud_target))
    assert resp.ok and "left for the human" in resp.message
    cell.human_screws = True
    resp = cell.screws_response(ctx, step, cell.check_screws(step, step.T_world_stud_target))
    assert resp.ok and cell.human_screwing == [{"step": step.index, "screw": "J24", "why": c.reach}]


def test_a_screw_whose_layers_are_apart_fails_the_screw_service(planned):
    from timbertwin.twin.services import ServiceContext
    from timbertwin.twin.sim.assembly import BuiltStud

    plan = planned.plan
    cell = assembly_cell(plan)
    step = _step(plan, "S06")
    for s in plan.steps[: step.index]:
        T = s.T_world_stud_target
        cell.built[s.stud] = BuiltStud(s.stud, s.index, "drawn", T, T)
    top = Pose((0.0, 0.0, 0.030)) @ step.T_world_stud_target
    ctx = ServiceContext(robot=None, emit=lambda *a: None)
    resp = cell.screws_response(ctx, step, cell.check_screws(step, top))
    assert not resp.ok and resp.message.startswith("not screwed: screw J01")


def test_the_design_names_the_screws_no_robot_reaches(planned):
    from timbertwin.twin.sim.screwing import screws_out_of_reach

    plan = planned.plan
    far = screws_out_of_reach(plan, support_blocks_of(plan))
    assert far == [{"step": _step(plan, "S17").index, "stud": "S17", "screw": "J24"}]
