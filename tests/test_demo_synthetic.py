"""The generated minimum-jerk demonstration used by tests, benchmarks and examples."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from timbertwin.demo import interval_speeds, minimum_jerk, minimum_jerk_demo
from timbertwin.demo.synthetic import DEFAULT_OFFSET_M, DEFAULT_START
from timbertwin.errors import ConfigurationError
from timbertwin.spatial import Pose, quat_angle, quat_error, random_quat_wxyz


def test_minimum_jerk_profile() -> None:
    tau = np.linspace(0.0, 1.0, 1001)
    s = minimum_jerk(tau)
    assert s[0] == 0.0 and s[-1] == 1.0
    assert s[500] == pytest.approx(0.5, abs=1e-15)
    assert np.all(np.diff(s) >= 0.0)
    # Zero velocity and acceleration at both ends, peak velocity 15/8 at tau = 1/2.
    ds = np.gradient(s, tau)
    assert ds[0] == pytest.approx(0.0, abs=1e-5) and ds[-1] == pytest.approx(0.0, abs=1e-5)
    assert ds.max() == pytest.approx(15.0 / 8.0, rel=1e-5)
    np.testing.assert_array_equal(minimum_jerk(np.array([-1.0, 2.0])), [0.0, 1.0])


def test_default_demo() -> None:
    d = minimum_jerk_demo()
    assert d.n_samples == 1000 and d.duration_s == 2.0
    assert d.start_pose.isclose(DEFAULT_START, atol_rad=1e-7)
    np.testing.assert_array_equal(d.position[0], DEFAULT_START.position)
    np.testing.assert_array_equal(d.position[-1], DEFAULT_START.position + DEFAULT_OFFSET_M)
    total = float(np.linalg.norm(quat_error(d.quat_wxyz[-1], d.quat_wxyz[0])))
    assert np.degrees(total) == pytest.approx(120.0, abs=1e-9)
    # The default goal rotation is about the world z axis.
    axis = quat_error(d.quat_wxyz[-1], d.quat_wxyz[0]) / total
    np.testing.assert_allclose(np.abs(axis), [0, 0, 1], atol=1e-12)
    assert d.joints is None and d.wrench is None
    assert d.metadata.source == "synthetic-minimum-jerk"
    assert d.metadata.extra["rotation_deg"] == 120.0
    # Deterministic without an rng.
    np.testing.assert_array_equal(minimum_jerk_demo().quat_wxyz, d.quat_wxyz)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0.1, 5.0), st.floats(0.0, 80.0))
def test_given_start_and_goal_are_met_exactly_at_rest(
    seed: int, duration: float, tilt: float
) -> None:
    rng = np.random.default_rng(seed)
    start = Pose(rng.normal(size=3), random_quat_wxyz(rng))
    goal = Pose(rng.normal(size=3), random_quat_wxyz(rng))
    d = minimum_jerk_demo(duration, 200, start, goal, rng=rng, axis_tilt_deg=tilt)
    np.testing.assert_array_equal(d.position[0], start.position)
    np.testing.assert_array_equal(d.position[-1], goal.position)
    assert quat_angle(d.quat_wxyz[0], start.quat_wxyz) < 1e-7
    assert quat_angle(d.quat_wxyz[-1], goal.quat_wxyz) < 1e-7
    speed, omega = interval_speeds(d)
    peak = max(speed.max(), 1e-9)
    assert speed[0] < 1e-3 * peak and speed[-1] < 1e-3 * peak
    if omega.max() > 1e-6:
        assert omega[0] < 1e-2 * omega.max() and omega[-1] < 1e-2 * omega.max()


def test_rotation_axis_varies_smoothly() -> None:
    d = minimum_jerk_demo(n_samples=2001, axis_tilt_deg=30.0)
    omega = quat_error(d.quat_wxyz[1:], d.quat_wxyz[:-1])
    mid = omega[100:-100]
    axes = mid / np.linalg.norm(mid, axis=1, keepdims=True)
    total = quat_error(d.quat_wxyz[-1], d.quat_wxyz[0])
    cosines = axes @ (total / np.linalg.norm(total))
    # The instantaneous axis is not fixed: it turns by a sizeable angle ...
    assert np.degrees(np.arccos(cosines.min())) > 20.0
    # ... and smoothly: consecutive axes differ by little.
    step = np.degrees(np.arccos(np.clip(np.sum(axes[1:] * axes[:-1], axis=1), -1, 1)))
    assert step.max() < 0.5
    # Without tilt, the axis is fixed.
    e = minimum_jerk_demo(n_samples=201, axis_tilt_deg=0.0)
    om = quat_error(e.quat_wxyz[1:], e.quat_wxyz[:-1])[5:-5]
    np.testing.assert_allclose(np.cross(om, om[50]), 0.0, atol=1e-12)


def test_still_phases_and_noise() -> None:
    d = minimum_jerk_demo(2.0, 401, still_start_s=0.5, still_end_s=0.5)
    assert d.duration_s == 3.0
    assert np.all(d.position[d.t <= 0.5] == d.position[0])
    assert np.all(d.position[d.t >= 2.5] == d.position[-1])
    a = minimum_jerk_demo(rng=np.random.default_rng(7), noise_position_m=1e-3, noise_angle_rad=1e-3)
    b = minimum_jerk_demo(rng=np.random.default_rng(7), noise_position_m=1e-3, noise_angle_rad=1e-3)
    np.testing.assert_array_equal(a.position, b.position)
    clean = minimum_jerk_demo(rng=np.random.default_rng(7))
    assert np.std(a.position - clean.position) == pytest.approx(1e-3, rel=0.1)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"duration_s": 0.0}, r"duration_s must be a finite number > 0, got 0.0"),
        ({"n_samples": 2}, r"n_samples must be an int >= 3, got 2"),
        ({"n_samples": 10.0}, r"n_samples must be an int >= 3, got 10.0"),
        ({"rotation_deg": float("inf")}, r"rotation_deg must be finite"),
        ({"axis_tilt_deg": 90.0}, r"axis_tilt_deg must be in \[0, 90\)"),
        ({"still_start_s": -1.0}, r"still_start_s must be a finite number >= 0"),
        ({"noise_position_m": 1e-3}, r"noise_position_m > 0 needs an rng"),
        ({"noise_angle_rad": -1.0}, r"noise_angle_rad must be a finite number >= 0"),
        ({"goal": (0, 0, 0)}, r"goal must be a Pose or None, got tuple"),
    ],
)
def test_errors(kwargs: dict, match: str) -> None:
    with pytest.raises(ConfigurationError, match=match):
        minimum_jerk_demo(**kwargs)
