"""The code that produces every campaign number: one execution in the simulated cell."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip("mujoco", reason="the simulated cell needs MuJoCo (extra 'sim')")

from timbertwin.design.joint import CrossLapJoint
from timbertwin.dmp import CartesianDMP
from timbertwin.experiments.campaign import ExecutionSpec
from timbertwin.experiments.sim_executor import (
    SimExecutionSettings,
    run_sim_execution,
)
from timbertwin.spatial import Pose, quat_wxyz_from_axis_angle
from timbertwin.twin.sim.joint_cell import joint_cell_spec
from timbertwin.twin.sim.profiles import NONE
from timbertwin.twin.sim.teach import teach_demonstration
from timbertwin.twin.skill import Skill, joint_params
from timbertwin.twin.skill_services import thresholds_for

pytestmark = [pytest.mark.sim, pytest.mark.slow]

T_TEACH = Pose([-0.75, 0.0, 0.15])
#: a joint pose elsewhere on the table, turned (the skill is re-posed to it)
T_JOINT = Pose([-0.2, -0.7, 0.15], quat_wxyz_from_axis_angle([0, 0, 1], 1.9))

TRUTH_KEYS = {
    "poses_at_rest",
    "seated",
    "locked",
    "placed",
    "locked_geometric",
    "deviation",
    "deviation_while_held",
    "seated_limits",
    "pull_move_mm",
    "pull_force_n",
    "seated_while_held",
    "locked_while_held",
    "position_error_mm",
    "angle_error_deg",
    "position_error_while_held_mm",
    "angle_error_while_held_deg",
    "roll_after_release_deg",
    "cause",
}


@pytest.fixture(scope="module")
def settings() -> SimExecutionSettings:
    joint = CrossLapJoint()
    demo = teach_demonstration(
        joint_cell_spec(joint, T_TEACH), joint, T_TEACH, rng=np.random.default_rng(0)
    )
    assert demo.wrench is not None
    dmp = CartesianDMP.fit(demo.t, demo.position, demo.quat_wxyz, n_basis=50)
    f = float(np.mean(np.linalg.norm(demo.wrench[:, :3], axis=1)))
    m = float(np.mean(np.linalg.norm(demo.wrench[:, 3:], axis=1)))
    skill = Skill(dmp, joint_params(joint), T_TEACH, f, m)
    return SimExecutionSettings(skill=skill.to_dict(), thresholds=thresholds_for(skill).to_dict())


def _spec(arm: str, placement_y_m: float = 0.0) -> ExecutionSpec:
    d = NONE.draw(np.random.default_rng(0))
    d = replace(d, placement_error=Pose([0.0, placement_y_m, 0.0]))
    return ExecutionSpec(0, arm, T_JOINT, False, d, seed=1)


def test_an_undisturbed_adaptive_execution_is_placed_accepted_and_recorded(settings):
    out = run_sim_execution(settings, _spec("adaptive"))
    assert set(out.ground_truth) == TRUTH_KEYS
    assert out.ground_truth["placed"] and out.ground_truth["cause"] == ""
    assert out.verdict["accepted"], out.verdict
    # the ground truth is read after release: the stud was held, then let go
    assert out.ground_truth["seated_while_held"]
    assert out.metrics["press_start_s"] is not None
    # stored series at timeseries_hz (50 Hz of a 500 Hz loop)
    t = out.timeseries["t"]
    assert np.allclose(np.diff(t), 1.0 / settings.timeseries_hz)
    # the pull test ran in both extraction directions and the stud stayed in its play
    play_mm = 2 * CrossLapJoint().clearance_m * 1e3 + 1.0
    assert set(out.ground_truth["pull_move_mm"]) == {"normal", "channel"}
    assert all(0 < v < play_mm for v in out.ground_truth["pull_move_mm"].values())
    # every verdict is stored; the twin's own is the probe's followed by the localization
    # after the release, and the probe was held back
    assert set(out.metrics["verdicts"]) == {"floor", "probe", "probe_vision"}
    assert out.verdict["method"] == "probe_vision"
    assert out.metrics["probe"]["blocked"] and out.metrics["probe"]["travel_mm"] < 3.0
    # the localization measured the released pair near its design pose (stated noise)
    loc = out.metrics["localization"]
    assert loc["ok"] and abs(loc["deviation"]["turn_deg"]) < 1.0, loc


def test_every_arm_of_the_ablation_runs_what_it_says(settings):
    outs = {arm: run_sim_execution(settings, _spec(arm)) for arm in ("coupling", "adaptive_paper")}
    # the coupling alone: no press; the paper's modulation is used where asked
    assert outs["coupling"].metrics["press_start_s"] is None
    assert outs["coupling"].metrics["modulation"] == "rigid"
    assert outs["adaptive_paper"].metrics["modulation"] == "paper"
    assert outs["adaptive_paper"].metrics["press_start_s"] is not None
    # the coupling alone seats an undisturbed stud
    assert outs["coupling"].ground_truth["placed"]


def test_the_pull_test_lets_a_stud_that_is_not_turned_out_and_holds_a_turned_one():
    from timbertwin.twin.sim.joint_cell import (
        INSERTED_STUD,
        RECEIVING_STUD,
        extraction_directions,
        open_joint_cell,
        pull_test,
    )

    joint = CrossLapJoint()
    spec = joint_cell_spec(joint, T_JOINT)
    with open_joint_cell(spec) as robot:
        robot.set_gripper(False)
        T = robot.get_tcp_pose()
        robot.move_linear(Pose(T.position + np.array([0.0, 0.0, 0.1]), T.quat_wxyz))
        T_w_r = robot.stud_pose(RECEIVING_STUD)
        # seated and turned: the final pose
        final = T_w_r @ joint.T_joint_receiving.inverse() @ joint.T_joint_inserted_final
        robot.set_stud_pose(INSERTED_STUD, final)
        robot.step_idle(0.2)
        held = pull_test(robot, joint, extraction_directions(robot, joint)["normal"])
        assert held < 2 * joint.clearance_m + 1e-3
        # all the way in but not turned: the channel is parallel to the flats
        untur = (
            T_w_r
            @ joint.T_joint_receiving.inverse()
            @ joint.T_joint_inserted(joint.lock_angle_rad, np.zeros(3))
        )
        robot.set_stud_pose(INSERTED_STUD, untur)
        robot.step_idle(0.05)
        d = extraction_directions(robot, joint)
        assert (
            max(pull_test(robot, joint, d["normal"]), pull_test(robot, joint, d["channel"])) > 0.005
        )


def test_the_probe_is_not_held_back_in_free_space():
    from timbertwin.twin.probe import ProbeConfig, extraction_probe
    from timbertwin.twin.sim.joint_cell import open_joint_cell

    with open_joint_cell(joint_cell_spec(CrossLapJoint(), T_JOINT)) as robot:
        start = robot.get_tcp_pose()
        r = extraction_probe(robot, start, T_JOINT.rotation_matrix[:, 2], config=ProbeConfig())
        assert not r.blocked and r.error == ""
        assert r.travel_m == pytest.approx(ProbeConfig().travel_m)
        assert abs(r.peak_force_n) < ProbeConfig().margin_n
        # the tool came back along the normal, at most the travel past its start (the
        # re-seat stops where the force is back to its start value: here, noise)
        d = robot.get_tcp_pose().position - start.position
        along = float(d @ T_JOINT.rotation_matrix[:, 2])
        assert -ProbeConfig().travel_m - 2e-4 < along < 2e-4
        assert np.linalg.norm(d - along * T_JOINT.rotation_matrix[:, 2]) < 2e-4


def test_the_misplacement_reaches_the_physics_and_jams_position_control(settings):
    nominal = run_sim_execution(settings, _spec("position"))
    moved = run_sim_execution(settings, _spec("position", placement_y_m=1.5e-3))
    # the receiving stud 1.5 mm off: far more force without the coupling, and a verdict
    # that is not a success
    assert moved.metrics["peak_force_n"] > nominal.metrics["peak_force_n"] + 20.0
    assert not moved.verdict["accepted"]
    adaptive = run_sim_execution(settings, _spec("adaptive", placement_y_m=1.5e-3))
    assert adaptive.metrics["peak_force_n"] < moved.metrics["peak_force_n"]


def test_a_smoke_campaign_in_the_sim_stores_every_verdict_and_keeps_the_summary_keys(
    settings, tmp_path
):
    from timbertwin.experiments.campaign import CampaignConfig, Workspace, run_campaign
    from timbertwin.experiments.sim_executor import make_sim_executor
    from timbertwin.experiments.summary import summarize
    from timbertwin.store import open_store

    ws = Workspace(
        radius_min_m=0.7,
        radius_max_m=0.75,
        angle_min_rad=np.deg2rad(175.0),
        angle_max_rad=np.deg2rad(185.0),
        z_m=0.15,
        tilted_share=0.0,
    )
    config = CampaignConfig(name="smoke", n=1, seed=3, workspace=ws, workers=1, profile="paper")
    with open_store(f"sqlite:///{tmp_path / 'smoke.db'}") as store:
        cid = run_campaign(config, store, make_sim_executor(settings), progress=False)
        ex = store.executions(cid)
        summary = summarize(ex)
    assert {e.arm for e in ex} == {"adaptive", "position"}
    for e in ex:
        # the ground truth was read after release: its deviations and limits are stored
        assert e.ground_truth["deviation"] and e.ground_truth["seated_limits"]
        assert set(e.metrics["verdicts"]) >= {"floor", "probe"}
    a = summary["arms"]["adaptive"]
    for key in ("n", "placed", "success_rate", "success_ci95", "confusion", "false_accepts"):
        assert key in a
    assert set(a["verdicts"]) >= {"twin", "probe", "floor"}
    assert "false_accepts_total" in summary and "peak_force_ratio_adaptive_over_position" in summary
    assert "adaptive_vs_position" in summary["paired"]
