"""One step numbering (from 1, with the stud) and named frames wherever a person reads
a step or a position: the drawing, the command's messages, the errors."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from timbertwin.cli import build_parser
from timbertwin.cli.design import build
from timbertwin.design.plan import step_label, step_number
from timbertwin.design.planner import PlannedDesign, plan_design
from timbertwin.errors import ConfigurationError, UnreachableError
from timbertwin.spatial import Pose, axis_label, format_position


@pytest.fixture(scope="module")
def default_design() -> PlannedDesign:
    """What ``timbertwin design`` plans with its defaults."""
    return build(build_parser().parse_args(["design"]))


@pytest.fixture(scope="module")
def drawn(default_design: PlannedDesign, tmp_path_factory: pytest.TempPathFactory) -> Any:
    """The default drawing's axes as they are saved (texts, positions, axis labels)."""
    pytest.importorskip("matplotlib")
    from matplotlib.figure import Figure

    from timbertwin.design.drawing import draw_truss

    seen: dict[str, Any] = {}
    original = Figure.savefig

    def record(fig: Figure, fname: Any, *args: Any, **kwargs: Any) -> Any:
        ax = fig.axes[0]
        seen["texts"] = [(t.get_text(), t.get_position()) for t in ax.texts]
        seen["xlabel"], seen["ylabel"] = ax.get_xlabel(), ax.get_ylabel()
        return original(fig, fname, *args, **kwargs)

    mp = pytest.MonkeyPatch()
    mp.setattr(Figure, "savefig", record)
    try:
        draw_truss(default_design, [tmp_path_factory.mktemp("drawing") / "truss.png"])
    finally:
        mp.undo()
    return seen


def test_steps_are_read_from_one_with_their_stud() -> None:
    assert [step_number(i) for i in range(3)] == [1, 2, 3]
    assert step_label(0, "S05") == "step 1 (stud S05)"
    assert step_label(4) == "step 5"


def test_the_drawing_shows_every_stud_with_the_step_the_messages_name(
    drawn: Any, default_design: PlannedDesign, capsys: pytest.CaptureFixture[str]
) -> None:
    from timbertwin.cli.assemble import _print_step
    from timbertwin.twin.sequencer import StepResult, StepStatus

    plan = default_design.plan
    on_studs = {}
    for text, _ in drawn["texts"]:
        parts = text.split("\n")
        if len(parts) == 2 and parts[0].isdigit():
            on_studs[parts[1]] = f"step {parts[0]} (stud {parts[1]})"
    # every stud's name is on the drawing, once
    assert sorted(on_studs) == sorted(s.name for s in plan.studs)
    for step in plan.steps:
        # the drawing's number is the one the plan and the command print
        assert on_studs[step.stud] == step.label
        _print_step(StepResult(step.index, StepStatus.DONE, stud=step.stud))
        assert capsys.readouterr().out.strip() == f"{step.label}: done"
    assert plan.steps[0].label.startswith("step 1 ")


def test_the_drawing_is_a_plan_view_in_the_world_frame(
    drawn: Any, default_design: PlannedDesign
) -> None:
    assert drawn["xlabel"] == axis_label("x", "world") == "x in the world frame [m]"
    assert drawn["ylabel"] == "y in the world frame [m]"
    plan = default_design.plan
    # the truss is not at the world origin, so the truss frame would not pass this
    assert float(np.linalg.norm(plan.T_world_truss.position[:2])) > 0.5
    at = {text.split("\n")[1]: np.array(pos) for text, pos in drawn["texts"] if "\n" in text}
    for stud in plan.studs:
        np.testing.assert_allclose(at[stud.name], stud.T_world_stud.position[:2], atol=1e-9)


def test_a_position_names_its_frame() -> None:
    assert (
        format_position([0.61, 0.37, 0.1], "world") == "(0.610, 0.370, 0.100) m in the world frame"
    )
    assert format_position(np.array([1.0, 2.0]), "truss", digits=1) == (
        "(1.0, 2.0) m in the truss frame"
    )
    with pytest.raises(ConfigurationError, match="2 or 3 coordinates"):
        format_position([1.0], "world")
    with pytest.raises(ConfigurationError, match="needs a name"):
        format_position([1.0, 2.0, 3.0], " ")


def test_an_unreachable_pose_names_its_frame_in_the_ik_error() -> None:
    from timbertwin.robot.ur10e import inverse_kinematics

    with pytest.raises(
        UnreachableError, match=r"\(3\.0000, 0\.0000, 0\.5000\) m in the robot base"
    ):
        inverse_kinematics(Pose((3.0, 0.0, 0.5)))


def test_an_unreachable_step_names_the_world_frame(default_design: PlannedDesign) -> None:
    pd = plan_design(
        default_design.structure,
        T_world_truss=default_design.plan.T_world_truss,
        reach=lambda T_base_tcp: False,
    )
    why = pd.plan.steps[0].unreachable
    assert "cannot reach the" in why and " m in the world frame, " in why
    assert math.isfinite(float(why.split(" m from its base axis")[0].split(", ")[-1]))


def test_assemble_steps_is_a_count_of_steps_numbered_from_one(
    capsys: pytest.CaptureFixture[str],
) -> None:
    with pytest.raises(SystemExit):
        build_parser().parse_args(["assemble", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "--steps N run only the plan's first N steps: a count" in text
    assert "numbered from 1" in text


def test_the_fabrication_table_numbers_each_stud_s_step_as_the_drawing(
    drawn: Any, default_design: PlannedDesign
) -> None:
    from timbertwin.design.fabrication import fabrication_table

    on_drawing = {t.split("\n")[1]: int(t.split("\n")[0]) for t, _ in drawn["texts"] if "\n" in t}
    rows = fabrication_table(default_design)
    assert {r["stud"] for r in rows} == set(on_drawing)
    for r in rows:
        assert r["step"] == on_drawing[r["stud"]]
