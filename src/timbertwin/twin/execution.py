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
:class:`ExecutionResult`. :class:`AdaptationConfig` (in
:mod:`timbertwin.twin.admittance`) gives the coupling's gains as a Cartesian
admittance; the rest (payload compensation, bias drift, the press and hand-over
before release, the admittance's deviation shaping, settling past ``tau``) are the
small objects of :mod:`timbertwin.twin.phases`, which the loop only combines.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from timbertwin.dmp import CartesianDMP, CartesianDMPState, ForceCoupling
from timbertwin.errors import ConfigurationError, ProtectiveStopError, RobotError, SkillError
from timbertwin.robot.base import Robot
from timbertwin.spatial import FloatArray, Pose, quat_make_continuous, quat_wxyz_from_matrix
from timbertwin.twin.admittance import AdaptationConfig, AdmittanceCoupling, desired_from_replay
from timbertwin.twin.phases import (
    BiasDriftEstimate,
    DeviationShaping,
    GravityCompensation,
    HandoverPhase,
    Payload,
    Press,
    PressPhase,
    ReleasePhase,
    settle_term,
)

__all__ = [
    "AdaptationConfig",
    "AdmittanceCoupling",
    "ExecutionResult",
    "OnTick",
    "Payload",
    "Press",
    "desired_from_replay",
    "execute_skill",
]

#: ``at_release(robot, commanded T_world_tcp)``: a check made once the skill has settled.
AtRelease = Callable[[Robot, Pose], Any]

#: ``on_tick(tick_index, t_s, robot) -> stop?``: called after every control period;
#: return True to end the execution (the result is then not ``stopped``).
OnTick = Callable[[int, float, Robot], bool | None]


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
            m for the position system, rad for the orientation system); past ``tau``
            they include the term that cancels the forcing while settling.
        final_pose: measured ``T_world_tcp`` at the end.
        final_commanded: last commanded ``T_world_tcp``.
        stopped: True if the robot made a protective stop (or refused a command).
        stop_reason: the controller's reason ("" when not stopped).
        press_start_s: when the press (:class:`Press`) began [s] (inf: no press). The
            wrench after it is commanded (the tool pushes the part into its seat on
            purpose), so the force check of the verdict uses :attr:`skill_wrench_ext`.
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
    press_start_s: float = math.inf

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

    @property
    def skill_wrench_ext(self) -> FloatArray:
        """``wrench_ext`` (M, 6) of the skill itself: the samples before the press."""
        if not math.isfinite(self.press_start_s):
            return self.wrench_ext
        return self.wrench_ext[self.t <= self.press_start_s]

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


class _Recorder:
    """The executed series, preallocated for ``n_max`` control periods."""

    def __init__(self, n_max: int) -> None:
        self.t = np.empty(n_max)
        self.cmd_p = np.empty((n_max, 3))
        self.cmd_q = np.empty((n_max, 4))
        self.meas_m = np.empty((n_max, 4, 4))
        self.wrench = np.empty((n_max, 6))
        self.terms = np.zeros((n_max, 6))
        self.n = 0

    def record(
        self,
        t_s: float,
        position: FloatArray,
        quat_wxyz: FloatArray,
        T_world_tcp: FloatArray,
        wrench_ext: FloatArray,
        term: FloatArray | None,
    ) -> None:
        k = self.n
        self.t[k] = t_s
        self.cmd_p[k] = position
        self.cmd_q[k] = quat_wxyz
        self.meas_m[k] = T_world_tcp
        self.wrench[k] = wrench_ext
        if term is not None:
            self.terms[k] = term
        self.n = k + 1

    def result(
        self, final_pose: Pose, start: Pose, failed_target: Pose | None, **kw: Any
    ) -> ExecutionResult:
        """The series so far; ``failed_target``: the command the robot refused, if any."""
        n = self.n
        target = start if n == 0 else Pose(self.cmd_p[n - 1], self.cmd_q[n - 1])
        if failed_target is not None:
            target = failed_target
        meas_q = np.empty((0, 4))
        if n > 0:
            meas_q = quat_make_continuous(quat_wxyz_from_matrix(self.meas_m[:n, :3, :3]))
        return ExecutionResult(
            t=self.t[:n],
            commanded_position=self.cmd_p[:n],
            commanded_quat_wxyz=self.cmd_q[:n],
            measured_position=self.meas_m[:n, :3, 3],
            measured_quat_wxyz=meas_q,
            wrench_ext=self.wrench[:n],
            coupling=self.terms[:n],
            final_pose=final_pose,
            final_commanded=target,
            **kw,
        )


def _check_duration(name: str, value: float, *, positive: bool = False) -> float:
    ok = math.isfinite(value) and (value > 0 if positive else value >= 0)
    if not ok:
        raise ConfigurationError(f"{name} must be {'> 0' if positive else '>= 0'}, got {value}")
    return float(value)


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
    payload: Payload | None = None,
    handover: Payload | None = None,
    handover_s: float = 0.0,
    bias_window_s: float = 0.0,
    press: Press | None = None,
    at_release: AtRelease | None = None,
) -> ExecutionResult:
    """Run a (modulated) Cartesian DMP on ``robot`` with force coupling (eqs. 9, 16–17).

    Args:
        robot: a connected robot in position control, at (or near) ``cdmp.start``.
        cdmp: the skill, already re-posed for the target (``cdmp.modulated(...)``).
        coupling: the PI force coupling fed with the measured ``wrench_ext``; it is
            reset here. None: pure position control (open loop, the baseline).
        settle_s: time after the DMP's duration ``tau`` during which the loop keeps
            running so the DMP reaches its goal [s].
        max_duration_s: hard limit on the execution time [s] (None: until the end of
            the settling, press and hand-over).
        on_tick: called after every control period as ``on_tick(k, t, robot)``;
            returning True ends the run early (disturbance hooks, live displays).
        zero_ft_sensor: zero the F/T sensor before the first step (the tool is in
            free space at the skill's start: removes the tool's and stud's weight).
        start_tolerance_m, start_tolerance_rad: the measured TCP must be this close
            to ``cdmp.start``.
        payload: the load below the sensor (tool + part): its weight change since the
            zeroing is removed from the measured wrench (as a UR does with
            ``setPayload``; :class:`~timbertwin.twin.phases.GravityCompensation`), for
            the coupling and in the returned ``wrench_ext``. None: the zeroed reading.
        handover: the part whose weight the joint takes over during ``handover_s``
            after ``tau + settle_s`` (:class:`~timbertwin.twin.phases.HandoverPhase`),
            or, after a ``press``, the time over which the press ramps down. Only with
            a coupling.
        handover_s: duration of the hand-over [s] (0: none).
        bias_window_s: the first seconds of the run in which the part is surely in
            free space: the sensor's linear bias drift is estimated there and removed
            afterwards (:class:`~timbertwin.twin.phases.BiasDriftEstimate`). 0: off.
        press: seat the part before the hand-over (:class:`Press`,
            :class:`~timbertwin.twin.phases.PressPhase`; only with a coupling).
        at_release: called once as ``at_release(robot, commanded)`` when the skill and
            its settling are done (``tau + settle_s``), before the press and hand-over
            (or at the end, without them), with the last commanded ``T_world_tcp``: a
            check that moves the robot and brings it back (the extraction probe,
            :func:`~timbertwin.twin.probe.extraction_probe`). Not called after a stop.

    Returns:
        The executed time series; ``stopped`` tells whether the controller stopped.

    Raises:
        StartPoseError: the robot is too far from the skill's start (a
            :class:`~timbertwin.errors.SkillError`; nothing was commanded).
        ConfigurationError: a duration is not valid.
    """
    # --- everything is validated before anything is commanded ---------------------
    dt = float(robot.control_period_s)
    settle_s = _check_duration("settle_s", settle_s)
    handover_s = _check_duration("handover_s", handover_s)
    bias_window_s = _check_duration("bias_window_s", bias_window_s)
    if max_duration_s is not None:
        max_duration_s = _check_duration("max_duration_s", max_duration_s, positive=True)
    plan = _Timeline.of(cdmp, coupling, settle_s, max_duration_s, handover, handover_s, press)
    _check_start(robot, cdmp.start, start_tolerance_m, start_tolerance_rad)

    # --- the phases, then the loop: one control period per pass --------------------
    if zero_ft_sensor:
        robot.zero_ft_sensor()
    R = robot.get_tcp_pose().rotation_matrix
    forces = _ForceTerm(cdmp, coupling, payload, R, bias_window_s, plan.release)
    state = cdmp.initial_state()
    rec = _Recorder(max(1, round(plan.duration_s / dt)))
    failed: Pose | None = None  # the command the robot refused
    stopped, reason = False, ""
    pending = at_release
    p, q = cdmp.start.position, cdmp.start.quat_wxyz
    for k in range(rec.t.shape[0]):
        t_k = (k + 1) * dt
        if pending is not None and t_k > plan.t_release_s + 0.5 * dt:
            pending(robot, Pose(p, q))
            pending = None
            R = robot.get_tcp_matrix()[:3, :3]
        w = forces.measured(robot.get_wrench_ext(), t_k, R)
        term = forces.term(w, t_k, R, state, dt)
        state = cdmp.step(state, dt, coupling=term)
        p, q = state.position, state.quat_wxyz
        try:
            robot.servo_cartesian_pq(p, q)
        except RobotError as e:
            stopped = (
                isinstance(e, ProtectiveStopError) or robot.get_safety_status().protective_stop
            )
            reason = str(e) or type(e).__name__
            failed = Pose(p, q)
            break
        T = robot.get_tcp_matrix()
        R = T[:3, :3]
        rec.record(t_k, p, q, T, w, term)
        if on_tick is not None and on_tick(k, t_k, robot):
            break
    if pending is not None and not stopped:
        pending(robot, Pose(p, q) if rec.n else cdmp.start)
    forces.restore()
    return rec.result(
        robot.get_tcp_pose(),
        cdmp.start,
        failed,
        stop_reason=reason,
        stopped=stopped,
        press_start_s=plan.t_release_s if plan.press is not None else math.inf,
    )


@dataclass(frozen=True, eq=False)
class _Timeline:
    """When the phases of one execution happen.

    Attributes:
        t_release_s: end of the skill and its settling, ``tau + settle_s`` [s].
        duration_s: the whole run: settling, press and hand-over, capped by
            ``max_duration_s`` [s].
        press: the press, None without one or without a coupling.
        release: the press or the hand-over as a phase, None without either.
    """

    t_release_s: float
    duration_s: float
    press: Press | None
    release: ReleasePhase | None

    @classmethod
    def of(
        cls,
        cdmp: CartesianDMP,
        coupling: ForceCoupling | None,
        settle_s: float,
        max_duration_s: float | None,
        handover: Payload | None,
        handover_s: float,
        press: Press | None,
    ) -> _Timeline:
        """The timeline of :func:`execute_skill`'s (validated) arguments."""
        if coupling is None:
            press = None
        if (handover is None and press is None) or coupling is None:
            handover_s = 0.0
        t_release = float(cdmp.tau) + settle_s
        release: ReleasePhase | None = None
        if press is not None:
            release = PressPhase(press, t_release, handover_s)
        elif handover is not None and handover_s > 0.0:
            release = HandoverPhase(handover, t_release, handover_s)
        duration = t_release + (press.duration_s if press is not None else 0.0) + handover_s
        if max_duration_s is not None:
            duration = min(duration, max_duration_s)
        return cls(t_release, duration, press, release)


class _ForceTerm:
    """The coupling term of one control period, from the measured ``wrench_ext``.

    Combines the phases of :mod:`timbertwin.twin.phases` in a fixed order: payload
    compensation and bias drift on the measured wrench (:meth:`measured`), then the
    release phase, the coupling (eqs. 16–17), the admittance's deviation shaping and
    the settling term (:meth:`term`). Built after the sensor is zeroed (``R_world_tcp``
    is the TCP orientation there); resets the coupling.
    """

    def __init__(
        self,
        cdmp: CartesianDMP,
        coupling: ForceCoupling | None,
        payload: Payload | None,
        R_world_tcp: FloatArray,
        bias_window_s: float,
        release: ReleasePhase | None,
    ) -> None:
        self.gravity = GravityCompensation(payload, R_world_tcp) if payload is not None else None
        self.drift = BiasDriftEstimate(bias_window_s) if bias_window_s > 0.0 else None
        if coupling is not None:
            coupling.reset()
        self.coupling = coupling
        self.shaping: DeviationShaping | None = None
        if isinstance(coupling, AdmittanceCoupling):
            self.shaping = DeviationShaping(cdmp, coupling)
        self.band_f = coupling.dead_band_force_n if coupling is not None else 0.0
        self.release = release

    def measured(self, wrench_ext: FloatArray, t_s: float, R_world_tcp: FloatArray) -> FloatArray:
        """The measured ``wrench_ext`` (6,) less the payload's weight change and the drift."""
        w = np.asarray(wrench_ext, dtype=np.float64)
        if self.gravity is not None:
            w = self.gravity.remove(w, R_world_tcp)
        if self.drift is not None:
            w = self.drift.correct(w, t_s)
        return w

    def term(
        self,
        w: FloatArray,
        t_s: float,
        R_world_tcp: FloatArray,
        state: CartesianDMPState,
        dt: float,
    ) -> FloatArray | None:
        """``[F_c, M_c]`` (6,) added to eq. 9 this period, None when there is none."""
        coupling, shaping = self.coupling, self.shaping
        w_used = w
        phase = self.release.apply(w, t_s, R_world_tcp) if self.release is not None else None
        if phase is not None and coupling is not None:
            w_used, scale, band_factor = phase
            if shaping is not None:
                shaping.coupling.translation_scale = scale
            coupling.dead_band_force_n = self.band_f * band_factor
        term = coupling.update(w_used, dt) if coupling is not None else None
        if shaping is not None and term is not None:
            term = shaping.add(term, state, dt)
        hold = settle_term(state)
        if hold is not None:
            term = hold if term is None else term + hold
        return term

    def restore(self) -> None:
        """Give the coupling back its dead band."""
        if self.coupling is not None:
            self.coupling.dead_band_force_n = self.band_f


class StartPoseError(SkillError):
    """The robot is too far from the skill's start: nothing was commanded (a step that
    cannot start, which the twin treats like any failed execution)."""


def _check_start(robot: Robot, start: Pose, tol_m: float, tol_rad: float) -> None:
    d_m, d_rad = robot.get_tcp_pose().distance(start)
    if d_m > tol_m or d_rad > tol_rad:
        raise StartPoseError(
            f"the robot's TCP is {d_m * 1e3:.1f} mm / {math.degrees(d_rad):.1f}° from the "
            f"skill's start; at most {tol_m * 1e3:.1f} mm / "
            f"{math.degrees(tol_rad):.1f}° is allowed: move to cdmp.start first"
        )
