"""Preprocessing: resampling, zero-phase low-pass, trimming the still start and end."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from timbertwin.demo import (
    Demonstration,
    interval_speeds,
    lowpass,
    minimum_jerk_demo,
    resample,
    trim,
)
from timbertwin.errors import ConfigurationError, DemonstrationError
from timbertwin.spatial import (
    quat_angle,
    quat_error,
    quat_mul,
    quat_wxyz_from_axis_angle,
    random_quat_wxyz,
)


def _rotation_about_z(t: np.ndarray, rate_rad_s: float = 1.0) -> Demonstration:
    ang = rate_rad_s * t
    q = quat_wxyz_from_axis_angle(np.array([0.0, 0.0, 1.0]), ang)
    p = np.stack([t, 2 * t, -t], axis=1)
    j = np.stack([t * k for k in range(6)], axis=1)
    return Demonstration(t, p, q, joints=j, wrench=-j)


# --- resampling ----------------------------------------------------------------------


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10_000), st.floats(20.0, 1000.0))
def test_resample_of_linear_motion_is_exact(seed: int, rate: float) -> None:
    rng = np.random.default_rng(seed)
    t = np.sort(rng.uniform(0.0, 2.0, 30))
    t = np.unique(t)
    d = _rotation_about_z(t)
    r = d.resampled(rate)
    assert r.is_uniform()
    assert r.t[0] == d.t[0] and r.t[-1] == d.t[-1]
    assert abs(np.mean(np.diff(r.t)) * rate - 1.0) <= 1.0 / (r.n_samples - 1)
    expected = _rotation_about_z(r.t)
    # Linear channels and a constant-rate rotation are reproduced exactly by
    # linear interpolation and slerp.
    np.testing.assert_allclose(r.position, expected.position, atol=1e-12)
    np.testing.assert_allclose(r.joints, expected.joints, atol=1e-12)
    np.testing.assert_allclose(r.wrench, expected.wrench, atol=1e-12)
    np.testing.assert_allclose(quat_error(r.quat_wxyz, expected.quat_wxyz), 0.0, atol=1e-12)
    assert r.metadata == d.metadata


def test_resample_keeps_original_samples_on_the_grid() -> None:
    d = minimum_jerk_demo(n_samples=201)  # dt = 10 ms
    r = d.resampled(100.0)
    np.testing.assert_array_equal(r.t, d.t)
    np.testing.assert_array_equal(r.position, d.position)
    np.testing.assert_array_equal(r.quat_wxyz, d.quat_wxyz)


def test_resample_exact_rate_without_keep_end() -> None:
    t = np.linspace(0.0, 1.0037, 50)
    d = _rotation_about_z(t)
    r = resample(d, 100.0, keep_end=False)
    np.testing.assert_allclose(np.diff(r.t), 0.01, rtol=1e-9)
    assert r.t[-1] <= d.t[-1] and d.t[-1] - r.t[-1] < 0.01
    assert r.n_samples == 101


def test_resample_slerp_takes_the_short_way_and_stays_unit() -> None:
    rng = np.random.default_rng(5)
    q = random_quat_wxyz(rng, (10,))
    d = Demonstration(np.arange(10.0), np.zeros((10, 3)), q)
    r = d.resampled(7.0)
    np.testing.assert_allclose(np.linalg.norm(r.quat_wxyz, axis=1), 1.0, atol=1e-15)
    # Each new sample lies on the geodesic between its bracketing samples.
    idx = np.clip(np.searchsorted(d.t, r.t, side="right") - 1, 0, 8)
    a = quat_angle(d.quat_wxyz[idx], r.quat_wxyz)
    b = quat_angle(r.quat_wxyz, d.quat_wxyz[idx + 1])
    np.testing.assert_allclose(a + b, quat_angle(d.quat_wxyz[idx], d.quat_wxyz[idx + 1]), atol=1e-7)


def test_resample_cubic_is_more_accurate_than_linear_on_smooth_motion() -> None:
    d = minimum_jerk_demo(n_samples=21)
    fine = minimum_jerk_demo(n_samples=401)
    lin = d.resampled(200.0, method="linear")
    cub = d.resampled(200.0, method="cubic")
    np.testing.assert_allclose(lin.t, fine.t, atol=1e-12)
    err_lin = np.abs(lin.position - fine.position).max()
    err_cub = np.abs(cub.position - fine.position).max()
    assert err_cub < 0.1 * err_lin


def test_resample_errors() -> None:
    d = minimum_jerk_demo(n_samples=10)
    with pytest.raises(ConfigurationError, match=r"rate_hz must be a finite number > 0, got -1"):
        d.resampled(-1.0)
    with pytest.raises(ConfigurationError, match=r"rate_hz must be a finite number > 0, got nan"):
        d.resampled(float("nan"))
    with pytest.raises(ConfigurationError, match=r"method must be 'linear' or 'cubic'"):
        d.resampled(100.0, method="quadratic")
    with pytest.raises(DemonstrationError, match=r"resampling 2 s at 0.5 Hz gives 2 samples"):
        d.resampled(0.5)


# --- low-pass -------------------------------------------------------------------------


def test_lowpass_keeps_slow_signals_and_removes_fast_noise() -> None:
    rng = np.random.default_rng(1)
    clean = minimum_jerk_demo(n_samples=1001)
    noisy = minimum_jerk_demo(n_samples=1001, rng=rng, noise_position_m=1e-3, noise_angle_rad=1e-3)
    # Same path (the noise rng also tilts the rotation axis): compare to its noiseless twin.
    twin = minimum_jerk_demo(n_samples=1001, rng=np.random.default_rng(1))
    f = noisy.filtered(cutoff_hz=10.0, order=2)
    assert f.n_samples == noisy.n_samples
    np.testing.assert_array_equal(f.t, noisy.t)

    def rms(x: np.ndarray) -> float:
        return float(np.sqrt(np.mean(np.square(x))))

    # White noise of which a 10 Hz low-pass at 500 Hz keeps about a fifth (in RMS).
    assert rms(f.position - twin.position) < 0.3 * rms(noisy.position - twin.position)
    ang_noisy = rms(quat_angle(noisy.quat_wxyz, twin.quat_wxyz))
    assert rms(quat_angle(f.quat_wxyz, twin.quat_wxyz)) < 0.3 * ang_noisy
    np.testing.assert_allclose(np.linalg.norm(f.quat_wxyz, axis=1), 1.0, atol=1e-15)
    # A smooth, noiseless demonstration passes through almost unchanged.
    g = clean.filtered(cutoff_hz=20.0)
    assert np.abs(g.position - clean.position).max() < 1e-4
    assert quat_angle(g.quat_wxyz, clean.quat_wxyz).max() < 1e-3


def test_lowpass_of_constants_is_constant() -> None:
    n = 100
    rng = np.random.default_rng(2)
    q = random_quat_wxyz(rng)
    d = Demonstration(
        np.arange(n) * 0.002,
        np.tile([0.1, 0.2, 0.3], (n, 1)),
        np.tile(q, (n, 1)),
        joints=np.ones((n, 6)),
        wrench=np.full((n, 6), -2.0),
    )
    f = lowpass(d, 5.0, order=3)
    np.testing.assert_allclose(f.position, d.position, atol=1e-12)
    np.testing.assert_allclose(f.joints, d.joints, atol=1e-12)
    np.testing.assert_allclose(f.wrench, d.wrench, atol=1e-12)
    np.testing.assert_allclose(quat_error(f.quat_wxyz, d.quat_wxyz), 0.0, atol=1e-12)


def test_lowpass_attenuates_a_sine_above_cutoff_by_butterworth_gain() -> None:
    fs, f0, fc, order = 500.0, 40.0, 10.0, 2
    t = np.arange(2000) / fs
    x = np.sin(2 * np.pi * f0 * t)
    d = Demonstration(t, np.stack([x, 0 * x, 0 * x], 1), np.tile([1.0, 0, 0, 0], (t.size, 1)))
    y = d.filtered(fc, order=order).position[500:-500, 0]
    # filtfilt applies |H|^2; digital Butterworth (bilinear transform, frequencies
    # pre-warped): |H|^2 = 1 / (1 + (tan(pi f / fs) / tan(pi fc / fs))^(2 order)).
    ratio = np.tan(np.pi * f0 / fs) / np.tan(np.pi * fc / fs)
    gain = 1.0 / (1.0 + ratio ** (2 * order))
    assert np.abs(y).max() == pytest.approx(gain, rel=0.01)


def test_lowpass_short_demonstration() -> None:
    d = minimum_jerk_demo(n_samples=5)
    f = d.filtered(cutoff_hz=0.5)
    assert f.n_samples == 5


def test_lowpass_errors() -> None:
    d = minimum_jerk_demo(n_samples=101)  # 50 Hz
    with pytest.raises(ConfigurationError, match=r"below the Nyquist frequency 25 Hz"):
        d.filtered(cutoff_hz=30.0)
    with pytest.raises(ConfigurationError, match=r"cutoff_hz must be a finite number > 0, got 0"):
        d.filtered(cutoff_hz=0.0)
    with pytest.raises(ConfigurationError, match=r"order must be an int >= 1, got 0"):
        d.filtered(cutoff_hz=1.0, order=0)
    t = np.array([0.0, 0.1, 0.3, 0.4])
    uneven = Demonstration(t, np.zeros((4, 3)), np.tile([1.0, 0, 0, 0], (4, 1)))
    with pytest.raises(DemonstrationError, match=r"needs a uniform time step; .* resampled\(\)"):
        uneven.filtered(cutoff_hz=1.0)


def test_lowpass_refuses_orientation_far_from_its_mean() -> None:
    # Rotate by 700 degrees about z: the quaternion path covers 350 deg of a great circle.
    t = np.linspace(0.0, 1.0, 200)
    q = quat_wxyz_from_axis_angle(np.array([0.0, 0.0, 1.0]), np.radians(700.0) * t)
    d = Demonstration(t, np.zeros((200, 3)), q)
    with pytest.raises(DemonstrationError, match=r"deg away from its mean; .* at most 270"):
        d.filtered(cutoff_hz=5.0)


def test_lowpass_handles_large_rotations_within_limit() -> None:
    # 300 degrees about a fixed axis: linear in the tangent space, filtering keeps it.
    t = np.linspace(0.0, 1.0, 500)
    q = quat_wxyz_from_axis_angle(np.array([1.0, 1.0, 0.0]), np.radians(300.0) * t)
    q = quat_mul(q, random_quat_wxyz(np.random.default_rng(0)))
    d = Demonstration(t, np.zeros((500, 3)), q)
    f = d.filtered(cutoff_hz=20.0)
    assert quat_angle(f.quat_wxyz, d.quat_wxyz).max() < 1e-6


# --- trimming ----------------------------------------------------------------------------


def test_trim_removes_still_start_and_end() -> None:
    d = minimum_jerk_demo(n_samples=2001, still_start_s=0.5, still_end_s=0.7)
    speed, omega = interval_speeds(d)
    r = d.trimmed(speed_threshold_m_s=1e-3, angular_threshold_rad_s=1e-2)
    assert 0.5 <= r.t[0] < 0.6
    assert 2.4 < r.t[-1] <= 2.5
    # The kept part starts and ends with exactly one still interval boundary.
    i0 = int(np.searchsorted(d.t, r.t[0]))
    i1 = int(np.searchsorted(d.t, r.t[-1]))
    moving = (speed > 1e-3) | (omega > 1e-2)
    assert moving[i0] and not moving[:i0].any()
    assert moving[i1 - 1] and not moving[i1:].any()
    np.testing.assert_array_equal(r.position, d.position[i0 : i1 + 1])


def test_trim_margin_and_channels() -> None:
    d = minimum_jerk_demo(n_samples=2001, still_start_s=0.5, still_end_s=0.7)
    d = d.with_wrench(np.arange(2001.0)[:, None] * np.ones(6)).with_joints(np.zeros((2001, 6)))
    a = trim(d, 1e-3, 1e-2)
    b = trim(d, 1e-3, 1e-2, margin_s=0.2)
    assert b.t[0] == pytest.approx(a.t[0] - 0.2, abs=1e-3)
    assert b.t[-1] == pytest.approx(a.t[-1] + 0.2, abs=1e-3)
    i0 = int(np.searchsorted(d.t, a.t[0]))
    np.testing.assert_array_equal(a.wrench[:, 0], np.arange(i0, i0 + a.n_samples))
    assert a.joints is not None and a.joints.shape == (a.n_samples, 6)


def test_trim_nothing_to_trim() -> None:
    d = minimum_jerk_demo(n_samples=100)
    r = d.trimmed(speed_threshold_m_s=1e-9, angular_threshold_rad_s=1e-9)
    assert r.n_samples == d.n_samples


def test_trim_errors() -> None:
    n = 10
    still = Demonstration(np.arange(n) * 0.1, np.zeros((n, 3)), np.tile([1.0, 0, 0, 0], (n, 1)))
    with pytest.raises(DemonstrationError, match=r"the demonstration never moves: linear speed"):
        still.trimmed()
    blip = Demonstration(
        np.arange(n) * 0.1,
        np.r_[np.zeros((5, 3)), np.ones((5, 3))],
        np.tile([1.0, 0, 0, 0], (n, 1)),
    )
    with pytest.raises(DemonstrationError, match=r"only 2 samples move .* at least 3 are needed"):
        blip.trimmed()
    d = minimum_jerk_demo(n_samples=10)
    with pytest.raises(ConfigurationError, match=r"speed_threshold_m_s must be a finite"):
        d.trimmed(speed_threshold_m_s=0.0)
    with pytest.raises(ConfigurationError, match=r"angular_threshold_rad_s must be a finite"):
        d.trimmed(angular_threshold_rad_s=-1.0)
    with pytest.raises(ConfigurationError, match=r"margin_s must be a finite number >= 0"):
        d.trimmed(margin_s=-0.1)


def test_interval_speeds_match_analytic_rates() -> None:
    t = np.linspace(0.0, 1.0, 11)
    d = _rotation_about_z(t, rate_rad_s=0.7)
    speed, omega = interval_speeds(d)
    np.testing.assert_allclose(speed, np.sqrt(6.0), rtol=1e-12)
    np.testing.assert_allclose(omega, 0.7, rtol=1e-9)
