"""Position DMP: canonical system, basis, learning, rollout, convergence, time scaling."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from timbertwin.dmp import CanonicalSystem, PositionDMP, RadialBasis
from timbertwin.dmp.integrate import rollout_position


def min_jerk(t: np.ndarray, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
    u = (t - t[0]) / (t[-1] - t[0])
    s = 10 * u**3 - 15 * u**4 + 6 * u**5
    return start + s[:, None] * (goal - start)


T_DEMO = np.linspace(0.0, 2.0, 1000)
Y_DEMO = min_jerk(T_DEMO, np.array([0.5, -0.1, 0.3]), np.array([0.8, 0.1, 0.2]))


def sample(traj_t: np.ndarray, traj_y: np.ndarray, t: np.ndarray) -> np.ndarray:
    return np.stack([np.interp(t, traj_t, traj_y[:, i]) for i in range(traj_y.shape[1])], 1)


def test_phase_is_the_exact_solution_of_eq5() -> None:
    cs = CanonicalSystem(alpha_s=3.0)
    tau = 1.7
    t = np.linspace(0, 2 * tau, 2001)
    s = cs.phase(t, tau)
    assert s[0] == 1.0
    assert math.isclose(cs.phase_scalar(tau, tau), math.exp(-3.0), rel_tol=1e-15)
    ds = np.gradient(s, t, edge_order=2)
    np.testing.assert_allclose(tau * ds, -3.0 * s, atol=1e-5)
    np.testing.assert_allclose(cs.time(s, tau), t, atol=1e-12)


def test_features_sum_to_the_phase_and_stay_finite_beyond_the_last_centre() -> None:
    cs = CanonicalSystem()
    basis = RadialBasis.spaced_in_time(100, cs)
    s = np.concatenate([cs.phase(np.linspace(0, 1, 500), 1.0), [1e-3, 1e-9, 0.0]])
    f = basis.features(s)
    assert np.all(np.isfinite(f))
    np.testing.assert_allclose(f.sum(axis=-1), s, rtol=1e-12, atol=1e-300)
    # Centres equally spaced in time (eq. 8 placed along eq. 5).
    np.testing.assert_allclose(cs.time(basis.centers, 1.0), np.linspace(0, 1, 100), atol=1e-12)


def test_reproduction_of_a_minimum_jerk_demonstration() -> None:
    dmp = PositionDMP.fit(T_DEMO, Y_DEMO, n_basis=50)
    traj = dmp.rollout(dt=0.002)
    err = np.linalg.norm(sample(traj.t, traj.y, T_DEMO) - Y_DEMO, axis=1)
    assert np.sqrt(np.mean(err**2)) < 2e-5  # 0.02 mm
    assert err.max() < 5e-5
    np.testing.assert_allclose(traj.y[-1], Y_DEMO[-1], atol=1e-5)
    np.testing.assert_allclose(traj.yd[0], 0.0, atol=1e-12)
    # The returned derivatives are those of the returned path.
    np.testing.assert_allclose(np.gradient(traj.y, traj.t, axis=0), traj.yd, atol=2e-3)


@pytest.mark.parametrize("n", [1, 2, 7])
def test_any_number_of_dimensions(n: int) -> None:
    rng = np.random.default_rng(n)
    y = min_jerk(T_DEMO, rng.normal(size=n), rng.normal(size=n))
    y += 0.05 * np.sin(np.pi * T_DEMO / 2.0)[:, None] ** 4
    dmp = PositionDMP.fit(T_DEMO, y[:, 0] if n == 1 else y, n_basis=50)
    assert dmp.weights.shape == (50, n)
    traj = dmp.rollout(dt=0.002)
    assert traj.y.shape == (1001, n)
    assert np.abs(sample(traj.t, traj.y, T_DEMO) - y).max() < 1e-4


def test_zero_forcing_matches_the_critically_damped_solution_to_second_order() -> None:
    tau, alpha = 1.5, 24.0
    lam = alpha / (2 * tau)
    p0, g = np.array([0.3]), np.array([-0.2])
    errors = []
    for dt in (0.004, 0.002, 0.001):
        t = np.arange(round(2 * tau / dt) + 1) * dt
        p, _ = rollout_position(
            p0, np.zeros(1), g, np.zeros((t.size, 1)), dt=dt, tau=tau, alpha=alpha, beta=alpha / 4
        )
        exact = g + (p0 - g) * ((1 + lam * t) * np.exp(-lam * t))[:, None]
        errors.append(np.abs(p - exact).max())
    assert errors[-1] < 1e-5 * 0.5  # relative to the 0.5 m step
    assert 3.5 < errors[0] / errors[1] < 4.5 and 3.5 < errors[1] / errors[2] < 4.5


@settings(max_examples=25, deadline=None)
@given(
    st.lists(st.floats(-2, 2), min_size=3, max_size=3),
    st.lists(st.floats(-2, 2), min_size=3, max_size=3),
)
def test_converges_to_the_goal_from_any_start(start: list[float], goal: list[float]) -> None:
    dmp = PositionDMP.fit(T_DEMO, Y_DEMO, n_basis=20)
    traj = dmp.rollout(dt=0.004, start=start, goal=goal, t_end=6 * dmp.tau)
    np.testing.assert_allclose(traj.y[-1], goal, atol=1e-6)
    np.testing.assert_allclose(traj.yd[-1], 0.0, atol=1e-5)


def test_start_equal_to_goal() -> None:
    # A loop that returns to its start, and a demonstration that does not move.
    loop = np.stack([0.1 * np.sin(np.pi * T_DEMO / 2.0) ** 4, 0 * T_DEMO], 1)
    dmp = PositionDMP.fit(T_DEMO, loop, n_basis=50)
    traj = dmp.rollout(dt=0.002, t_end=4.0)
    assert np.abs(sample(traj.t, traj.y, T_DEMO) - loop).max() < 1e-4
    np.testing.assert_allclose(traj.y[-1], loop[0], atol=1e-5)
    still = PositionDMP.fit(T_DEMO, np.ones((1000, 2)), n_basis=10)
    np.testing.assert_allclose(still.weights, 0.0, atol=1e-9)
    np.testing.assert_allclose(still.rollout(dt=0.01).y, 1.0, atol=1e-9)


def test_double_tau_same_path_half_the_speed() -> None:
    dmp = PositionDMP.fit(T_DEMO, Y_DEMO, n_basis=30)
    fast = dmp.rollout(dt=0.002)
    slow = dmp.rollout(dt=0.004, tau=2 * dmp.tau)
    np.testing.assert_allclose(slow.t, 2 * fast.t, atol=1e-12)
    np.testing.assert_allclose(slow.y, fast.y, atol=1e-12)
    np.testing.assert_allclose(slow.yd, fast.yd / 2, atol=1e-12)
    np.testing.assert_allclose(slow.ydd, fast.ydd / 4, atol=1e-10)
