"""The vision localization after the release, on constructed cases at each boundary."""

from __future__ import annotations

import math

import numpy as np
import pytest

from timbertwin.design.joint import CrossLapJoint
from timbertwin.errors import ConfigurationError
from timbertwin.spatial import Pose, quat_wxyz_from_axis_angle
from timbertwin.twin.evaluation import Outcome, Verdict, with_localization
from timbertwin.twin.localization import (
    LocalizationConfig,
    SeatedLimits,
    check_localized,
    is_seated,
    measure_pose,
    relative_deviation,
)

JOINT = CrossLapJoint()
T_WORLD_R = Pose((0.4, -0.2, 0.1), quat_wxyz_from_axis_angle((0, 0, 1), 0.3))
NOISE_FREE = LocalizationConfig(noise_position_m=0.0, noise_angle_rad=0.0)


def _inserted(turn_deg: float = 0.0, tilt_y_deg: float = 0.0) -> Pose:
    """I's world pose: the design pose, turned about J's x and tilted about J's y."""
    T_world_j = T_WORLD_R @ JOINT.T_joint_receiving.inverse()
    rot = Pose(
        (0.0, 0.0, 0.0),
        quat_wxyz_from_axis_angle((1, 0, 0), math.radians(turn_deg)),
    ) @ Pose((0.0, 0.0, 0.0), quat_wxyz_from_axis_angle((0, 1, 0), math.radians(tilt_y_deg)))
    # rotate about the hole centre (on I's y axis), where the deviation is measured
    hole = JOINT.T_joint_inserted_final @ Pose((0.0, JOINT.inserted_offset_m, 0.0))
    about_hole = Pose(hole.position) @ rot @ Pose(-hole.position)
    return T_world_j @ about_hole @ JOINT.T_joint_inserted_final


def test_the_design_pose_has_no_deviation():
    dev = relative_deviation(T_WORLD_R.inverse() @ _inserted(), JOINT)
    assert max(abs(v) for v in dev.values()) < 1e-9
    assert is_seated(dev, SeatedLimits.for_joint(JOINT))


def test_a_turn_reads_as_a_turn_and_nothing_else():
    dev = relative_deviation(T_WORLD_R.inverse() @ _inserted(turn_deg=2.07), JOINT)
    assert dev["turn_deg"] == pytest.approx(2.07, abs=1e-6)
    assert abs(dev["tilt_y_deg"]) < 1e-6 and abs(dev["dx_mm"]) < 1e-6


def test_the_guard_band_is_three_sigma_of_two_measured_studs():
    cfg = LocalizationConfig()
    lim = SeatedLimits.for_joint(JOINT)
    guard = 3.0 * math.sqrt(2.0) * 0.1  # degrees
    c = check_localized(T_WORLD_R, _inserted(), JOINT, cfg)
    assert c.ok
    assert c.limits["turn_deg"] == pytest.approx(math.degrees(lim.turn_rad) - guard)
    assert c.limits["tilt_deg"] == pytest.approx(math.degrees(lim.tilt_rad) - guard)


@pytest.mark.parametrize(
    ("turn", "tilt", "ok"),
    [(0.0, 0.0, True), (1.57, 0.0, True), (1.59, 0.0, False), (-1.59, 0.0, False),
     (2.07, 0.0, False), (0.0, 0.97, True), (0.0, 1.01, False)],
)  # fmt: skip
def test_measured_turn_and_tilt_against_the_guarded_limits(turn, tilt, ok):
    cfg = LocalizationConfig()
    c = check_localized(T_WORLD_R, _inserted(turn, tilt), JOINT, cfg)
    assert c.limits["turn_deg"] == pytest.approx(2.0 - 0.4243, abs=1e-3)
    tilt_lim = c.limits["tilt_deg"]
    assert tilt_lim == pytest.approx(
        math.degrees(SeatedLimits.for_joint(JOINT).tilt_rad) - 0.4243, abs=1e-3
    )
    assert c.ok is ok, c
    if not ok:
        assert c.reasons and ("turned" in c.reasons[0] or "tilted" in c.reasons[0])


def test_without_noise_and_guard_the_check_is_the_ground_truths_turn_and_tilt():
    cfg = LocalizationConfig(noise_position_m=0.0, noise_angle_rad=0.0, guard_sigmas=0.0)
    lim = SeatedLimits.for_joint(JOINT)
    for turn in (1.99, 2.01):
        c = check_localized(T_WORLD_R, _inserted(turn), JOINT, cfg)
        assert c.ok is (turn <= math.degrees(lim.turn_rad))


def test_the_measurement_noise_is_the_stated_one():
    cfg = LocalizationConfig()
    rng = np.random.default_rng(3)
    T = _inserted()
    m = [measure_pose(T, cfg, rng) for _ in range(4000)]
    dp = np.array([x.position - T.position for x in m])
    ang = np.array([T.distance(x)[1] for x in m])
    assert np.allclose(dp.mean(axis=0), 0.0, atol=2e-5)
    assert np.allclose(dp.std(axis=0), 0.3e-3, rtol=0.05)
    # the angle of a 3-D rotation with 0.1 deg per axis: Maxwell, mean 0.1 * sqrt(8 / pi)
    assert ang.mean() == pytest.approx(math.radians(0.1) * math.sqrt(8 / math.pi), rel=0.05)
    assert measure_pose(T, NOISE_FREE, rng).distance(T)[0] == 0.0


def test_a_released_stud_that_turned_is_rejected_a_rejection_stands():
    accepted = Verdict(Outcome.SUCCESS, {"depth_mm": 0.1})
    bad = check_localized(T_WORLD_R, _inserted(2.07), JOINT, LocalizationConfig())
    good = check_localized(T_WORLD_R, _inserted(0.5), JOINT, LocalizationConfig())
    v = with_localization(accepted, bad)
    assert v.outcome is Outcome.MOVED_ON_RELEASE and not v.accepted
    assert v.metrics["localized_turn_deg"] == pytest.approx(2.07, abs=1e-6)
    assert with_localization(accepted, good.to_dict()).accepted
    rejected = Verdict(Outcome.NOT_LOCKED, {}, ("probe",))
    assert with_localization(rejected, good).outcome is Outcome.NOT_LOCKED
    assert with_localization(rejected, bad).reasons == ("probe",)


def test_bad_configuration_is_refused():
    with pytest.raises(ConfigurationError, match="noise_angle_rad"):
        LocalizationConfig(noise_angle_rad=-1.0)
    with pytest.raises(ConfigurationError, match="guard_sigmas"):
        LocalizationConfig(guard_sigmas=float("nan"))
