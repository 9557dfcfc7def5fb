"""Kinematics of the Universal Robots 6R arm from its standard DH table.

Every UR (UR3e ... UR16e) has the same structure: standard Denavit-Hartenberg
parameters ``a = (0, a2, a3, 0, 0, 0)``, ``d = (d1, 0, 0, d4, d5, d6)``,
``alpha = (pi/2, 0, 0, pi/2, -pi/2, 0)``, and no joint offsets, so the joint angles
are the DH angles. One link transform is (standard DH)::

    A_i(theta_i) = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i),   T_base_flange = A_1 ... A_6

The inverse kinematics is the closed form for this geometry (three parallel middle
axes, as derived e.g. by Hawkins 2013, "Analytic inverse kinematics for the Universal
Robots UR-5/UR-10 arms"), written here from the DH geometry:

1. wrist centre ``p_05 = p_06 - d6 z_6``; since ``p_05 . z_1 = d4`` with
   ``z_1 = (sin t1, -cos t1, 0)``: ``t1 = atan2(p_y, p_x) + pi/2 +- acos(d4 / r)``;
2. ``z_6 . z_1 = cos t5`` and ``p_06 . z_1 = d4 + d6 cos t5``: ``t5 = +- acos(...)``;
3. ``z_1`` in the flange frame is ``(s5 c6, -s5 s6, c5)``: ``t6 = atan2(-v_y/s5, v_x/s5)``
   (free when ``sin t5 = 0``, the wrist singularity: then ``t6`` is taken from ``q_near``);
4. the planar 3R chain of joints 2-4 in frame 1: two-link law of cosines for ``t3``,
   then ``t2``, and ``t4`` from the direction of ``x_4``.

The per-tick functions work on plain floats (``math``) because they run at 500 Hz
inside the simulation loop; the public checks are in :mod:`timbertwin.robot.ur10e`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from timbertwin.spatial import FloatArray

_TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class URGeometry:
    """The six non-zero DH lengths of a UR arm [m] (standard DH, see module docstring)."""

    d1: float
    a2: float
    a3: float
    d4: float
    d5: float
    d6: float

    @property
    def a(self) -> tuple[float, ...]:
        """DH ``a_i`` [m], 6 values."""
        return (0.0, self.a2, self.a3, 0.0, 0.0, 0.0)

    @property
    def d(self) -> tuple[float, ...]:
        """DH ``d_i`` [m], 6 values."""
        return (self.d1, 0.0, 0.0, self.d4, self.d5, self.d6)

    @property
    def alpha(self) -> tuple[float, ...]:
        """DH ``alpha_i`` [rad], 6 values."""
        h = math.pi / 2.0
        return (h, 0.0, 0.0, h, -h, 0.0)


def dh_matrix(theta: float, d: float, a: float, alpha: float) -> FloatArray:
    """``Rz(theta) Tz(d) Tx(a) Rx(alpha)`` as a 4x4 homogeneous matrix."""
    ct, st = math.cos(theta), math.sin(theta)
    ca, sa = math.cos(alpha), math.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0.0, sa, ca, d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def fk_frames(geom: URGeometry, q: FloatArray) -> list[FloatArray]:
    """All DH frames ``T_base_i`` for i = 0..6, each 4x4 (``T_base_0`` is the identity)."""
    T = np.eye(4)
    frames = [T]
    for i, (a, d, al) in enumerate(zip(geom.a, geom.d, geom.alpha, strict=True)):
        T = T @ dh_matrix(float(q[i]), d, a, al)
        frames.append(T)
    return frames


def fk_matrix(geom: URGeometry, q: FloatArray) -> FloatArray:
    """``T_base_flange`` (4x4) for joints ``q`` (6,) [rad]."""
    return fk_frames(geom, q)[-1]


def geometric_jacobian(
    geom: URGeometry, q: FloatArray, point_in_flange: FloatArray | None = None
) -> FloatArray:
    """Geometric Jacobian (6, 6): rows ``[v; omega]`` in the base frame [m/s, rad/s per rad/s].

    ``v`` is the velocity of the point ``point_in_flange`` (3,) [m] (default: the flange
    origin) rigidly attached to the flange; column i is ``[z_{i-1} x (p - o_{i-1}); z_{i-1}]``.
    """
    frames = fk_frames(geom, q)
    T6 = frames[-1]
    p = T6[:3, 3] if point_in_flange is None else T6[:3, :3] @ point_in_flange + T6[:3, 3]
    J = np.empty((6, 6))
    for i in range(6):
        z = frames[i][:3, 2]
        o = frames[i][:3, 3]
        J[:3, i] = np.cross(z, p - o)
        J[3:, i] = z
    return J


def _rows3(T: FloatArray | list[list[float]]) -> list[list[float]]:
    """The first three rows of a 4x4 matrix as Python floats (a nested list passes)."""
    rows: list[list[float]] = T.tolist() if isinstance(T, np.ndarray) else T
    return rows[:3]


def _clamp_unit(x: float, tol: float) -> float | None:
    """``x`` clamped to [-1, 1] if within ``tol`` of it, else None."""
    if x > 1.0:
        return 1.0 if x <= 1.0 + tol else None
    if x < -1.0:
        return -1.0 if x >= -1.0 - tol else None
    return x


def ik_all(
    geom: URGeometry,
    T: FloatArray | list[list[float]],
    q6_if_singular: float = 0.0,
    singular_eps: float = 1e-9,
    tol: float = 1e-9,
) -> list[list[float]]:
    """All closed-form solutions (up to 8) for ``T_base_flange`` ``T`` (4x4) [rad].

    Angles are not wrapped (each lies within about 2 pi of zero); no joint limits, no
    FK check (see :func:`wrap_near` and ``ur10e.inverse_kinematics``). An empty list
    means the pose is outside the workspace (wrist centre inside the shoulder cylinder,
    or too far for the elbow).
    """
    d1, a2, a3, d4, d5, d6 = geom.d1, geom.a2, geom.a3, geom.d4, geom.d5, geom.d6
    (x6x, y6x, z6x, px), (x6y, y6y, z6y, py), (x6z, y6z, z6z, pz) = _rows3(T)
    # 1. wrist centre p_05 and the base angle
    wx, wy, wz = px - d6 * z6x, py - d6 * z6y, pz - d6 * z6z
    r = math.hypot(wx, wy)
    if r < 1e-12:
        return []
    c = _clamp_unit(d4 / r, tol)
    if c is None:
        return []
    psi = math.atan2(wy, wx)
    phi = math.acos(c)
    out: list[list[float]] = []
    for t1 in (psi + phi + 0.5 * math.pi, psi - phi + 0.5 * math.pi):
        s1, c1 = math.sin(t1), math.cos(t1)
        # 2. wrist 2 from the flange's offset along z_1
        c5 = _clamp_unit((px * s1 - py * c1 - d4) / d6, tol)
        if c5 is None:
            continue
        a5 = math.acos(c5)
        for t5 in (a5, -a5):
            s5 = math.sin(t5)
            # 3. wrist 3 from z_1 seen in the flange frame
            vx = x6x * s1 - x6y * c1
            vy = y6x * s1 - y6y * c1
            t6 = q6_if_singular if abs(s5) < singular_eps else math.atan2(-vy / s5, vx / s5)
            s6, c6 = math.sin(t6), math.cos(t6)
            # frame 5 axes, frame 4 origin and x axis in the base frame
            x5x, x5y, x5z = c6 * x6x - s6 * y6x, c6 * x6y - s6 * y6y, c6 * x6z - s6 * y6z
            y5x, y5y, y5z = s6 * x6x + c6 * y6x, s6 * x6y + c6 * y6y, s6 * x6z + c6 * y6z
            p4x, p4y, p4z = wx + d5 * y5x, wy + d5 * y5y, wz + d5 * y5z
            x4x, x4y, x4z = c5 * x5x - s5 * z6x, c5 * x5y - s5 * z6y, c5 * x5z - s5 * z6z
            # 4. planar chain in frame 1: x1 = (c1, s1, 0), y1 = (0, 0, 1)
            u = c1 * p4x + s1 * p4y
            w = p4z - d1
            c3 = _clamp_unit((u * u + w * w - a2 * a2 - a3 * a3) / (2.0 * a2 * a3), tol)
            if c3 is None:
                continue
            a3ang = math.acos(c3)
            t234 = math.atan2(x4z, c1 * x4x + s1 * x4y)
            for t3 in (a3ang, -a3ang):
                s3 = math.sin(t3)
                t2 = math.atan2(w, u) - math.atan2(a3 * s3, a2 + a3 * c3)
                t4 = t234 - t2 - t3
                out.append([t1, t2, t3, t4, t5, t6])
    return out


def _wrap_pi(x: float) -> float:
    """``x`` wrapped to (-pi, pi]."""
    y = math.fmod(x + math.pi, _TWO_PI)
    if y <= 0.0:
        y += _TWO_PI
    return y - math.pi


def wrap_near(
    solution: list[float],
    q_near: FloatArray | list[float],
    lower: FloatArray | list[float],
    upper: FloatArray | list[float],
) -> list[float] | None:
    """Shift each angle by multiples of 2 pi to be nearest ``q_near`` inside [lower, upper].

    ``q_near``, ``lower`` and ``upper`` (6,) may be arrays or lists of floats (the same
    arithmetic; lists are faster). Returns None when some joint has no representative
    inside its limits.
    """
    qs = q_near.tolist() if isinstance(q_near, np.ndarray) else q_near
    lo = lower.tolist() if isinstance(lower, np.ndarray) else lower
    hi = upper.tolist() if isinstance(upper, np.ndarray) else upper
    out: list[float] = []
    for j, t in enumerate(solution):
        qn = float(qs[j])
        lo_j, hi_j = float(lo[j]), float(hi[j])
        a, b = lo_j - 1e-12, hi_j + 1e-12
        k = round((qn - t) / _TWO_PI)
        # the shifts k - 1, k, k + 1 in this order; a later one only if strictly nearer
        best = t + (k - 1) * _TWO_PI
        if not a <= best <= b:
            best = math.nan
        v = t + k * _TWO_PI
        if a <= v <= b and (best != best or abs(v - qn) < abs(best - qn)):
            best = v
        v = t + (k + 1) * _TWO_PI
        if a <= v <= b and (best != best or abs(v - qn) < abs(best - qn)):
            best = v
        if best != best:
            return None
        out.append(min(max(best, lo_j), hi_j))
    return out


def pose_error_frame12(f: tuple[float, ...], T_b: list[list[float]]) -> tuple[float, float]:
    """:func:`pose_error` of a 12-tuple frame ``f`` (:func:`flange_fast`) and the first
    three rows of a 4x4 matrix ``T_b`` (Python floats), on floats.

    The same quantities summed in another order: equal to :func:`pose_error` of the
    matrices to rounding (about 1e-15), not bit for bit.
    """
    (bxx, byx, bzx, bpx), (bxy, byy, bzy, bpy), (bxz, byz, bzz, bpz) = T_b[:3]
    dx, dy, dz = f[9] - bpx, f[10] - bpy, f[11] - bpz
    # R = R_a^T R_b: R_ij = (column i of R_a) . (column j of R_b)
    r_xx = f[0] * bxx + f[1] * bxy + f[2] * bxz
    r_yy = f[3] * byx + f[4] * byy + f[5] * byz
    r_zz = f[6] * bzx + f[7] * bzy + f[8] * bzz
    v0 = (f[6] * byx + f[7] * byy + f[8] * byz) - (f[3] * bzx + f[4] * bzy + f[5] * bzz)
    v1 = (f[0] * bzx + f[1] * bzy + f[2] * bzz) - (f[6] * bxx + f[7] * bxy + f[8] * bxz)
    v2 = (f[3] * bxx + f[4] * bxy + f[5] * bxz) - (f[0] * byx + f[1] * byy + f[2] * byz)
    c = 0.5 * (r_xx + r_yy + r_zz - 1.0)
    return math.sqrt(dx * dx + dy * dy + dz * dz), math.atan2(0.5 * math.hypot(v0, v1, v2), c)


def pose_error(T_a: FloatArray, T_b: FloatArray) -> tuple[float, float]:
    """``(|p_a - p_b| [m], rotation angle between R_a and R_b [rad])``."""
    dp = float(np.linalg.norm(T_a[:3, 3] - T_b[:3, 3]))
    R = T_a[:3, :3].T @ T_b[:3, :3]
    c = 0.5 * (float(np.trace(R)) - 1.0)
    s = 0.5 * float(np.linalg.norm([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]))
    return dp, math.atan2(s, c)


def rotation_error_vector(R_target: FloatArray, R_current: FloatArray) -> FloatArray:
    """Rotation vector (3,) [rad], base frame, that takes ``R_current`` to ``R_target``."""
    R = R_target @ R_current.T
    v = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    s = float(np.linalg.norm(v))
    c = 0.5 * (float(np.trace(R)) - 1.0)
    angle = math.atan2(s, c)
    if s < 1e-12:
        if c > 0.0:
            return v  # small angle: v is already the rotation vector
        # angle near pi: axis from the symmetric part
        M = 0.5 * (R + np.eye(3))
        k = int(np.argmax(np.diag(M)))
        axis = M[:, k] / math.sqrt(max(M[k, k], 1e-300))
        return np.asarray(axis * math.pi, dtype=np.float64)
    return np.asarray(v * (angle / s), dtype=np.float64)


def dls_step(
    geom: URGeometry,
    q: FloatArray,
    T_target: FloatArray,
    damping: float = 0.05,
    iterations: int = 1,
) -> FloatArray:
    """Damped least-squares IK iterations from ``q`` towards ``T_base_flange`` target.

    ``dq = J^T (J J^T + lambda^2 I)^-1 e`` with ``e = [p_t - p; rotvec(R_t R^T)]``
    (Wampler 1986; Nakamura & Hanafusa 1986). Smooth through singularities, where it
    trades tracking accuracy for bounded joint speed. Returns new joints (6,) [rad].
    """
    qn = np.array(q, dtype=np.float64)
    lam2 = damping * damping
    for _ in range(iterations):
        frames = fk_frames(geom, qn)
        T6 = frames[-1]
        e = np.empty(6)
        e[:3] = T_target[:3, 3] - T6[:3, 3]
        e[3:] = rotation_error_vector(T_target[:3, :3], T6[:3, :3])
        J = np.empty((6, 6))
        p = T6[:3, 3]
        for i in range(6):
            z = frames[i][:3, 2]
            J[:3, i] = np.cross(z, p - frames[i][:3, 3])
            J[3:, i] = z
        qn = qn + J.T @ np.linalg.solve(J @ J.T + lam2 * np.eye(6), e)
    return qn


# --- fast paths (plain floats) used at the control rate --------------------------------
def _frames_fast(geom: URGeometry, q: FloatArray | list[float]) -> list[tuple[float, ...]]:
    """DH frames 0..6 as 12-tuples ``(Xx, Xy, Xz, Yx, Yy, Yz, Zx, Zy, Zz, px, py, pz)``.

    Same product as :func:`fk_frames`, unrolled for the UR's alphas (0, ±pi/2).
    """
    X = (1.0, 0.0, 0.0)
    Y = (0.0, 1.0, 0.0)
    Z = (0.0, 0.0, 1.0)
    P = (0.0, 0.0, 0.0)
    out: list[tuple[float, ...]] = [(*X, *Y, *Z, *P)]
    a_s, d_s, al_s = geom.a, geom.d, geom.alpha
    for i in range(6):
        ct, st = math.cos(q[i]), math.sin(q[i])
        # columns of Rz(theta): X' = ct X + st Y, Y' = -st X + ct Y
        Xn = (ct * X[0] + st * Y[0], ct * X[1] + st * Y[1], ct * X[2] + st * Y[2])
        Yr = (-st * X[0] + ct * Y[0], -st * X[1] + ct * Y[1], -st * X[2] + ct * Y[2])
        a, d, al = a_s[i], d_s[i], al_s[i]
        P = (
            P[0] + d * Z[0] + a * Xn[0],
            P[1] + d * Z[1] + a * Xn[1],
            P[2] + d * Z[2] + a * Xn[2],
        )
        if al == 0.0:
            Yn, Zn = Yr, Z
        elif al > 0.0:  # Rx(+pi/2): Y' = Z, Z' = -Y
            Yn, Zn = Z, (-Yr[0], -Yr[1], -Yr[2])
        else:  # Rx(-pi/2): Y' = -Z, Z' = Y
            Yn, Zn = (-Z[0], -Z[1], -Z[2]), Yr
        X, Y, Z = Xn, Yn, Zn
        out.append((*X, *Y, *Z, *P))
    return out


def flange_fast(geom: URGeometry, q: FloatArray | list[float]) -> tuple[float, ...]:
    """``T_base_flange`` as a 12-tuple ``(Xx, Xy, Xz, Yx, Yy, Yz, Zx, Zy, Zz, px, py, pz)``.

    The product of :func:`_frames_fast` unrolled for the UR's alphas
    (pi/2, 0, 0, pi/2, -pi/2, 0): the same products in the same order, without the
    terms that multiply a zero DH length or a zero entry of the identity; the result
    equals :func:`_frames_fast`'s last frame exactly (up to the sign of a zero).
    """
    d1, a2, a3, d4, d5, d6 = geom.d1, geom.a2, geom.a3, geom.d4, geom.d5, geom.d6
    cos, sin = math.cos, math.sin
    # joint 1 (alpha pi/2, a 0, d d1) from the identity: X = (c, s, 0), Y = z0, Z = -Yr
    c, s = cos(q[0]), sin(q[0])
    Xx, Xy = c, s
    Zx, Zy = s, -c
    # joint 2 (alpha 0, a a2, d 0): Y was (0, 0, 1), X had no z
    c, s = cos(q[1]), sin(q[1])
    Xx, Xy, Xz, Yx, Yy, Yz = c * Xx, c * Xy, s, -s * Xx, -s * Xy, c
    Px, Py, Pz = a2 * Xx, a2 * Xy, d1 + a2 * Xz
    # joint 3 (alpha 0, a a3, d 0)
    c, s = cos(q[2]), sin(q[2])
    Xx, Xy, Xz, Yx, Yy, Yz = (
        c * Xx + s * Yx, c * Xy + s * Yy, c * Xz + s * Yz,
        -s * Xx + c * Yx, -s * Xy + c * Yy, -s * Xz + c * Yz,
    )  # fmt: skip
    Px, Py, Pz = Px + a3 * Xx, Py + a3 * Xy, Pz + a3 * Xz
    # joint 4 (alpha pi/2, a 0, d d4): Y' = Z, Z' = -Yr; Z was (Zx, Zy, 0)
    c, s = cos(q[3]), sin(q[3])
    Px, Py = Px + d4 * Zx, Py + d4 * Zy
    Xx, Xy, Xz, Yx, Yy, Yz, Zx, Zy, Zz = (
        c * Xx + s * Yx, c * Xy + s * Yy, c * Xz + s * Yz,
        Zx, Zy, 0.0,
        -(-s * Xx + c * Yx), -(-s * Xy + c * Yy), -(-s * Xz + c * Yz),
    )  # fmt: skip
    # joint 5 (alpha -pi/2, a 0, d d5): Y' = -Z, Z' = Yr
    c, s = cos(q[4]), sin(q[4])
    Px, Py, Pz = Px + d5 * Zx, Py + d5 * Zy, Pz + d5 * Zz
    Xx, Xy, Xz, Yx, Yy, Yz, Zx, Zy, Zz = (
        c * Xx + s * Yx, c * Xy + s * Yy, c * Xz + s * Yz,
        -Zx, -Zy, -Zz,
        -s * Xx + c * Yx, -s * Xy + c * Yy, -s * Xz + c * Yz,
    )  # fmt: skip
    # joint 6 (alpha 0, a 0, d d6)
    c, s = cos(q[5]), sin(q[5])
    Px, Py, Pz = Px + d6 * Zx, Py + d6 * Zy, Pz + d6 * Zz
    return (
        c * Xx + s * Yx, c * Xy + s * Yy, c * Xz + s * Yz,
        -s * Xx + c * Yx, -s * Xy + c * Yy, -s * Xz + c * Yz,
        Zx, Zy, Zz, Px, Py, Pz,
    )  # fmt: skip


def fk_fast(geom: URGeometry, q: FloatArray | list[float]) -> FloatArray:
    """``T_base_flange`` (4x4) like :func:`fk_matrix`, computed on floats (faster)."""
    return matrix_from_frame12(flange_fast(geom, q))


def matrix_from_frame12(f: tuple[float, ...]) -> FloatArray:
    """The 4x4 matrix of a 12-tuple frame ``(X, Y, Z, p)`` (columns, see :func:`flange_fast`)."""
    return np.array(
        (
            f[0], f[3], f[6], f[9],
            f[1], f[4], f[7], f[10],
            f[2], f[5], f[8], f[11],
            0.0, 0.0, 0.0, 1.0,
        )
    ).reshape(4, 4)  # fmt: skip


def fk_and_jacobian_fast(
    geom: URGeometry, q: FloatArray | list[float]
) -> tuple[FloatArray, FloatArray]:
    """``(T_base_flange (4x4), geometric Jacobian (6, 6) at the flange origin)``."""
    fr = _frames_fast(geom, q)
    f = fr[-1]
    px, py, pz = f[9], f[10], f[11]
    J = np.empty((6, 6))
    cols = []
    for i in range(6):
        g = fr[i]
        zx, zy, zz = g[6], g[7], g[8]
        rx, ry, rz = px - g[9], py - g[10], pz - g[11]
        cols.append((zy * rz - zz * ry, zz * rx - zx * rz, zx * ry - zy * rx, zx, zy, zz))
    J[:, :] = np.array(cols).T
    T = np.array(
        [
            [f[0], f[3], f[6], px],
            [f[1], f[4], f[7], py],
            [f[2], f[5], f[8], pz],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )
    return T, J


def dls_step_fast(
    geom: URGeometry,
    q: FloatArray,
    T_target: FloatArray,
    damping: float = 0.05,
) -> FloatArray:
    """One damped least-squares iteration (same maths as :func:`dls_step`), fast path."""
    T6, J = fk_and_jacobian_fast(geom, q)
    e = np.empty(6)
    e[:3] = T_target[:3, 3] - T6[:3, 3]
    e[3:] = rotation_error_vector(T_target[:3, :3], T6[:3, :3])
    A = J @ J.T
    A[np.diag_indices(6)] += damping * damping
    return np.asarray(q + J.T @ np.linalg.solve(A, e), dtype=np.float64)


def homogeneous_from_pq(position: FloatArray, quat_wxyz: FloatArray) -> FloatArray:
    """4x4 matrix from a position (3,) [m] and a unit quaternion (4,) wxyz (fast path)."""
    w, x, y, z = quat_wxyz.tolist() if isinstance(quat_wxyz, np.ndarray) else quat_wxyz
    px, py, pz = position.tolist() if isinstance(position, np.ndarray) else position
    return np.array(
        (
            1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y), px,
            2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x), py,
            2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y), pz,
            0.0, 0.0, 0.0, 1.0,
        )
    ).reshape(4, 4)  # fmt: skip


def quat_wxyz_from_rotation(R: FloatArray) -> FloatArray:
    """Unit quaternion wxyz (4,) of a rotation matrix (3x3) by Shepperd's method, w >= 0."""
    m00, m01, m02 = float(R[0, 0]), float(R[0, 1]), float(R[0, 2])
    m10, m11, m12 = float(R[1, 0]), float(R[1, 1]), float(R[1, 2])
    m20, m21, m22 = float(R[2, 0]), float(R[2, 1]), float(R[2, 2])
    tr = m00 + m11 + m22
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = (0.25 * s, (m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s)
    elif m00 > m11 and m00 > m22:
        s = 2.0 * math.sqrt(1.0 + m00 - m11 - m22)
        q = ((m21 - m12) / s, 0.25 * s, (m01 + m10) / s, (m02 + m20) / s)
    elif m11 > m22:
        s = 2.0 * math.sqrt(1.0 + m11 - m00 - m22)
        q = ((m02 - m20) / s, (m01 + m10) / s, 0.25 * s, (m12 + m21) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + m22 - m00 - m11)
        q = ((m10 - m01) / s, (m02 + m20) / s, (m12 + m21) / s, 0.25 * s)
    a = np.array(q)
    if a[0] < 0.0:
        a = -a
    return np.asarray(a / math.sqrt(float(a @ a)), dtype=np.float64)


def _nearest_angle(a: float, b: float, ref: float) -> float:
    """Of the angles ``a`` and ``b``, the one angularly nearest ``ref``, shifted next to it."""
    da = (a - ref + math.pi) % _TWO_PI - math.pi
    db = (b - ref + math.pi) % _TWO_PI - math.pi
    return ref + (da if abs(da) <= abs(db) else db)


def ik_near(
    geom: URGeometry, T: FloatArray | list[list[float]], seed: list[float], tol: float = 1e-9
) -> list[float] | None:
    """The closed-form solution on the branch of ``seed``: at each of the three binary
    choices (shoulder, wrist, elbow) the root nearest the seed's angle is taken.

    Same formulas as :func:`ik_all` but one branch (a fast path for a servo whose
    target moves little per tick); angles are shifted next to ``seed``. None when the
    pose is outside the workspace. No joint limits or FK check.
    """
    d1, a2, a3, d4, d5, d6 = geom.d1, geom.a2, geom.a3, geom.d4, geom.d5, geom.d6
    (x6x, y6x, z6x, px), (x6y, y6y, z6y, py), (x6z, y6z, z6z, pz) = _rows3(T)
    wx, wy, wz = px - d6 * z6x, py - d6 * z6y, pz - d6 * z6z
    r = math.hypot(wx, wy)
    if r < 1e-12:
        return None
    c = _clamp_unit(d4 / r, tol)
    if c is None:
        return None
    psi = math.atan2(wy, wx)
    phi = math.acos(c)
    t1 = _nearest_angle(psi + phi + 0.5 * math.pi, psi - phi + 0.5 * math.pi, seed[0])
    s1, c1 = math.sin(t1), math.cos(t1)
    c5 = _clamp_unit((px * s1 - py * c1 - d4) / d6, tol)
    if c5 is None:
        return None
    a5 = math.acos(c5)
    t5 = _nearest_angle(a5, -a5, seed[4])
    s5 = math.sin(t5)
    if abs(s5) < 1e-7:
        t6 = seed[5]
    else:
        vx = x6x * s1 - x6y * c1
        vy = y6x * s1 - y6y * c1
        t6 = math.atan2(-vy / s5, vx / s5)
    t6 = seed[5] + (t6 - seed[5] + math.pi) % _TWO_PI - math.pi
    s6, c6 = math.sin(t6), math.cos(t6)
    x5x, x5y, x5z = c6 * x6x - s6 * y6x, c6 * x6y - s6 * y6y, c6 * x6z - s6 * y6z
    y5x, y5y, y5z = s6 * x6x + c6 * y6x, s6 * x6y + c6 * y6y, s6 * x6z + c6 * y6z
    p4x, p4y, p4z = wx + d5 * y5x, wy + d5 * y5y, wz + d5 * y5z
    x4x, x4z = c5 * x5x - s5 * z6x, c5 * x5z - s5 * z6z
    x4y = c5 * x5y - s5 * z6y
    u = c1 * p4x + s1 * p4y
    w = p4z - d1
    c3 = _clamp_unit((u * u + w * w - a2 * a2 - a3 * a3) / (2.0 * a2 * a3), tol)
    if c3 is None:
        return None
    a3ang = math.acos(c3)
    t3 = _nearest_angle(a3ang, -a3ang, seed[2])
    s3 = math.sin(t3)
    c3v = math.cos(t3)
    t2 = math.atan2(w, u) - math.atan2(a3 * s3, a2 + a3 * c3v)
    t2 = seed[1] + (t2 - seed[1] + math.pi) % _TWO_PI - math.pi
    t234 = math.atan2(x4z, c1 * x4x + s1 * x4y)
    t4 = t234 - t2 - t3
    t4 = seed[3] + (t4 - seed[3] + math.pi) % _TWO_PI - math.pi
    return [t1, t2, t3, t4, t5, t6]
