"""The force coupling of an execution, with gains given as a Cartesian admittance.

**Why not the bare PI of eqs. 16–17.** Eq. 9 adds ``F_c`` to ``tau dz``. A deviation
``e = p - p_nom`` of the commanded pose from the skill's nominal (uncoupled) motion
therefore obeys ``tau² ë + alpha tau ė + alpha beta e = F_c``: the DMP is a mass-spring-
damper whose damping and stiffness per unit "mass" are fixed by the skill,
``alpha / tau`` and ``alpha beta / tau²`` (3 s⁻¹ and 1.6 s⁻² for ``tau`` = 10 s and the
defaults ``alpha`` = 25, ``beta`` = 6.25). With ``F_c = K_p F_ext`` alone the tool is
either far too slow to yield when a lead-in pushes it (a stiff contact reaches the
protective stop long before the DMP's deviation, at ``alpha / tau`` and
``alpha beta / tau²``, has moved) or, with a gain high enough to respond, almost
undamped against the stiff contact (what the simulated cell showed: BENCHMARKS.md,
"Measured notes moved from docstrings").

**The admittance.** :class:`AdmittanceCoupling` is a
:class:`~timbertwin.dmp.ForceCoupling` (filter, dead band, PI of eqs. 16–17 on the
measured ``wrench_ext``) plus a *shaping* term on the deviation from the nominal DMP
state (run alongside, uncoupled), also added at the acceleration level of eq. 9::

    F_c = K_p (F_ext - F_d) + K_i ∫(F_ext - F_d) dt  -  K_x e  -  D_x (z - z_nom)

so that the deviation behaves as the admittance the user asks for, in physical units::

    M ë + D ė + K e = F_ext - F_d   (+ integral),
    K_p = tau² / M,   D_x = D K_p / tau - alpha,   K_x = K K_p - alpha beta.

This is the "gains expressed as an admittance and scaled by ``tau²``" of the design
notes; the same for the orientation with the rotation vector
``e_q = 2 log(q * conj(q_nom))``. The integrator state lives in the coupling object;
the nominal state in :func:`~timbertwin.twin.execution.execute_skill`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from timbertwin.dmp import CartesianDMP, DesiredWrench, ForceCoupling
from timbertwin.errors import ConfigurationError
from timbertwin.spatial import FloatArray

if TYPE_CHECKING:
    from timbertwin.demo import Demonstration

__all__ = ["AdaptationConfig", "AdmittanceCoupling", "PathAdmittance", "desired_from_replay"]


class AdmittanceCoupling(ForceCoupling):
    """A :class:`ForceCoupling` plus deviation shaping (see the module docstring).

    Args:
        shaping_stiffness: ``(K_x, K_xq)`` added stiffness on the deviation, DMP units
            (``tau dz`` per metre, ``tau deta`` per radian).
        shaping_damping: ``(D_x, D_xq)`` added damping on ``z - z_nom`` / ``eta - eta_nom``.
        attractor_stiffness: ``(alpha_p beta_p, alpha_q beta_q)`` of the skill, so that
            :attr:`translation_scale` can scale the *physical* stiffness ``K`` (the DMP's
            own attractor is part of it).
        **kwargs: the :class:`ForceCoupling` arguments.

    Attributes:
        translation_scale: factor on the physical translational stiffness ``K`` (1:
            as configured; 0: the tool keeps no position of its own and only yields, as
            during a hand-over). Set by the execution loop.
    """

    def __init__(
        self,
        *,
        shaping_stiffness: tuple[float, float],
        shaping_damping: tuple[float, float],
        attractor_stiffness: tuple[float, float] = (0.0, 0.0),
        **kwargs: Any,
    ) -> None:
        super().__init__(**kwargs)
        self.attractor_stiffness = (float(attractor_stiffness[0]), float(attractor_stiffness[1]))
        self.translation_scale = 1.0
        vals = (*shaping_stiffness, *shaping_damping)
        if len(vals) != 4 or not all(math.isfinite(v) for v in vals):
            raise ConfigurationError(
                f"shaping_stiffness and shaping_damping must be pairs of finite numbers, "
                f"got {shaping_stiffness}, {shaping_damping}"
            )
        self.shaping_stiffness = (float(shaping_stiffness[0]), float(shaping_stiffness[1]))
        self.shaping_damping = (float(shaping_damping[0]), float(shaping_damping[1]))

    def shaping(
        self,
        position: FloatArray,
        z_state: FloatArray,
        quat_wxyz: FloatArray,
        eta: FloatArray,
        nominal_position: FloatArray,
        nominal_z: FloatArray,
        nominal_quat_wxyz: FloatArray,
        nominal_eta: FloatArray,
    ) -> FloatArray:
        """The shaping term (6,) from the coupled and the nominal DMP states (world frame)."""
        kx, kq = self.shaping_stiffness
        if self.translation_scale != 1.0:  # K' = scale K: K_x' = scale (K_x + a b) - a b
            ab = self.attractor_stiffness[0]
            kx = self.translation_scale * (kx + ab) - ab
        dx, dq = self.shaping_damping
        # e_q = 2 log(q * conj(q_nom)) on floats (called every control period)
        aw, ax, ay, az = quat_wxyz.tolist()
        bw, bx, by, bz = nominal_quat_wxyz.tolist()
        w = aw * bw + ax * bx + ay * by + az * bz
        x = -aw * bx + ax * bw - ay * bz + az * by
        y = -aw * by + ax * bz + ay * bw - az * bx
        z = -aw * bz - ax * by + ay * bx + az * bw
        if w < 0.0:
            w, x, y, z = -w, -x, -y, -z
        nv = math.sqrt(x * x + y * y + z * z)
        sc = 2.0 * math.atan2(nv, w) / nv if nv > 1e-12 else 2.0
        p, pn = position.tolist(), nominal_position.tolist()
        zz, zn = z_state.tolist(), nominal_z.tolist()
        h, hn = eta.tolist(), nominal_eta.tolist()
        e_q = (sc * x, sc * y, sc * z)
        return np.array(
            [-kx * (p[i] - pn[i]) - dx * (zz[i] - zn[i]) for i in range(3)]
            + [-kq * e_q[i] - dq * (h[i] - hn[i]) for i in range(3)]
        )


@dataclass(frozen=True, kw_only=True)
class AdaptationConfig:
    """The execution's compliance as a Cartesian admittance, tuned for the simulated cell.

    Translation ``M ë + D ė + K e = F_ext - F_d`` and rotation
    ``I ë_q + D_r ė_q + K_r e_q = M_ext - M_d`` of the commanded pose about the skill's
    nominal motion; converted to eq. 9 gains by :meth:`make_coupling` with the skill's
    ``tau``, ``alpha`` and ``beta`` (module docstring).

    **Tuning.** The simulated arm in position control with contact is stiff,
    ``k_c`` ≈ 3e4 N/m at the TCP (joint servo plus wood contact), and the
    sensor path lags (20 Hz Butterworth in the sensor, ``cutoff_hz`` here, one control
    period). ``M`` sets the speed of the contact loop, ``ω = sqrt((K + k_c) / M)``
    (≈ 57 rad/s for 10 kg), well below the filters' bandwidth; ``D`` makes that loop
    about critically damped, ``D ≈ 2 sqrt((K + k_c) M)``; ``K`` is the stiffness the
    tool keeps in free space: with the dead band it bounds the drift from noise, from
    the part's weight when the tool turns (the sensor is zeroed at the start only) and
    from a bias drift to a few mm. The integral of eqs. 16–17 is off by default
    (``integral_time_s = 0``): with ``K`` = 3 kN/m the steady sideways force of a
    1.5 mm misplacement is 4.5 N, and an integral would also push the stud back out
    against the insertion's friction.

    Attributes:
        mass_kg: virtual mass ``M`` [kg].
        damping_n_s_m: ``D`` [N·s/m].
        stiffness_n_m: ``K`` [N/m].
        inertia_kg_m2: virtual inertia ``I`` [kg·m²].
        damping_nm_s_rad: ``D_r`` [N·m·s/rad].
        stiffness_nm_rad: ``K_r`` [N·m/rad].
        integral_time_s: ``T_i`` of the PI (``K_i = K_p / T_i``) [s]; 0: no integral.
        cutoff_hz: low-pass of the measurement inside the coupling [Hz].
        dead_band_force_n, dead_band_torque_nm: errors below these are ignored.
        max_yield_m, max_yield_rad: bound of the integral's steady offset (anti-windup).
        saturation_force_n, saturation_torque_nm: wrench at which the term saturates.
    """

    mass_kg: float = 10.0
    damping_n_s_m: float = 1200.0
    stiffness_n_m: float = 3000.0
    inertia_kg_m2: float = 0.2
    damping_nm_s_rad: float = 40.0
    stiffness_nm_rad: float = 60.0
    integral_time_s: float = 0.0
    cutoff_hz: float = 30.0
    dead_band_force_n: float = 2.0
    dead_band_torque_nm: float = 0.1
    max_yield_m: float = 5.0e-3
    max_yield_rad: float = math.radians(3.0)
    saturation_force_n: float = 150.0
    saturation_torque_nm: float = 10.0

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            v = getattr(self, name)
            nonneg = name in ("integral_time_s", "dead_band_force_n", "dead_band_torque_nm")
            if not (math.isfinite(v) and (v >= 0 if nonneg else v > 0)):
                allowed = ">= 0" if nonneg else "> 0"
                raise ConfigurationError(f"AdaptationConfig.{name} must be {allowed}, got {v}")

    def to_dict(self) -> dict[str, float]:
        return {k: float(getattr(self, k)) for k in self.__dataclass_fields__}

    def make_coupling(
        self,
        cdmp: CartesianDMP | None = None,
        *,
        tau_s: float | None = None,
        desired: DesiredWrench | None = None,
    ) -> AdmittanceCoupling:
        """The coupling for a skill (a :class:`ForceCoupling` subclass).

        Args:
            cdmp: the skill whose ``alpha``, ``beta`` and ``tau`` convert the gains
                (None: the defaults ``alpha`` = 25, ``beta`` = 6.25 and ``tau_s``).
            tau_s: the run's time constant [s] (default ``cdmp.tau``, or 10 s).
            desired: desired wrench ``F_d`` over time (None: zero, pure compliance).
        """
        if cdmp is None:
            a_p = a_q = 25.0
            b_p = b_q = 6.25
            tau = 10.0 if tau_s is None else float(tau_s)
        else:
            a_p, b_p = cdmp.position.alpha, cdmp.position.beta
            a_q, b_q = cdmp.orientation.alpha, cdmp.orientation.beta
            tau = float(cdmp.tau) if tau_s is None else float(tau_s)
        if not (math.isfinite(tau) and tau > 0):
            raise ConfigurationError(f"tau_s must be > 0, got {tau_s}")
        kp_f = tau * tau / self.mass_kg
        kp_m = tau * tau / self.inertia_kg_m2
        t_i = self.integral_time_s
        ki_f = kp_f / t_i if t_i > 0 else 0.0
        ki_m = kp_m / t_i if t_i > 0 else 0.0
        # the integral's bound: its steady offset ki * I / K stays below max_yield
        lim_f = self.max_yield_m * self.stiffness_n_m * t_i if t_i > 0 else math.inf
        lim_m = self.max_yield_rad * self.stiffness_nm_rad * t_i if t_i > 0 else math.inf
        sat_f = kp_f * (self.saturation_force_n + self.max_yield_m * self.stiffness_n_m)
        sat_m = kp_m * (self.saturation_torque_nm + self.max_yield_rad * self.stiffness_nm_rad)
        return AdmittanceCoupling(
            shaping_stiffness=(
                self.stiffness_n_m * kp_f - a_p * b_p,
                self.stiffness_nm_rad * kp_m - a_q * b_q,
            ),
            shaping_damping=(
                self.damping_n_s_m * kp_f / tau - a_p,
                self.damping_nm_s_rad * kp_m / tau - a_q,
            ),
            attractor_stiffness=(a_p * b_p, a_q * b_q),
            kp_force=kp_f,
            ki_force=ki_f,
            kp_torque=kp_m,
            ki_torque=ki_m,
            cutoff_hz=self.cutoff_hz,
            dead_band_force_n=self.dead_band_force_n,
            dead_band_torque_nm=self.dead_band_torque_nm,
            integral_limit_force=lim_f,
            integral_limit_torque=lim_m,
            max_force_term=sat_f,
            max_torque_term=sat_m,
            desired=desired,
        )


def desired_from_replay(demo: Demonstration, cdmp: CartesianDMP) -> DesiredWrench:
    """``F_d`` (eqs. 16–17) = the demonstration's replayed wrench (eq. 2), re-posed.

    The replay wrench was recorded in the teaching frame; a rigidly re-posed skill
    (``modulated(..., method="rigid")``) runs the same motion rotated by ``R_p``, so the
    profile is rotated by the skill's ``rotation_position`` (forces and torques alike).
    Besides the demonstration's own contact forces it holds what the zeroed sensor reads
    when the tool turns with its load (the payload's weight seen from the turned sensor),
    so the coupling does not yield to that.

    Args:
        demo: a demonstration with ``wrench`` (eq. 2), ``t`` from 0 at the skill's start.
        cdmp: the skill as executed (learned from ``demo``, possibly re-posed).

    Raises:
        ConfigurationError: the demonstration has no wrench.
    """
    if demo.wrench is None:
        raise ConfigurationError(
            "the demonstration has no replay wrench (eq. 2): teach with replay=True"
        )
    R = np.asarray(cdmp.rotation_position)
    w = np.asarray(demo.wrench, dtype=np.float64)
    rotated = np.concatenate([w[:, :3] @ R.T, w[:, 3:] @ R.T], axis=1)
    return DesiredWrench(np.asarray(demo.t) - float(demo.t[0]), rotated)


class PathAdmittance:
    """A translational admittance about a path followed in position control.

    Each control period ``step(f)`` integrates ``M ë + D ė + K e = f_b`` (semi-implicit
    Euler) and returns the deviation ``e`` [m] to add to the path's next position: ``f``
    is the measured force (world frame), low-passed at ``cutoff_hz`` and less the dead
    band (``f_b``), and ``|e|`` is kept within ``max_yield_m``. The constants are an
    :class:`AdaptationConfig`'s, so the motion yields as the execution it belongs to
    does (used by the back-out, :class:`~timbertwin.twin.skill_services.BackOutService`).
    """

    def __init__(self, config: AdaptationConfig, dt: float) -> None:
        if not (math.isfinite(dt) and dt > 0):
            raise ConfigurationError(f"PathAdmittance: dt must be > 0, got {dt}")
        self.config = config
        self.dt = dt
        self._alpha = 1.0 - math.exp(-2.0 * math.pi * config.cutoff_hz * dt)
        self.e = np.zeros(3)
        self._v = np.zeros(3)
        self._f = np.zeros(3)

    def step(self, force: FloatArray) -> FloatArray:
        c, dt = self.config, self.dt
        self._f += self._alpha * (np.asarray(force, dtype=np.float64)[:3] - self._f)
        n = float(np.linalg.norm(self._f))
        band = c.dead_band_force_n
        f_b = self._f * (1.0 - band / n) if n > band else np.zeros(3)
        acc = (f_b - c.damping_n_s_m * self._v - c.stiffness_n_m * self.e) / c.mass_kg
        self._v += acc * dt
        self.e += self._v * dt
        e_n = float(np.linalg.norm(self.e))
        if e_n > c.max_yield_m:
            self.e *= c.max_yield_m / e_n
            self._v[:] = 0.0
        return self.e.copy()
