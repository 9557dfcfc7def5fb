"""The twin's verdicts and the ground truth's limits on constructed cases, at each boundary."""

from __future__ import annotations

import math

import numpy as np
import pytest

from timbertwin.design.joint import CrossLapJoint
from timbertwin.errors import ConfigurationError
from timbertwin.twin.evaluation import (
    PAPER_FORCE_FACTOR,
    EvaluationThresholds,
    Outcome,
    ProbeTolerances,
    evaluate_with_probe,
    judge_by_thresholds,
    paper_thresholds,
)

TOL = ProbeTolerances()
HELD = {"blocked": True, "travel_mm": 1.2, "peak_force_n": 15.5, "limit_n": 15.0, "error": ""}


def _metrics(**kw: float) -> dict[str, float]:
    m = {
        "in_plane_error_mm": 1.0,
        "depth_error_mm": 0.3,
        "depth_mm": -0.3,
        "yaw_error_deg": 0.2,
        "tilt_error_deg": 0.2,
        "turn_error_deg": 0.1,
        "tilt_y_error_deg": 0.1,
        "peak_force_n": 80.0,
        "peak_torque_nm": 1.0,
    }
    m.update(kw)
    return m


def test_the_probe_verdict_accepts_a_held_stud_whatever_the_insertion_force():
    v = evaluate_with_probe(_metrics(peak_force_n=140.0), HELD, TOL)
    assert v.accepted and v.outcome is Outcome.SUCCESS
    assert v.metrics["probe_travel_mm"] == pytest.approx(1.2)


@pytest.mark.parametrize(
    ("key", "limit"),
    [
        ("depth_mm", TOL.depth_m * 1e3),
        ("turn_error_deg", math.degrees(TOL.turn_rad)),
        ("tilt_y_error_deg", math.degrees(TOL.tilt_rad)),
        ("in_plane_error_mm", TOL.in_plane_m * 1e3),
        ("yaw_error_deg", math.degrees(TOL.yaw_rad)),
    ],
)
def test_each_pose_check_of_the_probe_verdict_passes_at_its_limit_and_fails_just_above(key, limit):
    assert evaluate_with_probe(_metrics(**{key: limit}), HELD, TOL).accepted
    above = evaluate_with_probe(_metrics(**{key: limit * 1.001 + 1e-9}), HELD, TOL)
    assert above.outcome is Outcome.POSE_ERROR
    if key in ("depth_mm", "turn_error_deg", "tilt_y_error_deg"):  # signed: both sides count
        below = evaluate_with_probe(_metrics(**{key: -(limit * 1.001 + 1e-9)}), HELD, TOL)
        assert below.outcome is Outcome.POSE_ERROR


def test_a_probe_that_was_not_held_back_or_failed_or_is_missing_rejects():
    free = {**HELD, "blocked": False, "peak_force_n": 2.0, "travel_mm": 3.0}
    v = evaluate_with_probe(_metrics(), free, TOL)
    assert v.outcome is Outcome.NOT_LOCKED and "not held back" in v.reasons[0]
    err = {**HELD, "blocked": False, "error": "protective stop at t = 9 s"}
    assert evaluate_with_probe(_metrics(), err, TOL).reasons[0].startswith("protective stop")
    assert evaluate_with_probe(_metrics(), None, TOL).outcome is Outcome.NOT_LOCKED


def test_a_protective_stop_rejects_first_and_every_failed_check_is_listed():
    v = evaluate_with_probe(_metrics(depth_mm=5.0), None, TOL, protective_stop=True)
    assert v.outcome is Outcome.PROTECTIVE_STOP
    assert len(v.reasons) == 3  # the stop, no probe, the depth


def test_the_threshold_verdict_from_stored_metrics_is_the_force_and_pose_check():
    th = EvaluationThresholds(force_n=35.0)
    assert judge_by_thresholds(_metrics(peak_force_n=35.0), th).accepted
    assert judge_by_thresholds(_metrics(peak_force_n=35.01), th).outcome is Outcome.FORCE_EXCEEDED
    assert judge_by_thresholds(_metrics(peak_force_n=10.0, depth_error_mm=1.6), th).outcome is (
        Outcome.POSE_ERROR
    )


def test_the_paper_threshold_is_three_times_the_replay_average_without_a_floor():
    th = paper_thresholds(5.6, 0.2)
    assert th.force_n == pytest.approx(PAPER_FORCE_FACTOR * 5.6)
    assert th.torque_nm == pytest.approx(PAPER_FORCE_FACTOR * 0.2)
    with pytest.raises(ConfigurationError, match="mean force"):
        paper_thresholds(float("nan"), 0.2)
    with pytest.raises(ConfigurationError, match=r"ProbeTolerances\.depth_m"):
        ProbeTolerances(depth_m=0.0)


def test_the_seated_limits_follow_the_clearance_and_the_boundary_is_inclusive():
    pytest.importorskip("trimesh", reason="the joint cell module imports the design meshes")
    from timbertwin.twin.sim.joint_cell import SEATED_MARGIN_M, SeatedLimits, is_seated

    joint = CrossLapJoint(clearance_m=0.0007)
    lim = SeatedLimits.for_joint(joint)
    assert lim.offset_m == pytest.approx(0.0007 + SEATED_MARGIN_M)
    lever = 0.5 * joint.inserted_length_m
    assert lim.tilt_rad == pytest.approx(2 * 0.0007 / 0.06 + math.atan(0.002 / lever))
    assert math.degrees(lim.turn_rad) == pytest.approx(2.0)
    zero = dict.fromkeys(("dx_mm", "dy_mm", "dz_mm", "turn_deg", "tilt_y_deg", "tilt_z_deg"), 0.0)
    assert is_seated(zero, lim)
    off = lim.offset_m * 1e3
    for k in ("dx_mm", "dy_mm", "dz_mm"):
        assert is_seated({**zero, k: -off}, lim)
        assert not is_seated({**zero, k: off + 1e-6}, lim)
    tilt = math.degrees(lim.tilt_rad)
    t = tilt / math.sqrt(2)
    assert is_seated({**zero, "tilt_y_deg": t * 0.999, "tilt_z_deg": t * 0.999}, lim)
    assert not is_seated({**zero, "tilt_y_deg": t * 1.001, "tilt_z_deg": t * 1.001}, lim)
    assert is_seated({**zero, "turn_deg": 2.0}, lim)
    assert not is_seated({**zero, "turn_deg": -2.001}, lim)
    # a wider clearance allows more play: the same deviation is seated there
    wide = SeatedLimits.for_joint(CrossLapJoint(clearance_m=0.0009))
    assert is_seated({**zero, "dz_mm": 1.35}, wide) and not is_seated({**zero, "dz_mm": 1.35}, lim)
    assert np.isfinite(list(lim.to_dict().values())).all()
