"""Unit quaternions: Hamilton convention, scalar first (``quat_wxyz``).

Every function is vectorised over leading axes: a quaternion array has shape
``(..., 4)`` and a 3-vector array ``(..., 3)``; the leading axes broadcast.

The logarithmic and exponential maps follow Ude et al. (2014), "Orientation in
Cartesian space dynamic movement primitives", ICRA:

* ``quat_log(q) = arccos(w) * v / |v|`` for ``q = (w, v)`` (a 3-vector, half the
  rotation vector), ``quat_log(1) = 0``;
* ``quat_exp(r) = (cos|r|, sin|r| r / |r|)``, ``quat_exp(0) = 1``;
* the orientation error used by the DMP is ``2 log(q1 * conj(q2))``, the rotation
  vector that takes ``q2`` to ``q1`` (:func:`quat_error`).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from timbertwin.errors import ConfigurationError

FloatArray = NDArray[np.float64]

#: A quaternion whose norm differs from one by more than this is refused by
#: :func:`check_quat_wxyz` (``normalize=True`` renormalises anything closer).
UNIT_NORM_TOLERANCE = 1e-3

#: A quaternion whose norm is this close to one is unit to float precision and kept
#: as it is: renormalising it again could change its last bits, so that building a
#: :class:`~timbertwin.spatial.Pose` from a pose's own quaternion (a JSON round trip)
#: would not give it back exactly. ``q / |q|`` itself lands within 2 ulp of one.
UNIT_NORM_EXACT = 8.0 * 2.220446049250313e-16

_SMALL = 1e-12


def _as_array(x: ArrayLike, last: int, name: str) -> FloatArray:
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise ConfigurationError(f"{name} must be numeric, shape (..., {last}): {e}") from None
    if a.ndim == 0 or a.shape[-1] != last:
        raise ConfigurationError(f"{name} must have shape (..., {last}), got shape {np.shape(a)}")
    return a


def check_quat_wxyz(
    q: ArrayLike,
    *,
    name: str = "quat_wxyz",
    tolerance: float = UNIT_NORM_TOLERANCE,
    normalize: bool = True,
) -> FloatArray:
    """Convert to float64, check shape ``(..., 4)``, finiteness and unit norm.

    Args:
        q: quaternion(s), scalar first, shape ``(..., 4)``.
        name: name used in error messages.
        tolerance: largest accepted ``| |q| - 1 |``.
        normalize: return the renormalised quaternion (otherwise a float64 copy).

    Returns:
        The quaternion(s) as float64, shape ``(..., 4)``.

    Raises:
        ConfigurationError: wrong shape, non-finite values, or a norm off by more
            than ``tolerance``.
    """
    a = _as_array(q, 4, name)
    if not np.all(np.isfinite(a)):
        raise ConfigurationError(f"{name} contains non-finite values")
    norm = np.linalg.norm(a, axis=-1)
    bad = np.abs(norm - 1.0) > tolerance
    if np.any(bad):
        idx = np.argwhere(np.atleast_1d(bad))[0]
        worst = float(np.atleast_1d(norm)[tuple(idx)])
        raise ConfigurationError(
            f"{name} must be a unit quaternion (|q| within {tolerance:g} of 1); "
            f"got norm {worst:.6g} at index {tuple(int(i) for i in idx)}"
        )
    if normalize:
        return np.asarray(a / norm[..., None], dtype=np.float64)
    return a.copy()


def quat_identity(shape: tuple[int, ...] = ()) -> FloatArray:
    """The identity rotation ``(1, 0, 0, 0)``, broadcast to ``shape + (4,)``."""
    q = np.zeros((*shape, 4))
    q[..., 0] = 1.0
    return q


def quat_mul(q1: ArrayLike, q2: ArrayLike) -> FloatArray:
    """Hamilton product ``q1 * q2`` (apply ``q2`` first, then ``q1``). Shapes ``(..., 4)``."""
    a = _as_array(q1, 4, "q1")
    b = _as_array(q2, 4, "q2")
    if a.ndim == 1 and b.ndim == 1:  # scalar fast path (control loops)
        w1, x1, y1, z1 = a.tolist()
        w2, x2, y2, z2 = b.tolist()
        return np.array(
            [
                w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
                w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
            ]
        )
    w1, x1, y1, z1 = np.moveaxis(a, -1, 0)
    w2, x2, y2, z2 = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ],
        axis=-1,
    )


def quat_conj(q: ArrayLike) -> FloatArray:
    """Conjugate ``(w, -v)``; the inverse of a unit quaternion. Shape ``(..., 4)``."""
    a = _as_array(q, 4, "q")
    out = a.copy()
    out[..., 1:] *= -1.0
    return out


def quat_normalize(q: ArrayLike) -> FloatArray:
    """Scale to unit norm. Raises on a zero quaternion."""
    a = _as_array(q, 4, "q")
    n = np.linalg.norm(a, axis=-1, keepdims=True)
    if np.any(n < _SMALL):
        raise ConfigurationError("cannot normalise a zero quaternion")
    return np.asarray(a / n, dtype=np.float64)


def quat_log(q: ArrayLike) -> FloatArray:
    """Logarithmic map of a unit quaternion, ``(..., 4) -> (..., 3)`` (Ude 2014).

    ``log(q) = arccos(w) v / |v|``: half the rotation vector of ``q`` when ``w >= 0``.
    No sign canonicalisation is done here (``log(-q)`` differs from ``log(q)``);
    use :func:`quat_error` for the shortest rotation between two orientations.
    ``log(-1)`` has no defined axis: it is returned as ``(pi, 0, 0)``.
    """
    a = _as_array(q, 4, "q")
    if a.ndim == 1:  # scalar fast path (control loops), same arithmetic
        w0, x0, y0, z0 = a.tolist()
        n0 = math.hypot(x0, y0, z0)
        if n0 > 0.0:
            k = math.atan2(n0, w0) / n0
            return np.array([x0 * k, y0 * k, z0 * k])
        return np.array([math.pi, 0.0, 0.0]) if w0 < 0.0 else np.zeros(3)
    w = a[..., 0]
    v = a[..., 1:]
    nv = np.linalg.norm(v, axis=-1)
    theta = np.arctan2(nv, w)  # = arccos(w) for unit q, accurate near 0 and pi
    pos = nv > 0.0
    # theta / |v| -> 1 as |v| -> 0 with w > 0 (|v| = sin(theta) for a unit q)
    scale = np.where(pos, theta / np.where(pos, nv, 1.0), 1.0)
    out = v * scale[..., None]
    at_minus_one = ~pos & (w < 0.0)
    if np.any(at_minus_one):
        out = np.where(at_minus_one[..., None], np.array([np.pi, 0.0, 0.0]), out)
    return np.asarray(out, dtype=np.float64)


def quat_exp(r: ArrayLike) -> FloatArray:
    """Exponential map ``(..., 3) -> (..., 4)``: ``(cos|r|, sin|r| r/|r|)`` (Ude 2014)."""
    a = _as_array(r, 3, "r")
    n = np.linalg.norm(a, axis=-1)
    # sinc(n/pi) = sin(n)/n, smooth at 0.
    s = np.sinc(n / np.pi)
    return np.concatenate([np.cos(n)[..., None], a * s[..., None]], axis=-1)


def quat_canonical(q: ArrayLike) -> FloatArray:
    """The representative with ``w >= 0`` (of ``q`` and ``-q``)."""
    a = _as_array(q, 4, "q")
    return np.where(a[..., :1] < 0.0, -a, a)


def quat_error(q1: ArrayLike, q2: ArrayLike) -> FloatArray:
    """Rotation vector ``2 log(q1 * conj(q2))`` of the shortest rotation from q2 to q1.

    The sign of the product is chosen with ``w >= 0`` so that ``q`` and ``-q`` give
    the same error and ``|error| <= pi``. Shapes ``(..., 4), (..., 4) -> (..., 3)``.
    """
    return 2.0 * quat_log(quat_canonical(quat_mul(q1, quat_conj(q2))))


def quat_angle(q1: ArrayLike, q2: ArrayLike) -> FloatArray:
    """Angle in [rad], in ``[0, pi]``, of the rotation between two orientations.

    Two unit quaternions an arc ``phi`` apart on the sphere satisfy
    ``|a - b| = 2 sin(phi/2)`` and ``|a + b| = 2 cos(phi/2)``; with ``b`` sign-aligned to
    ``a`` the rotation angle is ``2 phi = 4 atan2(|a - b|, |a + b|)``. Unlike
    ``2 arccos(|a . b|)`` this keeps full precision near zero, and it is exactly
    symmetric in its arguments.
    """
    a = quat_normalize(q1)
    b = quat_normalize(q2)
    a, b = np.broadcast_arrays(a, b)
    sign = np.where(np.sum(a * b, axis=-1, keepdims=True) < 0.0, -1.0, 1.0)
    b = b * sign
    return np.asarray(
        4.0 * np.arctan2(np.linalg.norm(a - b, axis=-1), np.linalg.norm(a + b, axis=-1)),
        dtype=np.float64,
    )


def quat_rotate(q: ArrayLike, v: ArrayLike) -> FloatArray:
    """Rotate vector(s) ``v`` (..., 3) by unit quaternion(s) ``q`` (..., 4)."""
    a = _as_array(q, 4, "q")
    b = _as_array(v, 3, "v")
    if a.ndim == 1 and b.ndim == 1:  # scalar fast path (poses), the same operations
        w0, x, y, z = a.tolist()
        b0, b1, b2 = b.tolist()
        t0 = 2.0 * (y * b2 - z * b1)
        t1 = 2.0 * (z * b0 - x * b2)
        t2 = 2.0 * (x * b1 - y * b0)
        return np.array(
            [
                b0 + w0 * t0 + (y * t2 - z * t1),
                b1 + w0 * t1 + (z * t0 - x * t2),
                b2 + w0 * t2 + (x * t1 - y * t0),
            ]
        )
    w = a[..., :1]
    u = a[..., 1:]
    t = 2.0 * np.cross(u, b)
    return np.asarray(b + w * t + np.cross(u, t), dtype=np.float64)


def quat_make_continuous(q: ArrayLike, axis: int = 0) -> FloatArray:
    """Flip signs along ``axis`` so that consecutive quaternions have ``q_i . q_{i+1} >= 0``.

    A trajectory recorded from a controller may jump between ``q`` and ``-q``
    (the same rotation); the DMP needs a continuous path on the sphere.
    """
    a = _as_array(q, 4, "q")
    a = np.moveaxis(a, axis, 0).copy()
    if a.shape[0] < 2:
        return np.moveaxis(a, 0, axis)
    dots = np.sum(a[1:] * a[:-1], axis=-1)
    flips = np.cumsum(dots < 0.0, axis=0) % 2
    sign = np.ones(a.shape[:-1])
    sign[1:] = np.where(flips == 1, -1.0, 1.0)
    a = a * sign[..., None]
    return np.moveaxis(a, 0, axis)


def quat_slerp(q1: ArrayLike, q2: ArrayLike, u: ArrayLike) -> FloatArray:
    """Spherical interpolation ``exp(u/2 * quat_error(q2, q1)) * q1``; ``u`` in [0, 1]."""
    a = quat_normalize(q1)
    uu = np.asarray(u, dtype=np.float64)[..., None]
    return quat_mul(quat_exp(0.5 * uu * quat_error(q2, a)), a)


# --- conversions ---------------------------------------------------------------


def quat_xyzw_from_wxyz(q: ArrayLike) -> FloatArray:
    """Reorder scalar-first (MuJoCo, timbertwin) to scalar-last (scipy, ROS)."""
    a = _as_array(q, 4, "quat_wxyz")
    return np.asarray(np.roll(a, -1, axis=-1), dtype=np.float64)


def quat_wxyz_from_xyzw(q: ArrayLike) -> FloatArray:
    """Reorder scalar-last (scipy, ROS) to scalar-first (MuJoCo, timbertwin)."""
    a = _as_array(q, 4, "quat_xyzw")
    return np.asarray(np.roll(a, 1, axis=-1), dtype=np.float64)


def rotvec_from_quat_wxyz(q: ArrayLike) -> FloatArray:
    """Axis-angle vector (UR's pose format, angle in [rad] ``<= pi``) from ``quat_wxyz``."""
    return 2.0 * quat_log(quat_canonical(quat_normalize(q)))


def quat_wxyz_from_rotvec(r: ArrayLike) -> FloatArray:
    """``quat_wxyz`` from an axis-angle vector (UR's pose format), ``(..., 3) -> (..., 4)``."""
    return quat_exp(0.5 * _as_array(r, 3, "rotvec"))


def matrix_from_quat_wxyz(q: ArrayLike) -> FloatArray:
    """Rotation matrix ``(..., 3, 3)`` from ``quat_wxyz`` ``(..., 4)`` (normalised first)."""
    a = _as_array(q, 4, "q")
    if a.ndim == 1:  # scalar fast path (poses), the same operations in the same order
        w, x, y, z = a.tolist()
        n = math.sqrt(w * w + x * x + y * y + z * z)
        if n < _SMALL:
            raise ConfigurationError("cannot normalise a zero quaternion")
        w, x, y, z = w / n, x / n, y / n, z / n
        return np.array(
            [
                [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
            ]
        )
    a = quat_normalize(a)
    w, x, y, z = np.moveaxis(a, -1, 0)
    m = np.empty((*a.shape[:-1], 3, 3))
    m[..., 0, 0] = 1 - 2 * (y * y + z * z)
    m[..., 0, 1] = 2 * (x * y - w * z)
    m[..., 0, 2] = 2 * (x * z + w * y)
    m[..., 1, 0] = 2 * (x * y + w * z)
    m[..., 1, 1] = 1 - 2 * (x * x + z * z)
    m[..., 1, 2] = 2 * (y * z - w * x)
    m[..., 2, 0] = 2 * (x * z - w * y)
    m[..., 2, 1] = 2 * (y * z + w * x)
    m[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return m


def quat_wxyz_from_matrix(m: ArrayLike) -> FloatArray:
    """``quat_wxyz`` with ``w >= 0`` from rotation matrix(es) ``(..., 3, 3)``.

    Raises:
        ConfigurationError: the matrix is not a rotation (orthonormal, det +1) to 1e-6.
    """
    try:
        a = np.asarray(m, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise ConfigurationError(f"rotation matrix must be numeric: {e}") from None
    if a.ndim < 2 or a.shape[-2:] != (3, 3):
        raise ConfigurationError(f"rotation matrix must have shape (..., 3, 3), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ConfigurationError("rotation matrix contains non-finite values")
    eye = np.eye(3)
    orth = np.abs(np.swapaxes(a, -1, -2) @ a - eye).max(axis=(-1, -2))
    det = np.linalg.det(a)
    if np.any(orth > 1e-6) or np.any(det < 0):
        raise ConfigurationError(
            "matrix is not a rotation: R^T R must equal I to 1e-6 and det(R) = +1 "
            f"(got max |R^T R - I| = {float(np.max(orth)):.3g}, det = {float(np.min(det)):.3g})"
        )
    # Shepperd's method, choosing the largest diagonal term for stability.
    m00, m11, m22 = a[..., 0, 0], a[..., 1, 1], a[..., 2, 2]
    tr = m00 + m11 + m22
    cand = np.stack([tr, m00, m11, m22], axis=-1)
    k = np.argmax(cand, axis=-1)
    q = np.empty((*a.shape[:-2], 4))
    t0 = np.sqrt(np.maximum(1.0 + tr, 0.0)) * 2
    t1 = np.sqrt(np.maximum(1.0 + m00 - m11 - m22, 0.0)) * 2
    t2 = np.sqrt(np.maximum(1.0 - m00 + m11 - m22, 0.0)) * 2
    t3 = np.sqrt(np.maximum(1.0 - m00 - m11 + m22, 0.0)) * 2
    with np.errstate(invalid="ignore", divide="ignore"):
        q0 = np.stack(
            [
                0.25 * t0,
                (a[..., 2, 1] - a[..., 1, 2]) / t0,
                (a[..., 0, 2] - a[..., 2, 0]) / t0,
                (a[..., 1, 0] - a[..., 0, 1]) / t0,
            ],
            axis=-1,
        )
        q1 = np.stack(
            [
                (a[..., 2, 1] - a[..., 1, 2]) / t1,
                0.25 * t1,
                (a[..., 0, 1] + a[..., 1, 0]) / t1,
                (a[..., 0, 2] + a[..., 2, 0]) / t1,
            ],
            axis=-1,
        )
        q2 = np.stack(
            [
                (a[..., 0, 2] - a[..., 2, 0]) / t2,
                (a[..., 0, 1] + a[..., 1, 0]) / t2,
                0.25 * t2,
                (a[..., 1, 2] + a[..., 2, 1]) / t2,
            ],
            axis=-1,
        )
        q3 = np.stack(
            [
                (a[..., 1, 0] - a[..., 0, 1]) / t3,
                (a[..., 0, 2] + a[..., 2, 0]) / t3,
                (a[..., 1, 2] + a[..., 2, 1]) / t3,
                0.25 * t3,
            ],
            axis=-1,
        )
    choices = np.stack([q0, q1, q2, q3], axis=0)
    q = np.take_along_axis(choices, k[None, ..., None], axis=0)[0]
    return quat_canonical(quat_normalize(q))


def random_quat_wxyz(rng: np.random.Generator, shape: tuple[int, ...] = ()) -> FloatArray:
    """Uniformly distributed unit quaternions (Shoemake 1992), ``shape + (4,)``."""
    u1, u2, u3 = rng.random((3, *shape))
    a = np.sqrt(1 - u1)
    b = np.sqrt(u1)
    return np.stack(
        [
            a * np.sin(2 * np.pi * u2),
            a * np.cos(2 * np.pi * u2),
            b * np.sin(2 * np.pi * u3),
            b * np.cos(2 * np.pi * u3),
        ],
        axis=-1,
    )


def quat_wxyz_from_axis_angle(axis: ArrayLike, angle: ArrayLike) -> FloatArray:
    """``quat_wxyz`` of a rotation by ``angle`` [rad] about ``axis`` (normalised here)."""
    ax = _as_array(axis, 3, "axis")
    n = np.linalg.norm(ax, axis=-1, keepdims=True)
    if np.any(n < _SMALL):
        raise ConfigurationError("rotation axis must be non-zero")
    ang = np.asarray(angle, dtype=np.float64)[..., None]
    return quat_exp(0.5 * ang * ax / n)
