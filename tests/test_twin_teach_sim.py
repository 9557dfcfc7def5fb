"""Teaching and executing the cross-lap joint in the simulated cell (MuJoCo)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from timbertwin.demo import Demonstration  # noqa: E402
from timbertwin.design.joint import CrossLapJoint  # noqa: E402
from timbertwin.dmp import CartesianDMP  # noqa: E402
from timbertwin.robot.sim import SensorSpec  # noqa: E402
from timbertwin.spatial import Pose, quat_wxyz_from_axis_angle  # noqa: E402
from timbertwin.twin.execution import AdaptationConfig, execute_skill  # noqa: E402
from timbertwin.twin.sim.joint_cell import (  # noqa: E402
    INSERTED_STUD,
    joint_cell_spec,
    joint_state,
    open_joint_cell,
)
from timbertwin.twin.sim.teach import OperatorVariability, teach_demonstration  # noqa: E402
from timbertwin.twin.skill import joint_params, tcp_goal_for_joint  # noqa: E402

pytestmark = pytest.mark.sim

JOINT = CrossLapJoint()
T_WORLD_JOINT = Pose([-0.75, 0.2, 0.15], quat_wxyz_from_axis_angle([0, 0, 1], 0.3))
SENSOR = SensorSpec(noise_force_n=1.5, noise_torque_nm=0.05)


@pytest.fixture(scope="module")
def demo() -> Demonstration:
    spec = joint_cell_spec(JOINT, T_WORLD_JOINT)
    var = OperatorVariability(duration_s=7.0)
    return teach_demonstration(
        spec,
        JOINT,
        T_WORLD_JOINT,
        rng=np.random.default_rng(1),
        variability=var,
        robot_kwargs={"sensor": SENSOR},
    )


def test_open_joint_cell_grasps_at_the_offset() -> None:
    offset = Pose([0.0, 0.8e-3, 0.0], quat_wxyz_from_axis_angle([0, 0, 1], 0.005))
    spec = joint_cell_spec(JOINT, T_WORLD_JOINT, grasp_offset=offset, clearance_m=0.4e-3)
    with open_joint_cell(spec, rng=np.random.default_rng(0)) as robot:
        assert robot.grasped_stud() == INSERTED_STUD
        T_tcp_i = robot.get_tcp_pose().inverse() @ robot.stud_pose(INSERTED_STUD)
        expect = JOINT.T_inserted_tcp.inverse() @ offset
        d_m, d_rad = T_tcp_i.distance(expect)
        assert d_m < 1e-4 and d_rad < 1e-3
        assert joint_state(robot, spec.joint) == (False, False)
    assert spec.joint.clearance_m == 0.4e-3


def test_taught_demonstration_replayed_seats_the_stud(demo: Demonstration) -> None:
    assert demo.joints is not None and demo.wrench is not None
    assert demo.metadata.source == "simulated-operator"
    spec = joint_cell_spec(JOINT, T_WORLD_JOINT)
    with open_joint_cell(spec, rng=np.random.default_rng(3), sensor=SENSOR) as robot:
        robot.zero_ft_sensor()
        for q in demo.joints[1:]:
            robot.servo_joints(q)
        assert not robot.get_safety_status().protective_stop
        assert joint_state(robot, spec.joint) == (True, True)
    # the replay wrench (eq. 2) saw the contact, and stayed far below the stop
    peak = float(np.max(np.linalg.norm(demo.wrench[:, :3], axis=1)))
    assert 3.0 < peak < 100.0


@pytest.mark.parametrize(
    "T_world_joint",
    [
        T_WORLD_JOINT,
        Pose([-0.62, -0.22, 0.2], quat_wxyz_from_axis_angle([0, 0, 1], -0.6)),
    ],
    ids=["demonstrated", "moved-rotated"],
)
def test_learned_skill_assembles_the_joint(demo: Demonstration, T_world_joint: Pose) -> None:
    """CartesianDMP from the demonstration, rigidly re-posed, with adaptation."""
    cdmp = CartesianDMP.fit(demo.t, demo.position, demo.quat_wxyz)
    moved = cdmp.modulated(goal=tcp_goal_for_joint(JOINT, T_world_joint), method="rigid")
    placement = Pose([1.0e-3, -0.8e-3, 0.0])  # a misplaced receiving stud
    spec = joint_cell_spec(JOINT, T_world_joint, placement_error=placement)
    with open_joint_cell(spec, rng=np.random.default_rng(4), sensor=SENSOR) as robot:
        res = execute_skill(robot, moved, AdaptationConfig().make_coupling(moved))
        assert not res.stopped, res.stop_reason
        assert joint_state(robot, spec.joint) == (True, True)
    assert res.peak_force_n < 70.0


def test_cli_teach_then_learn(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from timbertwin.cli import main
    from timbertwin.twin.skill import load_skill

    demo_file = tmp_path / "demo.npz"
    assert main(["teach", "--out", str(demo_file), "--duration-s", "5", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["mode"] == "simulated-operator" and demo_file.exists()
    skill_file = tmp_path / "skill.json"
    assert main(["learn", str(demo_file), "--out", str(skill_file), "--json"]) == 0
    learned = json.loads(capsys.readouterr().out)
    assert learned["goal_error_mm"] < 0.5
    skill = load_skill(skill_file)
    assert skill.joint == joint_params(JOINT)
    assert skill.replay_mean_force_n > 0
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["teach", "--interactive", "--out", str(tmp_path / "x.csv")]) == 1
    assert "needs a display" in capsys.readouterr().err
