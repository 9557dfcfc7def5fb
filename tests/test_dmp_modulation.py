"""Modulation to a new goal (eqs. 9-15): the rigid method's equivariance, the paper method."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from timbertwin.dmp import CartesianDMP, rotation_between
from timbertwin.spatial import (
    Pose,
    quat_angle,
    quat_error,
    quat_identity,
    quat_mul,
    quat_wxyz_from_axis_angle,
    random_quat_wxyz,
)

T_DEMO = np.linspace(0.0, 2.0, 1000)


def demo() -> tuple[np.ndarray, np.ndarray]:
    u = T_DEMO / 2.0
    s = 10 * u**3 - 15 * u**4 + 6 * u**5
    p = np.array([0.6, -0.2, 0.4]) + s[:, None] * np.array([0.25, 0.3, -0.15])
    axis = np.stack([np.cos(s), np.sin(s), 0.5 + 0 * s], 1)
    q = quat_mul(quat_wxyz_from_axis_angle(axis, np.deg2rad(120) * s), [0, 1, 0, 0])
    return p, q


@pytest.fixture(scope="module")
def skill() -> CartesianDMP:
    p, q = demo()
    return CartesianDMP.fit(T_DEMO, p, q, n_basis=50)


def rot_z(deg: float) -> np.ndarray:
    return Rotation.from_euler("z", deg, degrees=True).as_matrix()


# --- rigid --------------------------------------------------------------------------


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 100_000))
def test_rigid_rollout_equals_the_rigidly_moved_rollout(seed: int) -> None:
    p, q = demo()
    skill = CartesianDMP.fit(T_DEMO, p, q, n_basis=20)
    rng = np.random.default_rng(seed)
    goal = Pose(rng.uniform(-1, 1, 3), random_quat_wxyz(rng))
    ref = skill.rollout(dt=0.004)
    moved = skill.modulated(goal, method="rigid")
    traj = moved.rollout(dt=0.004)
    p_ref, q_ref = skill.transform_demonstration(ref.position, ref.quat_wxyz, goal)
    np.testing.assert_allclose(traj.position, p_ref, atol=1e-9)
    assert quat_angle(traj.quat_wxyz, q_ref).max() < 1e-9
    r = goal.rotation_matrix @ skill.goal.rotation_matrix.T
    np.testing.assert_allclose(traj.velocity, ref.velocity @ r.T, atol=1e-9)
    np.testing.assert_allclose(traj.angular_velocity, ref.angular_velocity @ r.T, atol=1e-9)
    assert moved.goal.isclose(goal)
    assert moved.start.isclose(goal @ skill.goal.inverse() @ skill.start, atol_m=1e-12)


def test_rigid_rollout_follows_the_rigidly_moved_demonstration(skill: CartesianDMP) -> None:
    p, q = demo()
    goal = Pose([-0.3, 0.9, 0.1], quat_wxyz_from_axis_angle([0.3, -0.2, 1.0], 2.9))
    traj = skill.modulated(goal).rollout(dt=0.002)
    p_new, q_new = skill.transform_demonstration(p, q, goal)
    idx = np.round(T_DEMO / 0.002).astype(int)
    # Nearest samples are up to 1 ms apart: compare with the demonstrated velocity removed.
    dt_off = T_DEMO - traj.t[idx]
    v_new = np.gradient(p_new, T_DEMO, axis=0)
    assert np.abs(traj.position[idx] + v_new * dt_off[:, None] - p_new).max() < 5e-5
    assert quat_angle(traj.quat_wxyz[-1], q_new[-1]) < 1e-5


def test_modulating_a_modulated_skill_is_relative_to_the_demonstration(
    skill: CartesianDMP,
) -> None:
    g1 = Pose([0.1, 0.2, 0.3], quat_wxyz_from_axis_angle([1, 0, 0], 1.0))
    g2 = Pose([-0.4, 0.0, 0.8], quat_wxyz_from_axis_angle([0, 1, 1], -2.0))
    for method in ("rigid", "paper"):
        twice = skill.modulated(g1, method=method).modulated(g2, method=method)  # type: ignore[arg-type]
        once = skill.modulated(g2, method=method)  # type: ignore[arg-type]
        assert twice.to_dict() == once.to_dict()


# --- paper: eqs. 12-15 on constructed cases ------------------------------------------


def test_rotation_between_constructed_cases() -> None:
    np.testing.assert_allclose(
        rotation_between(np.array([1.0, 0, 0]), np.array([0, 2.0, 0])), rot_z(90), atol=1e-15
    )
    np.testing.assert_allclose(
        rotation_between(np.array([1.0, 1, 0]), np.array([-1.0, 1, 0])), rot_z(90), atol=1e-15
    )
    np.testing.assert_array_equal(rotation_between(np.zeros(3), np.array([1.0, 0, 0])), np.eye(3))
    np.testing.assert_array_equal(rotation_between(np.array([0, 0, 3.0]), np.zeros(3)), np.eye(3))
    np.testing.assert_array_equal(
        rotation_between(np.array([0, 2.0, 0]), np.array([0, 5.0, 0])), np.eye(3)
    )


@pytest.mark.parametrize("a", [[1.0, 0, 0], [0, 0, -2.0], [0.3, -0.7, 0.1]])
def test_rotation_between_antiparallel_is_a_half_turn_about_a_perpendicular(a: list) -> None:
    av = np.array(a)
    r = rotation_between(av, -3.0 * av)
    np.testing.assert_allclose(r @ av, -av, atol=1e-14)
    np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-14)
    assert np.linalg.det(r) == pytest.approx(1.0)
    axis = Rotation.from_matrix(r).as_rotvec()
    assert np.linalg.norm(axis) == pytest.approx(np.pi)
    assert abs(axis @ av) < 1e-12


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 100_000))
def test_rotation_between_matches_eqs_12_13(seed: int) -> None:
    rng = np.random.default_rng(seed)
    a, b = rng.normal(size=3), rng.normal(size=3)
    angle = np.arccos(a @ b / np.linalg.norm(a) / np.linalg.norm(b))  # eq. 12
    axis = np.cross(a, b) / np.linalg.norm(np.cross(a, b))  # eq. 13
    expected = Rotation.from_rotvec(angle * axis).as_matrix()
    r = rotation_between(a, b)
    np.testing.assert_allclose(r, expected, atol=1e-12)
    np.testing.assert_allclose(r @ a / np.linalg.norm(a), b / np.linalg.norm(b), atol=1e-12)


def test_paper_method_on_a_constructed_skill() -> None:
    # Training: from the origin along x, turning 90° about x.
    t = T_DEMO
    u = t / 2.0
    s = 10 * u**3 - 15 * u**4 + 6 * u**5
    p = s[:, None] * np.array([1.0, 0, 0])
    q = quat_wxyz_from_axis_angle([1.0, 0, 0], np.pi / 2 * s)
    skill = CartesianDMP.fit(t, p, q, n_basis=20)
    # New goal 2 m along y, 60° about y, from the origin at identity.
    goal = Pose([0, 2.0, 0], quat_wxyz_from_axis_angle([0, 1.0, 0], np.pi / 3))
    moved = skill.modulated(goal, method="paper", start=Pose())
    np.testing.assert_allclose(moved.rotation_position, rot_z(90), atol=1e-12)  # eqs. 12-13
    # a = 2 log(g conj(q0)) = (pi/2, 0, 0) (15), b = (0, pi/3, 0) (14).
    np.testing.assert_allclose(moved.rotation_orientation, rot_z(90), atol=1e-12)
    assert moved.start.isclose(Pose())
    traj = moved.rollout(dt=0.002, t_end=6.0)
    assert Pose(traj.position[-1], traj.quat_wxyz[-1]).isclose(goal, atol_m=1e-5, atol_rad=1e-5)
    # The forcing is the learned one, rotated (eq. 9).
    s_ = skill.canonical.phase(np.linspace(0, 2, 5), skill.tau)
    np.testing.assert_allclose(
        moved.forcing(s_)[:, :3], skill.forcing(s_)[:, :3] @ rot_z(90).T, atol=1e-12
    )


def test_paper_default_start_translates_and_r_p_is_identity(skill: CartesianDMP) -> None:
    goal = Pose([0.1, 0.5, 0.2], quat_wxyz_from_axis_angle([0, 0, 1], 0.8))
    moved = skill.modulated(goal, method="paper")
    p_t = goal.position - skill.goal_position  # eq. 10
    q_t = quat_mul(goal.quat_wxyz, skill.goal_quat_wxyz * [1, -1, -1, -1])  # eq. 11
    np.testing.assert_allclose(moved.start_position, skill.start_position + p_t, atol=1e-15)
    assert quat_angle(moved.start_quat_wxyz, quat_mul(q_t, skill.start_quat_wxyz)) < 1e-12
    np.testing.assert_allclose(moved.rotation_position, np.eye(3), atol=1e-12)  # a = b
    a = quat_error(skill.goal_quat_wxyz, skill.start_quat_wxyz)
    b = quat_error(goal.quat_wxyz, moved.start_quat_wxyz)
    np.testing.assert_allclose(moved.rotation_orientation @ a, b, atol=1e-12)


def test_paper_start_equal_to_goal_is_the_identity(skill: CartesianDMP) -> None:
    goal = Pose([0.1, 0.5, 0.2], quat_identity())
    moved = skill.modulated(goal, method="paper", start=goal)
    np.testing.assert_array_equal(moved.rotation_position, np.eye(3))
    np.testing.assert_array_equal(moved.rotation_orientation, np.eye(3))
    traj = moved.rollout(dt=0.004, t_end=8.0)
    assert Pose(traj.position[-1], traj.quat_wxyz[-1]).isclose(goal, atol_m=1e-5, atol_rad=1e-5)


def test_paper_antiparallel_start(skill: CartesianDMP) -> None:
    a = skill.goal_position - skill.start_position
    goal = Pose([0.0, 0.0, 0.0], skill.goal_quat_wxyz)
    moved = skill.modulated(goal, method="paper", start=Pose(a, skill.start_quat_wxyz))
    np.testing.assert_allclose(moved.rotation_position @ a, -a, atol=1e-12)
    np.testing.assert_allclose(moved.rotation_orientation, np.eye(3), atol=1e-12)
