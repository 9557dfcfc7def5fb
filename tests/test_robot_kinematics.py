"""UR10e kinematics: FK against the DH table, closed-form IK round trips, Jacobian."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from timbertwin.errors import ConfigurationError, UnreachableError
from timbertwin.robot import ik
from timbertwin.robot.ur10e import (
    HOME_JOINTS_RAD,
    JOINT_LIMITS_RAD,
    MAX_JOINT_SPEED_RAD_S,
    MAX_JOINT_TORQUE_NM,
    READY_JOINTS_RAD,
    UR10E_GEOMETRY,
    check_joints,
    forward_kinematics,
    inverse_kinematics,
    inverse_kinematics_all,
    jacobian,
)
from timbertwin.spatial import Pose, quat_error

# The UR10e DH table of SIM_NOTES.md, typed in again independently of the module.
A = [0.0, -0.6127, -0.57155, 0.0, 0.0, 0.0]
D = [0.1807, 0.0, 0.0, 0.17415, 0.11985, 0.11655]
ALPHA = [math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0]


def reference_fk(q: np.ndarray) -> np.ndarray:
    """Standard DH: Rz(theta) Tz(d) Tx(a) Rx(alpha), multiplied out with numpy."""
    T = np.eye(4)
    for th, d, a, al in zip(q, D, A, ALPHA, strict=True):
        Rz = np.eye(4)
        Rz[:2, :2] = [[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]]
        Tz = np.eye(4)
        Tz[2, 3] = d
        Tx = np.eye(4)
        Tx[0, 3] = a
        Rx = np.eye(4)
        Rx[1:3, 1:3] = [[math.cos(al), -math.sin(al)], [math.sin(al), math.cos(al)]]
        T = T @ Rz @ Tz @ Tx @ Rx
    return T


def test_fk_matches_sim_notes_checks() -> None:
    np.testing.assert_allclose(
        forward_kinematics(np.zeros(6)).position, [-1.18425, -0.2907, 0.06085], atol=1e-9
    )
    np.testing.assert_allclose(
        forward_kinematics(HOME_JOINTS_RAD).position, [0.0, -0.2907, 1.4848], atol=1e-9
    )


def test_fk_matches_dh_product_at_random_joints() -> None:
    rng = np.random.default_rng(0)
    for _ in range(50):
        q = rng.uniform(-2 * math.pi, 2 * math.pi, 6)
        T = reference_fk(q)
        P = forward_kinematics(q)
        np.testing.assert_allclose(P.position, T[:3, 3], atol=1e-9)
        np.testing.assert_allclose(P.rotation_matrix, T[:3, :3], atol=1e-9)
        np.testing.assert_allclose(ik.fk_fast(UR10E_GEOMETRY, q), T, atol=1e-12)


def test_ik_round_trip_random() -> None:
    rng = np.random.default_rng(1)
    lo, hi = JOINT_LIMITS_RAD[:, 0], JOINT_LIMITS_RAD[:, 1]
    for _ in range(300):
        q = rng.uniform(lo, hi)
        q_ik = inverse_kinematics(forward_kinematics(q), q_near=q)
        np.testing.assert_allclose(q_ik, q, atol=1e-7)
        # and every returned branch reproduces the pose
        T = forward_kinematics(q).as_matrix()
        for s in inverse_kinematics_all(forward_kinematics(q), q):
            dp, da = ik.pose_error(forward_kinematics(s).as_matrix(), T)
            assert dp < 1e-9
            assert da < 1e-9


@pytest.mark.parametrize("q1", [0.0, 0.7, -2.0, 3.0])
def test_ik_tool_down_pose(q1: float) -> None:
    """q5 = -90°, q6 = 0 (tool pointing down): all eight branches, the right one nearest."""
    q = np.array([q1, -1.2, 1.7, -2.07, -math.pi / 2, 0.0])
    T = forward_kinematics(q)
    sols = inverse_kinematics_all(T, q)
    assert sols.shape[0] == 8
    np.testing.assert_allclose(sols[0], q, atol=1e-9)
    np.testing.assert_allclose(inverse_kinematics(T, q), q, atol=1e-9)
    # from a neighbour 0.2 rad away the same branch is found
    np.testing.assert_allclose(inverse_kinematics(T, q + 0.2), q, atol=1e-9)


def test_ik_ready_pose_points_tool_down() -> None:
    R = forward_kinematics(READY_JOINTS_RAD).rotation_matrix
    np.testing.assert_allclose(R[:, 2], [0.0, 0.0, -1.0], atol=1e-9)


def test_ik_at_wrist_singularity_keeps_q6_from_q_near() -> None:
    q = np.array([0.2, -1.3, 1.4, -0.5, 0.0, 0.4])  # sin q5 = 0
    T = forward_kinematics(q)
    q_ik = inverse_kinematics(T, q_near=q)
    dp, da = ik.pose_error(forward_kinematics(q_ik).as_matrix(), T.as_matrix())
    assert dp < 1e-9
    assert da < 1e-9
    assert q_ik[5] == pytest.approx(0.4)


def test_ik_unreachable_and_joint_jump_errors() -> None:
    with pytest.raises(UnreachableError, match="outside the UR10e workspace"):
        inverse_kinematics(Pose([2.0, 0.0, 0.5]))
    q = np.array([0.3, -1.2, 1.5, -1.9, -math.pi / 2, 0.0])
    T = forward_kinematics(q)
    with pytest.raises(UnreachableError, match=r"allowed 0\.010 rad"):
        inverse_kinematics(T, q_near=q + 0.1, max_joint_jump_rad=0.01)
    with pytest.raises(ConfigurationError, match="must be a Pose"):
        inverse_kinematics(np.eye(4))  # type: ignore[arg-type]


def test_check_joints_limits_message() -> None:
    with pytest.raises(UnreachableError, match=r"joints\[2\].*joint 3 limits"):
        check_joints([0, 0, 3.5, 0, 0, 0])
    with pytest.raises(ConfigurationError, match=r"shape \(6,\)"):
        check_joints([0, 0, 0])


def test_jacobian_matches_finite_differences() -> None:
    rng = np.random.default_rng(2)
    tcp = np.array([0.01, -0.02, 0.2])
    for _ in range(10):
        q = rng.uniform(-3, 3, 6)
        J = jacobian(q, tcp)
        h = 1e-6
        P0 = forward_kinematics(q) @ Pose(tcp)
        for i in range(6):
            dq = np.zeros(6)
            dq[i] = h
            P1 = forward_kinematics(q + dq) @ Pose(tcp)
            np.testing.assert_allclose((P1.position - P0.position) / h, J[:3, i], atol=1e-5)
            w = quat_error(P1.quat_wxyz, P0.quat_wxyz) / h
            np.testing.assert_allclose(w, J[3:, i], atol=1e-5)


def test_dls_step_reduces_error_and_limits_are_sane() -> None:
    q = np.array([0.3, -1.2, 1.5, -1.9, -1.0, 0.2])
    T = ik.fk_matrix(UR10E_GEOMETRY, q)
    qk = q + 0.02
    errs = []
    for _ in range(4):
        qk = ik.dls_step_fast(UR10E_GEOMETRY, qk, T, damping=0.01)
        errs.append(sum(ik.pose_error(ik.fk_matrix(UR10E_GEOMETRY, qk), T)))
    assert all(b < a for a, b in itertools.pairwise(errs))
    assert errs[-1] < 1e-8
    assert MAX_JOINT_SPEED_RAD_S.shape == MAX_JOINT_TORQUE_NM.shape == (6,)


def test_ik_near_is_the_seed_branch_of_the_closed_form() -> None:
    """The servo fast path picks, for a seed near a solution, that very solution."""
    rng = np.random.default_rng(4)
    checked = 0
    for _ in range(200):
        q = rng.uniform(-3.0, 3.0, 6)
        T = ik.fk_matrix(UR10E_GEOMETRY, q)
        seed = (q + rng.normal(0.0, 0.01, 6)).tolist()
        near = ik.ik_near(UR10E_GEOMETRY, T, seed)
        assert near is not None
        np.testing.assert_allclose(ik.fk_matrix(UR10E_GEOMETRY, np.array(near)), T, atol=1e-9)
        others = [np.array(s) for s in ik.ik_all(UR10E_GEOMETRY, T)]
        gaps = [np.max(np.abs((s - q + np.pi) % (2 * np.pi) - np.pi)) for s in others]
        if sorted(gaps)[1] > 0.2:  # branches well separated (away from singularities)
            np.testing.assert_allclose(near, q, atol=1e-8)
            checked += 1
    assert checked > 150
    far = np.eye(4)
    far[0, 3] = 3.0
    assert ik.ik_near(UR10E_GEOMETRY, far, [0.0] * 6) is None
