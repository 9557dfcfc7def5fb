"""The execution cell: the default design is reachable step by step by the UR10e inverse
kinematics, no insertion path goes through the table, and what cannot be done is named."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from timbertwin.cli import build_parser, main
from timbertwin.cli.design import build, ur10e_reach
from timbertwin.design.cell import ExecutionCellSpec, paper_cell
from timbertwin.design.planner import PlannedDesign, PlanOptions, plan_design
from timbertwin.errors import DesignError
from timbertwin.spatial import Pose


@pytest.fixture(scope="module")
def default_design() -> PlannedDesign:
    """What ``timbertwin design`` plans with its defaults (UR10e IK, 0.20 m tool)."""
    return build(build_parser().parse_args(["design"]))


def test_every_step_of_the_default_design_is_reachable_at_every_path_pose(
    default_design: PlannedDesign,
) -> None:
    plan = default_design.plan
    assert len(plan.steps) == 18 and plan.unreachable_steps == []
    reach = ur10e_reach(0.20)
    used = set()
    for step in plan.steps:
        assert step.robot is not None and step.unreachable == ""
        used.add(step.robot)
        T_base_world = plan.cell.robot(step.robot).T_world_base.inverse()
        # every path sample, not only the ones the planner samples, and the pick poses
        poses = [step.T_world_tcp_pick, Pose((0, 0, 0.15)) @ step.T_world_tcp_pick]
        for T in (*poses, *step.T_world_tcp_path, step.T_world_tcp_target):
            assert reach(T_base_world @ T), f"{step.stud} by {step.robot} at {T.position}"
    assert used == {"ur10e_a", "ur10e_b"}  # both robots work


def test_the_default_stays_reachable_when_the_truss_is_placed_5_cm_off(
    default_design: PlannedDesign,
) -> None:
    Tw = default_design.plan.T_world_truss
    for dx, dy in ((0.05, 0.0), (-0.05, 0.0), (0.0, 0.05), (0.0, -0.05)):
        pd = plan_design(
            default_design.structure, T_world_truss=Pose((dx, dy, 0.0)) @ Tw, reach=ur10e_reach()
        )
        assert pd.plan.unreachable_steps == [], (dx, dy)


def test_10_cm_off_the_retreat_of_one_step_is_out_of_reach_and_named(
    default_design: PlannedDesign,
) -> None:
    # with the retreat after release checked, the margin of the default truss with every
    # stud grasped at its centre is 5 cm, not 10 cm (S15's retreat; over their crossings,
    # the default grasp, the interlocking studs are reachable 20 cm off)
    Tw = Pose((0.1, 0.0, 0.0)) @ default_design.plan.T_world_truss
    pd = plan_design(
        default_design.structure,
        T_world_truss=Tw,
        reach=ur10e_reach(),
        options=PlanOptions(interlock_grasp="centre"),
    )
    bad = pd.plan.unreachable_steps
    assert len(bad) == 1 and "cannot reach the retreat" in bad[0].unreachable


def test_robot_bases_stand_clear_of_the_truss(default_design: PlannedDesign) -> None:
    plan = default_design.plan
    T_truss_world = plan.T_world_truss.inverse()
    for r in plan.cell.robots:
        b = T_truss_world.transform_points(r.T_world_base.position[None])[0, :2]
        for s in default_design.structure.studs:
            # distance from the base axis to the stud's axis segment, less half its width
            d = s.direction
            t = float(np.clip((b - s.start_m) @ d, 0.0, s.length_m))
            gap = float(np.linalg.norm(b - (s.start_m + t * d))) - 0.5 * s.width_m
            assert gap > 0.15, f"{r.name} base is {gap:.3f} m from {s.name}"  # base r 0.095 m


def _lowest_z(pd: PlannedDesign, i: int) -> np.ndarray:
    """Lowest world z (K,) of stud i's detailed pieces along its path."""
    v = np.concatenate([np.asarray(p.vertices()) for p in pd.geometries[i].pieces])
    W = pd.plan.T_world_truss.as_matrix() @ pd.paths[i]
    return np.asarray(
        (np.einsum("kij,nj->kni", W[:, :3, :3], v) + W[:, None, :3, 3])[..., 2].min(1)
    )


def test_no_insertion_path_goes_below_the_table_top(default_design: PlannedDesign) -> None:
    pd = default_design
    table = pd.plan.cell.table_height_m
    assert pd.plan.cell.support_height_m == pytest.approx(0.10)
    lowest = []
    for i in range(len(pd.structure.studs)):
        z = _lowest_z(pd, i) - table
        assert z.min() >= 0.0
        assert z[:-1].min() >= PlanOptions().table_clearance_m  # while moving
        assert z[-1] == pytest.approx(pd.plan.cell.support_height_m, abs=1e-6)  # on the jig
        lowest.append(z[:-1].min())
    # the tilted approach really dips below the slab: the supports are needed
    assert min(lowest) < pd.plan.cell.support_height_m - 0.03
    assert pd.extras["table_clearance_m"] == pytest.approx(min(lowest), abs=1e-9)


def test_a_truss_on_the_table_without_supports_is_refused_naming_stud_and_height(
    default_design: PlannedDesign,
) -> None:
    with pytest.raises(DesignError) as e:
        plan_design(default_design.structure, cell=paper_cell(support_height_m=0.0))
    msg = str(e.value)
    assert "below the table top" in msg and "interlocking at J" in msg
    assert "supports of at least 0.0" in msg and msg.startswith("stud S")


def test_the_support_height_suggested_clears_the_path_and_exceeds_the_one_set(
    default_design: PlannedDesign,
) -> None:
    # a gap just short of the clearance once suggested the height already set ("at
    # least 0.100 m (now 0.100 m)", --offset-mm 80); the suggestion must be one that works
    for h in (0.0, 0.05):
        with pytest.raises(DesignError) as e:
            plan_design(default_design.structure, cell=paper_cell(support_height_m=h))
        msg = str(e.value)
        need = float(msg.split("supports of at least ")[1].split(" m")[0])
        assert need > h
        pd = plan_design(default_design.structure, cell=paper_cell(support_height_m=need))
        assert pd.extras["table_clearance_m"] >= PlanOptions().table_clearance_m - 1e-9


def test_a_far_truss_reports_its_unreachable_steps_with_stud_robot_and_pose(
    default_design: PlannedDesign,
) -> None:
    Tw = Pose((1.0, 0.0, 0.0)) @ default_design.plan.T_world_truss
    pd = plan_design(default_design.structure, T_world_truss=Tw, reach=ur10e_reach())
    bad = pd.plan.unreachable_steps
    assert 0 < len(bad) < len(pd.plan.steps)
    for step in bad:
        assert step.robot is None
        assert "ur10e_a cannot reach the" in step.unreachable
        assert "ur10e_b cannot reach the" in step.unreachable
        assert "pose: TCP at (" in step.unreachable and "m from its base axis" in step.unreachable
    # the message's distance is past the arm's reach
    dist = [
        float(w.split(" m from its base axis")[0].split(", ")[-1])
        for w in bad[0].unreachable.split("; ")
    ]
    assert min(dist) > 1.0


def test_the_command_lists_unreachable_steps_for_a_large_truss(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    argv = ["design", "--depth", "2.2", "--fan-angle", "50", "--subdivisions", "4"]
    argv += ["--offset-mm", "55", "--no-meshes", "--no-drawing", "--out", str(tmp_path)]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "UNREACHABLE:" in out and "of 50 steps" in out
    line = next(x for x in out.splitlines() if x.strip().startswith("step") and "cannot reach" in x)
    assert "TCP at (" in line
    assert main([*argv, "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["unreachable_steps"] and set(summary["unreachable_reasons"]) == set(
        summary["unreachable_steps"]
    )
    assert summary["support_height_m"] == pytest.approx(0.1)
    assert main([*argv, "--support-height-mm", "20"]) == 1
    assert "below the table top" in capsys.readouterr().err


def test_cell_support_height_is_validated_and_round_trips_in_the_plan(
    default_design: PlannedDesign,
) -> None:
    cell = default_design.plan.cell
    back = ExecutionCellSpec.from_dict(json.loads(json.dumps(cell.to_dict())))
    assert back.support_height_m == cell.support_height_m == pytest.approx(0.1)
    assert back.slab_bottom_m == pytest.approx(cell.table_height_m + 0.1)
    old = cell.to_dict()
    del old["support_height_m"]  # a plan written before the field existed
    assert ExecutionCellSpec.from_dict(old).support_height_m == 0.0
    with pytest.raises(DesignError, match="support_height_m must be in"):
        paper_cell(support_height_m=-0.01)
    assert default_design.plan.T_world_truss.position[2] == pytest.approx(cell.slab_bottom_m)
