"""Property tests of Pose: composition and inverse vs 4x4 matrices, frames, UR vectors, dicts."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from scipy.spatial.transform import Rotation

from support.strategies import positions, rotvecs, same_rotation, unit_quats
from timbertwin.spatial import Pose, quat_angle, quat_wxyz_from_xyzw, random_quat_wxyz

poses = st.builds(Pose, positions, unit_quats)

points = hnp.arrays(np.float64, (5, 3), elements=st.floats(-10.0, 10.0))


def _close(a: Pose, b: Pose, atol: float = 1e-12) -> None:
    np.testing.assert_allclose(a.position, b.position, atol=atol)
    assert same_rotation(a.quat_wxyz, b.quat_wxyz, atol=atol), (a, b)


@given(poses, poses)
def test_composition_matches_matrix_product(a: Pose, b: Pose) -> None:
    np.testing.assert_allclose((a @ b).as_matrix(), a.as_matrix() @ b.as_matrix(), atol=1e-13)


@given(poses, poses, poses)
def test_composition_is_associative(a: Pose, b: Pose, c: Pose) -> None:
    _close((a @ b) @ c, a @ (b @ c), atol=1e-13)


@given(poses)
def test_inverse_matches_matrix_inverse(a: Pose) -> None:
    np.testing.assert_allclose(a.inverse().as_matrix(), np.linalg.inv(a.as_matrix()), atol=1e-13)
    _close(a @ a.inverse(), Pose.identity(), atol=1e-14)
    _close(a.inverse() @ a, Pose.identity(), atol=1e-14)
    _close(a.inverse().inverse(), a, atol=1e-14)


@given(poses, poses)
def test_inverse_of_product(a: Pose, b: Pose) -> None:
    _close((a @ b).inverse(), b.inverse() @ a.inverse(), atol=1e-13)


@given(poses, points)
def test_transform_points_and_vectors_match_matrix(a: Pose, p: np.ndarray) -> None:
    M = a.as_matrix()
    hom = np.c_[p, np.ones(len(p))] @ M.T
    np.testing.assert_allclose(a.transform_points(p), hom[:, :3], atol=1e-12)
    np.testing.assert_allclose(a.rotate_vectors(p), p @ M[:3, :3].T, atol=1e-12)
    np.testing.assert_allclose(a.inverse().transform_points(a.transform_points(p)), p, atol=1e-12)


@given(poses)
def test_matrix_round_trip(a: Pose) -> None:
    M = a.as_matrix()
    np.testing.assert_array_equal(M[3], [0, 0, 0, 1])
    np.testing.assert_array_equal(M[:3, 3], a.position)
    np.testing.assert_allclose(M[:3, :3], a.rotation_matrix, atol=0)
    _close(Pose.from_matrix(M), a, atol=1e-14)
    _close(Pose.from_rotation_matrix(a.position, a.rotation_matrix), a, atol=1e-14)


@given(poses)
def test_frame_round_trip(a: Pose) -> None:
    origin, x, y = a.as_frame()
    np.testing.assert_array_equal(origin, a.position)
    np.testing.assert_allclose(x, a.rotation_matrix[:, 0], atol=0)
    np.testing.assert_allclose(y, a.rotation_matrix[:, 1], atol=0)
    _close(Pose.from_frame(origin, x, y), a, atol=1e-14)


@given(poses, st.floats(0.1, 10.0), st.floats(0.1, 10.0), st.floats(-5.0, 5.0))
def test_from_frame_orthonormalises_keeping_x(a: Pose, sx: float, sy: float, shear: float) -> None:
    origin, x, y = a.as_frame()
    b = Pose.from_frame(origin, sx * x, sy * y + shear * x)
    _close(b, a, atol=1e-12)


@given(positions, rotvecs)
def test_ur_round_trip_and_scipy(p: np.ndarray, r: np.ndarray) -> None:
    v = np.r_[p, r]
    a = Pose.from_ur(v)
    ref = quat_wxyz_from_xyzw(Rotation.from_rotvec(r).as_quat())
    assert same_rotation(a.quat_wxyz, ref, atol=1e-14)
    np.testing.assert_allclose(a.as_ur(), v, atol=1e-12)


@given(poses)
def test_as_ur_gives_shortest_rotation_vector(a: Pose) -> None:
    v = a.as_ur()
    assert v.shape == (6,)
    assert np.linalg.norm(v[3:]) <= np.pi + 1e-12
    _close(Pose.from_ur(v), a, atol=1e-12)


@given(poses)
def test_dict_round_trip_is_exact_and_json(a: Pose) -> None:
    d = json.loads(json.dumps(a.to_dict()))
    b = Pose.from_dict(d)
    np.testing.assert_array_equal(b.position, a.position)
    np.testing.assert_array_equal(b.quat_wxyz, a.quat_wxyz)


@given(poses, poses)
def test_distance_symmetric_and_sign_invariant(a: Pose, b: Pose) -> None:
    d, ang = a.distance(b)
    assert b.distance(a) == pytest.approx((d, ang), abs=1e-15)
    assert Pose(b.position, -b.quat_wxyz).distance(a) == pytest.approx((d, ang), abs=1e-15)
    assert d == pytest.approx(np.linalg.norm(a.position - b.position))
    assert 0.0 <= ang <= np.pi
    # Left-invariance of both: moving both poses by the same rigid transform.
    c = Pose((1.0, 2.0, 3.0), (0.5, 0.5, 0.5, 0.5))
    d2, ang2 = (c @ a).distance(c @ b)
    assert d2 == pytest.approx(d, abs=1e-12)
    assert ang2 == pytest.approx(ang, abs=1e-7)


def test_isclose_tolerances() -> None:
    a = Pose((0.1, 0.2, 0.3), (0.0, 1.0, 0.0, 0.0))
    assert a.isclose(Pose((0.1, 0.2, 0.3), (0.0, -1.0, 0.0, 0.0)))
    assert not a.isclose(Pose((0.1, 0.2, 0.3 + 1e-6), a.quat_wxyz))
    assert a.isclose(Pose((0.1, 0.2, 0.3 + 1e-6), a.quat_wxyz), atol_m=1e-5)


def test_pose_isclose_to_itself() -> None:
    rng = np.random.default_rng(0)
    q = random_quat_wxyz(rng, (1000,))
    not_close = [i for i in range(1000) if not Pose((0, 0, 0), q[i]).isclose(Pose((0, 0, 0), q[i]))]
    assert not_close == []
    assert float(quat_angle(q[0], q[0])) == 0.0


def test_pose_is_frozen_and_readonly() -> None:
    a = Pose((1.0, 2.0, 3.0))
    with pytest.raises(AttributeError):
        a.position = np.zeros(3)  # type: ignore[misc]
    with pytest.raises(ValueError, match="read-only"):
        a.position[0] = 0.0
    with pytest.raises(ValueError, match="read-only"):
        a.quat_wxyz[0] = 0.0
    src = np.array([1.0, 2.0, 3.0])
    b = Pose(src)
    src[0] = 9.0
    assert b.position[0] == 1.0


def test_pose_renormalises_and_repr() -> None:
    a = Pose((0, 0, 0), (1.0005, 0, 0, 0))
    np.testing.assert_array_equal(a.quat_wxyz, [1, 0, 0, 0])
    assert (
        repr(Pose((1, 2, 3), (0, -1, 0, 0))) == "Pose(position=[1, 2, 3], quat_wxyz=[0, -1, 0, 0])"
    )
    assert (
        repr(Pose((1, 2, 3), (-1, 0, 0, 0)))
        == "Pose(position=[1, 2, 3], quat_wxyz=[1, -0, -0, -0])"
    )


def test_matmul_with_non_pose() -> None:
    with pytest.raises(TypeError):
        Pose() @ "T_world_tcp"  # type: ignore[operator]


def test_renormalisation_is_idempotent() -> None:
    """A pose's own quaternion is kept bit for bit (JSON round trips stay exact)."""
    rng = np.random.default_rng(7)
    for q in rng.normal(size=(2000, 4)):
        a = Pose((0.0, 0.0, 0.0), q / np.linalg.norm(q) * (1.0 + 1e-9))
        b = Pose(a.position, a.quat_wxyz)
        np.testing.assert_array_equal(b.quat_wxyz, a.quat_wxyz)
    # the case hypothesis found: renormalising q / |q| again changed its last bits
    q = np.array([0.5044360594918749, 0.8634490499643331, 0.0, 0.0])
    a = Pose((0.0, 0.0, 0.0), q)
    np.testing.assert_array_equal(Pose.from_dict(a.to_dict()).quat_wxyz, a.quat_wxyz)
