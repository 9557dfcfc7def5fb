"""Place steps in physics: the plan's notched stud laid onto its seat, screwed, and the
twin's aim at the structure as built (issue 12)."""

import math

import numpy as np
import pytest

from support.truss_cell import assembly_cell, plan_default_truss
from timbertwin.spatial import Pose
from timbertwin.twin.sim.place_step import AIM_MARGIN_M, least_correction

POINTS = np.array([[0.0, 0.0, 0.13], [0.5, 0.0, 0.13], [0.2, 0.3, 0.13]])


def _miss(C: Pose, src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    return np.linalg.norm((C.transform_points(src) - dst)[:, :2], axis=1)


def test_partners_within_the_margin_leave_the_design_alone():
    dst = POINTS + np.array([0.0008, -0.0003, 0.0])
    C, miss = least_correction(POINTS, dst)
    assert C.isclose(Pose(), atol_m=1e-12, atol_rad=1e-12)
    assert miss == pytest.approx(float(np.max(_miss(Pose(), POINTS, dst))))


def test_partners_beyond_the_margin_move_the_aim_no_more_than_needed():
    dst = POINTS + np.array([0.003, 0.0, 0.0])  # every partner 3 mm along x
    C, miss = least_correction(POINTS, dst)
    assert miss == pytest.approx(AIM_MARGIN_M, abs=1e-6)
    assert np.all(_miss(C, POINTS, dst) <= AIM_MARGIN_M + 1e-6)
    # 2 mm of the 3: the least move that brings every crossing within 1 mm
    assert C.position[0] == pytest.approx(0.002, abs=2e-5)
    assert C.distance(Pose())[1] < 1e-4


def test_partners_that_disagree_get_the_smallest_largest_miss():
    dst = POINTS.copy()
    dst[2, :2] += [0.004, -0.003]  # one partner 5 mm off, the others in place
    C, miss = least_correction(POINTS, dst)
    assert miss > AIM_MARGIN_M
    assert miss == pytest.approx(float(np.max(_miss(C, POINTS, dst))), abs=1e-9)
    assert miss < float(np.max(_miss(Pose(), POINTS, dst)))


@pytest.fixture(scope="module")
def planned():
    return plan_default_truss()


def _run_step(cell, step):
    """The step's services in order until one fails: ``(name, response)`` of each."""
    ctx = cell.begin_step(step)
    out = []
    try:
        for name in step.services:
            resp = cell.registry.call(name, ctx, cell.request(name, step, 0))
            out.append((name, resp))
            if not resp.ok:
                break
    finally:
        cell.end_step(step)
    return out


@pytest.mark.sim
def test_a_stud_is_laid_on_its_support_screwed_and_built_where_it_lies(planned):
    pytest.importorskip("mujoco")
    plan = planned.plan
    cell = assembly_cell(plan, place_physics=True)
    step = plan.steps[0]  # S00 onto support A: its centre of mass off the block
    assert step.mode == "place" and step.stud == "S00"
    calls = _run_step(cell, step)
    assert [n for n, r in calls if r.ok] == list(step.services), calls
    b = cell.built["S00"]
    assert b.source == "physics" and b.truth == {"seated": True, "locked": True, "placed": True}
    # screwed before the gripper opened: it did not tip off its support; where it lies
    # is the aim's error, the look at the held stud (0.3 mm / 0.1° of noise, 1 sigma)
    dp, da = b.T_world_true.distance(step.T_world_stud_target)
    assert dp < 1.5e-3 and da < math.radians(0.3)
    assert cell.robot_contacts.get(0, []) == []
    assert cell.released[0]["height_mm"] == pytest.approx(0.0, abs=1.0)


@pytest.mark.sim
@pytest.mark.parametrize("targets", ["as_built", "nominal"])
def test_a_layered_stud_over_a_misplaced_partner_needs_the_aim_at_the_structure_as_built(
    planned, targets
):
    pytest.importorskip("mujoco")
    from timbertwin.twin.sim.assembly import BuiltStud

    plan = planned.plan
    cell = assembly_cell(plan, targets=targets, place_physics=True)
    step = next(s for s in plan.steps if s.stud == "S06")  # over S00 and S01
    assert step.mode == "place" and set(step.receiving) == {"S00", "S01"}
    for s in plan.steps[: step.index]:
        T = s.T_world_stud_target
        cell.built[s.stud] = BuiltStud(s.stud, s.index, "drawn", T, T)
    # S00 and S01 lie 4 mm off along world x (twice the slot's play), as measured
    for name in ("S00", "S01"):
        T = Pose((0.004, 0.0, 0.0)) @ cell.built[name].T_world_true
        cell.built[name] = BuiltStud(name, 0, "drawn", T, T)
    calls = _run_step(cell, step)
    place = dict(calls)["place"]
    if targets == "nominal":  # aimed at the design: it lands on top of a partner
        assert not place.ok and "rests +" in place.message and "S06" not in cell.built
    else:
        assert place.ok, place.message
        b = cell.built["S06"]
        assert b.truth["placed"]
        # it followed its partners: about 3 of their 4 mm (within 1 mm of each crossing)
        dx = b.T_world_true.position[0] - step.T_world_stud_target.position[0]
        assert 0.0025 < dx < 0.0045
