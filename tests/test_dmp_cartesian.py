"""Cartesian DMP: one shared phase, the step-wise API, goal changes, batch rollouts."""

from __future__ import annotations

import numpy as np
import pytest

from timbertwin.dmp import CartesianDMP, CartesianDMPState
from timbertwin.spatial import (
    Pose,
    quat_angle,
    quat_mul,
    quat_wxyz_from_axis_angle,
    random_quat_wxyz,
)

T_DEMO = np.linspace(0.0, 2.0, 1000)


def demo() -> tuple[np.ndarray, np.ndarray]:
    """1000 samples over 2 s: minimum-jerk position, 120° about a varying axis."""
    u = T_DEMO / 2.0
    s = 10 * u**3 - 15 * u**4 + 6 * u**5
    p = np.array([0.6, -0.2, 0.4]) + s[:, None] * np.array([0.25, 0.3, -0.15])
    axis = np.stack([np.cos(s), np.sin(s), 0.5 + 0 * s], 1)  # varies, at rest at both ends
    q = quat_mul(quat_wxyz_from_axis_angle(axis, np.deg2rad(120) * s), [0, 1, 0, 0])
    return p, q


@pytest.fixture(scope="module")
def skill() -> CartesianDMP:
    p, q = demo()
    return CartesianDMP.fit(T_DEMO, p, q, n_basis=50)


def run_steps(dmp: CartesianDMP, state: CartesianDMPState, dt: float, n: int) -> tuple:
    ps, qs = [state.position.copy()], [state.quat_wxyz.copy()]
    for _ in range(n):
        dmp.step(state, dt)
        ps.append(state.position.copy())
        qs.append(state.quat_wxyz.copy())
    return np.array(ps), np.array(qs)


def test_fit_and_reproduce(skill: CartesianDMP) -> None:
    p, q = demo()
    traj = skill.rollout(dt=0.002)
    assert traj.t[-1] == pytest.approx(skill.tau) and skill.tau == pytest.approx(2.0)
    idx = np.round(T_DEMO / 0.002).astype(int)  # nearest rollout sample
    assert np.abs(traj.t[idx] - T_DEMO).max() <= 0.001
    assert skill.start.isclose(Pose(p[0], q[0]))
    assert skill.goal.isclose(Pose(p[-1], q[-1]))
    # Velocities and accelerations are consistent with the returned path.
    np.testing.assert_allclose(np.gradient(traj.position, traj.t, axis=0), traj.velocity, atol=1e-3)
    np.testing.assert_allclose(
        np.gradient(traj.velocity, traj.t, axis=0)[1:-1], traj.acceleration[1:-1], atol=1e-2
    )
    assert np.rad2deg(quat_angle(traj.quat_wxyz[-1], q[-1])) < 1e-3
    np.testing.assert_allclose(traj.position[-1], p[-1], atol=1e-5)


def test_step_loop_equals_rollout(skill: CartesianDMP) -> None:
    traj = skill.rollout(dt=0.002, t_end=2.5)
    state = skill.initial_state()
    ps, qs = run_steps(skill, state, 0.002, traj.t.size - 1)
    np.testing.assert_allclose(ps, traj.position, atol=1e-10)
    np.testing.assert_allclose(qs, traj.quat_wxyz, atol=1e-12)
    np.testing.assert_allclose(state.velocity, traj.velocity[-1], atol=1e-10)
    np.testing.assert_allclose(state.angular_velocity, traj.angular_velocity[-1], atol=1e-10)
    assert state.s == pytest.approx(np.exp(-skill.canonical.alpha_s * 2.5 / skill.tau))
    assert skill.is_done(state) and not skill.is_done(state, settle=1.0)


def test_step_with_a_scaled_tau(skill: CartesianDMP) -> None:
    traj = skill.rollout(dt=0.002)
    state = skill.initial_state(tau=2 * skill.tau)
    ps, _ = run_steps(skill, state, 0.004, traj.t.size - 1)
    np.testing.assert_allclose(ps, traj.position, atol=1e-10)
    np.testing.assert_allclose(state.velocity, traj.velocity[-1] / 2, atol=1e-10)


def test_goal_change_during_execution(skill: CartesianDMP) -> None:
    state = skill.initial_state()
    run_steps(skill, state, 0.002, 400)
    new = Pose([0.2, 0.1, 0.3], quat_wxyz_from_axis_angle([0, 0, 1], 2.0))
    flipped = state.copy()
    state.set_goal(new.position, new.quat_wxyz)
    flipped.set_goal(new.position, -new.quat_wxyz)  # the same rotation
    run_steps(skill, state, 0.002, 3000)
    run_steps(skill, flipped, 0.002, 3000)
    assert state.pose.isclose(new, atol_m=1e-6, atol_rad=1e-6)
    np.testing.assert_allclose(flipped.position, state.position, atol=1e-12)
    assert quat_angle(flipped.quat_wxyz, state.quat_wxyz) < 1e-9


def test_initial_state_start_sign_is_irrelevant(skill: CartesianDMP) -> None:
    start = Pose([0.5, 0.0, 0.5], quat_wxyz_from_axis_angle([1, 1, 0], 0.4))
    a = skill.initial_state(start)
    b = skill.initial_state(Pose(start.position, -start.quat_wxyz))
    run_steps(skill, a, 0.002, 3000)
    run_steps(skill, b, 0.002, 3000)
    assert quat_angle(a.quat_wxyz, b.quat_wxyz) < 1e-9
    assert a.pose.isclose(skill.goal, atol_m=1e-4, atol_rad=1e-4)


def test_zero_coupling_changes_nothing(skill: CartesianDMP) -> None:
    a, b = skill.initial_state(), skill.initial_state()
    for _ in range(300):
        skill.step(a, 0.002)
        skill.step(b, 0.002, np.zeros(6))
    assert np.array_equal(a.position, b.position) and np.array_equal(a.quat_wxyz, b.quat_wxyz)


@pytest.mark.parametrize("method", ["rigid", "paper"])
def test_batch_equals_individual_rollouts(skill: CartesianDMP, method: str) -> None:
    rng = np.random.default_rng(5)
    gp = skill.goal_position + rng.normal(scale=0.3, size=(6, 3))
    gq = random_quat_wxyz(rng, (6,))
    batch = skill.rollout_batch(gp, gq, dt=0.004, method=method)  # type: ignore[arg-type]
    assert batch.position.shape == (6, 501, 3) and batch.quat_wxyz.shape == (6, 501, 4)
    for i in range(6):
        one = skill.modulated(Pose(gp[i], gq[i]), method=method).rollout(dt=0.004)  # type: ignore[arg-type]
        np.testing.assert_allclose(batch.position[i], one.position, atol=1e-10)
        np.testing.assert_allclose(batch.velocity[i], one.velocity, atol=1e-10)
        np.testing.assert_allclose(batch.quat_wxyz[i], one.quat_wxyz, atol=1e-10)
        np.testing.assert_allclose(batch.angular_velocity[i], one.angular_velocity, atol=1e-9)


def test_forcing_is_shared_and_rotated(skill: CartesianDMP) -> None:
    s = skill.canonical.phase(np.linspace(0, 2, 7), skill.tau)
    f = skill.forcing(s)
    np.testing.assert_allclose(f[:, :3], skill.position.forcing(s), atol=1e-12)
    np.testing.assert_allclose(f[:, 3:], skill.orientation.forcing(s), atol=1e-12)
