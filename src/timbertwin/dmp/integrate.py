"""The integration scheme shared by rollouts, batch rollouts and the step-wise API.

Each transformation system (eqs. 3-4, 9) is split into two parts that are solved
exactly, and composed symmetrically (Strang splitting, "kick-drift-kick", second
order in ``dt``):

* kick (half a step, position and time fixed): ``tau dz = -alpha z + u`` with
  ``u = alpha beta (g - p) + phi`` is linear in ``z``:
  ``z <- a z + (1 - a) u / alpha`` with ``a = exp(-alpha dt / (2 tau))``; the same for
  ``eta`` with ``u = alpha beta 2 log(g * conj(q)) + phi``;
* drift (a full step, velocity fixed): ``p <- p + dt / tau z`` and, on the sphere,
  ``q <- exp(dt / (2 tau) eta) * q`` (Ude et al. 2014; docs/method.md).

``phi`` is the (rotated) forcing term plus the coupling, evaluated at the exactly
integrated phase ``s(t) = exp(-alpha_s t / tau)`` at both ends of the step. All
operations commute with a rigid change of frame, so the scheme keeps the exact
equivariance of the rigid modulation.

The position system is linear; its rollout is evaluated as a linear recurrence with
``scipy.signal.lfilter`` (no Python loop). The orientation loop runs on Python floats.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.signal import lfilter

from timbertwin.spatial import FloatArray, quat_log, quat_mul

_SMALL = 1e-12


def kick_coefficients(alpha: float, tau: float, dt: float) -> tuple[float, float]:
    """``(a, b)`` of a half-step kick ``z <- a z + b u``: ``a = exp(-alpha dt/(2 tau))``."""
    a = math.exp(-alpha * dt / (2.0 * tau))
    return a, (1.0 - a) / alpha


def position_transition(
    alpha: float, beta: float, tau: float, dt: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """One kick-drift-kick step of eq. 3/4 (one dimension) as a linear map.

    With ``x = (p - g, z)``: ``x_{k+1} = M x_k + n0 phi_k + n1 phi_{k+1}``.

    Returns:
        ``M`` (2, 2), ``n0`` (2,), ``n1`` (2,).
    """
    a, b = kick_coefficients(alpha, tau, dt)
    c = dt / tau
    k = alpha * beta

    def step(d: float, z: float, f0: float, f1: float) -> tuple[float, float]:
        zh = a * z + b * (-k * d + f0)
        d1 = d + c * zh
        return d1, a * zh + b * (-k * d1 + f1)

    m = np.array([step(1.0, 0.0, 0.0, 0.0), step(0.0, 1.0, 0.0, 0.0)]).T
    n0 = np.array(step(0.0, 0.0, 1.0, 0.0))
    n1 = np.array(step(0.0, 0.0, 0.0, 1.0))
    return m, n0, n1


def rollout_position(
    p0: FloatArray,
    z0: FloatArray,
    goal: FloatArray,
    phi: FloatArray,
    *,
    dt: float,
    tau: float,
    alpha: float,
    beta: float,
) -> tuple[FloatArray, FloatArray]:
    """Kick-drift-kick rollout of the position system (eqs. 3-4, 9), vectorised.

    Args:
        p0: start position, shape (..., n) [m or the unit of the data].
        z0: start velocity state ``z = tau dp/dt``, shape (..., n).
        goal: attractor ``g``, shape (..., n).
        phi: forcing (+ coupling) at every sample, shape (N, ..., n).
        dt: step [s]; tau: time constant [s]; alpha, beta: gains of eq. 3.

    Returns:
        ``p`` and ``z``, each of shape (N, ..., n).
    """
    m, n0, n1 = position_transition(alpha, beta, tau, dt)
    n = phi.shape[0]
    x0 = np.stack([p0 - goal, z0])  # (2, ..., n)
    ex = (slice(None),) + (None,) * (phi.ndim - 1)
    out = np.empty((n, *x0.shape))
    out[0] = x0
    if n > 1:
        # w_k = n0 phi_k + n1 phi_{k+1}, k = 0..N-2.
        w = n0[ex][:, None] * phi[None, :-1] + n1[ex][:, None] * phi[None, 1:]
        w = np.moveaxis(w, 1, 0)  # (N-1, 2, ..., n)
        x1 = np.tensordot(m, x0, axes=1) + w[0]
        out[1] = x1
    if n > 2:
        # Cayley-Hamilton: x_{k+2} = tr(M) x_{k+1} - det(M) x_k + r_k with
        # r_k = w_{k+1} + (M - tr(M) I) w_k.
        tr = float(np.trace(m))
        det = float(np.linalg.det(m))
        mm = m - tr * np.eye(2)
        r = w[1:] + np.moveaxis(np.tensordot(mm, w[:-1], axes=([1], [1])), 0, 1)
        zi = np.stack([tr * x1 - det * x0, -det * x1])
        out[2:], _ = lfilter([1.0], [1.0, -tr, det], r, axis=0, zi=zi)
    return out[:, 0] + goal, out[:, 1]


def rollout_quaternion(
    q0: FloatArray,
    eta0: FloatArray,
    goal: FloatArray,
    phi: FloatArray,
    *,
    dt: float,
    tau: float,
    alpha: float,
    beta: float,
) -> tuple[FloatArray, FloatArray]:
    """Kick-drift-kick rollout of the orientation system (eqs. 3-4, 9), one start.

    Args:
        q0: start ``quat_wxyz`` (4,); eta0: start ``eta = tau omega`` (3,) [rad].
        goal: ``g_q`` (4,); phi: forcing (+ coupling) (N, 3).
        dt, tau, alpha, beta: as in :func:`rollout_position`.

    Returns:
        ``quat_wxyz`` (N, 4) and ``eta`` (N, 3).
    """
    n = phi.shape[0]
    a, b = kick_coefficients(alpha, tau, dt)
    k = alpha * beta
    half = 0.5 * dt / tau
    gw, gx, gy, gz = (float(v) for v in goal)
    qw, qx, qy, qz = (float(v) for v in q0)
    ex, ey, ez = error_scalar(gw, gx, gy, gz, qw, qx, qy, qz)
    hx, hy, hz = (float(v) for v in eta0)
    fl = phi.tolist()
    qs = [(qw, qx, qy, qz)]
    etas = [(hx, hy, hz)]
    sqrt, cos, sin, atan2 = math.sqrt, math.cos, math.sin, math.atan2
    f0 = fl[0]
    for i in range(1, n):
        f1 = fl[i]
        # Kick (half step) with the error and forcing at the start of the step.
        hx = a * hx + b * (k * ex + f0[0])
        hy = a * hy + b * (k * ey + f0[1])
        hz = a * hz + b * (k * ez + f0[2])
        # Drift on the sphere: q <- exp(dt/(2 tau) eta) * q.
        rx, ry, rz = half * hx, half * hy, half * hz
        nr = sqrt(rx * rx + ry * ry + rz * rz)
        if nr > _SMALL:
            sc = sin(nr) / nr
            dw, dx, dy, dz = cos(nr), sc * rx, sc * ry, sc * rz
        else:
            dw, dx, dy, dz = 1.0, rx, ry, rz
        qw, qx, qy, qz = (
            dw * qw - dx * qx - dy * qy - dz * qz,
            dw * qx + dx * qw + dy * qz - dz * qy,
            dw * qy - dx * qz + dy * qw + dz * qx,
            dw * qz + dx * qy - dy * qx + dz * qw,
        )
        nq = 1.0 / sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        qw, qx, qy, qz = qw * nq, qx * nq, qy * nq, qz * nq
        # Error at the end of the step: 2 log(g * conj(q)) (eq. 3).
        mw = gw * qw + gx * qx + gy * qy + gz * qz
        mx = -gw * qx + gx * qw - gy * qz + gz * qy
        my = -gw * qy + gx * qz + gy * qw - gz * qx
        mz = -gw * qz - gx * qy + gy * qx + gz * qw
        nv = sqrt(mx * mx + my * my + mz * mz)
        sc = 2.0 * atan2(nv, mw) / nv if nv > _SMALL else 2.0
        ex, ey, ez = sc * mx, sc * my, sc * mz
        # Kick (half step) with the error and forcing at the end of the step.
        hx = a * hx + b * (k * ex + f1[0])
        hy = a * hy + b * (k * ey + f1[1])
        hz = a * hz + b * (k * ez + f1[2])
        qs.append((qw, qx, qy, qz))
        etas.append((hx, hy, hz))
        f0 = f1
    return np.array(qs), np.array(etas)


def error_scalar(
    gw: float, gx: float, gy: float, gz: float, qw: float, qx: float, qy: float, qz: float
) -> tuple[float, float, float]:
    """``2 log(g * conj(q))`` on Python floats (no sign canonicalisation, Ude 2014)."""
    mw = gw * qw + gx * qx + gy * qy + gz * qz
    mx = -gw * qx + gx * qw - gy * qz + gz * qy
    my = -gw * qy + gx * qz + gy * qw - gz * qx
    mz = -gw * qz - gx * qy + gy * qx + gz * qw
    nv = math.sqrt(mx * mx + my * my + mz * mz)
    sc = 2.0 * math.atan2(nv, mw) / nv if nv > _SMALL else 2.0
    return sc * mx, sc * my, sc * mz


def orientation_error(goal: FloatArray, q: FloatArray) -> FloatArray:
    """``2 log(g * conj(q))`` vectorised, (..., 4), (..., 4) -> (..., 3) (no canonicalisation)."""
    gc = np.asarray(goal, dtype=np.float64)
    qc = np.array(q, dtype=np.float64)
    qc[..., 1:] *= -1.0
    return 2.0 * quat_log(quat_mul(gc, qc))
