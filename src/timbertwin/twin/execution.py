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
:mod:`timbertwin.twin.execution_coupling`) gives the coupling's gains as a Cartesian
admittance; its :class:`AdmittanceCoupling` also shapes the deviation from the nominal
DMP motion, which runs alongside here, uncoupled.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from timbertwin.dmp import CartesianDMP, CartesianDMPState, ForceCoupling
from timbertwin.errors import ConfigurationError, ProtectiveStopError, RobotError, SkillError
from timbertwin.robot.base import Robot
from timbertwin.spatial import FloatArray, Pose, quat_make_continuous, quat_wxyz_from_matrix
from timbertwin.twin.execution_coupling import (
    AdaptationConfig,
    AdmittanceCoupling,
    Payload,
    Press,
    desired_from_replay,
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


def _settle(state: CartesianDMPState) -> FloatArray | None:
    """Past ``tau``: a term cancelling the forcing, so the DMP settles on its goal.

    Beyond the demonstration's duration the learned forcing term (eq. 6) is an
    extrapolation: with the last basis function dominating, ``f = s w_K`` stays large
    (measured: a taught 13.6 s skill drifted 7 mm from its goal 0.5 s after ``tau`` and
    20 mm after 1 s, pushing a seated stud into a protective stop). During
    ``settle_s`` the loop therefore runs the attractor and the coupling only. When the
    DMP's forcing is zero past ``tau`` this is a no-op.
    """
    if state.t < state.tau:
        return None
    return -np.asarray(state.forcing, dtype=np.float64)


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
        payload: the load below the sensor (tool + part, :class:`Payload`): its weight
            change since the zeroing is removed from the measured wrench (as a UR does
            with ``setPayload``), for the coupling and in the returned ``wrench_ext``.
            None: the zeroed reading is used as it is.
        handover: the part (:class:`Payload`) whose weight the joint takes over during
            ``handover_s`` after ``tau + settle_s``: the coupling's desired wrench ramps
            to :meth:`Payload.weight_wrench` while the translational stiffness of an
            :class:`AdmittanceCoupling` ramps to zero, so the tool lets the part settle
            on its seat as gravity would, and opening the gripper changes little.
            Only with a coupling. Without it a stud held off-centre in its clearance
            drops onto the neck when released and rolls on it: measured, 0.4 mm of
            clearance turned into 1.4° about the neck axis (ratio hole radius to
            clearance, 18.5 mm / 0.5 mm).
        handover_s: duration of the hand-over [s] (0: none).
        press: seat the part before the hand-over (:class:`Press`, only with a
            coupling): for ``press.duration_s`` after ``tau + settle_s`` the desired
            wrench ramps to ``press.force_n`` along the joint normal, the translational
            stiffness to zero, and the measured torque about the neck axis is ignored
            (the orientation about it stays at the nominal final one); a decaying
            dither across the neck axis slides the part past friction. The hand-over
            that follows then ramps the press down to ``press.release_force_n`` (instead
            of to the part's weight), still holding the neck axis. Measured: see
            :class:`Press` and BENCHMARKS.md ("Campaign").
        bias_window_s: the first seconds of the run in which the part is known to be
            in free space (from the design's approach phase): the sensor's bias drift is
            estimated there by least squares of the (compensated) wrench on ``t``
            through the origin (the drift starts at the zeroing), and ``rate * t`` is
            removed afterwards. A linear drift of up to 0.2 N/s per axis (the paper
            profile) is 2 N after 10 s: as much as the dead band, and enough to press a
            stud against the side of its clearance during the hand-over. 0: off.

    Returns:
        The executed time series; ``stopped`` tells whether the controller stopped.

    Raises:
        SkillError: the robot is too far from the skill's start.
        ConfigurationError: a duration is not positive.
    """
    dt = float(robot.control_period_s)
    if not (math.isfinite(settle_s) and settle_s >= 0):
        raise ConfigurationError(f"settle_s must be >= 0, got {settle_s}")
    if not (math.isfinite(handover_s) and handover_s >= 0):
        raise ConfigurationError(f"handover_s must be >= 0, got {handover_s}")
    if coupling is None:
        press = None
    if (handover is None and press is None) or coupling is None:
        handover_s = 0.0
    t_press = float(cdmp.tau) + settle_s
    press_s = press.duration_s if press is not None else 0.0
    t_handover = t_press + press_s
    duration = t_handover + handover_s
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
    # SimRobot's T_world_tcp as a 4x4 matrix skips a Pose per tick
    tcp_matrix = getattr(robot, "get_tcp_matrix", None)
    tcp_matrix = tcp_matrix if callable(tcp_matrix) else None
    meas_m = np.empty((n_max, 4, 4)) if tcp_matrix is not None else np.empty((0, 4, 4))
    # ... and its servo_cartesian_pq skips building the commanded Pose (same numbers)
    servo_pq = getattr(robot, "servo_cartesian_pq", None)
    servo_pq = servo_pq if callable(servo_pq) else None

    if zero_ft_sensor:
        robot.zero_ft_sensor()
    # gravity compensation (floats: called at 500 Hz); R = the TCP orientation now
    R = robot.get_tcp_pose().rotation_matrix
    comp = payload is not None
    if payload is not None:
        g_m = payload.mass_kg * 9.81
        f0x, f0y, f0z = payload.weight_in_tcp(R).tolist()
        cx, cy, cz = payload.com_tcp_m
    if coupling is not None:
        coupling.reset()
    state = cdmp.initial_state()
    shaping = coupling if isinstance(coupling, AdmittanceCoupling) else None
    if shaping is not None:
        shaping.translation_scale = 1.0
    band_f = coupling.dead_band_force_n if coupling is not None else 0.0
    nominal = cdmp.initial_state() if shaping is not None else None
    stopped = False
    reason = ""
    target = start
    failed = False  # a servo command raised: ``target`` is the one that failed
    n = 0
    if not (math.isfinite(bias_window_s) and bias_window_s >= 0):
        raise ConfigurationError(f"bias_window_s must be >= 0, got {bias_window_s}")
    if press is not None:
        n_x, n_y, n_z = press.normal_world
        a_x, a_y, a_z = press.axis_world
        # the dither's direction: across the neck axis and the normal (joint y)
        d_x, d_y, d_z = a_y * n_z - a_z * n_y, a_z * n_x - a_x * n_z, a_x * n_y - a_y * n_x
    sum_tw = np.zeros(6)
    sum_tt = 0.0
    rate: FloatArray | None = None
    for k in range(n_max):
        w = np.asarray(robot.get_wrench_ext(), dtype=np.float64)
        if comp:
            (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R.tolist()
            ax = -(r00 * f0x + r01 * f0y + r02 * f0z)
            ay = -(r10 * f0x + r11 * f0y + r12 * f0z)
            az = -g_m - (r20 * f0x + r21 * f0y + r22 * f0z)
            rx = r00 * cx + r01 * cy + r02 * cz
            ry = r10 * cx + r11 * cy + r12 * cz
            rz = r20 * cx + r21 * cy + r22 * cz
            w = w - np.array([ax, ay, az, ry * az - rz * ay, rz * ax - rx * az, rx * ay - ry * ax])
        t_k = (k + 1) * dt
        if bias_window_s > 0.0:
            if t_k <= bias_window_s:
                sum_tw += t_k * w
                sum_tt += t_k * t_k
            else:
                if rate is None:
                    rate = sum_tw / sum_tt
                w = w - rate * t_k
        w_used = w
        if press is not None and t_k > t_press:
            f_d = 0.0  # the dither, across the neck axis and the normal
            if t_k <= t_handover:
                s_d = t_k - t_press
                u = min(1.0, s_d / (press.ramp_share * press_s))
                u = u * u * (3.0 - 2.0 * u)
                f_press, hold_neck, scale = u * press.force_n, u, 1.0 - u
                if press.dither_force_n > 0.0:
                    amp = press.dither_force_n * u * (1.0 - s_d / press_s)
                    f_d = amp * math.sin(2.0 * math.pi * press.dither_hz * s_d)
            else:
                v = min(1.0, (t_k - t_handover) / (0.6 * handover_s)) if handover_s > 0 else 1.0
                v = v * v * (3.0 - 2.0 * v)
                f_press = press.force_n + v * (press.release_force_n - press.force_n)
                hold_neck, scale = 1.0, 0.0
            m_neck = hold_neck * float(w[3] * a_x + w[4] * a_y + w[5] * a_z)
            fx = f_press * n_x + f_d * d_x
            fy = f_press * n_y + f_d * d_y
            fz = f_press * n_z + f_d * d_z
            w_used = w - np.array([fx, fy, fz, m_neck * a_x, m_neck * a_y, m_neck * a_z])
            if shaping is not None:
                shaping.translation_scale = scale
            if coupling is not None:
                coupling.dead_band_force_n = band_f * (0.4 + 0.6 * scale)
        elif handover_s > 0.0 and handover is not None and (k + 1) * dt > t_handover:
            u = min(1.0, ((k + 1) * dt - t_handover) / (0.6 * handover_s))
            u = u * u * (3.0 - 2.0 * u)
            w_used = w - u * handover.weight_wrench(R)
            if shaping is not None:
                shaping.translation_scale = 1.0 - u
            if coupling is not None:
                coupling.dead_band_force_n = band_f * (1.0 - 0.6 * u)
        term = coupling.update(w_used, dt) if coupling is not None else None
        if shaping is not None and nominal is not None and term is not None:
            term = term + shaping.shaping(
                state.position,
                state.z,
                state.quat_wxyz,
                state.eta,
                nominal.position,
                nominal.z,
                nominal.quat_wxyz,
                nominal.eta,
            )
            cdmp.step(nominal, dt, coupling=_settle(nominal))
        hold = _settle(state)
        if hold is not None:
            term = hold if term is None else term + hold
        state = cdmp.step(state, dt, coupling=term)
        p, q = state.position, state.quat_wxyz
        try:
            if servo_pq is not None:
                servo_pq(p, q)
            else:
                robot.servo_cartesian(Pose(p, q))
        except RobotError as e:
            stopped = (
                isinstance(e, ProtectiveStopError) or robot.get_safety_status().protective_stop
            )
            reason = str(e) or type(e).__name__
            target, failed = Pose(p, q), True
            break
        t[k] = (k + 1) * dt
        cmd_p[k] = p
        cmd_q[k] = q
        if tcp_matrix is not None:  # fast path: orientations converted once, at the end
            meas_m[k] = tcp_matrix()
            R = meas_m[k, :3, :3]
        else:
            meas = robot.get_tcp_pose()
            meas_p[k] = meas.position
            meas_q[k] = meas.quat_wxyz
            if comp or handover_s > 0.0:
                R = meas.rotation_matrix
        wrench[k] = w
        if term is not None:
            terms[k] = term
        n = k + 1
        if on_tick is not None and on_tick(k, t[k], robot):
            break
    if coupling is not None:
        coupling.dead_band_force_n = band_f
    if not failed and n > 0:
        target = Pose(cmd_p[n - 1], cmd_q[n - 1])
    if tcp_matrix is not None and n > 0:
        meas_p[:n] = meas_m[:n, :3, 3]
        meas_q[:n] = quat_make_continuous(quat_wxyz_from_matrix(meas_m[:n, :3, :3]))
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
        press_start_s=t_press if press is not None else math.inf,
    )
