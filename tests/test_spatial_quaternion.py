"""Property tests of the quaternion algebra (Hamilton, wxyz) against identities and scipy."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from scipy.spatial.transform import Rotation

from support.strategies import rotvecs, same_rotation, unit_quats, unit_vectors
from timbertwin.spatial import (
    UNIT_NORM_TOLERANCE,
    check_quat_wxyz,
    matrix_from_quat_wxyz,
    quat_angle,
    quat_canonical,
    quat_conj,
    quat_error,
    quat_exp,
    quat_identity,
    quat_log,
    quat_make_continuous,
    quat_mul,
    quat_normalize,
    quat_rotate,
    quat_slerp,
    quat_wxyz_from_axis_angle,
    quat_wxyz_from_matrix,
    quat_wxyz_from_rotvec,
    quat_wxyz_from_xyzw,
    quat_xyzw_from_wxyz,
    random_quat_wxyz,
    rotvec_from_quat_wxyz,
)

vectors = hnp.arrays(np.float64, 3, elements=st.floats(-10.0, 10.0))


def _scipy(q: np.ndarray) -> Rotation:
    return Rotation.from_quat(quat_xyzw_from_wxyz(q))


# --- the group ----------------------------------------------------------------------


@given(unit_quats, unit_quats, unit_quats)
def test_mul_is_associative(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> None:
    np.testing.assert_allclose(
        quat_mul(quat_mul(a, b), c), quat_mul(a, quat_mul(b, c)), atol=1e-15 * 8
    )


@given(unit_quats, unit_quats)
def test_mul_keeps_unit_norm_and_identity(a: np.ndarray, b: np.ndarray) -> None:
    assert abs(np.linalg.norm(quat_mul(a, b)) - 1.0) < 1e-15 * 4
    np.testing.assert_array_equal(quat_mul(quat_identity(), a), a)
    np.testing.assert_array_equal(quat_mul(a, quat_identity()), a)


@given(unit_quats, unit_quats)
def test_conj_is_inverse_and_reverses_products(a: np.ndarray, b: np.ndarray) -> None:
    np.testing.assert_allclose(quat_mul(a, quat_conj(a)), [1, 0, 0, 0], atol=1e-15 * 4)
    np.testing.assert_allclose(quat_mul(quat_conj(a), a), [1, 0, 0, 0], atol=1e-15 * 4)
    np.testing.assert_allclose(
        quat_conj(quat_mul(a, b)), quat_mul(quat_conj(b), quat_conj(a)), atol=1e-15 * 4
    )
    np.testing.assert_array_equal(quat_conj(quat_conj(a)), a)


@given(unit_quats, unit_quats, vectors)
def test_mul_is_composition_of_rotations(a: np.ndarray, b: np.ndarray, v: np.ndarray) -> None:
    # Hamilton: a * b applies b first, then a.
    np.testing.assert_allclose(
        quat_rotate(quat_mul(a, b), v), quat_rotate(a, quat_rotate(b, v)), atol=1e-13
    )
    np.testing.assert_allclose(
        matrix_from_quat_wxyz(quat_mul(a, b)),
        matrix_from_quat_wxyz(a) @ matrix_from_quat_wxyz(b),
        atol=1e-14,
    )


@given(unit_quats, vectors)
def test_rotate_matches_matrix_and_scipy_and_keeps_length(q: np.ndarray, v: np.ndarray) -> None:
    w = quat_rotate(q, v)
    np.testing.assert_allclose(w, matrix_from_quat_wxyz(q) @ v, atol=1e-13)
    np.testing.assert_allclose(w, _scipy(q).apply(v), atol=1e-13)
    assert np.linalg.norm(w) == pytest.approx(np.linalg.norm(v), abs=1e-13)
    np.testing.assert_allclose(quat_rotate(-q, v), w, atol=1e-13)


def test_hamilton_convention_on_basis() -> None:
    i, j, k = np.eye(4)[1], np.eye(4)[2], np.eye(4)[3]
    np.testing.assert_array_equal(quat_mul(i, j), k)
    np.testing.assert_array_equal(quat_mul(j, k), i)
    np.testing.assert_array_equal(quat_mul(k, i), j)
    np.testing.assert_array_equal(quat_mul(i, i), [-1, 0, 0, 0])
    # 90 deg about z takes x to y.
    qz = quat_wxyz_from_axis_angle([0, 0, 1], np.pi / 2)
    np.testing.assert_allclose(quat_rotate(qz, [1, 0, 0]), [0, 1, 0], atol=1e-15)


def test_vectorised_and_broadcast() -> None:
    rng = np.random.default_rng(0)
    a = random_quat_wxyz(rng, (5, 3))
    b = random_quat_wxyz(rng, (3,))
    ab = quat_mul(a, b)
    assert ab.shape == (5, 3, 4)
    np.testing.assert_allclose(ab[2, 1], quat_mul(a[2, 1], b[1]), atol=1e-16)
    assert quat_log(a).shape == (5, 3, 3)
    assert matrix_from_quat_wxyz(a).shape == (5, 3, 3, 3)
    assert quat_wxyz_from_matrix(matrix_from_quat_wxyz(a)).shape == (5, 3, 4)


# --- exp and log ----------------------------------------------------------------------


@settings(max_examples=300)
@given(rotvecs)
def test_log_exp_inverse_for_half_rotation_vectors(r: np.ndarray) -> None:
    """log(exp(r)) = r for |r| < pi, incl. near 0 and near pi/2 (rotations near pi)."""
    q = quat_exp(r)
    assert abs(np.linalg.norm(q) - 1.0) < 1e-15 * 2
    np.testing.assert_allclose(quat_log(q), r, atol=1e-13)


@settings(max_examples=300)
@given(unit_quats)
def test_exp_log_inverse_for_unit_quaternions(q: np.ndarray) -> None:
    if q[0] < 0 and np.linalg.norm(q[1:]) < 1e-6:
        return
    np.testing.assert_allclose(quat_exp(quat_log(q)), q, atol=1e-13)


@pytest.mark.parametrize("eps", [1e-8, 1e-12, 1e-15, 1e-200])
def test_log_near_identity_is_accurate(eps: float) -> None:
    r = np.array([eps, -2 * eps, 0.5 * eps])
    q = quat_exp(r)
    np.testing.assert_allclose(quat_log(q), r, rtol=1e-12, atol=0)
    np.testing.assert_array_equal(quat_exp(np.zeros(3)), [1, 0, 0, 0])
    np.testing.assert_array_equal(quat_log(np.array([1.0, 0, 0, 0])), [0, 0, 0])


@pytest.mark.parametrize("eps", [1e-13, 1e-300])
def test_exp_log_inverse_near_minus_identity(eps: float) -> None:
    q = -quat_exp(np.array([eps, 0.0, 0.0]))  # within eps of (-1, 0, 0, 0)
    np.testing.assert_allclose(quat_exp(quat_log(q)), q, atol=1e-12)


def test_log_exp_inverse_at_pi_minus_tiny() -> None:
    r = np.array([0.0, np.pi - 1e-13, 0.0])
    np.testing.assert_allclose(quat_log(quat_exp(r)), r, atol=1e-9)


# --- orientation error, angle, canonical form --------------------------------------------


@given(unit_quats, unit_quats)
def test_error_is_sign_invariant_shortest_and_exact(a: np.ndarray, b: np.ndarray) -> None:
    e = quat_error(a, b)
    for sa in (1, -1):
        for sb in (1, -1):
            e2 = quat_error(sa * a, sb * b)
            if np.linalg.norm(e) < np.pi - 1e-9:
                np.testing.assert_allclose(e2, e, atol=1e-15 * 8)
            else:  # a half turn: +pi n and -pi n are the same rotation, either is right
                assert same_rotation(quat_exp(0.5 * e2), quat_exp(0.5 * e), atol=1e-12)
    assert np.linalg.norm(e) <= np.pi + 1e-12
    # exp(e / 2) * b is a (same rotation up to sign).
    assert same_rotation(quat_mul(quat_exp(0.5 * e), b), a, atol=1e-12)
    # e is the rotation vector of a * conj(b), as scipy has it.
    ref = (_scipy(a) * _scipy(b).inv()).as_rotvec()
    if np.linalg.norm(ref) < np.pi - 1e-6:  # at exactly pi the sign is a convention
        np.testing.assert_allclose(e, ref, atol=1e-12)
    np.testing.assert_allclose(quat_error(a, a), 0.0, atol=1e-15)
    np.testing.assert_allclose(quat_error(a, -a), 0.0, atol=1e-15)


@given(unit_quats, unit_quats)
def test_angle_is_norm_of_error_symmetric_and_sign_invariant(a: np.ndarray, b: np.ndarray) -> None:
    ang = float(quat_angle(a, b))
    assert 0.0 <= ang <= np.pi
    assert ang == pytest.approx(float(np.linalg.norm(quat_error(a, b))), abs=1e-12)
    assert float(quat_angle(b, a)) == pytest.approx(ang, abs=1e-15 * 8)
    assert float(quat_angle(-a, b)) == pytest.approx(ang, abs=1e-15 * 8)


def test_angle_is_accurate_for_small_angles() -> None:
    rng = np.random.default_rng(0)
    q = random_quat_wxyz(rng, (200,))
    for delta in (2e-9, 2e-7):
        r = delta / 2 * np.array([1.0, 0.0, 0.0])
        q2 = quat_mul(quat_exp(r), q)
        np.testing.assert_allclose(quat_angle(q, q2), delta, rtol=1e-6)
    np.testing.assert_allclose(quat_angle(q, q), 0.0, atol=1e-12)


@given(unit_quats)
def test_canonical(q: np.ndarray) -> None:
    c = quat_canonical(q)
    assert c[0] >= 0
    assert same_rotation(c, q, atol=0.0)


# --- rotation matrices and rotation vectors vs scipy --------------------------------------


@given(unit_quats)
def test_matrix_from_quat_matches_scipy(q: np.ndarray) -> None:
    R = matrix_from_quat_wxyz(q)
    np.testing.assert_allclose(R, _scipy(q).as_matrix(), atol=1e-15 * 8)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-14)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-14)


@settings(max_examples=300)
@given(unit_quats)
def test_quat_from_matrix_round_trip_and_scipy(q: np.ndarray) -> None:
    R = matrix_from_quat_wxyz(q)
    back = quat_wxyz_from_matrix(R)
    assert back[0] >= 0.0
    assert same_rotation(back, q, atol=1e-14)
    ref = quat_wxyz_from_xyzw(Rotation.from_matrix(R).as_quat())
    assert same_rotation(back, ref, atol=1e-14)
    np.testing.assert_allclose(matrix_from_quat_wxyz(back), R, atol=1e-15 * 8)


@pytest.mark.parametrize(
    "R",
    [
        np.eye(3),
        np.diag([1.0, -1.0, -1.0]),  # half turns: trace -1, every Shepperd branch
        np.diag([-1.0, 1.0, -1.0]),
        np.diag([-1.0, -1.0, 1.0]),
        np.array([[0.0, 1, 0], [1, 0, 0], [0, 0, -1]]),
        np.array([[0.0, 0, 1], [1, 0, 0], [0, 1, 0]]),
    ],
)
def test_quat_from_special_matrices(R: np.ndarray) -> None:
    q = quat_wxyz_from_matrix(R)
    np.testing.assert_allclose(matrix_from_quat_wxyz(q), R, atol=1e-15)


@settings(max_examples=300)
@given(rotvecs)
def test_rotvec_round_trips_and_scipy(r: np.ndarray) -> None:
    q = quat_wxyz_from_rotvec(r)
    assert same_rotation(q, quat_wxyz_from_xyzw(Rotation.from_rotvec(r).as_quat()), atol=1e-14)
    np.testing.assert_allclose(rotvec_from_quat_wxyz(q), r, atol=1e-12)


@given(unit_quats)
def test_rotvec_from_quat_matches_scipy(q: np.ndarray) -> None:
    r = rotvec_from_quat_wxyz(q)
    assert np.linalg.norm(r) <= np.pi + 1e-12
    if np.linalg.norm(r) < np.pi - 1e-9:  # at a half turn, +pi n and -pi n are both right
        np.testing.assert_allclose(rotvec_from_quat_wxyz(-q), r, atol=1e-15 * 8)
    ref = _scipy(q).as_rotvec()
    if np.linalg.norm(ref) < np.pi - 1e-6:
        np.testing.assert_allclose(r, ref, atol=1e-12)
    assert same_rotation(quat_wxyz_from_rotvec(r), q, atol=1e-12)


@given(unit_vectors, st.floats(-10.0, 10.0))
def test_axis_angle_matches_scipy(axis: np.ndarray, angle: float) -> None:
    q = quat_wxyz_from_axis_angle(3.0 * axis, angle)
    ref = quat_wxyz_from_xyzw(Rotation.from_rotvec(axis * angle).as_quat())
    assert same_rotation(q, ref, atol=1e-13)


@given(hnp.arrays(np.float64, (3, 4), elements=st.floats(-1, 1)))
def test_xyzw_wxyz_reorder(q: np.ndarray) -> None:
    x = quat_xyzw_from_wxyz(q)
    np.testing.assert_array_equal(x[:, 3], q[:, 0])
    np.testing.assert_array_equal(x[:, :3], q[:, 1:])
    np.testing.assert_array_equal(quat_wxyz_from_xyzw(x), q)


# --- continuity, slerp, sampling, checks --------------------------------------------------


@settings(max_examples=100)
@given(st.integers(0, 2**32 - 1), st.integers(1, 40))
def test_make_continuous(seed: int, n: int) -> None:
    rng = np.random.default_rng(seed)
    # A smooth path with random sign flips.
    r = np.cumsum(rng.normal(scale=0.2, size=(n, 3)), axis=0)
    path = quat_exp(r)
    flipped = path * rng.choice([-1.0, 1.0], size=(n, 1))
    c = quat_make_continuous(flipped)
    np.testing.assert_array_equal(c[0], flipped[0])
    assert np.all(np.sum(c[1:] * c[:-1], axis=1) >= 0)
    assert np.all(np.all(c == flipped, axis=1) | np.all(c == -flipped, axis=1))
    np.testing.assert_array_equal(quat_make_continuous(c), c)
    # Along another axis of a batch, the same per sequence.
    batch = np.stack([flipped, -flipped], axis=0)
    cb = quat_make_continuous(batch, axis=1)
    np.testing.assert_array_equal(cb[0], c)
    np.testing.assert_array_equal(cb[1], -c)


@given(unit_quats, unit_quats, st.floats(0.0, 1.0))
def test_slerp_is_geodesic_at_constant_speed(a: np.ndarray, b: np.ndarray, u: float) -> None:
    total = np.linalg.norm(quat_error(b, a))
    s = quat_slerp(a, b, u)
    assert abs(np.linalg.norm(s) - 1.0) < 1e-14
    assert np.linalg.norm(quat_error(s, a)) == pytest.approx(u * total, abs=1e-12)
    assert np.linalg.norm(quat_error(b, s)) == pytest.approx((1 - u) * total, abs=1e-12)
    assert same_rotation(quat_slerp(a, b, 0.0), a, atol=1e-15)
    assert same_rotation(quat_slerp(a, b, 1.0), b, atol=1e-12)


def test_slerp_vectorised() -> None:
    rng = np.random.default_rng(1)
    a, b = random_quat_wxyz(rng, (2,))
    u = np.linspace(0, 1, 5)
    s = quat_slerp(a, b, u)
    assert s.shape == (5, 4)
    np.testing.assert_allclose(s[2], quat_slerp(a, b, 0.5), atol=1e-16)


def test_random_quats_are_unit_and_uniform() -> None:
    rng = np.random.default_rng(0)
    q = random_quat_wxyz(rng, (20000,))
    assert q.shape == (20000, 4)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-15)
    # For the uniform (Haar) distribution on SO(3), E[R] = 0 and E[R_ij^2] = 1/3.
    R = matrix_from_quat_wxyz(q)
    assert np.abs(R.mean(axis=0)).max() < 0.02
    np.testing.assert_allclose((R**2).mean(axis=0), 1 / 3, atol=0.01)
    # Reproducible with the same seed.
    np.testing.assert_array_equal(random_quat_wxyz(np.random.default_rng(0), (20000,)), q)


@given(unit_quats, st.floats(-0.999, 0.999))
def test_check_quat_renormalises_within_tolerance(q: np.ndarray, frac: float) -> None:
    scaled = q * (1.0 + frac * UNIT_NORM_TOLERANCE)
    out = check_quat_wxyz(scaled)
    assert abs(np.linalg.norm(out) - 1.0) < 1e-15
    np.testing.assert_allclose(out, q, atol=1e-15 * 4)
    np.testing.assert_array_equal(check_quat_wxyz(scaled, normalize=False), scaled)


@given(unit_quats, st.floats(1.01, 100.0), st.booleans())
def test_check_quat_refuses_beyond_tolerance(q: np.ndarray, factor: float, up: bool) -> None:
    off = factor * UNIT_NORM_TOLERANCE
    scaled = q * (1.0 + off if up else max(1.0 - off, 0.0))
    with pytest.raises(ValueError, match=r"must be a unit quaternion \(\|q\| within 0.001 of 1\)"):
        check_quat_wxyz(scaled)


def test_normalize() -> None:
    np.testing.assert_allclose(quat_normalize([2.0, 0, 0, 0]), [1, 0, 0, 0])
    assert quat_normalize(np.ones((3, 4))).shape == (3, 4)
