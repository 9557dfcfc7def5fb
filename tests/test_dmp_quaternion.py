"""Quaternion DMP: reproduction, q and -q, rotations beyond 180°, convergence, analytic case."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from timbertwin.dmp import QuaternionDMP
from timbertwin.spatial import (
    quat_angle,
    quat_slerp,
    quat_wxyz_from_axis_angle,
    random_quat_wxyz,
)

T_DEMO = np.linspace(0.0, 2.0, 1000)


def rotation_demo(total_deg: float) -> np.ndarray:
    """A minimum-jerk rotation by ``total_deg`` about an axis that turns along the path."""
    u = T_DEMO / 2.0
    s = 10 * u**3 - 15 * u**4 + 6 * u**5
    axis = np.stack([np.cos(s), np.sin(s), 0.5 + 0 * s], 1)  # varies, at rest at both ends
    q = quat_wxyz_from_axis_angle(axis, np.deg2rad(total_deg) * s)
    # Compose with a fixed start orientation.
    q0 = quat_wxyz_from_axis_angle([0.2, -1.0, 0.3], 0.7)
    from timbertwin.spatial import quat_mul

    return quat_mul(q, q0)


def sample(t: np.ndarray, q: np.ndarray, at: np.ndarray) -> np.ndarray:
    i = np.clip(np.searchsorted(t, at), 1, t.size - 1)
    u = (at - t[i - 1]) / (t[i] - t[i - 1])
    return quat_slerp(q[i - 1], q[i], u)


def test_reproduction_of_a_rotation_about_a_varying_axis() -> None:
    q = rotation_demo(120.0)
    dmp = QuaternionDMP.fit(T_DEMO, q, n_basis=50)
    traj = dmp.rollout(dt=0.002)
    err = np.rad2deg(quat_angle(sample(traj.t, traj.quat_wxyz, T_DEMO), q))
    assert np.sqrt(np.mean(err**2)) < 0.01
    assert np.rad2deg(quat_angle(traj.quat_wxyz[-1], q[-1])) < 0.001
    np.testing.assert_allclose(np.linalg.norm(traj.quat_wxyz, axis=1), 1.0, atol=1e-12)


@pytest.mark.parametrize("total_deg", [200.0, 300.0])
def test_rotations_beyond_180_degrees_along_the_path(total_deg: float) -> None:
    q = rotation_demo(total_deg)
    dmp = QuaternionDMP.fit(T_DEMO, q, n_basis=50)
    traj = dmp.rollout(dt=0.002)
    turned = np.rad2deg(quat_angle(traj.quat_wxyz, traj.quat_wxyz[0]))
    assert turned.max() > 179.0  # it really passes the half turn
    err = np.rad2deg(quat_angle(sample(traj.t, traj.quat_wxyz, T_DEMO), q))
    assert err.max() < 0.05


def test_q_and_minus_q_are_treated_alike() -> None:
    rng = np.random.default_rng(3)
    q = rotation_demo(120.0)
    flips = np.where(rng.random(q.shape[0]) < 0.3, -1.0, 1.0)[:, None]
    ref = QuaternionDMP.fit(T_DEMO, q, n_basis=30).rollout(dt=0.002)
    for demo in (-q, q * flips):
        traj = QuaternionDMP.fit(T_DEMO, demo, n_basis=30).rollout(dt=0.002)
        assert quat_angle(traj.quat_wxyz, ref.quat_wxyz).max() < 1e-7
        np.testing.assert_allclose(traj.angular_velocity, ref.angular_velocity, atol=1e-9)
    dmp = QuaternionDMP.fit(T_DEMO, q, n_basis=30)
    a = dmp.rollout(dt=0.004, start=-q[0], goal=-q[-1])
    b = dmp.rollout(dt=0.004, start=q[0], goal=q[-1])
    assert quat_angle(a.quat_wxyz, b.quat_wxyz).max() < 1e-7


def test_zero_forcing_rotates_about_a_fixed_axis_like_the_critically_damped_solution() -> None:
    dmp = QuaternionDMP(np.zeros((10, 3)), [1, 0, 0, 0], [1, 0, 0, 0], tau=1.0)
    start = quat_wxyz_from_axis_angle([1.0, 2.0, 2.0], 2.5)
    traj = dmp.rollout(dt=0.001, start=start, t_end=3.0)
    lam = dmp.alpha / (2 * dmp.tau)
    exact = 2.5 * (1 + lam * traj.t) * np.exp(-lam * traj.t)
    angle = quat_angle(traj.quat_wxyz, [1, 0, 0, 0])
    np.testing.assert_allclose(angle, exact, atol=5e-5)  # 2e-5 of the 2.5 rad
    # The angular velocity stays on the axis.
    w = traj.angular_velocity[1:]
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    np.testing.assert_allclose(np.cross(w, axis), 0.0, atol=1e-9)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000), st.booleans())
def test_converges_to_the_goal_from_any_start(seed: int, start_is_goal: bool) -> None:
    rng = np.random.default_rng(seed)
    dmp = QuaternionDMP.fit(T_DEMO, rotation_demo(120.0), n_basis=20)
    goal = random_quat_wxyz(rng)
    start = goal.copy() if start_is_goal else random_quat_wxyz(rng)
    traj = dmp.rollout(dt=0.004, start=start, goal=goal, t_end=6 * dmp.tau)
    assert quat_angle(traj.quat_wxyz[-1], goal) < 1e-6
    assert np.linalg.norm(traj.angular_velocity[-1]) < 1e-5


def test_double_tau_same_path_half_the_speed() -> None:
    dmp = QuaternionDMP.fit(T_DEMO, rotation_demo(120.0), n_basis=30)
    fast = dmp.rollout(dt=0.002)
    slow = dmp.rollout(dt=0.004, tau=2 * dmp.tau)
    np.testing.assert_allclose(slow.quat_wxyz, fast.quat_wxyz, atol=1e-12)
    np.testing.assert_allclose(slow.angular_velocity, fast.angular_velocity / 2, atol=1e-12)
