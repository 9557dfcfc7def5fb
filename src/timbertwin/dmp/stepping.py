"""The step-wise API's kernel: one kick-drift-kick step on Python floats (see integrate.py).

Written out on scalars because a control loop calls it every cycle (2 ms on a UR):
one basis evaluation (two small numpy products), one read and one write of the state
vector, everything else on Python floats.

Package-internal: :class:`CartesianDMP` builds its :class:`StepKernel` once
(:attr:`CartesianDMP.step_kernel`) and :meth:`CartesianDMP.step` calls :func:`step`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from timbertwin.dmp.integrate import error_scalar
from timbertwin.dmp.state import CartesianDMPState
from timbertwin.errors import ConfigurationError
from timbertwin.spatial import FloatArray

if TYPE_CHECKING:
    from timbertwin.dmp.position import PositionDMP
    from timbertwin.dmp.quaternion import QuaternionDMP

__all__ = ["ForcingCache", "StepKernel", "step"]

_SMALL = 1e-12


class ForcingCache:
    """A one-entry cache of the rotated forcing at the end of a step, keyed by ``(t1, tau)``.

    The forcing of eqs. 6–9 depends on the time ``t1`` and the time constant ``tau``
    only, not on the state: a second state stepped to the same time on the same DMP
    (the nominal one of an admittance, run in lockstep with the executed one) reuses
    the last result, which is the same six numbers a fresh evaluation gives
    (``tests/test_robot_sim_fastpaths.py``,
    ``test_the_forcing_memo_gives_the_numbers_of_separate_dmps``). The key is compared
    exactly (``==``). This is the only mutable part of a :class:`CartesianDMP`; it is
    not part of its value. Like ``functools.lru_cache``: :meth:`cache_info`,
    :meth:`cache_clear`.
    """

    def __init__(self) -> None:
        self._entry: tuple[float, float, list[float]] | None = None
        self.hits = 0
        self.misses = 0

    def lookup(self, t1: float, tau: float) -> list[float] | None:
        """The forcing ``[f_p (3), f_q (3)]`` stored for exactly ``(t1, tau)``, else None."""
        e = self._entry
        if e is not None and e[0] == t1 and e[1] == tau:
            self.hits += 1
            return e[2]
        self.misses += 1
        return None

    def store(self, t1: float, tau: float, forcing: list[float]) -> None:
        """Remember ``forcing`` (6 floats) for ``(t1, tau)``, replacing the entry."""
        self._entry = (t1, tau, forcing)

    def cache_info(self) -> tuple[int, int]:
        """``(hits, misses)`` since construction or the last :meth:`cache_clear`."""
        return self.hits, self.misses

    def cache_clear(self) -> None:
        """Forget the entry and the counts."""
        self._entry = None
        self.hits = self.misses = 0


@dataclass(frozen=True, eq=False)
class StepKernel:
    """What :func:`step` needs of a :class:`CartesianDMP`, derived once from it.

    Attributes:
        w_step: (K, 7) the forcing weights of both systems rotated by ``R_p``, ``R_q``
            (eq. 9), ``[w_p R_p^T, w_q R_q^T, 1]``: the last column sums the basis
            (the normalisation of eq. 6), so one product gives the whole forcing.
        exponent: (3, K) the exponent of eq. 8 as one product,
            ``-h (s - c)^2 = [s^2, s, 1] @ exponent``.
        alpha_p, k_p: the position system's ``alpha_z`` and ``alpha_z beta_z`` (eq. 3).
        alpha_q, k_q: the same for the orientation system (eq. 3, on ``eta``).
        alpha_s: the canonical system's decay (eq. 5).
        forcing_cache: the :class:`ForcingCache` of this DMP's steps.
    """

    w_step: FloatArray
    exponent: FloatArray
    alpha_p: float
    k_p: float
    alpha_q: float
    k_q: float
    alpha_s: float
    forcing_cache: ForcingCache = field(default_factory=ForcingCache, repr=False)

    @classmethod
    def of(
        cls,
        position: PositionDMP,
        orientation: QuaternionDMP,
        R_p: FloatArray,
        R_q: FloatArray,
    ) -> StepKernel:
        """The kernel of the DMP with these learned systems and forcing rotations (3, 3)."""
        w = np.concatenate(
            [
                position.weights @ R_p.T,
                orientation.weights @ R_q.T,
                np.ones((position.weights.shape[0], 1)),
            ],
            axis=1,
        )
        c, h = position.rbf.centers, position.rbf.widths
        exponent = np.stack([-h, 2.0 * h * c, -h * c * c])
        for a in (w, exponent):
            a.setflags(write=False)
        return cls(
            w,
            exponent,
            position.alpha,
            position.alpha * position.beta,
            orientation.alpha,
            orientation.alpha * orientation.beta,
            position.canonical.alpha_s,
        )


def step(
    kernel: StepKernel, state: CartesianDMPState, dt: float, coupling: ArrayLike | None
) -> CartesianDMPState:
    """Advance ``state`` in place by ``dt`` [s]; see :meth:`CartesianDMP.step`."""
    if not dt > 0.0:
        raise ConfigurationError(f"dt must be > 0, got {dt!r}")
    alpha_p, k_p, alpha_q, k_q = kernel.alpha_p, kernel.k_p, kernel.alpha_q, kernel.k_q
    alpha_s = kernel.alpha_s
    tau = state.tau
    t1 = state.t + dt
    s1 = math.exp(-alpha_s * t1 / tau)
    # Forcing at the end of the step (eqs. 6-8), rotated (eq. 9): exponent, exp, product.
    # It depends on (t1, tau) only: see ForcingCache.
    cache = kernel.forcing_cache
    f1: list[float] | None = cache.lookup(t1, tau)
    if f1 is None:
        buf = state.buffer
        np.dot((s1 * s1, s1, 1.0), kernel.exponent, out=buf)
        if t1 > tau:  # past the last centre: shift to avoid underflow (cancels in eq. 6)
            np.subtract(buf, buf[-1], out=buf)
        np.exp(buf, out=buf)
        num = np.dot(buf, kernel.w_step).tolist()  # = buf @ w_step, bit for bit, less overhead
        sc = s1 / num[6]
        f1 = [num[0] * sc, num[1] * sc, num[2] * sc, num[3] * sc, num[4] * sc, num[5] * sc]
        cache.store(t1, tau, f1)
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
