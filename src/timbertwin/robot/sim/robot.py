"""``SimRobot``: the :class:`~timbertwin.robot.base.Robot` interface on a MuJoCo cell.

Timing: physics at ``SimSceneSpec.timestep_s`` (1 ms), control at 500 Hz: every command
tick sets position-actuator targets and advances 2 ms. Joint control is a stiff PD
(position actuators with ``kp``, ``kv``, torque limits as ``forcerange``, gravity
compensation through the actuators) plus a slow integral term on the target (as a
real controller removes the sag under a payload), so pressing against an obstacle
raises the contact force until the protective stop.

Safety (UR-style default, :class:`WrenchLimit`): the noise-free external wrench at the
TCP, low-passed at 20 Hz, must stay under 150 N and 25 N·m; a diverging step (MuJoCo
bad qacc / qvel / qpos warning or non-finite state) is undone and also becomes a
protective stop. The tick that detects it returns; the next motion command raises
:class:`~timbertwin.errors.ProtectiveStopError` until :meth:`reset_protective_stop`.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from timbertwin.errors import ConfigurationError, ProtectiveStopError, RobotError
from timbertwin.robot.base import Robot, SafetyStatus
from timbertwin.robot.ik import flange_fast, homogeneous_from_pq, matrix_from_frame12
from timbertwin.robot.sim.cell import SimSceneSpec
from timbertwin.robot.sim.scene import SceneMixin
from timbertwin.robot.sim.sensor import LowPass, SensorSpec
from timbertwin.robot.sim.servo import ServoIK, trapezoid_profile
from timbertwin.robot.ur10e import MAX_JOINT_SPEED_RAD_S, UR10E_GEOMETRY, check_joints
from timbertwin.spatial import FloatArray, Pose, quat_angle, quat_slerp
from timbertwin.spatial.quaternion import UNIT_NORM_EXACT, UNIT_NORM_TOLERANCE


@dataclass(frozen=True)
class WrenchLimit:
    """Protective-stop thresholds on the filtered true ``wrench_ext`` at the TCP.

    Attributes:
        force_n: limit on the force norm [N] (UR's default TCP force limit: 150 N).
        torque_nm: limit on the torque norm [N·m]. UR has no TCP torque limit; 25 N·m
            is 100 N at the end of a 0.5 m stud held at its middle (10 N·m tripped when
            merely setting a slightly tilted stud down on the table).
        cutoff_hz: low-pass applied before the comparison [Hz].
    """

    force_n: float = 150.0
    torque_nm: float = 25.0
    cutoff_hz: float = 20.0

    def __post_init__(self) -> None:
        if not (self.force_n > 0 and self.torque_nm > 0 and 0 < self.cutoff_hz < 250):
            raise ConfigurationError(
                f"WrenchLimit needs force_n > 0, torque_nm > 0, 0 < cutoff_hz < 250; got {self}"
            )


#: Integral gain on the joint error [1/s] and the bound of its correction [rad].
INTEGRAL_GAIN_PER_S = 8.0
INTEGRAL_LIMIT_RAD = 0.005
#: Joint damping of free drive [N·m·s/rad] (the arm glides, it does not drift).
FREE_DRIVE_DAMPING = (25.0, 25.0, 12.0, 2.0, 2.0, 2.0)


class SimRobot(SceneMixin, Robot):
    """The simulated UR10e cell (see the module docstring).

    Args:
        cell: the cell; None builds the default :class:`SimSceneSpec` (UR10e on a table, a
            fixed receiving stud, a stud to insert in the stock position).
        rng: source of sensor noise; None uses ``np.random.default_rng(0)``.
        sensor: noise / bias / filter of the wrist F/T sensor.
        wrench_limit: protective-stop thresholds; None disables the wrench check.
        arm_contact_hz: if given, the arm's contacts (:meth:`arm_contacts`, the grasp
            left out) are read this often [Hz] while the physics runs and kept in
            :attr:`arm_contact_log`; None (the default) reads none.
        stop_on_arm_contact: an arm contact so read is a protective stop, as the real
            arm's collision detection makes it (it feels a link's contact in its joint
            torques, which the wrist's F/T sensor does not).
        held_stud_may_touch: if given, the stud in the gripper counts as part of the arm
            for :meth:`arm_contacts`, and its contacts with anything but these studs (by
            name: the stud it is joined to) are arm contacts too ("stud_inserted touches
            stud_S05"); None (the default) leaves the held stud out.
        record_motion: keep the arm's joints and the grasped stud's pose at each read of
            ``arm_contact_hz`` in :attr:`motion_log` (what the arm swept: the twin
            checks that two robots working at once never came near each other).
    """

    def __init__(
        self,
        cell: SimSceneSpec | None = None,
        rng: np.random.Generator | None = None,
        sensor: SensorSpec | None = None,
        wrench_limit: WrenchLimit | None = WrenchLimit(),
        arm_contact_hz: float | None = None,
        stop_on_arm_contact: bool = False,
        held_stud_may_touch: Iterable[str] | None = None,
        record_motion: bool = False,
    ) -> None:
        if record_motion and arm_contact_hz is None:
            raise ConfigurationError("record_motion needs arm_contact_hz (its sampling rate)")
        #: ``(time [s], joints [rad], grasped stud's name or None, its pose or None)`` at
        #: each read of ``arm_contact_hz`` (``record_motion``), in order
        self.motion_log: list[tuple[float, tuple[float, ...], str | None, Pose | None]] = []
        self._record_motion = bool(record_motion)
        if arm_contact_hz is not None and not (
            math.isfinite(arm_contact_hz) and arm_contact_hz > 0
        ):
            raise ConfigurationError(f"arm_contact_hz must be > 0, got {arm_contact_hz}")
        #: ``(time [s], arm body, other body)`` of every arm contact read (see
        #: ``arm_contact_hz``), in order
        self.arm_contact_log: list[tuple[float, str, str]] = []
        self._arm_contact_hz = arm_contact_hz
        self._stop_on_arm_contact = bool(stop_on_arm_contact)
        self._held_may_touch = None if held_stud_may_touch is None else tuple(held_stud_may_touch)
        self._contact_every = 0
        self._contact_countdown = 0
        self.cell = SimSceneSpec() if cell is None else cell
        if not isinstance(self.cell, SimSceneSpec):
            raise ConfigurationError(f"cell must be a SimSceneSpec, got {type(cell).__name__}")
        names = [st.name for st in self.cell.studs]
        unknown = [n for n in self._held_may_touch or () if n not in names]
        if unknown:
            raise ConfigurationError(
                f"held_stud_may_touch names studs not in the cell: {unknown}; studs: {names}"
            )
        self.rng = np.random.default_rng(0) if rng is None else rng
        self.sensor_spec = SensorSpec() if sensor is None else sensor
        self.wrench_limit = wrench_limit
        self._model: Any = None
        self._data: Any = None

    # --- lifecycle ----------------------------------------------------------------
    def connect(self) -> None:
        """Compile the cell and place the arm at ``cell.initial_joints`` (at rest)."""
        import mujoco

        from timbertwin.robot.sim.mjcf import JOINT_KP, JOINT_KV, cell_xml
        from timbertwin.robot.sim.physics import CellIds, Snapshot, external_wrench_list
        from timbertwin.robot.sim.sensor import FTSensor

        if self._model is not None:
            return
        m = mujoco.MjModel.from_xml_string(cell_xml(self.cell))
        d = mujoco.MjData(m)
        self._model, self._data = m, d
        self._ids = CellIds.from_model(m, [s.name for s in self.cell.studs])
        self._kp = np.array(JOINT_KP)
        self._kv = np.array(JOINT_KV)
        self._n_sub = round(self.control_period_s / self.cell.timestep_s)
        q0 = np.array(self.cell.initial_joints)
        d.qpos[:6] = q0
        d.ctrl[:6] = q0
        mujoco.mj_forward(m, d)
        self._q_cmd = q0.copy()
        self._integral = [0.0] * 6
        self._servo = ServoIK(self.control_period_s)
        self._T_base_world = self.cell.base_pose.inverse().as_matrix()
        self._T_world_base = self.cell.base_pose.as_matrix()
        # I @ T is T exactly: skip that product when the arm stands at the world origin
        self._base_at_origin = bool(np.array_equal(self._T_world_base, np.eye(4)))
        self._T_flange_tcp = self.cell.tool.tcp_in_flange.as_matrix()
        self._T_tcp_flange = np.linalg.inv(self._T_flange_tcp)
        self._ft = FTSensor(self.sensor_spec, self.control_period_s, self.rng)
        lim = self.wrench_limit
        self._stop_filter = LowPass(lim.cutoff_hz if lim else None, self.control_period_s)
        self._true = np.zeros(6)
        self._status = SafetyStatus()
        self._free_drive = False
        self._grasped: str | None = None
        self._operator = np.zeros(6)
        self._stud_wrench: dict[str, FloatArray] = {}
        self._renderers: dict[tuple[int, int], Any] = {}
        self._snap = Snapshot(m, d)
        # per-tick fast path: functions, views of mjData's buffers (stable for the
        # life of d), ids and constants looked up once
        self._mj_step = mujoco.mj_step
        self._wrench_list = external_wrench_list
        self._qpos6 = d.qpos[:6]
        self._qvel = d.qvel
        self._ctrl6 = d.ctrl[:6]
        self._sensor6 = d.sensordata[:6]
        self._tcp_xpos = d.site_xpos[self._ids.tcp_site]
        self._ft_xpos = d.site_xpos[self._ids.ft_site]
        self._ft_R = d.site_xmat[self._ids.ft_site].reshape(3, 3)
        self._integral_step = INTEGRAL_GAIN_PER_S * self.control_period_s
        self._half_period = 0.5 * self.control_period_s
        tool = self._ids.tool_body
        self._bodies_free = ([tool], [int(m.body_rootid[tool])])
        self._bodies_grasped = {
            n: ([tool, b], [int(m.body_rootid[tool]), int(m.body_rootid[b])])
            for n, b in self._ids.stud_body.items()
        }
        self._discrete_dirty = True
        self._arm_bodies: set[int] | None = None
        if self._arm_contact_hz is not None:
            ticks = 1.0 / (self._arm_contact_hz * self.control_period_s)
            self._contact_every = max(1, round(ticks))
            self._contact_countdown = self._contact_every
        self._init_scene()
        # let contacts settle (studs resting on the table), then start the sensor
        for _ in range(5):
            self._tick()
        self._ft.start(self._raw_sensor())
        self._stop_filter.reset(self._true)

    def disconnect(self) -> None:
        """Drop the simulation (and the renderers); safe to call twice."""
        for r in getattr(self, "_renderers", {}).values():
            r.close()
        self._renderers = {}
        self._model = None
        self._data = None

    def _need(self) -> Any:
        if self._data is None:
            raise RobotError(
                "SimRobot is not connected: use `with SimRobot() as robot:` or call connect()"
            )
        return self._data

    # --- the control tick -----------------------------------------------------------
    def _raw_sensor(self) -> FloatArray:
        return np.asarray(self._data.sensordata[:6], dtype=np.float64).copy()

    def _tick(self) -> None:
        """Advance one control period holding ``self._q_cmd`` (or free drive / stop).

        Written on Python floats (6-vectors) with mjData views cached at connect: the
        numbers are those of the array formulation, operation for operation.
        """
        m, d = self._model, self._data
        snap = self._snap
        snap.save(d)
        if self._discrete_dirty:
            snap.save_discrete(d)
            self._discrete_dirty = False
        if self._operator_on or self._stud_wrench:
            self._apply_external_wrenches()
        status = self._status
        if not self._free_drive:
            q_cmd = self._q_cmd.tolist()
            if not status.protective_stop:
                q = self._qpos6.tolist()
                k, lim, integ = self._integral_step, INTEGRAL_LIMIT_RAD, self._integral
                self._integral = integ = [
                    min(max(i + k * (c - p), -lim), lim)
                    for i, c, p in zip(integ, q_cmd, q, strict=True)
                ]
            else:
                integ = self._integral
            self._ctrl6[:] = list(map(operator.add, q_cmd, integ))
        # nothing runs between the physics steps of one period (sensor at 500 Hz)
        self._mj_step(m, d, self._n_sub)
        # MuJoCo resets mjData (time -> 0) when qacc / qvel / qpos go bad
        if d.time < snap.time + self._half_period or not math.isfinite(sum(self._qvel.tolist())):
            snap.restore(m, d)
            self._stop("simulation diverged (MuJoCo bad qacc/qvel/qpos); step undone")
            return
        self._ft.update_list(self._sensor6.tolist())
        if self._grasped is None:
            bodies, roots = self._bodies_free
        else:
            bodies, roots = self._bodies_grasped[self._grasped]
        true = self._wrench_list(d, bodies, roots, self._tcp_xpos.tolist())
        self._true = np.array(true)
        w = self._stop_filter.update_list(true)
        lim_w = self.wrench_limit
        if lim_w is not None and not status.protective_stop:
            f = math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
            t = math.sqrt(w[3] * w[3] + w[4] * w[4] + w[5] * w[5])
            if f > lim_w.force_n or t > lim_w.torque_nm:
                self._stop(
                    f"TCP wrench limit exceeded: |F| = {f:.1f} N (limit {lim_w.force_n:g} N), "
                    f"|M| = {t:.2f} N·m (limit {lim_w.torque_nm:g} N·m)"
                )
        if self._contact_every:
            self._contact_countdown -= 1
            if self._contact_countdown <= 0:
                self._contact_countdown = self._contact_every
                self._read_arm_contacts()
                if self._record_motion:
                    g = self._grasped
                    self.motion_log.append(
                        (
                            float(self._data.time),
                            tuple(self._qpos6.tolist()),
                            g,
                            None if g is None else self.stud_pose(g),
                        )
                    )

    def _read_arm_contacts(self) -> None:
        hits = self.arm_contacts(grasp_stud=self._grasped or self._gripping)
        if not hits:
            return
        t = float(self._data.time)
        self.arm_contact_log.extend((t, a, o) for a, o in hits)
        if self._stop_on_arm_contact and not self._status.protective_stop:
            what = ", ".join(f"{a} touches {o}" for a, o in hits)
            self._stop(f"arm contact: {what}")

    def _stop(self, reason: str) -> None:
        d = self._data
        self._status = SafetyStatus(True, reason, float(d.time))
        self._q_cmd = d.qpos[:6].copy()
        self._integral = [0.0] * 6
        d.ctrl[:6] = self._q_cmd
        self._discrete_dirty = True
        if self._free_drive:
            self._set_gains(free=False)
            self._free_drive = False

    def _check_can_move(self) -> None:
        self._need()
        if self._status.protective_stop:
            raise ProtectiveStopError(
                f"protective stop at t = {self._status.time_s:.3f} s: {self._status.reason}; "
                f"call reset_protective_stop() first"
            )
        if self._free_drive:
            raise RobotError("free drive is on: call set_free_drive(False) before moving")

    def _set_gains(self, free: bool) -> None:
        m = self._model
        m.actuator_gainprm[:6, 0] = 0.0 if free else self._kp
        m.actuator_biasprm[:6, 1] = 0.0 if free else -self._kp
        m.actuator_biasprm[:6, 2] = -np.array(FREE_DRIVE_DAMPING) if free else -self._kv

    # --- state ----------------------------------------------------------------------
    def get_time(self) -> float:
        """Simulation time [s] since connect."""
        return float(self._need().time)

    def get_joint_positions(self) -> FloatArray:
        """Measured joints (6,) [rad]."""
        return np.asarray(self._need().qpos[:6], dtype=np.float64).copy()

    def get_joint_velocities(self) -> FloatArray:
        """Measured joint velocities (6,) [rad/s]."""
        return np.asarray(self._need().qvel[:6], dtype=np.float64).copy()

    def get_tcp_matrix(self) -> FloatArray:
        """``T_world_tcp`` as a 4x4 matrix from the measured joints (fast path)."""
        self._need()
        T = matrix_from_frame12(flange_fast(UR10E_GEOMETRY, self._qpos6.tolist()))
        if not self._base_at_origin:
            T = self._T_world_base @ T
        out: FloatArray = T @ self._T_flange_tcp
        return out

    def get_tcp_pose(self) -> Pose:
        """Measured ``T_world_tcp`` (forward kinematics of the measured joints)."""
        from timbertwin.robot.ik import quat_wxyz_from_rotation

        T = self.get_tcp_matrix()
        return Pose(T[:3, 3], quat_wxyz_from_rotation(T[:3, :3]))

    @property
    def tcp_in_flange(self) -> Pose:
        """``T_flange_tcp``: the tool's TCP offset (z out of the flange)."""
        return self.cell.tool.tcp_in_flange

    def get_wrench_ext(self) -> FloatArray:
        """Measured ``wrench_ext`` (6,) [N, N·m]: noisy, filtered, zeroed, TCP, world."""
        self._need()
        # wrench_ext_from_sensor on floats (the same operations; the rotations by R stay
        # numpy products so that the numbers are those of the array version)
        z = np.array(self._ft.reading_list())
        R = self._ft_R
        f0, f1, f2 = (R @ z[:3]).tolist()
        m0, m1, m2 = (R @ z[3:]).tolist()
        F0, F1, F2 = -f0, -f1, -f2
        ps, pt = self._ft_xpos.tolist(), self._tcp_xpos.tolist()
        r0, r1, r2 = ps[0] - pt[0], ps[1] - pt[1], ps[2] - pt[2]
        return np.array(
            [
                F0,
                F1,
                F2,
                -m0 + (r1 * F2 - r2 * F1),
                -m1 + (r2 * F0 - r0 * F2),
                -m2 + (r0 * F1 - r1 * F0),
            ]
        )

    def true_wrench_ext(self, filtered: bool = False) -> FloatArray:
        """Noise-free external wrench on tool + grasped stud at the TCP, world frame (6,).

        Contacts, operator and applied wrenches; not gravity or inertia. ``filtered``
        returns the 20 Hz low-passed value that the protective stop compares.
        """
        self._need()
        return (self._stop_filter.y if filtered else self._true).copy()

    def zero_ft_sensor(self) -> None:
        """``zeroFtSensor``: the current filtered reading becomes the zero."""
        self._need()
        self._ft.set_zero()

    def get_safety_status(self) -> SafetyStatus:
        """Protective-stop state."""
        self._need()
        return self._status

    # --- motion ---------------------------------------------------------------------
    def servo_cartesian(self, T_world_tcp: Pose) -> None:
        """Track ``T_world_tcp`` for one 2 ms period (IK inside, see :mod:`.servo`).

        Raises:
            ProtectiveStopError: stopped earlier; RobotError: free drive is on;
            UnreachableError: no IK solution at all (nothing moves).
        """
        self._check_can_move()
        T_w = homogeneous_from_pq(T_world_tcp.position, T_world_tcp.quat_wxyz)
        T = (T_w if self._base_at_origin else self._T_base_world @ T_w) @ self._T_tcp_flange
        self._q_cmd = self._servo.solve(T, self._q_cmd)
        self._tick()

    def servo_cartesian_pq(self, position: FloatArray, quat_wxyz: FloatArray) -> None:
        """``servo_cartesian(Pose(position, quat_wxyz))`` without building the Pose.

        The control-rate path of :func:`~timbertwin.twin.execution.execute_skill`: the
        same validation and renormalisation as :class:`Pose`, the same numbers. Written
        out rather than shared with ``Pose`` for speed (BENCHMARKS.md, "Measured notes
        moved from docstrings"); ``tests/test_robot_sim_fastpaths.py`` keeps the two in
        step.
        """
        px, py, pz = position.tolist()
        qw, qx, qy, qz = quat_wxyz.tolist()
        n = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        if not (
            math.isfinite(px)
            and math.isfinite(py)
            and math.isfinite(pz)
            and math.isfinite(n)
            and abs(n - 1.0) <= UNIT_NORM_TOLERANCE
        ):
            self.servo_cartesian(Pose(position, quat_wxyz))  # raises with Pose's message
            return
        if abs(n - 1.0) > UNIT_NORM_EXACT:  # as Pose does
            qw, qx, qy, qz = qw / n, qx / n, qy / n, qz / n
        self._check_can_move()
        T_w = homogeneous_from_pq((px, py, pz), (qw, qx, qy, qz))  # type: ignore[arg-type]
        T = (T_w if self._base_at_origin else self._T_base_world @ T_w) @ self._T_tcp_flange
        self._q_cmd = self._servo.solve(T, self._q_cmd)
        self._tick()

    def servo_joints(self, joints: FloatArray) -> None:
        """Command joints (6,) [rad] for one period (``servoJ``); speed-limited."""
        self._check_can_move()
        q = check_joints(joints)
        step = MAX_JOINT_SPEED_RAD_S * self.control_period_s
        self._q_cmd = self._q_cmd + np.clip(q - self._q_cmd, -step, step)
        self._tick()

    def _run_path(self, path: FloatArray) -> None:
        for q in path:
            self._q_cmd = q
            self._tick()
            if self._status.protective_stop:
                self._check_can_move()
        self._settle()

    def _settle(self, max_s: float = 1.0) -> None:
        """Hold the last target until the arm is on it (1e-5 rad) and still, at most max_s."""
        d = self._data
        for _ in range(round(max_s / self.control_period_s)):
            self._tick()
            if self._status.protective_stop:
                self._check_can_move()
            err = float(np.max(np.abs(d.qpos[:6] - self._q_cmd)))
            if err < 1e-5 and float(np.max(np.abs(d.qvel[:6]))) < 1e-3:
                break

    def move_joints(
        self, joints: FloatArray, speed_rad_s: float = 1.05, acceleration_rad_s2: float = 1.4
    ) -> None:
        """``moveJ``: synchronised trapezoidal joint move, blocking, then settle."""
        self._check_can_move()
        q1 = check_joints(joints, "move_joints target")
        if not (speed_rad_s > 0 and acceleration_rad_s2 > 0):
            raise ConfigurationError("speed_rad_s and acceleration_rad_s2 must be > 0")
        q0 = self._q_cmd.copy()
        dq = q1 - q0
        big = np.maximum(np.abs(dq), 1e-12)
        v = float(np.min(np.minimum(speed_rad_s, MAX_JOINT_SPEED_RAD_S) / big))
        a = float(np.min(acceleration_rad_s2 / big))
        s = trapezoid_profile(1.0, v, a, self.control_period_s)
        self._run_path(q0 + s[:, None] * dq)

    def inverse_kinematics(self, T_world_tcp: Pose) -> FloatArray:
        """UR10e closed-form IK for ``T_world_tcp``, the solution nearest the measured joints."""
        from timbertwin.robot.ur10e import inverse_kinematics

        T = self.cell.base_pose.inverse() @ T_world_tcp @ self.tcp_in_flange.inverse()
        return inverse_kinematics(T, self.get_joint_positions())

    def move_linear(
        self, T_world_tcp: Pose, speed_m_s: float = 0.25, acceleration_m_s2: float = 1.2
    ) -> None:
        """``moveL``: straight TCP line (slerp orientation), every point IK-checked first.

        Raises:
            UnreachableError: some point of the line has no solution near the previous
                one (before anything moves).
        """
        from timbertwin.robot.ur10e import inverse_kinematics

        self._check_can_move()
        if not (speed_m_s > 0 and acceleration_m_s2 > 0):
            raise ConfigurationError("speed_m_s and acceleration_m_s2 must be > 0")
        P0 = self.get_tcp_pose()
        length = max(
            float(np.linalg.norm(T_world_tcp.position - P0.position)),
            0.2 * float(quat_angle(T_world_tcp.quat_wxyz, P0.quat_wxyz)),
        )
        T_base_world = self.cell.base_pose.inverse()
        tcp_flange = self.tcp_in_flange.inverse()
        for _ in range(4):  # slow down until no joint exceeds its speed limit
            s = trapezoid_profile(length, speed_m_s, acceleration_m_s2, self.control_period_s)
            pos = P0.position + s[:, None] * (T_world_tcp.position - P0.position)
            quats = quat_slerp(P0.quat_wxyz, T_world_tcp.quat_wxyz, s).reshape(-1, 4)
            q = self._q_cmd.copy()
            path = np.empty((s.size, 6))
            for k in range(s.size):
                T = T_base_world @ Pose(pos[k], quats[k]) @ tcp_flange
                q = inverse_kinematics(T, q, max_joint_jump_rad=0.2)
                path[k] = q
            steps = np.abs(np.diff(np.vstack([self._q_cmd, path]), axis=0))
            ratio = float(np.max(steps / (MAX_JOINT_SPEED_RAD_S * self.control_period_s)))
            if ratio <= 1.0:
                break
            speed_m_s /= ratio * 1.05
            acceleration_m_s2 /= ratio * 1.05
        self._run_path(path)

    def set_free_drive(self, enabled: bool) -> None:
        """Free drive (``teachMode``): no position control, gravity compensated, damped."""
        self._need()
        if enabled and self._status.protective_stop:
            self._check_can_move()
        if bool(enabled) == self._free_drive:
            return
        self._set_gains(free=bool(enabled))
        self._free_drive = bool(enabled)
        if not enabled:
            self._q_cmd = self._data.qpos[:6].copy()
            self._integral = [0.0] * 6
            self._data.ctrl[:6] = self._q_cmd

    def protective_stop(self, reason: str = "requested") -> None:
        """``triggerProtectiveStop``: hold where the arm is; commands raise until reset."""
        self._need()
        self._stop(reason)

    def reset_protective_stop(self) -> None:
        """Clear the stop; the arm keeps its current position."""
        d = self._need()
        self._status = SafetyStatus()
        self._q_cmd = d.qpos[:6].copy()
        self._integral = [0.0] * 6
        self._stop_filter.reset(self._true)

    def arm_contacts(self, grasp_stud: str | None = None) -> list[tuple[str, str]]:
        """The arm's contacts now: sorted ``(arm body, other body)`` name pairs, one per
        pair, where the arm is the base, the six links and the tool, and the other body is
        not part of the arm (a stud ``stud_<name>``, the table, a fixture).

        ``grasp_stud``: a stud whose contacts with the tool are the grasp (the fingers and
        the gripper housing on the stud in the gripper), not reported. With
        ``held_stud_may_touch`` (the constructor's), that stud is part of the arm and its
        contacts with other bodies than those studs are reported too. Read from the last
        physics step (or the placement at connect); nothing is simulated here.
        """
        import mujoco

        d = self._need()
        m = self._model
        arm = self._arm_bodies
        if arm is None:  # looked up once per connection
            arm = {int(m.body(n).id) for n in ("ur_base", "tool")}
            arm |= {int(m.body(f"link{i}").id) for i in range(1, 7)}
            self._arm_bodies = arm
        tool = self._ids.tool_body
        held = self._ids.stud_body.get(grasp_stud) if grasp_stud is not None else None
        side = arm
        partners: set[int] = set()
        if held is not None and self._held_may_touch is not None:
            side = arm | {held}
            partners = {self._ids.stud_body[n] for n in self._held_may_touch}
        out: set[tuple[str, str]] = set()
        for c in d.contact[: d.ncon]:
            b1, b2 = int(m.geom_bodyid[c.geom1]), int(m.geom_bodyid[c.geom2])
            if (b1 in side) == (b2 in side):
                continue
            a, o = (b1, b2) if b1 in side else (b2, b1)
            if held is not None and a == tool and o == held:
                continue
            if a == held and o in partners:
                continue
            name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, o) or f"body {o}"
            out.add((str(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, a)), name))
        return sorted(out)

    def step_idle(self, duration_s: float, until_still: bool = False) -> None:
        """Advance ``duration_s`` [s] holding position (or free drive / stop); not a command.

        ``until_still`` returns early once every joint moves slower than 1e-3 rad/s.
        """
        d = self._need()
        n = max(0, round(float(duration_s) / self.control_period_s))
        for _ in range(n):
            self._tick()
            if until_still and float(np.max(np.abs(d.qvel[:6]))) < 1e-3:
                break

    # --- pictures -------------------------------------------------------------------
    def render(self, width: int = 640, height: int = 480, camera: str | int = "overview") -> Any:
        """An offscreen RGB picture (H, W, 3) uint8; RobotError if no GL backend exists."""
        from timbertwin.robot.sim.render import make_renderer

        d = self._need()
        key = (int(width), int(height))
        if key not in self._renderers:
            self._renderers[key] = make_renderer(self._model, *key)
        r = self._renderers[key]
        try:
            r.update_scene(d, camera=camera)
        except Exception as e:
            raise ConfigurationError(
                f"unknown camera {camera!r}: use 'overview', 'side' or -1"
            ) from e
        return np.asarray(r.render(), dtype=np.uint8).copy()

    def save_render(
        self, path: str | Path, width: int = 1280, height: int = 960, camera: str | int = "overview"
    ) -> Path:
        """Render and write a PNG; returns the path."""
        from timbertwin.robot.sim.render import write_png

        return write_png(path, self.render(width, height, camera))
