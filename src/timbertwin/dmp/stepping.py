"""The step-wise API's kernel: one kick-drift-kick step on Python floats (see integrate.py).

Written out on scalars because a control loop calls it every cycle (2 ms on a UR):
one basis evaluation (two small numpy products), one read and one write of the state
vector, everything else on Python floats.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from timbertwin.dmp.integrate import error_scalar
from timbertwin.dmp.state import CartesianDMPState
from timbertwin.errors import ConfigurationError

if TYPE_CHECKING:
    from timbertwin.dmp.cartesian import CartesianDMP

_SMALL = 1e-12


def step(
    dmp: CartesianDMP, state: CartesianDMPState, dt: float, coupling: ArrayLike | None
) -> CartesianDMPState:
    """Advance ``state`` in place by ``dt`` [s]; see :meth:`CartesianDMP.step`."""
    if not dt > 0.0:
        raise ConfigurationError(f"dt must be > 0, got {dt!r}")
    alpha_p, k_p, alpha_q, k_q, alpha_s = dmp._step_constants
    tau = state.tau
    t1 = state.t + dt
    s1 = math.exp(-alpha_s * t1 / tau)
    # Forcing at the end of the step (eqs. 6-8), rotated (eq. 9): exponent, exp, product.
    # It depends on (t1, tau) only: a second state stepped to the same time (the
    # nominal one of an admittance) reuses the last result (the same numbers).
    f1: list[float]
    memo = dmp._forcing_memo[0]
    if memo is not None and memo[0] == t1 and memo[1] == tau:
        f1 = memo[2]
    else:
        buf = state.buffer
        np.dot((s1 * s1, s1, 1.0), dmp._exponent, out=buf)
        if t1 > tau:  # past the last centre: shift to avoid underflow (cancels in eq. 6)
            np.subtract(buf, buf[-1], out=buf)
        np.exp(buf, out=buf)
        num = np.dot(buf, dmp._w_step).tolist()  # = buf @ w_step, bit for bit, less overhead
        sc = s1 / num[6]
        f1 = [num[0] * sc, num[1] * sc, num[2] * sc, num[3] * sc, num[4] * sc, num[5] * sc]
        dmp._forcing_memo[0] = (t1, tau, f1)
    v = state.vector.tolist()
    px, py, pz, zx, zy, zz, qw, qx, qy, qz, hx, hy, hz, gpx, gpy, gpz, gw, gx, gy, gz = v[:20]
    f0 = v[20:26]
    if coupling is not None:
        c: list[float] = (
            coupling.tolist() if isinstance(coupling, np.ndarray) else list(coupling)  # type: ignore[arg-type]
        )
        if len(c) != 6:
            raise ConfigurationError(f"coupling must have shape (6,), got length {len(c)}")
        u0 = [f0[0] + c[0], f0[1] + c[1], f0[2] + c[2], f0[3] + c[3], f0[4] + c[4], f0[5] + c[5]]
        u1 = [f1[0] + c[0], f1[1] + c[1], f1[2] + c[2], f1[3] + c[3], f1[4] + c[4], f1[5] + c[5]]
    else:
        u0, u1 = f0, f1
    cd = dt / tau
    # Position (eqs. 3-4, 9): kick, drift, kick; a = exp(-alpha dt/(2 tau)), b = (1-a)/alpha.
    a = math.exp(-0.5 * alpha_p * cd)
    b = (1.0 - a) / alpha_p
    zx = a * zx + b * (k_p * (gpx - px) + u0[0])
    zy = a * zy + b * (k_p * (gpy - py) + u0[1])
    zz = a * zz + b * (k_p * (gpz - pz) + u0[2])
    px += cd * zx
    py += cd * zy
    pz += cd * zz
    zx = a * zx + b * (k_p * (gpx - px) + u1[0])
    zy = a * zy + b * (k_p * (gpy - py) + u1[1])
    zz = a * zz + b * (k_p * (gpz - pz) + u1[2])
    # Orientation (eqs. 3-4, 9): kick, drift on the sphere, kick.
    a = math.exp(-0.5 * alpha_q * cd)
    b = (1.0 - a) / alpha_q
    ex, ey, ez = error_scalar(gw, gx, gy, gz, qw, qx, qy, qz)
    hx = a * hx + b * (k_q * ex + u0[3])
    hy = a * hy + b * (k_q * ey + u0[4])
    hz = a * hz + b * (k_q * ez + u0[5])
    half = 0.5 * cd
    rx, ry, rz = half * hx, half * hy, half * hz
    nr = math.sqrt(rx * rx + ry * ry + rz * rz)
    if nr > _SMALL:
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
    hx = a * hx + b * (k_q * ex + u1[3])
    hy = a * hy + b * (k_q * ey + u1[4])
    hz = a * hz + b * (k_q * ez + u1[5])
    state.vector[:] = (
        px, py, pz, zx, zy, zz, qw, qx, qy, qz, hx, hy, hz,
        gpx, gpy, gpz, gw, gx, gy, gz, *f1,
    )  # fmt: skip
    state.t = t1
    state.s = s1
    return state
