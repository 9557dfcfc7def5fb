"""Force adaptation: the PI coupling of eqs. 16-17 (docs/method.md, "Sign").

``F_c = K_pF (F_ext - F_d) + K_iF integral (F_ext - F_d) dt`` and the same for the
torque, where ``F_ext`` is :data:`wrench_ext` (what the environment exerts on the
tool, at the TCP, world frame) and ``F_d`` the desired wrench (zero, or the replayed
demonstration profile). With positive gains the coupling, added at the acceleration
level of eq. 9, makes the tool yield in the direction of ``wrench_ext``.

The measurement is low-pass filtered, a dead band removes sensor noise, the integral
is bounded (anti-windup) and the output saturated. Dead band, integral bound and
saturation act on the norm of the force and of the torque vector, so the coupling
commutes with a rotation of the world frame. All state lives in the
:class:`ForceCoupling` object; call :meth:`ForceCoupling.update` exactly once per
control cycle.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from timbertwin.dmp import _checks
from timbertwin.errors import ConfigurationError
from timbertwin.spatial import FloatArray


@dataclass(frozen=True, eq=False)
class DesiredWrench:
    """A desired wrench profile ``[F_d, M_d]`` over time (eqs. 16-17).

    Linear interpolation between samples, held constant before the first and after
    the last.

    Attributes:
        t: time [s] since the start of the run, (K,), strictly increasing, K >= 1.
        wrench: ``[fx, fy, fz, mx, my, mz]`` [N, N·m], world frame, (K, 6).
    """

    t: FloatArray
    wrench: FloatArray

    def __post_init__(self) -> None:
        t = np.array(self.t, dtype=np.float64)
        w = np.array(self.wrench, dtype=np.float64)
        if t.ndim != 1 or t.shape[0] < 1 or w.shape != (t.shape[0], 6):
            raise ConfigurationError(
                f"DesiredWrench needs t (K,) and wrench (K, 6), got {t.shape} and {w.shape}"
            )
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(w))):
            raise ConfigurationError("DesiredWrench t and wrench must be finite")
        if np.any(np.diff(t) <= 0.0):
            raise ConfigurationError("DesiredWrench t must be strictly increasing")
        t.setflags(write=False)
        w.setflags(write=False)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "wrench", w)
        object.__setattr__(self, "_t_list", t.tolist())
        object.__setattr__(self, "_w_list", w.tolist())

    def at(self, t: float) -> list[float]:
        """The desired wrench at time ``t`` [s] as 6 floats."""
        ts: list[float] = self._t_list  # type: ignore[attr-defined]
        ws: list[list[float]] = self._w_list  # type: ignore[attr-defined]
        i = bisect.bisect_right(ts, t)
        if i == 0:
            return ws[0]
        if i == len(ts):
            return ws[-1]
        t0, t1 = ts[i - 1], ts[i]
        u = (t - t0) / (t1 - t0)
        w0, w1 = ws[i - 1], ws[i]
        return [a + u * (b - a) for a, b in zip(w0, w1, strict=True)]


def _limit(v: list[float], limit: float) -> list[float]:
    """Scale the 3-vector ``v`` down to norm ``limit`` if it is longer."""
    n = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if n > limit:
        sc = limit / n
        return [v[0] * sc, v[1] * sc, v[2] * sc]
    return v


def _dead_band(v: list[float], band: float) -> list[float]:
    """Shrink the 3-vector ``v`` by ``band`` in norm (zero inside the band; continuous)."""
    if band <= 0.0:
        return v
    n = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if n <= band:
        return [0.0, 0.0, 0.0]
    sc = 1.0 - band / n
    return [v[0] * sc, v[1] * sc, v[2] * sc]


class ForceCoupling:
    """PI force/torque coupling of eqs. 16-17 that yields along ``wrench_ext``.

    Args:
        kp_force: ``K_pF`` [m/N] (the coupling has the units of ``tau dz``, eq. 9).
        ki_force: ``K_iF`` [m/(N·s)].
        kp_torque: ``K_pM`` [rad/(N·m)].
        ki_torque: ``K_iM`` [rad/(N·m·s)].
        cutoff_hz: first-order low-pass cut-off of the measurement [Hz]; ``None``: none.
        dead_band_force_n: force error norm [N] below which nothing happens.
        dead_band_torque_nm: torque error norm [N·m] below which nothing happens.
        integral_limit_force: bound of the force integral's norm [N·s].
        integral_limit_torque: bound of the torque integral's norm [N·m·s].
        max_force_term: saturation of the force term's norm [m].
        max_torque_term: saturation of the torque term's norm [rad].
        desired: desired wrench profile; ``None``: zero (pure compliance).

    Raises:
        ConfigurationError: a negative gain, band or limit, or a cut-off <= 0.
    """

    def __init__(
        self,
        *,
        kp_force: float = 0.0,
        ki_force: float = 0.0,
        kp_torque: float = 0.0,
        ki_torque: float = 0.0,
        cutoff_hz: float | None = None,
        dead_band_force_n: float = 0.0,
        dead_band_torque_nm: float = 0.0,
        integral_limit_force: float = math.inf,
        integral_limit_torque: float = math.inf,
        max_force_term: float = math.inf,
        max_torque_term: float = math.inf,
        desired: DesiredWrench | None = None,
    ) -> None:
        def nonneg(v: float, name: str) -> float:
            x = float(v)
            if math.isnan(x) or x < 0.0:
                raise ConfigurationError(f"{name} must be >= 0, got {v!r}")
            return x

        self.kp_force = _checks.non_negative(kp_force, "kp_force")
        self.ki_force = _checks.non_negative(ki_force, "ki_force")
        self.kp_torque = _checks.non_negative(kp_torque, "kp_torque")
        self.ki_torque = _checks.non_negative(ki_torque, "ki_torque")
        self.cutoff_hz = None if cutoff_hz is None else _checks.positive(cutoff_hz, "cutoff_hz")
        self.dead_band_force_n = _checks.non_negative(dead_band_force_n, "dead_band_force_n")
        self.dead_band_torque_nm = _checks.non_negative(dead_band_torque_nm, "dead_band_torque_nm")
        self.integral_limit_force = nonneg(integral_limit_force, "integral_limit_force")
        self.integral_limit_torque = nonneg(integral_limit_torque, "integral_limit_torque")
        self.max_force_term = nonneg(max_force_term, "max_force_term")
        self.max_torque_term = nonneg(max_torque_term, "max_torque_term")
        if desired is not None and not isinstance(desired, DesiredWrench):
            raise ConfigurationError(
                f"desired must be a DesiredWrench or None, got {type(desired).__name__}"
            )
        self.desired = desired
        self._alpha_dt = math.nan  # dt of the cached filter constant
        self._alpha = 0.0
        self.reset()

    def reset(self) -> None:
        """Forget the filter state, the integral and the clock (start of a run)."""
        self._filtered: list[float] | None = None
        self._int_f = [0.0, 0.0, 0.0]
        self._int_m = [0.0, 0.0, 0.0]
        self._time = 0.0

    @property
    def last_filtered(self) -> FloatArray:
        """The filtered ``wrench_ext`` of the last update [N, N·m], (6,) (zeros before)."""
        return np.array(self._filtered if self._filtered is not None else [0.0] * 6)

    @property
    def integral(self) -> FloatArray:
        """``integral (F_ext - F_d) dt`` after dead band and bound [N·s, N·m·s], (6,)."""
        return np.array(self._int_f + self._int_m)

    @property
    def time(self) -> float:
        """Time since :meth:`reset` [s] (the sum of the ``dt`` passed to :meth:`update`)."""
        return self._time

    def update(self, wrench_ext: ArrayLike, dt: float, t: float | None = None) -> FloatArray:
        """One control cycle: measurement in, coupling ``[F_c, M_c]`` (6,) out (eqs. 16-17).

        Args:
            wrench_ext: ``[fx, fy, fz, mx, my, mz]`` the environment exerts on the tool at
                the TCP, world frame [N, N·m], (6,).
            dt: time since the previous update [s] (> 0).
            t: time of the sample in the run [s], for the desired profile; ``None``: the
                internal clock (the sum of the ``dt`` before this update).

        Returns:
            ``[F_c (3) [m], M_c (3) [rad]]`` to pass as ``coupling`` to
            :meth:`CartesianDMP.step`.
        """
        w: list[float] = (
            wrench_ext.tolist() if isinstance(wrench_ext, np.ndarray) else list(wrench_ext)  # type: ignore[arg-type]
        )
        if len(w) != 6:
            raise ConfigurationError(f"wrench_ext must have shape (6,), got length {len(w)}")
        if not dt > 0.0:
            raise ConfigurationError(f"dt must be > 0, got {dt!r}")
        filt = self._filtered
        if filt is None or self.cutoff_hz is None:
            filt = [float(v) for v in w]
        else:
            if dt != self._alpha_dt:  # the filter's constant for this dt (cached)
                self._alpha = 1.0 - math.exp(-2.0 * math.pi * self.cutoff_hz * dt)
                self._alpha_dt = dt
            a = self._alpha
            filt = [f + a * (v - f) for f, v in zip(filt, w, strict=True)]
        if not all(map(math.isfinite, filt)):
            raise ConfigurationError(f"wrench_ext must be finite, got {w}")
        self._filtered = filt
        if self.desired is not None:
            d = self.desired.at(self._time if t is None else t)
            err = [f - v for f, v in zip(filt, d, strict=True)]
        else:
            err = filt
        self._time += dt
        # the same operations as _dead_band / _limit, written out (called at 500 Hz)
        e0, e1, e2, e3, e4, e5 = err
        band = self.dead_band_force_n
        if band > 0.0:
            n = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
            if n <= band:
                e0 = e1 = e2 = 0.0
            else:
                sc = 1.0 - band / n
                e0, e1, e2 = e0 * sc, e1 * sc, e2 * sc
        band = self.dead_band_torque_nm
        if band > 0.0:
            n = math.sqrt(e3 * e3 + e4 * e4 + e5 * e5)
            if n <= band:
                e3 = e4 = e5 = 0.0
            else:
                sc = 1.0 - band / n
                e3, e4, e5 = e3 * sc, e4 * sc, e5 * sc
        i0, i1, i2 = self._int_f
        i_f = _limit([i0 + e0 * dt, i1 + e1 * dt, i2 + e2 * dt], self.integral_limit_force)
        i3, i4, i5 = self._int_m
        i_m = _limit([i3 + e3 * dt, i4 + e4 * dt, i5 + e5 * dt], self.integral_limit_torque)
        self._int_f, self._int_m = i_f, i_m
        kp, ki = self.kp_force, self.ki_force
        c_f = _limit(
            [kp * e0 + ki * i_f[0], kp * e1 + ki * i_f[1], kp * e2 + ki * i_f[2]],
            self.max_force_term,
        )
        kp, ki = self.kp_torque, self.ki_torque
        c_m = _limit(
            [kp * e3 + ki * i_m[0], kp * e4 + ki * i_m[1], kp * e5 + ki * i_m[2]],
            self.max_torque_term,
        )
        return np.array(c_f + c_m)
