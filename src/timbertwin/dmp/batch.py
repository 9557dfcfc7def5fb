"""Rolling one skill out to many goals in one call (B goals, N samples).

The position system is linear and time-invariant, so a rollout is the sum of the
response to the start deviation ``p0 - g`` (the same scalar response for every
dimension and goal) and of the response to the forcing term; the forcing of goal b
is ``R_b f(s)`` (eq. 9) and its response is ``R_b`` times the response to ``f``.
Both responses are computed once. The orientation system is nonlinear and is
integrated for all goals together, with the same scheme as a single rollout.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from timbertwin.dmp import _checks
from timbertwin.dmp.integrate import kick_coefficients, rollout_position
from timbertwin.dmp.modulation import paper_rotations
from timbertwin.dmp.trajectory import CartesianTrajectoryBatch
from timbertwin.errors import ConfigurationError
from timbertwin.spatial import FloatArray, check_quat_wxyz, matrix_from_quat_wxyz, quat_mul

if TYPE_CHECKING:
    from timbertwin.dmp.cartesian import CartesianDMP


def modulation_batch(
    dmp: CartesianDMP, goals_position: FloatArray, goals_quat: FloatArray, method: str
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Starts and forcing rotations of :meth:`CartesianDMP.modulated` for B goals.

    Returns:
        ``p0`` (B, 3), ``q0`` (B, 4), ``R_p`` (B, 3, 3), ``R_q`` (B, 3, 3).
    """
    pos, ori = dmp.position, dmp.orientation
    g_conj = ori.goal * np.array([1.0, -1.0, -1.0, -1.0])
    q_t = quat_mul(goals_quat, g_conj)  # eq. 11
    q0 = quat_mul(q_t, ori.start)
    r = matrix_from_quat_wxyz(q_t)
    if method == "rigid":
        p0 = np.einsum("bij,j->bi", r, pos.start - pos.goal) + goals_position
        return p0, q0, r, r
    p0 = pos.start + (goals_position - pos.goal)  # p0 + p_T (eq. 10)
    r_p = np.empty_like(r)
    r_q = np.empty_like(r)
    for i in range(goals_position.shape[0]):
        r_p[i], r_q[i] = paper_rotations(
            pos.start, ori.start, pos.goal, ori.goal, p0[i], q0[i], goals_position[i], goals_quat[i]
        )
    return p0, q0, r_p, r_q


def _quaternion_batch(
    q0: FloatArray,
    goal: FloatArray,
    phi: FloatArray,
    *,
    dt: float,
    tau: float,
    alpha: float,
    beta: float,
) -> tuple[FloatArray, FloatArray]:
    """Kick-drift-kick orientation rollout from rest for B goals, on component arrays.

    Args:
        q0, goal: (B, 4); phi: (N, B, 3).

    Returns:
        ``quat_wxyz`` (B, N, 4), ``eta`` (B, N, 3).
    """
    n, nb = phi.shape[0], phi.shape[1]
    a, b = kick_coefficients(alpha, tau, dt)
    k = alpha * beta
    half = 0.5 * dt / tau
    qs = np.empty((n, 4, nb))
    etas = np.empty((n, 3, nb))
    ph = np.ascontiguousarray(np.moveaxis(phi, 2, 1))  # (N, 3, B)
    gw, gx, gy, gz = np.array(goal.T)
    qw, qx, qy, qz = np.array(q0.T)
    hx, hy, hz = np.zeros((3, nb))
    qs[0] = (qw, qx, qy, qz)
    etas[0] = 0.0

    def error(
        qw: FloatArray, qx: FloatArray, qy: FloatArray, qz: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        mw = gw * qw + gx * qx + gy * qy + gz * qz
        mx = -gw * qx + gx * qw - gy * qz + gz * qy
        my = -gw * qy + gx * qz + gy * qw - gz * qx
        mz = -gw * qz - gx * qy + gy * qx + gz * qw
        nv = np.sqrt(mx * mx + my * my + mz * mz)
        small = nv <= 1e-12
        sc = np.where(small, 2.0, 2.0 * np.arctan2(nv, mw) / np.where(small, 1.0, nv))
        return sc * mx, sc * my, sc * mz

    ex, ey, ez = error(qw, qx, qy, qz)
    for i in range(1, n):
        f0, f1 = ph[i - 1], ph[i]
        hx = a * hx + b * (k * ex + f0[0])
        hy = a * hy + b * (k * ey + f0[1])
        hz = a * hz + b * (k * ez + f0[2])
        rx, ry, rz = half * hx, half * hy, half * hz
        nr = np.sqrt(rx * rx + ry * ry + rz * rz)
        sn = np.sinc(nr / np.pi)
        dw, dx, dy, dz = np.cos(nr), sn * rx, sn * ry, sn * rz
        qw, qx, qy, qz = (
            dw * qw - dx * qx - dy * qy - dz * qz,
            dw * qx + dx * qw + dy * qz - dz * qy,
            dw * qy - dx * qz + dy * qw + dz * qx,
            dw * qz + dx * qy - dy * qx + dz * qw,
        )
        nq = 1.0 / np.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        qw, qx, qy, qz = qw * nq, qx * nq, qy * nq, qz * nq
        ex, ey, ez = error(qw, qx, qy, qz)
        hx = a * hx + b * (k * ex + f1[0])
        hy = a * hy + b * (k * ey + f1[1])
        hz = a * hz + b * (k * ez + f1[2])
        qs[i] = (qw, qx, qy, qz)
        etas[i] = (hx, hy, hz)
    return np.transpose(qs, (2, 0, 1)), np.transpose(etas, (2, 0, 1))


def rollout_batch(
    dmp: CartesianDMP,
    goals_position: ArrayLike,
    goals_quat_wxyz: ArrayLike,
    dt: float,
    method: str,
    *,
    tau: float | None,
    t_end: float | None,
) -> CartesianTrajectoryBatch:
    """See :meth:`CartesianDMP.rollout_batch`."""
    gp = np.asarray(goals_position, dtype=np.float64)
    gq = np.asarray(goals_quat_wxyz, dtype=np.float64)
    if gp.ndim != 2 or gp.shape[1] != 3 or gq.shape != (gp.shape[0], 4):
        raise ConfigurationError(
            "goals_position must have shape (B, 3) and goals_quat_wxyz (B, 4), "
            f"got {gp.shape} and {gq.shape}"
        )
    if not np.all(np.isfinite(gp)):
        raise ConfigurationError("goals_position must be finite")
    gq = check_quat_wxyz(gq, name="goals_quat_wxyz")
    if method not in ("rigid", "paper"):
        raise ConfigurationError(f"method must be one of ('rigid', 'paper'), got {method!r}")
    dt = _checks.positive(dt, "dt")
    tau = dmp.tau if tau is None else _checks.positive(tau, "tau")
    t_end = tau if t_end is None else _checks.positive(t_end, "t_end")
    p0, q0, r_p, r_q = modulation_batch(dmp, gp, gq, method)
    t = np.arange(_checks.n_steps(t_end, dt), dtype=np.float64) * dt
    feats = dmp.basis.features(dmp.canonical.phase(t, tau))
    pos, ori = dmp.position, dmp.orientation
    kw = {"dt": dt, "tau": tau, "alpha": pos.alpha, "beta": pos.beta}
    # Superposition (see the module docstring): unit start deviation + forcing response.
    h_p, h_z = rollout_position(np.ones(1), np.zeros(1), np.zeros(1), np.zeros((t.size, 1)), **kw)
    f_p = feats @ pos.weights
    y_p, y_z = rollout_position(np.zeros(3), np.zeros(3), np.zeros(3), f_p, **kw)
    d0 = p0 - gp  # (B, 3)
    p = gp[:, None, :] + h_p[None, :, :] * d0[:, None, :] + np.einsum("bij,nj->bni", r_p, y_p)
    v = (h_z[None, :, :] * d0[:, None, :] + np.einsum("bij,nj->bni", r_p, y_z)) / tau
    phi_q = np.einsum("bij,nj->nbi", r_q, feats @ ori.weights)
    q, eta = _quaternion_batch(q0, gq, phi_q, dt=dt, tau=tau, alpha=ori.alpha, beta=ori.beta)
    return CartesianTrajectoryBatch(t, p, q, v, eta / tau)
