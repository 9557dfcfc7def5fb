"""The cell the planner proposes (``timbertwin design --propose-cell``): its file reads
back as a cell, every step planned in it is reachable, the proposal is the same every
time, and bad uses are refused with a message, not a traceback."""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from timbertwin.cli import build_parser, main
from timbertwin.cli.design import build, summarize, ur10e_motion, ur10e_reach
from timbertwin.design.cell import ExecutionCellSpec, cell_from_json, cell_to_json, paper_cell
from timbertwin.design.cell_proposal import ROBOT_SPACING_M
from timbertwin.design.planner import plan_design
from timbertwin.design.truss_pose import BASE_CLEARANCE_M, stud_gaps
from timbertwin.errors import DesignError
from timbertwin.spatial import Pose

#: A small design (8 studs, hencky n = 1) that plans in about a second.
SMALL = ["design", "--subdivisions", "1", "--fan-angle", "20", "--depth", "1.6"]
QUIET = ["--no-meshes", "--no-drawing"]


def _run(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def proposed(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    """``timbertwin design ... --propose-cell --json`` on the small design."""
    out = tmp_path_factory.mktemp("proposed")
    code, text, err = _run([*SMALL, *QUIET, "--propose-cell", "--json", "--out", str(out)])
    assert code == 0, err
    return out, json.loads(text)


def test_the_proposed_cell_file_round_trips_through_cell_from_json(
    proposed: tuple[Path, dict[str, Any]],
) -> None:
    out, summary = proposed
    text = (out / "cell.json").read_text()
    cell = cell_from_json(text, source="cell.json")
    plan = json.loads((out / "plan.json").read_text())
    assert cell.to_dict() == plan["cell"]  # the file is the plan's cell
    assert cell.extras["tool_offset_m"] == pytest.approx(0.20)
    assert cell_to_json(cell) == text  # and writes back byte for byte
    # the paper's tables and supports are kept, the robots are the proposed ones
    paper = paper_cell()
    assert cell.tables_m == paper.tables_m and cell.support_height_m == paper.support_height_m
    names = [r.name for r in cell.robots]
    assert names == [r["name"] for r in summary["cell_proposal"]["robots"]]
    assert names == [f"ur10e_{k}" for k in range(1, len(names) + 1)]
    assert summary["cell_proposal"]["file"] == str(out / "cell.json")


def test_every_step_planned_in_the_proposed_cell_is_reachable(
    proposed: tuple[Path, dict[str, Any]], tmp_path: Path
) -> None:
    out, summary = proposed
    assert summary["unreachable_steps"] == [] and summary["cell_proposal"]["unreached_steps"] == []
    # planned again from the file, as a lab would: the same robots do every step
    args = build_parser().parse_args([*SMALL, *QUIET, "--cell", str(out / "cell.json")])
    pd = build(args)
    plan = pd.plan
    assert plan.unreachable_steps == []
    first = json.loads((out / "plan.json").read_text())
    assert [s.robot for s in plan.steps] == [s["robot"] for s in first["steps"]]
    # every pose of every step (not only the planner's samples) by its robot's UR10e IK
    reach = ur10e_reach(0.20)
    for step in plan.steps:
        assert step.robot is not None
        T_base_world = plan.cell.robot(step.robot).T_world_base.inverse()
        pick = step.T_world_tcp_pick
        for T in (pick, Pose((0, 0, 0.15)) @ pick, *step.T_world_tcp_path):
            assert reach(T_base_world @ T), f"{step.stud} by {step.robot} at {T.position}"


def test_the_bases_and_feeds_stand_off_the_tables_clear_of_the_studs_and_apart(
    proposed: tuple[Path, dict[str, Any]],
) -> None:
    out, summary = proposed
    assert "candidates_on_tables" not in summary["cell_proposal"]  # no fallback needed
    pd = build(build_parser().parse_args([*SMALL, *QUIET, "--cell", str(out / "cell.json")]))
    plan = pd.plan
    T_truss_world = plan.T_world_truss.inverse()
    spots = []
    for r in plan.cell.robots:
        for T in (r.T_world_base, r.T_world_feed):
            p = T.position
            truss = T_truss_world.transform_points(p[None])[:, :2]
            assert stud_gaps(truss, pd.structure)[0] >= BASE_CLEARANCE_M, r.name
            spots.append((r.name, p[:2]))
        b = r.T_world_base.position
        on = [x0 <= b[0] <= x1 and y0 <= b[1] <= y1 for x0, y0, x1, y1 in plan.cell.tables_m]
        assert not any(on), f"{r.name} stands on a table at {b}"
    for i, (a, p) in enumerate(spots):
        for b, q in spots[i + 1 :]:
            if a != b:
                assert float(np.linalg.norm(p - q)) >= ROBOT_SPACING_M - 1e-9, (a, b)


def test_the_proposal_is_deterministic(proposed: tuple[Path, dict[str, Any]]) -> None:
    out, _ = proposed
    cells, robots = [], []
    for _ in range(2):
        pd = build(build_parser().parse_args([*SMALL, *QUIET, "--propose-cell"]))
        cells.append(cell_to_json(pd.plan.cell, 0.20))
        robots.append([s.robot for s in pd.plan.steps])
    assert cells[0] == cells[1] == (out / "cell.json").read_text()
    assert robots[0] == robots[1]


def test_the_text_output_says_how_many_robots_stand_where(tmp_path: Path) -> None:
    code, text, err = _run([*SMALL, *QUIET, "--propose-cell", "--out", str(tmp_path)])
    assert code == 0, err
    n = len(cell_from_json((tmp_path / "cell.json").read_text()).robots)
    assert f"cell proposed by the planner: {n} UR10e" in text
    assert text.count(" m, yaw ") == n and "table edge" in text
    assert "every step reachable" in text and "no candidate base reaches" not in text


def test_without_the_option_nothing_is_proposed(tmp_path: Path) -> None:
    code, text, _ = _run([*SMALL, *QUIET, "--json", "--out", str(tmp_path)])
    assert code == 0
    assert "cell_proposal" not in json.loads(text) and not (tmp_path / "cell.json").exists()
    plan = json.loads((tmp_path / "plan.json").read_text())
    assert "cell_proposal" not in plan["design"]
    assert [r["name"] for r in plan["cell"]["robots"]] == ["ur10e_a", "ur10e_b"]


def test_steps_no_candidate_reaches_are_named() -> None:
    # one narrow table beside the truss: its far end is out of every candidate's reach
    structure = build(build_parser().parse_args([*SMALL, *QUIET, "--no-robots"])).structure
    cell = ExecutionCellSpec(
        robots=paper_cell().robots, tables_m=((0.0, 0.0, 0.6, 2.0),), support_height_m=0.10
    )
    Tw = Pose((1.9, 1.0, 0.10))  # the truss from x = 1.95 m to 3.6 m
    pd = plan_design(
        structure, cell=cell, T_world_truss=Tw, motion=ur10e_motion(), propose_robots=True
    )
    summary = summarize(pd, "C24")
    unreached = summary["cell_proposal"]["unreached_steps"]
    assert 0 < len(unreached) < len(pd.plan.steps)
    assert unreached == summary["unreachable_steps"]
    assert summary["cell_proposal"]["supports_off_tables"] == ["support A", "support B"]
    for step in pd.plan.unreachable_steps:
        assert "ur10e_1 cannot reach" in step.unreachable


def test_steps_no_base_beside_the_tables_follows_are_given_a_base_on_a_table() -> None:
    # a 4 m x 4 m table with the small truss in its middle: the truss's far side is out
    # of reach of every base beside the table (which alone left 4 of 8 steps unreached)
    structure = build(build_parser().parse_args([*SMALL, *QUIET, "--no-robots"])).structure
    table = (0.0, 0.0, 4.0, 4.0)
    cell = ExecutionCellSpec(robots=paper_cell().robots, tables_m=(table,), support_height_m=0.10)
    Tw = Pose((2.0, 2.0, 0.10))
    pd = plan_design(
        structure, cell=cell, T_world_truss=Tw, motion=ur10e_motion(), propose_robots=True
    )
    plan = pd.plan
    assert plan.unreachable_steps == [] and plan.design["cell_proposal"]["unreached_steps"] == []
    assert plan.design["cell_proposal"]["candidates_on_tables"] > 0
    x0, y0, x1, y1 = table
    bases = [r.T_world_base.position for r in plan.cell.robots]
    on = [bool(x0 <= b[0] <= x1 and y0 <= b[1] <= y1) for b in bases]
    assert not on[0] and any(on)  # beside the table first, then on it
    where = pd.extras["cell_proposal"].where
    assert all(("on table 1" in w) == o for w, o in zip(where, on, strict=True))
    T_truss_world = plan.T_world_truss.inverse()
    # a base inside the studs' outline is said to be (it is ringed once they are built)
    from scipy.spatial import ConvexHull

    st = pd.structure.studs
    ends = np.array([e for s in st for e in (s.start_m, s.start_m + s.length_m * s.direction)])
    eq = ConvexHull(ends).equations
    for w, b in zip(where, bases, strict=True):
        q = T_truss_world.transform_points(b[None])[0, :2]
        assert ("inside the truss's outline" in w) == bool(np.all(eq[:, :2] @ q + eq[:, 2] <= 0))
    spots = []
    for r in plan.cell.robots:
        for T in (r.T_world_base, r.T_world_feed):
            truss = T_truss_world.transform_points(T.position[None])[:, :2]
            assert stud_gaps(truss, pd.structure)[0] >= BASE_CLEARANCE_M, r.name
            spots.append((r.name, T.position[:2]))
    for i, (a, p) in enumerate(spots):
        for b, q in spots[i + 1 :]:
            if a != b:
                assert float(np.linalg.norm(p - q)) >= ROBOT_SPACING_M - 1e-9, (a, b)
    # the same cell again
    again = plan_design(
        structure, cell=cell, T_world_truss=Tw, motion=ur10e_motion(), propose_robots=True
    )
    assert cell_to_json(again.plan.cell) == cell_to_json(plan.cell)


def test_a_base_in_an_opening_of_the_truss_is_named_as_such(tmp_path: Path) -> None:
    # the 50-stud net at depth 2.0 m, fan 50 deg (a tuning design of the proposal): its
    # middle is out of reach of every base beside the tables (docs/design.md). Grasped at
    # their centres: over their crossings (the default), 3 interlocking studs of this net
    # have the tool 10 mm from a neighbour, and no base reaches them (the next test)
    argv = ["design", "--depth", "2.0", "--fan-angle", "50", "--subdivisions", "4"]
    argv += ["--interlock-grasp", "centre"]
    code, out, _ = _run([*argv, *QUIET, "--propose-cell", "--out", str(tmp_path)])
    assert code == 0 and "every step reachable" in out, out
    assert "or on a table" in out and "inside the truss's outline" in out, out


def test_a_step_no_base_reaches_is_named_with_its_reason(tmp_path: Path) -> None:
    # the same net with the interlocking studs held over their crossings, as the skill
    # runs: in its dense middle the tool comes within 10 mm of a neighbouring stud
    argv = ["design", "--depth", "2.0", "--fan-angle", "50", "--subdivisions", "4"]
    code, out, _ = _run([*argv, *QUIET, "--propose-cell", "--out", str(tmp_path)])
    assert code == 0 and "no candidate base reaches" in out and "UNREACHABLE:" in out, out
    assert "tool beam meets stud" in out, out


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--no-robots"], "cannot be used with --no-robots"),
        (["--place", "auto"], "give one of them"),
    ],
)
def test_bad_uses_of_the_option_are_refused_with_a_message(
    extra: list[str], needle: str, tmp_path: Path
) -> None:
    code, _, err = _run([*SMALL, *QUIET, "--propose-cell", *extra, "--out", str(tmp_path)])
    assert code == 1
    assert err.startswith("timbertwin design: error: --propose-cell") and needle in err
    assert "Traceback" not in err


def test_plan_design_refuses_a_proposal_it_cannot_make() -> None:
    structure = build(build_parser().parse_args([*SMALL, *QUIET, "--no-robots"])).structure
    with pytest.raises(DesignError, match="needs a motion or reach check"):
        plan_design(structure, propose_robots=True)
    with pytest.raises(DesignError, match="not one per robot name"):
        plan_design(structure, motion={"ur10e_a": ur10e_motion()}, propose_robots=True)
    with pytest.raises(DesignError, match="ask for one of them"):
        plan_design(structure, motion=ur10e_motion(), place="auto", propose_robots=True)
    no_tables = ExecutionCellSpec(robots=paper_cell().robots, support_height_m=0.10)
    with pytest.raises(DesignError, match="tables"):
        plan_design(structure, cell=no_tables, motion=ur10e_motion(), propose_robots=True)
    far = ExecutionCellSpec(
        robots=paper_cell().robots, tables_m=((20.0, 20.0, 21.0, 21.0),), support_height_m=0.10
    )
    Tw = Pose((0.0, 0.0, 0.10))  # the truss at the world origin, the table 20 m away
    with pytest.raises(DesignError, match="no robot base proposed"):
        plan_design(
            structure, cell=far, T_world_truss=Tw, motion=ur10e_motion(), propose_robots=True
        )
