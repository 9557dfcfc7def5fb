"""The structure as built: records, the plan-schema file, and the as-built targeting."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from timbertwin.design.frames import frame_dict
from timbertwin.spatial import Pose, quat_wxyz_from_axis_angle
from timbertwin.twin.as_built import as_built_plan, built_records, deviations

pytest.importorskip("mujoco")  # the records live with the simulated cell

from timbertwin.twin.sim.assembly import BuiltStud, planar_correction


def _yaw(rad: float) -> Any:
    return quat_wxyz_from_axis_angle((0.0, 0.0, 1.0), rad)


DESIGN_R = Pose((1.0, 0.5, 0.13), _yaw(0.4))


def test_a_built_stud_round_trips_in_the_plans_frame_format():
    b = BuiltStud("S01", 3, "physics", DESIGN_R, DESIGN_R @ Pose((0.001, 0, 0)), {"ok": True})
    d = b.to_dict()
    assert set(d["T_world_stud_true"]) == {"origin", "x_axis", "y_axis", "quat_wxyz"}
    back = BuiltStud.from_dict(d)
    assert back.T_world_measured.distance(b.T_world_measured)[0] < 1e-12
    assert (back.stud, back.step, back.source, back.localization) == (
        "S01",
        3,
        "physics",
        {"ok": True},
    )


def test_the_planar_correction_takes_the_measured_x_y_yaw_and_keeps_height_roll_pitch():
    tilt = Pose((0.0, 0.0, 0.0), quat_wxyz_from_axis_angle((1.0, 0.0, 0.0), 0.003))
    measured = Pose((1.002, 0.499, 0.1307), _yaw(0.41)) @ tilt
    C = planar_correction(DESIGN_R, measured)
    moved = C @ DESIGN_R
    assert np.allclose(moved.position[:2], measured.position[:2], atol=1e-12)
    assert moved.position[2] == pytest.approx(DESIGN_R.position[2])
    assert moved.rotation_matrix[:, 2] == pytest.approx(DESIGN_R.rotation_matrix[:, 2])
    x = moved.rotation_matrix[:, 0]
    assert math.atan2(x[1], x[0]) == pytest.approx(0.41, abs=1e-9)
    # a joint frame 0.5 m along the stud moves with the stud's turn, not only its shift
    J = DESIGN_R @ Pose((0.5, 0.0, 0.0))
    assert np.allclose((C @ J).position[:2], (moved @ Pose((0.5, 0.0, 0.0))).position[:2])


@dataclass
class _Rec:
    step_index: int
    status: str
    data: dict[str, Any] = field(default_factory=dict)


def _plan() -> dict[str, Any]:
    studs = [
        {"name": n, "T_world_stud": frame_dict(DESIGN_R @ Pose((0.0, 0.1 * k, 0.0)))}
        for k, n in enumerate(("S00", "S01", "S02"))
    ]
    steps = [{"index": k, "stud": s["name"]} for k, s in enumerate(studs)]
    return {"schema": "timbertwin.assembly_plan", "studs": studs, "steps": steps}


def test_the_as_built_plan_puts_measured_and_true_frames_beside_the_design():
    plan = _plan()
    design1 = DESIGN_R @ Pose((0.0, 0.1, 0.0))
    true1 = design1 @ Pose((0.002, 0.0, 0.0))
    meas1 = design1 @ Pose((0.0025, 0.0, 0.0))
    b1 = BuiltStud("S01", 1, "physics", true1, meas1, {}, {"placed": True})
    steps = [
        _Rec(0, "failed"),
        _Rec(1, "done", {"record": {"as_built": b1.to_dict()}}),
    ]
    out = as_built_plan(plan, steps)
    assert out["studs"][0]["T_world_stud"] == plan["studs"][0]["T_world_stud"]  # design kept
    a0, a1, a2 = (s["as_built"] for s in out["studs"])
    assert a0["status"] == "failed" and not a0["measured"]
    assert a2["status"] == "pending" and a2["step"] == 2
    assert a1["measured"] and a1["source"] == "physics" and a1["truth"] == {"placed": True}
    assert a1["deviation_mm"] == pytest.approx(2.5) and a1["true_deviation_mm"] == pytest.approx(2)
    assert out["as_built"]["studs_built"] == 1 and len(built_records(steps)) == 1
    (row,) = deviations(out)
    assert row["stud"] == "S01" and row["placed"] is True


def _cell(targets: str) -> Any:
    """A SimAssemblyCell with only what ``_joint_target`` reads (no MuJoCo)."""
    from timbertwin.twin.sim.assembly import SimAssemblyCell

    cell = SimAssemblyCell.__new__(SimAssemblyCell)
    cell.targets = targets
    cell.place_physics = False  # the place steps kinematic: no structure re-targeting
    cell.plan = SimpleNamespace(studs=(SimpleNamespace(name="R", T_world_stud=DESIGN_R),))
    cell.built = {}
    from timbertwin.twin.localization import LocalizationConfig

    cell.localization = LocalizationConfig()
    cell.joint_look_rng = np.random.default_rng(0)
    return cell


def test_as_built_targets_leave_only_the_measurement_error_nominal_ones_the_whole_deviation():
    """The as-built target is the joint on R as a look at the joint puts it: what is
    left is that look's noise (0.3 mm, 0.1°), whatever the lever from R's centre."""
    J = DESIGN_R @ Pose((0.4, 0.0, 0.0))  # the joint 0.4 m along R from its centre
    step = SimpleNamespace(T_world_joints=(J,), receiving=("R",))
    true = Pose(DESIGN_R.position, _yaw(0.4 + math.radians(0.5)))
    measured = Pose(true.position + np.array([0.0002, 0.0001, 0.0]), _yaw(0.4 + math.radians(0.55)))
    drawn = SimpleNamespace(placement_error=Pose((0.0, 0.001, 0.0)))
    errs: dict[str, list[tuple[float, float]]] = {}
    for targets in ("as_built", "nominal"):
        cell = _cell(targets)
        # not built in this run: the design with the profile's drawn error
        target, err, name = cell._joint_target(step, 0, drawn)
        assert name == "R" and target.distance(J)[0] == 0 and err is drawn.placement_error
        cell.built["R"] = BuiltStud("R", 0, "drawn", true, measured)
        errs[targets] = [cell._joint_target(step, 0, drawn)[1].distance(Pose()) for _ in range(200)]
    pos = np.array([e[0] for e in errs["as_built"]])
    ang = np.array([e[1] for e in errs["as_built"]])
    # 0.5 deg of yaw at 0.4 m is 3.5 mm at the joint; the look leaves its own noise
    assert min(e[0] for e in errs["nominal"]) > 3e-3
    assert np.median(pos) < 0.6e-3 and np.max(pos) < 1.5e-3
    assert np.median(ang) < math.radians(0.15) < math.radians(0.5) - 1e-9
    assert min(e[1] for e in errs["nominal"]) > math.radians(0.49)


def test_as_built_targets_take_the_joint_height_as_looked_at():
    """A receiving stud 1.5 mm low at the joint (it sagged): the as-built target is at
    its height within the look's noise; the nominal one keeps the design's."""
    J = DESIGN_R @ Pose((0.3, 0.0, 0.0))
    step = SimpleNamespace(T_world_joints=(J,), receiving=("R",))
    tilt = quat_wxyz_from_axis_angle((0.0, 1.0, 0.0), math.asin(1.5e-3 / 0.3))
    true = DESIGN_R @ Pose((0.0, 0.0, 0.0), tilt)  # the joint 0.3 m away 1.5 mm lower
    drawn = SimpleNamespace(placement_error=Pose())
    dz: dict[str, list[float]] = {}
    for targets in ("as_built", "nominal"):
        cell = _cell(targets)
        cell.built["R"] = BuiltStud("R", 0, "interlocking", true, true)
        dz[targets] = [
            float(cell._joint_target(step, 0, drawn)[0].position[2] - J.position[2])
            for _ in range(200)
        ]
    assert dz["nominal"] == [0.0] * 200
    assert np.median(dz["as_built"]) == pytest.approx(-1.5e-3, abs=0.1e-3)
    assert np.std(dz["as_built"]) == pytest.approx(0.3e-3, rel=0.25)  # the look's noise
