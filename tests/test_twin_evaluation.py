"""Verdict rules of section 6.2 on constructed cases."""

import numpy as np
import pytest

from timbertwin.errors import ConfigurationError
from timbertwin.spatial import Pose, quat_wxyz_from_axis_angle
from timbertwin.twin.evaluation import (
    EvaluationThresholds,
    GroundTruth,
    Outcome,
    classify,
    evaluate_execution,
    pose_error_in_joint,
)

# a joint tilted and turned in the world, so that joint-frame errors differ from world ones
T_WJ = Pose([0.6, -0.2, 0.1], quat_wxyz_from_axis_angle([1, 1, 0], 0.4))
GOAL = T_WJ @ Pose([0, 0, 0.03], quat_wxyz_from_axis_angle([1, 0, 0], np.pi))
TH = EvaluationThresholds(in_plane_m=0.004, depth_m=0.0015, force_n=50.0, torque_nm=5.0)
QUIET = np.zeros((10, 6))


def _final(offset_joint_frame, rot_joint_frame=(0.0, 0.0, 0.0)) -> Pose:
    """A final TCP displaced by an offset expressed in the joint frame."""
    R = T_WJ.rotation_matrix
    r = R @ np.asarray(rot_joint_frame, dtype=float)
    angle = float(np.linalg.norm(r))
    q = quat_wxyz_from_axis_angle(r if angle > 0 else [0, 0, 1], angle)
    from timbertwin.spatial import quat_mul

    return Pose(GOAL.position + R @ np.asarray(offset_joint_frame), quat_mul(q, GOAL.quat_wxyz))


def test_exact_goal_succeeds():
    v = evaluate_execution(
        final_tcp=GOAL, goal_tcp=GOAL, T_world_joint=T_WJ, wrench_ext=QUIET, thresholds=TH
    )
    assert v.outcome is Outcome.SUCCESS and v.accepted
    assert v.metrics["in_plane_error_mm"] == pytest.approx(0.0, abs=1e-9)


def test_errors_are_measured_in_the_joint_frame():
    dp, dr = pose_error_in_joint(_final([0.001, 0.002, -0.0005], [0, 0, 0.01]), GOAL, T_WJ)
    np.testing.assert_allclose(dp, [0.001, 0.002, -0.0005], atol=1e-12)
    np.testing.assert_allclose(dr, [0, 0, 0.01], atol=1e-12)


def test_in_plane_displacement_within_tolerance_is_accepted_but_depth_is_strict():
    ok = evaluate_execution(
        final_tcp=_final([0.003, 0.0, 0.0]),
        goal_tcp=GOAL,
        T_world_joint=T_WJ,
        wrench_ext=QUIET,
        thresholds=TH,
    )
    assert ok.accepted
    shallow = evaluate_execution(
        final_tcp=_final([0.0, 0.0, 0.002]),
        goal_tcp=GOAL,
        T_world_joint=T_WJ,
        wrench_ext=QUIET,
        thresholds=TH,
    )
    assert shallow.outcome is Outcome.POSE_ERROR
    assert "depth error 2.00 mm above 1.50 mm" in shallow.reasons[0]


def test_rotation_errors():
    v = evaluate_execution(
        final_tcp=_final([0, 0, 0], [0.0, np.deg2rad(2.0), 0.0]),
        goal_tcp=GOAL,
        T_world_joint=T_WJ,
        wrench_ext=QUIET,
        thresholds=TH,
    )
    assert v.outcome is Outcome.POSE_ERROR and "tilt error" in v.reasons[0]
    v = evaluate_execution(
        final_tcp=_final([0, 0, 0], [0.0, 0.0, np.deg2rad(3.0)]),
        goal_tcp=GOAL,
        T_world_joint=T_WJ,
        wrench_ext=QUIET,
        thresholds=TH,
    )
    assert v.outcome is Outcome.POSE_ERROR and "yaw error" in v.reasons[0]


def test_force_and_torque_thresholds():
    w = np.zeros((5, 6))
    w[2, :3] = [30.0, 30.0, 30.0]  # |F| = 52 N > 50 N
    v = evaluate_execution(
        final_tcp=GOAL, goal_tcp=GOAL, T_world_joint=T_WJ, wrench_ext=w, thresholds=TH
    )
    assert v.outcome is Outcome.FORCE_EXCEEDED
    assert v.metrics["peak_force_n"] == pytest.approx(np.sqrt(3) * 30)
    w = np.zeros((5, 6))
    w[1, 5] = 5.5
    v = evaluate_execution(
        final_tcp=GOAL, goal_tcp=GOAL, T_world_joint=T_WJ, wrench_ext=w, thresholds=TH
    )
    assert v.outcome is Outcome.FORCE_EXCEEDED


def test_protective_stop_comes_first_and_all_reasons_are_listed():
    w = np.full((3, 6), 100.0)
    v = evaluate_execution(
        final_tcp=_final([0, 0, 0.01]),
        goal_tcp=GOAL,
        T_world_joint=T_WJ,
        wrench_ext=w,
        thresholds=TH,
        protective_stop=True,
    )
    assert v.outcome is Outcome.PROTECTIVE_STOP
    assert len(v.reasons) == 3  # stop, force, depth


def test_thresholds_from_replay_average():
    rng = np.random.default_rng(0)
    w = np.zeros((1000, 6))
    w[:, 2] = 10.0 + rng.normal(0, 0.1, 1000)  # mean |F| ~ 10 N
    w[:, 5] = 1.0  # mean |M| = 1 N·m
    th = EvaluationThresholds.from_replay(w, factor=3.0, force_floor_n=5.0, torque_floor_nm=0.5)
    assert th.force_n == pytest.approx(30.0, rel=1e-2)
    assert th.torque_nm == pytest.approx(3.0)
    quiet = EvaluationThresholds.from_replay(np.zeros((10, 6)))
    assert quiet.force_n == 35.0 and quiet.torque_nm == 4.0  # the floors (chosen from data)


def test_bad_inputs_are_refused():
    with pytest.raises(ConfigurationError, match="force_n must be > 0"):
        EvaluationThresholds(force_n=0.0)
    with pytest.raises(ConfigurationError, match=r"shape \(T, 6\)"):
        EvaluationThresholds.from_replay(np.zeros((10, 3)))
    with pytest.raises(ConfigurationError, match="non-finite"):
        EvaluationThresholds.from_replay(np.full((2, 6), np.nan))
    with pytest.raises(ConfigurationError, match=r"shape \(N, 6\)"):
        evaluate_execution(
            final_tcp=GOAL,
            goal_tcp=GOAL,
            T_world_joint=T_WJ,
            wrench_ext=np.zeros(6),
            thresholds=TH,
        )


@pytest.mark.parametrize(
    ("accepted", "placed", "expected"),
    [
        (True, True, "true_accept"),
        (True, False, "false_accept"),
        (False, True, "false_reject"),
        (False, False, "true_reject"),
    ],
)
def test_classification_against_ground_truth(accepted, placed, expected):
    outcome = Outcome.SUCCESS if accepted else Outcome.POSE_ERROR
    from timbertwin.twin.evaluation import Verdict

    truth = GroundTruth(seated=placed, locked=placed)
    assert classify(Verdict(outcome), truth) == expected
    assert classify(Verdict(outcome), None) == "unknown"
