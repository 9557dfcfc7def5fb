"""Every error message of timbertwin.spatial, one case each."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from timbertwin.errors import ConfigurationError, TimbertwinError
from timbertwin.spatial import (
    Pose,
    check_quat_wxyz,
    matrix_from_quat_wxyz,
    quat_angle,
    quat_canonical,
    quat_conj,
    quat_error,
    quat_exp,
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
    rotvec_from_quat_wxyz,
)

Q = np.array([1.0, 0.0, 0.0, 0.0])
V = np.array([1.0, 0.0, 0.0])

SHAPE_CASES: list[tuple[Callable[..., Any], tuple[Any, ...], str]] = [
    (quat_mul, (np.ones(3), Q), r"q1 must have shape \(\.\.\., 4\), got shape \(3,\)"),
    (quat_mul, (Q, np.ones((2, 5))), r"q2 must have shape \(\.\.\., 4\), got shape \(2, 5\)"),
    (quat_conj, (1.0,), r"q must have shape \(\.\.\., 4\), got shape \(\)"),
    (quat_log, (V,), r"q must have shape \(\.\.\., 4\), got shape \(3,\)"),
    (quat_exp, (Q,), r"r must have shape \(\.\.\., 3\), got shape \(4,\)"),
    (quat_canonical, (V,), r"q must have shape \(\.\.\., 4\)"),
    (quat_error, (V, Q), r"q1 must have shape \(\.\.\., 4\)"),
    (quat_rotate, (V, V), r"q must have shape \(\.\.\., 4\)"),
    (quat_rotate, (Q, Q), r"v must have shape \(\.\.\., 3\), got shape \(4,\)"),
    (quat_make_continuous, (np.ones((5, 3)),), r"q must have shape \(\.\.\., 4\)"),
    (quat_normalize, (V,), r"q must have shape \(\.\.\., 4\)"),
    (quat_xyzw_from_wxyz, (V,), r"quat_wxyz must have shape \(\.\.\., 4\)"),
    (quat_wxyz_from_xyzw, (V,), r"quat_xyzw must have shape \(\.\.\., 4\)"),
    (quat_wxyz_from_rotvec, (Q,), r"rotvec must have shape \(\.\.\., 3\)"),
    (rotvec_from_quat_wxyz, (V,), r"q must have shape \(\.\.\., 4\)"),
    (matrix_from_quat_wxyz, (V,), r"q must have shape \(\.\.\., 4\)"),
    (quat_wxyz_from_axis_angle, (Q, 1.0), r"axis must have shape \(\.\.\., 3\)"),
    (check_quat_wxyz, (V,), r"quat_wxyz must have shape \(\.\.\., 4\), got shape \(3,\)"),
    (
        quat_wxyz_from_matrix,
        (np.eye(4)[:3],),
        r"rotation matrix must have shape \(\.\.\., 3, 3\), got \(3, 4\)",
    ),
    (quat_wxyz_from_matrix, (np.ones(3),), r"rotation matrix must have shape \(\.\.\., 3, 3\)"),
]


@pytest.mark.parametrize(("fn", "args", "match"), SHAPE_CASES)
def test_wrong_shapes(fn: Callable[..., Any], args: tuple[Any, ...], match: str) -> None:
    with pytest.raises(ConfigurationError, match=match):
        fn(*args)


def test_errors_are_timbertwin_and_value_errors() -> None:
    with pytest.raises(TimbertwinError):
        quat_mul(V, Q)
    with pytest.raises(ValueError):
        quat_mul(V, Q)


# --- non-unit and zero quaternions ------------------------------------------------------


def test_check_quat_non_finite() -> None:
    with pytest.raises(ConfigurationError, match=r"^quat_wxyz contains non-finite values$"):
        check_quat_wxyz([np.nan, 0, 0, 1])
    with pytest.raises(ConfigurationError, match=r"^goal contains non-finite values$"):
        check_quat_wxyz(np.array([[1.0, 0, 0, 0], [np.inf, 0, 0, 0]]), name="goal")


def test_check_quat_non_unit_names_norm_and_index() -> None:
    q = np.tile(Q, (2, 3, 1))
    q[1, 2] *= 1.5
    with pytest.raises(
        ConfigurationError,
        match=r"^q0 must be a unit quaternion \(\|q\| within 0.001 of 1\); "
        r"got norm 1.5 at index \(1, 2\)$",
    ):
        check_quat_wxyz(q, name="q0")
    with pytest.raises(ConfigurationError, match=r"within 0.1 of 1\); got norm 0.5 at index \(0,"):
        check_quat_wxyz([0.5, 0, 0, 0], tolerance=0.1)
    np.testing.assert_array_equal(check_quat_wxyz([0.95, 0, 0, 0], tolerance=0.1), Q)


@pytest.mark.parametrize(
    "call",
    [
        lambda: quat_normalize(np.zeros(4)),
        lambda: quat_normalize(np.array([Q, np.zeros(4)])),
        lambda: matrix_from_quat_wxyz(np.zeros(4)),
        lambda: quat_angle(np.zeros(4), Q),
        lambda: quat_slerp(np.zeros(4), Q, 0.5),
        lambda: rotvec_from_quat_wxyz(np.zeros(4)),
    ],
)
def test_zero_quaternion(call: Callable[[], Any]) -> None:
    with pytest.raises(ConfigurationError, match=r"^cannot normalise a zero quaternion$"):
        call()


def test_zero_rotation_axis() -> None:
    with pytest.raises(ConfigurationError, match=r"^rotation axis must be non-zero$"):
        quat_wxyz_from_axis_angle([0.0, 0.0, 0.0], 1.0)


# --- non-rotation matrices --------------------------------------------------------------


@pytest.mark.parametrize(
    ("R", "detail"),
    [
        (2.0 * np.eye(3), r"max \|R\^T R - I\| = 3, det = 8"),
        (np.diag([1.0, 1.0, -1.0]), r"max \|R\^T R - I\| = 0, det = -1"),  # reflection
        (np.zeros((3, 3)), r"max \|R\^T R - I\| = 1, det = 0"),
        (np.eye(3) + 1e-5 * np.triu(np.ones((3, 3)), 1), r"max \|R\^T R - I\| = 1e-05"),
    ],
)
def test_non_rotation_matrix(R: np.ndarray, detail: str) -> None:
    with pytest.raises(
        ConfigurationError,
        match=r"^matrix is not a rotation: R\^T R must equal I to 1e-6 and det\(R\) = \+1 "
        rf"\(got {detail}",
    ):
        quat_wxyz_from_matrix(R)


def test_nearly_orthonormal_matrix_is_accepted() -> None:
    R = np.eye(3) + 1e-8 * np.triu(np.ones((3, 3)), 1)
    np.testing.assert_allclose(quat_wxyz_from_matrix(R), Q, atol=1e-8)


def test_non_finite_matrix_is_refused() -> None:
    with (
        np.errstate(invalid="ignore"),
        pytest.raises(ConfigurationError, match=r"non-finite|not a rotation"),
    ):
        quat_wxyz_from_matrix(np.full((3, 3), np.nan))


# --- Pose ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: Pose((0, 0)), r"^Pose.position must have shape \(3,\), got \(2,\)$"),
        (lambda: Pose(np.zeros((1, 3))), r"^Pose.position must have shape \(3,\), got \(1, 3\)$"),
        (lambda: Pose((0, np.nan, 0)), r"^Pose.position must be finite, got \[0.0, nan, 0.0\]$"),
        (
            lambda: Pose((0, 0, 0), (1, 0, 0)),
            r"^Pose.quat_wxyz must have shape \(4,\), got \(3,\)$",
        ),
        (
            lambda: Pose((0, 0, 0), (np.inf, 0, 0, 0)),
            r"^Pose.quat_wxyz contains non-finite values$",
        ),
        (
            lambda: Pose((0, 0, 0), (2, 0, 0, 0)),
            r"^Pose.quat_wxyz must be a unit quaternion \(\|q\| within 0.001 of 1\); got norm 2 ",
        ),
        (
            lambda: Pose.from_matrix(np.eye(3)),
            r"^homogeneous matrix must have shape \(4, 4\), got \(3, 3\)$",
        ),
        (
            lambda: Pose.from_matrix(np.eye(4) + _row(0.5)),
            r"^last row of a homogeneous matrix must be \[0 0 0 1\], got \[0.5",
        ),
        (lambda: Pose.from_matrix(np.diag([1.0, 1, -1, 1])), r"^matrix is not a rotation"),
        (lambda: Pose.from_rotation_matrix((0, 0, 0), 3 * np.eye(3)), r"^matrix is not a rotation"),
        (lambda: Pose.from_ur(np.zeros(7)), r"^UR pose vector must have shape \(6,\), got \(7,\)$"),
        (lambda: Pose.from_frame(V, V, (1, 0)), r"^frame axes must have shape \(3,\)$"),
        (lambda: Pose.from_frame(V, np.zeros(3), V), r"^frame x axis must be non-zero$"),
        (
            lambda: Pose.from_frame(V, (1, 2, 3), (-2, -4, -6)),
            r"^frame x and y axes must not be parallel$",
        ),
        (
            lambda: Pose.from_frame(V, (1, 0, 0), (1, 1e-12, 0)),
            r"^frame x and y axes must not be parallel$",
        ),
        (
            lambda: Pose.from_dict({"position": [0, 0, 0]}),
            r"^a pose dict needs keys 'position' \(3 floats\) and 'quat_wxyz' \(4 floats\): "
            r"'quat_wxyz'",
        ),
        (lambda: Pose.from_dict([1, 2]), r"^a pose dict needs keys"),  # type: ignore[arg-type]
        (lambda: Pose.from_dict({"position": [0, 0], "quat_wxyz": Q}), r"shape \(3,\), got \(2,\)"),
    ],
)
def test_pose_errors(call: Callable[[], Any], match: str) -> None:
    with pytest.raises(ConfigurationError, match=match):
        call()


def _row(v: float) -> np.ndarray:
    m = np.zeros((4, 4))
    m[3, 0] = v
    return m


def test_from_frame_parallel_test_is_scale_invariant() -> None:
    a = Pose.from_frame(V, (1, 0, 0), (0, 1, 0))
    b = Pose.from_frame(V, (1, 0, 0), (0, 1e-10, 0))
    assert a.isclose(b, atol_rad=1e-7)


@pytest.mark.parametrize(
    "call",
    [lambda: Pose(("a", "b", "c")), lambda: quat_mul("abcd", Q), lambda: quat_exp(["x"] * 3)],
)
def test_non_numeric_input_is_a_configuration_error(call: Callable[[], Any]) -> None:
    with pytest.raises(ConfigurationError):
        call()
