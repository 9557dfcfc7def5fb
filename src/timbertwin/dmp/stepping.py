"""The step-wise API's kernel: one kick-drift-kick step on Python floats (see integrate.py).

Written out on scalars because a control loop calls it every cycle (2 ms on a UR):
one basis evaluation per step, no temporary numpy arrays beyond the forcing product.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from timbertwin.dmp.integrate import error_scalar, kick_coefficients
from timbertwin.dmp.state import CartesianDMPState
from timbertwin.errors import ConfigurationError

if TYPE_CHECKING:
    from timbertwin.dmp.cartesian import CartesianDMP


def step(
    dmp: CartesianDMP, state: CartesianDMPState, dt: float, coupling: ArrayLike | None
) -> CartesianDMPState:
    """Advance ``state`` in place by ``dt`` [s]; see :meth:`CartesianDMP.step`."""
    if not dt > 0.0:
        raise ConfigurationError(f"dt must be > 0, got {dt!r}")
    tau = state.tau
    t1 = state.t + dt
    s1 = math.exp(-dmp.canonical.alpha_s * t1 / tau)
    # Forcing at the end of the step (eqs. 6-8), rotated (eq. 9), in one product.
    buf = state.buffer
    np.subtract(s1, dmp.basis.centers, out=buf)
    np.multiply(buf, buf, out=buf)
    np.multiply(buf, dmp._neg_widths, out=buf)  # type: ignore[attr-defined]
    if t1 > tau:  # past the last centre: shift to avoid underflow (cancels in eq. 6)
        np.subtract(buf, buf[-1], out=buf)
    np.exp(buf, out=buf)
    num = (buf @ dmp._w_step).tolist()  # type: ignore[attr-defined]
    sc = s1 / num[6]
    f1 = [v * sc for v in num[:6]]
    f0 = state.forcing.tolist()
    if coupling is not None:
        c = coupling.tolist() if isinstance(coupling, np.ndarray) else list(coupling)  # type: ignore[arg-type]
        if len(c) != 6:
            raise ConfigurationError(f"coupling must have shape (6,), got length {len(c)}")
        u0 = [x + y for x, y in zip(f0, c, strict=True)]
        u1 = [x + y for x, y in zip(f1, c, strict=True)]
    else:
        u0, u1 = f0, f1
    # Position (eqs. 3-4, 9): kick, drift, kick.
    pos = dmp.position
    a, b = kick_coefficients(pos.alpha, tau, dt)
    k = pos.alpha * pos.beta
    cd = dt / tau
    p = state.position.tolist()
    z = state.z.tolist()
    g = state.goal_position.tolist()
    for i in range(3):
        zh = a * z[i] + b * (k * (g[i] - p[i]) + u0[i])
        p[i] += cd * zh
        z[i] = a * zh + b * (k * (g[i] - p[i]) + u1[i])
    # Orientation (eqs. 3-4, 9): kick, drift on the sphere, kick.
    ori = dmp.orientation
    a, b = kick_coefficients(ori.alpha, tau, dt)
    k = ori.alpha * ori.beta
    gw, gx, gy, gz = state.goal_quat_wxyz.tolist()
    qw, qx, qy, qz = state.quat_wxyz.tolist()
    hx, hy, hz = state.eta.tolist()
    ex, ey, ez = error_scalar(gw, gx, gy, gz, qw, qx, qy, qz)
    hx = a * hx + b * (k * ex + u0[3])
    hy = a * hy + b * (k * ey + u0[4])
    hz = a * hz + b * (k * ez + u0[5])
    half = 0.5 * cd
    rx, ry, rz = half * hx, half * hy, half * hz
    nr = math.sqrt(rx * rx + ry * ry + rz * rz)
    if nr > 1e-12:
        sn = math.sin(nr) / nr
        dw, dx, dy, dz = math.cos(nr), sn * rx, sn * ry, sn * rz
    else:
        dw, dx, dy, dz = 1.0, rx, ry, rz
    qw, qx, qy, qz = (
        dw * qw - dx * qx - dy * qy - dz * qz,
        dw * qx + dx * qw + dy * qz - dz * qy,
        dw * qy - dx * qz + dy * qw + dz * qx,
        dw * qz + dx * qy - dy * qx + dz * qw,
    )
    nq = 1.0 / math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    qw, qx, qy, qz = qw * nq, qx * nq, qy * nq, qz * nq
    ex, ey, ez = error_scalar(gw, gx, gy, gz, qw, qx, qy, qz)
    hx = a * hx + b * (k * ex + u1[3])
    hy = a * hy + b * (k * ey + u1[4])
    hz = a * hz + b * (k * ez + u1[5])
    state.position[:] = p
    state.z[:] = z
    state.quat_wxyz[:] = (qw, qx, qy, qz)
    state.eta[:] = (hx, hy, hz)
    state.forcing[:] = f1
    state.t = t1
    state.s = s1
    return state
