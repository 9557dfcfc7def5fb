"""A simulated human operator for kinesthetic teaching (paper section 5.1).

The operator holds the gripper of an arm in free drive and guides it along an
intended TCP path (in practice: the joint's ideal insertion path mapped to
``T_world_tcp``). A person does not follow a path like a machine; the variability
modelled here, all drawn from the passed ``rng``:

* **uneven speed**: the progress rate along the path is modulated by a few slow
  sinusoids of random phase (relative amplitude ``speed_variation``), slower in the
  path's contact phases (``phase_speed``), with a smooth start and a decelerating end;
* **pauses**: ``n_pauses`` stops of ``pause_s`` seconds at random places;
* **tremor**: physiological tremor, a sum of sinusoids at 5–9 Hz with an RMS of
  ``tremor_m`` / ``tremor_rad`` in the intended pose (the arm's inertia filters it);
* **deviations**: a slow wandering off the ideal path (``deviation_m`` /
  ``deviation_rad``), which the operator **corrects** when the contact pushes back:
  the deviation fades while the felt force exceeds ``contact_force_n`` and comes back
  slowly in free space, and the progress slows down in proportion to the felt force
  above ``push_force_n`` (a person does not shove harder into a jam, they slow down).

The hand is a spring-damper from the TCP to the intended pose,
``w_op = [K (p_int - p) - D v, K_r 2 log(q_int q*) - D_r omega]`` (N, N·m, world
frame), applied to the gripper through ``apply_operator_wrench``. This module is pure
numerics; :mod:`timbertwin.twin.sim.teach` runs it against a robot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from timbertwin.errors import ConfigurationError
from timbertwin.spatial import (
    FloatArray,
    Pose,
    check_quat_wxyz,
    quat_angle,
    quat_error,
    quat_exp,
    quat_make_continuous,
    quat_mul,
    quat_slerp,
)

#: Length that weighs one radian against metres in the path's arc length [m/rad].
ROTATION_LENGTH_M = 0.1


@dataclass(frozen=True, kw_only=True)
class OperatorVariability:
    """How the simulated operator departs from the ideal path (all SI units).

    Attributes:
        duration_s: nominal duration of the guided motion, pauses excluded [s].
        speed_variation: relative amplitude of the progress-rate modulation (0..0.9).
        n_pauses: (fewest, most) pauses; the number is drawn uniformly.
        pause_s: (shortest, longest) pause [s].
        tremor_m: RMS translational tremor of the intended pose [m].
        tremor_rad: RMS rotational tremor of the intended pose [rad].
        deviation_m: amplitude of the slow deviation from the ideal path [m].
        deviation_rad: amplitude of the slow rotational deviation [rad].
        contact_force_n: felt force above which the operator corrects the deviation [N].
        push_force_n: felt force above which the progress slows down [N].
        hold_start_s: still time recorded before moving [s].
        hold_end_s: still time recorded after arriving [s].
        hand_stiffness_n_m: hand spring, translation [N/m].
        hand_damping_n_s_m: hand damper, translation [N·s/m].
        hand_stiffness_nm_rad: hand spring, rotation [N·m/rad].
        hand_damping_nm_s_rad: hand damper, rotation [N·m·s/rad].
        hand_integral_per_s: rate [1/s] at which the operator removes a steady offset
            (holding the part's weight, free-drive drift) by looking at it; only while
            the felt contact is below ``contact_force_n``.
        max_hold_force_n: bound of that correction's force [N].
        max_hold_torque_nm: bound of that correction's torque [N·m].
        max_force_n: the hand never pushes harder than this [N].
        max_torque_nm: the hand never twists harder than this [N·m].
    """

    duration_s: float = 10.0
    speed_variation: float = 0.3
    n_pauses: tuple[int, int] = (1, 2)
    pause_s: tuple[float, float] = (0.3, 0.8)
    tremor_m: float = 0.3e-3
    tremor_rad: float = 0.002
    deviation_m: float = 1.0e-3
    deviation_rad: float = 0.005
    contact_force_n: float = 5.0
    push_force_n: float = 20.0
    hold_start_s: float = 0.3
    hold_end_s: float = 0.6
    hand_stiffness_n_m: float = 3000.0
    hand_damping_n_s_m: float = 250.0
    hand_stiffness_nm_rad: float = 150.0
    hand_damping_nm_s_rad: float = 12.0
    hand_integral_per_s: float = 3.0
    max_hold_force_n: float = 40.0
    max_hold_torque_nm: float = 4.0
    max_force_n: float = 80.0
    max_torque_nm: float = 15.0

    def __post_init__(self) -> None:
        positive = (
            "duration_s",
            "contact_force_n",
            "push_force_n",
            "hand_stiffness_n_m",
            "hand_damping_n_s_m",
            "hand_stiffness_nm_rad",
            "hand_damping_nm_s_rad",
            "max_hold_force_n",
            "max_hold_torque_nm",
            "max_force_n",
            "max_torque_nm",
        )
        for name in positive:
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ConfigurationError(f"OperatorVariability.{name} must be > 0, got {v}")
        non_negative = (
            "tremor_m",
            "tremor_rad",
            "deviation_m",
            "deviation_rad",
            "hold_start_s",
            "hold_end_s",
            "hand_integral_per_s",
        )
        for name in non_negative:
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ConfigurationError(f"OperatorVariability.{name} must be >= 0, got {v}")
        if not 0.0 <= self.speed_variation <= 0.9:
            raise ConfigurationError(
                f"OperatorVariability.speed_variation must be in [0, 0.9], got "
                f"{self.speed_variation}"
            )
        lo, hi = self.n_pauses
        if not (0 <= lo <= hi <= 5):
            raise ConfigurationError(
                f"OperatorVariability.n_pauses must be (lo, hi) with 0 <= lo <= hi <= 5, "
                f"got {self.n_pauses}"
            )
        a, b = self.pause_s
        if not (0 <= a <= b and math.isfinite(b)):
            raise ConfigurationError(
                f"OperatorVariability.pause_s must be (shortest, longest) >= 0, got {self.pause_s}"
            )

    @classmethod
    def none(cls, duration_s: float = 10.0) -> OperatorVariability:
        """A machine-like operator: no pauses, tremor, deviation or speed variation."""
        return cls(
            duration_s=duration_s,
            speed_variation=0.0,
            n_pauses=(0, 0),
            tremor_m=0.0,
            tremor_rad=0.0,
            deviation_m=0.0,
            deviation_rad=0.0,
        )


def _sinusoids(
    rng: np.random.Generator, n: int, f_lo: float, f_hi: float, dims: int
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Random frequencies [Hz] (n,), phases (n, dims) and unit-RMS amplitudes (n, dims)."""
    f = rng.uniform(f_lo, f_hi, n)
    ph = rng.uniform(0.0, 2.0 * np.pi, (n, dims))
    a = rng.normal(0.0, 1.0, (n, dims))
    a *= np.sqrt(2.0 / np.maximum(np.sum(a**2, axis=0, keepdims=True), 1e-12))
    return f, ph, a


def _eval(t: float, f: FloatArray, ph: FloatArray, a: FloatArray) -> FloatArray:
    return np.asarray(np.sum(a * np.sin(2.0 * np.pi * f[:, None] * t + ph), axis=0))


class SimulatedOperator:
    """A person guiding the TCP along an intended path, with human variability.

    Args:
        position: intended TCP positions ``(N, 3)`` [m], world frame, ``N >= 2``.
        quat_wxyz: intended TCP orientations ``(N, 4)``.
        rng: generator for every random choice (drawn once, here).
        variability: the operator's habits.
        phase_speed: relative speed ``(N,)`` on each path sample (e.g. 1 in free
            space, 0.5 in contact phases); None: 1 everywhere.

    The operator is stepped by :meth:`step` once per control period with the felt
    contact wrench; :meth:`hand_wrench` gives the wrench to apply to the gripper.
    """

    def __init__(
        self,
        position: ArrayLike,
        quat_wxyz: ArrayLike,
        *,
        rng: np.random.Generator,
        variability: OperatorVariability | None = None,
        phase_speed: ArrayLike | None = None,
    ) -> None:
        p = np.asarray(position, dtype=np.float64)
        if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] < 2 or not np.all(np.isfinite(p)):
            raise ConfigurationError(
                f"operator path positions must be finite (N>=2, 3), got {p.shape}"
            )
        q = check_quat_wxyz(np.asarray(quat_wxyz, dtype=np.float64), name="operator path quat_wxyz")
        if q.shape != (p.shape[0], 4):
            raise ConfigurationError(
                f"operator path quat_wxyz must have shape ({p.shape[0]}, 4), got {q.shape}"
            )
        q = quat_make_continuous(q)
        k = (
            np.ones(p.shape[0])
            if phase_speed is None
            else np.asarray(phase_speed, dtype=np.float64)
        )
        if k.shape != (p.shape[0],) or not np.all(np.isfinite(k)) or np.any(k <= 0):
            raise ConfigurationError(f"phase_speed must be positive with shape ({p.shape[0]},)")
        self.variability = var = variability or OperatorVariability()
        self._p, self._q, self._k = p, q, k
        # arc length with rotation weighted by ROTATION_LENGTH_M
        ds = np.linalg.norm(np.diff(p, axis=0), axis=1) + ROTATION_LENGTH_M * quat_angle(
            q[1:], q[:-1]
        )
        self._s = np.concatenate([[0.0], np.cumsum(ds)])
        self.length = float(self._s[-1])
        if self.length <= 0:
            raise ConfigurationError("operator path has zero length: start and end coincide")
        # nominal rate so that the path takes about duration_s (phase slowdowns included)
        k_mid = 0.5 * (k[1:] + k[:-1])
        self._rate = float(np.sum(ds / k_mid)) / var.duration_s
        # the random habits, drawn once
        self._speed_mod = _sinusoids(rng, 3, 0.05, 0.4, 1)
        n_p = int(rng.integers(var.n_pauses[0], var.n_pauses[1] + 1))
        self._pauses = sorted(
            (float(u), float(rng.uniform(*var.pause_s))) for u in rng.uniform(0.15, 0.85, n_p)
        )
        self._tremor = _sinusoids(rng, 4, 5.0, 9.0, 6)
        self._deviation = _sinusoids(rng, 3, 0.1, 0.5, 6)
        # online state
        self.t = 0.0
        self.progress_m = 0.0
        self._pause_left = 0.0
        self._pauses_done = 0
        self._correction = 1.0
        self._arrived_t: float | None = None
        self._in_contact = False
        self._hold = np.zeros(6)
        self.intended = self._path_pose(0.0)

    # --- geometry -------------------------------------------------------------------
    def _path_pose(self, s: float) -> tuple[FloatArray, FloatArray]:
        s = min(max(s, 0.0), self.length)
        i = int(np.clip(np.searchsorted(self._s, s, side="right") - 1, 0, len(self._s) - 2))
        span = self._s[i + 1] - self._s[i]
        u = 0.0 if span <= 0 else (s - self._s[i]) / span
        p = (1 - u) * self._p[i] + u * self._p[i + 1]
        q = quat_slerp(self._q[i], self._q[i + 1], u)
        return np.asarray(p), np.asarray(q)

    def _local_speed(self, s: float) -> float:
        return float(np.interp(s, self._s, self._k))

    # --- behaviour ------------------------------------------------------------------
    @property
    def n_pauses(self) -> int:
        """Number of pauses this operator will make."""
        return len(self._pauses)

    @property
    def done(self) -> bool:
        """True once the path's end was reached and the end hold is over."""
        return (
            self._arrived_t is not None and self.t - self._arrived_t >= self.variability.hold_end_s
        )

    def step(self, dt: float, felt_wrench: ArrayLike) -> Pose:
        """Advance the operator by ``dt`` [s] given the felt contact wrench (6,).

        Returns:
            The intended ``T_world_tcp`` (path point + deviation + tremor).
        """
        var = self.variability
        w = np.asarray(felt_wrench, dtype=np.float64)
        f = float(np.linalg.norm(w[:3]))
        self._in_contact = f > var.contact_force_n
        self.t += dt
        t_move = self.t - var.hold_start_s
        # corrections: fade the deviation while the contact pushes back
        if f > var.contact_force_n:
            self._correction *= math.exp(-dt / 0.15)
        else:
            self._correction += (1.0 - self._correction) * (1.0 - math.exp(-dt / 2.0))
        if t_move > 0 and self._arrived_t is None:
            if self._pause_left > 0:
                self._pause_left -= dt
            else:
                if self._pauses_done < len(self._pauses):
                    u_pause, length = self._pauses[self._pauses_done]
                    if self.progress_m >= u_pause * self.length:
                        self._pauses_done += 1
                        self._pause_left = length
                fq, ph, amp = self._speed_mod
                mod = 1.0 + var.speed_variation * float(_eval(self.t, fq, ph, amp)[0]) / math.sqrt(
                    2
                )
                rate = self._rate * max(mod, 0.1) * self._local_speed(self.progress_m)
                rate *= min(1.0, t_move / 0.8) ** 2  # smooth start
                remaining = self.length - self.progress_m
                ramp = 0.1 * self.length
                rate *= min(1.0, math.sqrt(max(remaining, 0.0) / ramp))  # decelerating end
                rate = max(rate, 0.02 * self._rate * min(1.0, t_move / 0.8) ** 2)
                if f > var.push_force_n:
                    rate *= var.push_force_n / f
                self.progress_m = min(self.length, self.progress_m + rate * dt)
                if self.length - self.progress_m <= 1e-9:
                    self._arrived_t = self.t
        p, q = self._path_pose(self.progress_m)
        # deviation (slow, corrected in contact, zero at the start and at the end)
        envelope = self._correction * min(1.0, max(t_move, 0.0) / 1.5)
        still = 1.0 if t_move > 0 else 0.0
        if self._arrived_t is not None:  # arrived: the hand comes to rest on the part
            still = math.exp(-(self.t - self._arrived_t) / 0.15)
            envelope *= still
        dev = _eval(self.t, *self._deviation) * envelope
        trem = _eval(self.t, *self._tremor) * still
        dp = var.deviation_m * dev[:3] + var.tremor_m * trem[:3]
        dr = var.deviation_rad * dev[3:] + var.tremor_rad * trem[3:]
        q = quat_mul(quat_exp(0.5 * dr), q)
        self.intended = (p + dp, q)
        return Pose(p + dp, q)

    def hand_wrench(
        self,
        T_world_tcp: Pose,
        velocity: ArrayLike,
        angular_velocity: ArrayLike,
        dt: float = 0.002,
    ) -> FloatArray:
        """The hand's wrench on the gripper (6,) [N, N·m], world frame.

        A spring-damper to the intended pose plus a slow, bounded correction of the
        steady offset (``hand_integral_per_s``), updated here by ``dt`` [s].

        Args:
            T_world_tcp: measured TCP pose.
            velocity: TCP linear velocity (3,) [m/s], world frame.
            angular_velocity: TCP angular velocity (3,) [rad/s], world frame.
            dt: time since the previous call [s].
        """
        var = self.variability
        p_int, q_int = self.intended
        e_p = p_int - T_world_tcp.position
        e_r = quat_error(q_int, T_world_tcp.quat_wxyz)
        if not self._in_contact:
            k_i = var.hand_integral_per_s * dt
            h = self._hold
            h[:3] += k_i * var.hand_stiffness_n_m * e_p
            h[3:] += k_i * var.hand_stiffness_nm_rad * e_r
            for sl, bound in (
                (slice(0, 3), var.max_hold_force_n),
                (slice(3, 6), var.max_hold_torque_nm),
            ):
                n = float(np.linalg.norm(h[sl]))
                if n > bound:
                    h[sl] *= bound / n
        force = var.hand_stiffness_n_m * e_p + self._hold[:3]
        force -= var.hand_damping_n_s_m * np.asarray(velocity, dtype=np.float64)
        torque = var.hand_stiffness_nm_rad * e_r + self._hold[3:]
        torque -= var.hand_damping_nm_s_rad * np.asarray(angular_velocity, dtype=np.float64)
        nf = float(np.linalg.norm(force))
        if nf > var.max_force_n:
            force *= var.max_force_n / nf
        nt = float(np.linalg.norm(torque))
        if nt > var.max_torque_nm:
            torque *= var.max_torque_nm / nt
        return np.concatenate([force, torque])
