"""Force coupling (eqs. 16-17): sign, boundedness, filter, dead band, desired profile."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from timbertwin.dmp import CartesianDMP, DesiredWrench, ForceCoupling
from timbertwin.spatial import quat_error, quat_wxyz_from_axis_angle

T_DEMO = np.linspace(0.0, 2.0, 500)


@pytest.fixture(scope="module")
def skill() -> CartesianDMP:
    u = T_DEMO / 2.0
    s = 10 * u**3 - 15 * u**4 + 6 * u**5
    p = s[:, None] * np.array([0.0, 0.0, -0.1])
    q = quat_wxyz_from_axis_angle([0, 0, 1.0], 0.5 * s)
    return CartesianDMP.fit(T_DEMO, p, q, n_basis=20)


wrench = st.lists(st.floats(-50, 50), min_size=6, max_size=6).filter(
    lambda w: np.linalg.norm(w[:3]) > 1e-3 and np.linalg.norm(w[3:]) > 1e-3
)


@settings(max_examples=50, deadline=None)
@given(wrench)
def test_the_term_points_along_the_external_wrench(w: list[float]) -> None:
    fc = ForceCoupling(kp_force=0.01, ki_force=0.1, kp_torque=0.02, ki_torque=0.2)
    for _ in range(20):
        term = fc.update(w, 0.002)
    wv = np.array(w)
    # Proportional and integral parts share the direction of a constant wrench.
    np.testing.assert_allclose(np.cross(term[:3], wv[:3]), 0.0, atol=1e-9)
    assert term[:3] @ wv[:3] > 0 and term[3:] @ wv[3:] > 0


def test_the_tool_yields_along_a_constant_force(skill: CartesianDMP) -> None:
    force = np.array([2.0, -1.0, 5.0, 0.0, 0.0, 0.3])
    fc = ForceCoupling(kp_force=0.02, kp_torque=0.05)
    a, b = skill.initial_state(), skill.initial_state()
    for _ in range(2000):
        skill.step(a, 0.002, fc.update(force, 0.002))
        skill.step(b, 0.002)
    shift = a.position - b.position
    assert shift @ force[:3] > 0
    # Static yield: alpha beta (g - p) + F_c = 0 gives p - g = kp F / (alpha beta).
    k = skill.position.alpha * skill.position.beta
    np.testing.assert_allclose(shift, 0.02 * force[:3] / k, rtol=1e-3)
    turn = quat_error(a.quat_wxyz, b.quat_wxyz)
    np.testing.assert_allclose(turn, 0.05 * force[3:] / k, rtol=1e-2, atol=1e-7)


def test_zero_wrench_changes_nothing(skill: CartesianDMP) -> None:
    fc = ForceCoupling(kp_force=1.0, ki_force=1.0, kp_torque=1.0, ki_torque=1.0, cutoff_hz=20)
    a, b = skill.initial_state(), skill.initial_state()
    for _ in range(500):
        term = fc.update(np.zeros(6), 0.002)
        assert not np.any(term)
        skill.step(a, 0.002, term)
        skill.step(b, 0.002)
    assert np.array_equal(a.position, b.position) and np.array_equal(a.eta, b.eta)


def test_stays_bounded_under_a_huge_wrench() -> None:
    fc = ForceCoupling(
        kp_force=1.0,
        ki_force=10.0,
        kp_torque=1.0,
        ki_torque=10.0,
        integral_limit_force=0.5,
        integral_limit_torque=0.2,
        max_force_term=0.03,
        max_torque_term=0.01,
    )
    for _ in range(5000):
        term = fc.update([1e4, -2e4, 3e4, 1e3, 0, -1e3], 0.002)
        assert np.linalg.norm(term[:3]) <= 0.03 + 1e-15
        assert np.linalg.norm(term[3:]) <= 0.01 + 1e-15
    assert np.linalg.norm(fc.integral[:3]) <= 0.5 + 1e-12
    assert np.linalg.norm(fc.integral[3:]) <= 0.2 + 1e-12
    # Anti-windup: once the wrench is gone the integral unwinds from its bound.
    fc2 = ForceCoupling(ki_force=1.0, integral_limit_force=0.5)
    for _ in range(1000):
        fc2.update([100.0, 0, 0, 0, 0, 0], 0.01)
    for _ in range(25):
        fc2.update([-1.0, 0, 0, 0, 0, 0], 0.01)
    assert fc2.integral[0] == pytest.approx(0.25)


def test_dead_band() -> None:
    fc = ForceCoupling(kp_force=1.0, kp_torque=1.0, dead_band_force_n=2.0, dead_band_torque_nm=0.5)
    assert not np.any(fc.update([1.0, 1.0, -1.0, 0.2, 0.2, 0.2], 0.002))
    term = fc.update([3.0, 4.0, 0.0, 0.0, 0.0, 1.5], 0.002)
    # The norm shrinks by the band (continuous at its edge), the direction is kept.
    np.testing.assert_allclose(term, [3.0 * 0.6, 4.0 * 0.6, 0, 0, 0, 1.0], atol=1e-15)


def test_low_pass_filter_is_first_order_with_the_cutoff() -> None:
    fc = ForceCoupling(kp_force=1.0, cutoff_hz=5.0)
    fc.update(np.zeros(6), 0.001)  # the first sample initialises the filter
    n = 32  # 1 / (2 pi 5 Hz) = 31.8 ms
    for _ in range(n):
        term = fc.update([10.0, 0, 0, 0, 0, 0], 0.001)
    expected = 10.0 * (1 - math.exp(-2 * math.pi * 5.0 * 0.001 * n))
    assert term[0] == pytest.approx(expected, rel=1e-12)
    assert fc.last_filtered[0] == pytest.approx(expected, rel=1e-12)
    fc.reset()
    assert fc.time == 0.0 and not np.any(fc.integral) and not np.any(fc.last_filtered)
    assert fc.update([10.0, 0, 0, 0, 0, 0], 0.001)[0] == 10.0


def test_desired_profile_is_subtracted_and_interpolated() -> None:
    profile = DesiredWrench([0.0, 1.0], [[0, 0, -10.0, 0, 0, 0], [0, 0, -20.0, 0, 0, 1.0]])
    np.testing.assert_allclose(profile.at(0.25), [0, 0, -12.5, 0, 0, 0.25])
    np.testing.assert_allclose(profile.at(-1.0), [0, 0, -10.0, 0, 0, 0])
    np.testing.assert_allclose(profile.at(5.0), [0, 0, -20.0, 0, 0, 1.0])
    fc = ForceCoupling(kp_force=1.0, kp_torque=1.0, ki_force=1.0, desired=profile)
    # Measuring exactly the desired profile gives no correction (internal clock).
    for k in range(100):
        np.testing.assert_allclose(fc.update(profile.at(k * 0.01), 0.01), 0.0, atol=1e-12)
    # An explicit time overrides the clock; F_c = kp (F_ext - F_d).
    term = fc.update([0, 0, -12.5, 0, 0, 0], 0.01, t=0.5)
    np.testing.assert_allclose(term, [0, 0, 2.5 + 0.025, 0, 0, -0.5], atol=1e-12)


def test_pi_integral() -> None:
    fc = ForceCoupling(ki_force=2.0, ki_torque=3.0)
    for _ in range(100):
        term = fc.update([1.0, 0, 0, 0, -1.0, 0], 0.01)
    np.testing.assert_allclose(fc.integral, [1.0, 0, 0, 0, -1.0, 0], atol=1e-12)
    np.testing.assert_allclose(term, [2.0, 0, 0, 0, -3.0, 0], atol=1e-12)
