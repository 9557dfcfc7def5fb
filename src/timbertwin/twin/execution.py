"""Execution of a skill on a robot: a Cartesian DMP with force coupling at 500 Hz.

Every control period (``robot.control_period_s``, 2 ms on a UR e-series) the loop

1. reads the measured, filtered, zeroed ``wrench_ext`` (``robot.get_wrench_ext()``;
   never a ground truth: the loop must work the same on the real robot);
2. updates the PI force coupling of eqs. 16–17 with it, giving ``[F_c, M_c]``;
3. advances the Cartesian DMP one step with the coupling added at the acceleration
   level (eq. 9: ``tau dz = ... + F_c``, ``tau deta = ... + M_c``);
4. sends the DMP pose as the ``servo_cartesian`` target and reads the measured pose.

The run lasts the skill's duration ``tau`` plus ``settle_s`` (the DMP converges to
its goal while the coupling relaxes), or until ``max_duration_s``, a protective stop,
or ``on_tick`` asks to stop. The executed time series is returned as an
:class:`ExecutionResult`; :class:`AdaptationConfig` holds the coupling gains tuned for
the simulated cell.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from timbertwin.dmp import CartesianDMP, DesiredWrench, ForceCoupling
from timbertwin.errors import ConfigurationError, ProtectiveStopError, RobotError, SkillError
from timbertwin.robot.base import Robot
from timbertwin.spatial import FloatArray, Pose

__all__ = ["AdaptationConfig", "ExecutionResult", "OnTick", "execute_skill"]

#: ``on_tick(tick_index, t_s, robot) -> stop?``: called after every control period;
#: return True to end the execution (the result is then not ``stopped``).
OnTick = Callable[[int, float, Robot], bool | None]


@dataclass(frozen=True, kw_only=True)
class AdaptationConfig:
    """Gains of the force coupling (eqs. 16–17) in physical units, tuned for the cell.

    **How the gains act.** Eq. 9 adds ``F_c`` to ``tau dz``, so a deviation ``e`` of the
    commanded pose from the skill's nominal motion obeys
    ``tau² ë + alpha tau ė + alpha beta e = F_c``: a constant ``F_c`` offsets the pose
    by ``F_c / (alpha beta)`` whatever ``tau`` is, but the response is slowed by
    ``tau²``. The gains are therefore given by what they do, and converted with the
    skill's ``alpha beta`` and ``tau`` in :meth:`make_coupling`:

    * ``compliance_m_per_n`` (``c``): steady offset per newton of the P term,
      ``K_pF = c · alpha beta`` [m/N]. Against a contact of stiffness ``k`` the loop
      becomes ``tau² ë + alpha tau ė + (alpha beta + K_pF k) e = ...``: the contact
      force is divided by ``1 + c k`` and the damping ratio falls to
      ``alpha / (2 sqrt(alpha beta (1 + c k)))``.
    * ``integral_time_per_tau`` (``r``): the I term ``K_iF = K_pF / T_i`` with
      ``T_i = r · tau`` [s]. It removes the steady force a misplaced stud exerts
      sideways. With the integral the loop against a stiff contact is third order,
      ``tau² s³ + alpha tau s² + (alpha beta + K_pF k) s + K_iF k``, stable (Routh)
      only when ``T_i > tau / alpha`` for ``c k >> 1``; hence ``T_i`` scales with
      ``tau`` and ``r`` must exceed ``1 / alpha`` (0.04 for the default alpha = 25).
      ``r`` = 0.15 leaves a margin for the sensor's and the coupling's low-pass lag.
    * ``max_yield_m``: saturation of the whole term, ``max_force_term = max_yield ·
      alpha beta``, and the integral's bound (anti-windup) so that the integral alone
      never asks for more than ``max_yield_m``; the same for rotation.

    **Noise.** The wrist reading is 500 Hz, zeroed and low-pass filtered, with σ 1.5 N /
    0.05 N·m white noise, a slow bias drift and the tool's own inertial forces (a loop
    without filter and dead band diverged to 2.4 kN, SIM_NOTES.md). The coupling filters
    again at ``cutoff_hz`` and ignores ``dead_band_*`` (about 2 σ of the raw noise).

    Attributes:
        compliance_m_per_n: translational compliance of the P term [m/N].
        compliance_rad_per_nm: rotational compliance of the P term [rad/(N·m)].
        integral_time_per_tau: integral time over the skill's ``tau`` (0: no I term).
        cutoff_hz: low-pass of the measurement inside the coupling [Hz].
        dead_band_force_n: force error below which nothing happens [N].
        dead_band_torque_nm: torque error below which nothing happens [N·m].
        max_yield_m: largest offset the coupling may command [m].
        max_yield_rad: largest rotation the coupling may command [rad].
    """

    compliance_m_per_n: float = 2.0e-4
    compliance_rad_per_nm: float = 1.0e-2
    integral_time_per_tau: float = 0.15
    cutoff_hz: float = 10.0
    dead_band_force_n: float = 3.0
    dead_band_torque_nm: float = 0.1
    max_yield_m: float = 5.0e-3
    max_yield_rad: float = math.radians(3.0)

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            v = getattr(self, name)
            ok = math.isfinite(v) and (v > 0 if name in _POSITIVE else v >= 0)
            if not ok:
                allowed = "> 0" if name in _POSITIVE else ">= 0"
                raise ConfigurationError(f"AdaptationConfig.{name} must be {allowed}, got {v}")
        if 0 < self.integral_time_per_tau < 0.04:
            raise ConfigurationError(
                "AdaptationConfig.integral_time_per_tau must be 0 (no integral) or >= 0.04 "
                f"(= 1/alpha: below it the loop against a stiff contact is unstable), "
                f"got {self.integral_time_per_tau}"
            )

    @classmethod
    def position_control(cls) -> AdaptationConfig:
        """Zero gains: the coupling never acts (pure position control, for baselines)."""
        return cls(compliance_m_per_n=0.0, compliance_rad_per_nm=0.0, integral_time_per_tau=0.0)

    def make_coupling(
        self,
        cdmp: CartesianDMP | None = None,
        *,
        tau_s: float | None = None,
        desired: DesiredWrench | None = None,
    ) -> ForceCoupling:
        """The :class:`~timbertwin.dmp.ForceCoupling` for a skill.

        Args:
            cdmp: the skill whose ``alpha beta`` and ``tau`` convert the gains (None:
                the DMP defaults ``alpha`` = 25, ``beta`` = 6.25 and ``tau_s``).
            tau_s: the run's time constant [s] if it differs from ``cdmp.tau``
                (default: ``cdmp.tau``, or 10 s without a skill).
            desired: desired wrench profile ``F_d`` (None: zero, pure compliance).
        """
        if cdmp is None:
            k_p = k_q = 25.0 * 6.25
            tau = 10.0 if tau_s is None else float(tau_s)
        else:
            k_p = cdmp.position.alpha * cdmp.position.beta
            k_q = cdmp.orientation.alpha * cdmp.orientation.beta
            tau = float(cdmp.tau) if tau_s is None else float(tau_s)
        if not (math.isfinite(tau) and tau > 0):
            raise ConfigurationError(f"tau_s must be > 0, got {tau_s}")
        kp_f = self.compliance_m_per_n * k_p
        kp_m = self.compliance_rad_per_nm * k_q
        t_i = self.integral_time_per_tau * tau
        ki_f = kp_f / t_i if t_i > 0 else 0.0
        ki_m = kp_m / t_i if t_i > 0 else 0.0
        return ForceCoupling(
            kp_force=kp_f,
            ki_force=ki_f,
            kp_torque=kp_m,
            ki_torque=ki_m,
            cutoff_hz=self.cutoff_hz,
            dead_band_force_n=self.dead_band_force_n,
            dead_band_torque_nm=self.dead_band_torque_nm,
            integral_limit_force=self.max_yield_m * k_p / ki_f if ki_f > 0 else math.inf,
            integral_limit_torque=self.max_yield_rad * k_q / ki_m if ki_m > 0 else math.inf,
            max_force_term=self.max_yield_m * k_p,
            max_torque_term=self.max_yield_rad * k_q,
            desired=desired,
        )


_POSITIVE = frozenset({"cutoff_hz", "max_yield_m", "max_yield_rad"})


def _readonly(a: FloatArray) -> FloatArray:
    a = np.ascontiguousarray(a, dtype=np.float64)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class ExecutionResult:
    """The executed time series of one skill execution, sampled at the control rate.

    All poses are ``T_world_tcp`` and wrenches ``wrench_ext`` at the TCP, world frame.

    Attributes:
        t: time since the start of the execution [s], ``(N,)``, strictly increasing.
        commanded_position: DMP position sent to the robot ``(N, 3)`` [m].
        commanded_quat_wxyz: DMP orientation sent ``(N, 4)``.
        measured_position: measured TCP position after the period ``(N, 3)`` [m].
        measured_quat_wxyz: measured TCP orientation ``(N, 4)``.
        wrench_ext: the measured wrench the controller used ``(N, 6)`` [N, N·m].
        coupling: coupling terms ``[F_c, M_c]`` added to eq. 9 ``(N, 6)`` (DMP units:
            m for the position system, rad for the orientation system).
        final_pose: measured ``T_world_tcp`` at the end.
        final_commanded: last commanded ``T_world_tcp``.
        stopped: True if the robot made a protective stop (or refused a command).
        stop_reason: the controller's reason ("" when not stopped).
    """

    t: FloatArray
    commanded_position: FloatArray
    commanded_quat_wxyz: FloatArray
    measured_position: FloatArray
    measured_quat_wxyz: FloatArray
    wrench_ext: FloatArray
    coupling: FloatArray
    final_pose: Pose
    final_commanded: Pose
    stopped: bool = False
    stop_reason: str = ""

    def __post_init__(self) -> None:
        n = self.t.shape[0]
        shapes = {
            "t": (self.t, (n,)),
            "commanded_position": (self.commanded_position, (n, 3)),
            "commanded_quat_wxyz": (self.commanded_quat_wxyz, (n, 4)),
            "measured_position": (self.measured_position, (n, 3)),
            "measured_quat_wxyz": (self.measured_quat_wxyz, (n, 4)),
            "wrench_ext": (self.wrench_ext, (n, 6)),
            "coupling": (self.coupling, (n, 6)),
        }
        for name, (a, shape) in shapes.items():
            if a.shape != shape:
                raise ConfigurationError(
                    f"ExecutionResult.{name} must have shape {shape}, got {a.shape}"
                )
            object.__setattr__(self, name, _readonly(a))

    @property
    def n_samples(self) -> int:
        return int(self.t.shape[0])

    @property
    def peak_force_n(self) -> float:
        """Largest measured force magnitude [N] (0 for an empty run)."""
        if self.n_samples == 0:
            return 0.0
        return float(np.max(np.linalg.norm(self.wrench_ext[:, :3], axis=1)))

    @property
    def peak_torque_nm(self) -> float:
        """Largest measured torque magnitude [N·m] (0 for an empty run)."""
        if self.n_samples == 0:
            return 0.0
        return float(np.max(np.linalg.norm(self.wrench_ext[:, 3:], axis=1)))

    def to_timeseries(self) -> dict[str, FloatArray]:
        """Named columns for the store: ``{"t_s": (N,), "cmd_x_m": (N,), ...}``."""
        cols: dict[str, FloatArray] = {"t_s": self.t}
        groups = (
            ("cmd", self.commanded_position, ("x_m", "y_m", "z_m")),
            ("cmd", self.commanded_quat_wxyz, ("qw", "qx", "qy", "qz")),
            ("meas", self.measured_position, ("x_m", "y_m", "z_m")),
            ("meas", self.measured_quat_wxyz, ("qw", "qx", "qy", "qz")),
            ("", self.wrench_ext, ("fx_n", "fy_n", "fz_n", "mx_nm", "my_nm", "mz_nm")),
            ("coupling", self.coupling, ("fx", "fy", "fz", "mx", "my", "mz")),
        )
        for prefix, a, names in groups:
            for i, name in enumerate(names):
                cols[f"{prefix}_{name}" if prefix else name] = a[:, i]
        return cols


def execute_skill(
    robot: Robot,
    cdmp: CartesianDMP,
    coupling: ForceCoupling | None,
    *,
    settle_s: float = 0.5,
    max_duration_s: float | None = None,
    on_tick: OnTick | None = None,
    zero_ft_sensor: bool = True,
    start_tolerance_m: float = 0.01,
    start_tolerance_rad: float = math.radians(5.0),
) -> ExecutionResult:
    """Run a (modulated) Cartesian DMP on ``robot`` with force coupling (eqs. 9, 16–17).

    Args:
        robot: a connected robot in position control, at (or near) ``cdmp.start``.
        cdmp: the skill, already re-posed for the target (``cdmp.modulated(...)``).
        coupling: the PI force coupling fed with the measured ``wrench_ext``; it is
            reset here. None: pure position control (open loop, the baseline).
        settle_s: time after the DMP's duration ``tau`` during which the loop keeps
            running so the DMP reaches its goal [s].
        max_duration_s: hard limit on the execution time [s] (None: ``tau + settle_s``).
        on_tick: called after every control period as ``on_tick(k, t, robot)``;
            returning True ends the run early (disturbance hooks, live displays).
        zero_ft_sensor: zero the F/T sensor before the first step (the tool is in
            free space at the skill's start: removes the tool's and stud's weight).
        start_tolerance_m, start_tolerance_rad: the measured TCP must be this close
            to ``cdmp.start``.

    Returns:
        The executed time series; ``stopped`` tells whether the controller stopped.

    Raises:
        SkillError: the robot is too far from the skill's start.
        ConfigurationError: a duration is not positive.
    """
    dt = float(robot.control_period_s)
    if not (math.isfinite(settle_s) and settle_s >= 0):
        raise ConfigurationError(f"settle_s must be >= 0, got {settle_s}")
    duration = float(cdmp.tau) + settle_s
    if max_duration_s is not None:
        if not (math.isfinite(max_duration_s) and max_duration_s > 0):
            raise ConfigurationError(f"max_duration_s must be > 0, got {max_duration_s}")
        duration = min(duration, float(max_duration_s))
    start: Pose = cdmp.start
    d_m, d_rad = robot.get_tcp_pose().distance(start)
    if d_m > start_tolerance_m or d_rad > start_tolerance_rad:
        raise SkillError(
            f"the robot's TCP is {d_m * 1e3:.1f} mm / {math.degrees(d_rad):.1f}° from the "
            f"skill's start; at most {start_tolerance_m * 1e3:.1f} mm / "
            f"{math.degrees(start_tolerance_rad):.1f}° is allowed: move to cdmp.start first"
        )
    n_max = max(1, round(duration / dt))
    t = np.empty(n_max)
    cmd_p = np.empty((n_max, 3))
    cmd_q = np.empty((n_max, 4))
    meas_p = np.empty((n_max, 3))
    meas_q = np.empty((n_max, 4))
    wrench = np.empty((n_max, 6))
    terms = np.zeros((n_max, 6))

    if zero_ft_sensor:
        robot.zero_ft_sensor()
    if coupling is not None:
        coupling.reset()
    state = cdmp.initial_state()
    stopped = False
    reason = ""
    target = start
    n = 0
    for k in range(n_max):
        w = np.asarray(robot.get_wrench_ext(), dtype=np.float64)
        term = coupling.update(w, dt) if coupling is not None else None
        state = cdmp.step(state, dt, coupling=term)
        p, q = state.position, state.quat_wxyz
        target = Pose(p, q)
        try:
            robot.servo_cartesian(target)
        except RobotError as e:
            stopped = (
                isinstance(e, ProtectiveStopError) or robot.get_safety_status().protective_stop
            )
            reason = str(e) or type(e).__name__
            break
        meas = robot.get_tcp_pose()
        t[k] = (k + 1) * dt
        cmd_p[k] = p
        cmd_q[k] = q
        meas_p[k] = meas.position
        meas_q[k] = meas.quat_wxyz
        wrench[k] = w
        if term is not None:
            terms[k] = term
        n = k + 1
        if on_tick is not None and on_tick(k, t[k], robot):
            break
    final = robot.get_tcp_pose()
    return ExecutionResult(
        t=t[:n],
        commanded_position=cmd_p[:n],
        commanded_quat_wxyz=cmd_q[:n],
        measured_position=meas_p[:n],
        measured_quat_wxyz=meas_q[:n],
        wrench_ext=wrench[:n],
        coupling=terms[:n],
        final_pose=final,
        final_commanded=target,
        stopped=stopped,
        stop_reason=reason,
    )
