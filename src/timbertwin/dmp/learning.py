"""Learning the forcing-term weights from a demonstration (eqs. 3, 6-8).

The target forcing term is eq. 3 solved for ``f`` on the demonstrated samples and the
weights are a ridge regression on the basis features, for all dimensions at once.
"""

from __future__ import annotations

import numpy as np

from timbertwin.dmp.canonical import CanonicalSystem, RadialBasis
from timbertwin.dmp.integrate import orientation_error
from timbertwin.spatial import FloatArray, quat_conj, quat_log, quat_mul


def fit_weights(features: FloatArray, f_target: FloatArray, regularization: float) -> FloatArray:
    """Ridge regression ``W = argmin |Phi W - F|^2 + lambda |W|^2``.

    Args:
        features: ``Phi``, shape (T, K) (:meth:`RadialBasis.features`).
        f_target: ``F``, shape (T, n).
        regularization: ``lambda >= 0``, relative to the mean diagonal of ``Phi^T Phi``.

    Returns:
        ``W``, shape (K, n).
    """
    gram = features.T @ features
    k = gram.shape[0]
    lam = regularization * float(np.trace(gram)) / k
    rhs = features.T @ f_target
    w: FloatArray = np.linalg.solve(gram + lam * np.eye(k), rhs)
    return w


def position_targets(
    t: FloatArray, y: FloatArray, tau: float, alpha: float, beta: float
) -> FloatArray:
    """Target forcing term of eq. 3, ``f = tau^2 ydd - alpha (beta (g - y) - tau yd)``.

    Velocities and accelerations are second-order finite differences on ``t``.

    Args:
        t: (T,) [s]; y: (T, n); tau [s]; alpha, beta: gains of eq. 3.

    Returns:
        (T, n).
    """
    yd = np.gradient(y, t, axis=0, edge_order=2)
    ydd = np.gradient(yd, t, axis=0, edge_order=2)
    f: FloatArray = tau * tau * ydd - alpha * (beta * (y[-1] - y) - tau * yd)
    return f


def angular_velocity(t: FloatArray, quat_wxyz: FloatArray) -> FloatArray:
    """World-frame angular velocity [rad/s] (T, 3) of a sign-continuous path (T, 4).

    On each interval ``omega_{i+1/2} = 2 log(q_{i+1} conj(q_i)) / dt_i`` (Ude et al. 2014); the
    value at a sample interpolates the two neighbouring intervals linearly in time
    (second order), and the end samples extrapolate linearly.
    """
    dt = np.diff(t)
    w_mid = 2.0 * quat_log(quat_mul(quat_wxyz[1:], quat_conj(quat_wxyz[:-1]))) / dt[:, None]
    t_mid = 0.5 * (t[1:] + t[:-1])
    out = np.empty((t.shape[0], 3))
    lam = ((t[1:-1] - t_mid[:-1]) / (t_mid[1:] - t_mid[:-1]))[:, None]
    out[1:-1] = (1.0 - lam) * w_mid[:-1] + lam * w_mid[1:]
    s0 = (w_mid[1] - w_mid[0]) / (t_mid[1] - t_mid[0])
    out[0] = w_mid[0] + (t[0] - t_mid[0]) * s0
    s1 = (w_mid[-1] - w_mid[-2]) / (t_mid[-1] - t_mid[-2])
    out[-1] = w_mid[-1] + (t[-1] - t_mid[-1]) * s1
    return out


def orientation_targets(
    t: FloatArray, quat_wxyz: FloatArray, tau: float, alpha: float, beta: float
) -> FloatArray:
    """Target forcing term of eq. 3 (orientation), ``f = tau^2 domega -
    alpha (beta 2 log(g conj(q)) - tau omega)``, shape (T, 3)."""
    omega = angular_velocity(t, quat_wxyz)
    omega_d = np.gradient(omega, t, axis=0, edge_order=2)
    err = orientation_error(quat_wxyz[-1], quat_wxyz)
    f: FloatArray = tau * tau * omega_d - alpha * (beta * err - tau * omega)
    return f


def demo_features(t: FloatArray, canonical: CanonicalSystem, basis: RadialBasis) -> FloatArray:
    """Basis features (T, K) at the demonstrated phases, with ``tau = t[-1] - t[0]``."""
    tau = float(t[-1] - t[0])
    return basis.features(canonical.phase(t - t[0], tau))
