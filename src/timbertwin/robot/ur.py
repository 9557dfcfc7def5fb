"""``URRobot``: the :class:`~timbertwin.robot.base.Robot` interface on a real UR e-series.

Built on ur_rtde (PyPI ``ur-rtde``; modules ``rtde_control``, ``rtde_receive``,
``rtde_io``, ``dashboard_client``), imported only in :meth:`URRobot.connect`. Creating
the control interface uploads a script to a live controller: this backend cannot run
without a robot (URSim is not available here); its tests use a fake ``rtde`` module.

Mapping (timbertwin -> ur_rtde):

==========================  ===========================================================
``get_tcp_pose``            ``getActualTCPPose`` (base frame, axis-angle) -> ``Pose``,
                            then ``T_world_base @``
``get_joint_positions``     ``getActualQ``; ``get_joint_velocities``: ``getActualQd``
``get_wrench_ext``          ``getActualTCPForce``: ``[F, M]`` at the TCP in the base
                            frame, rotated into the world; ``tcp_force_sign`` (default
                            +1: the reading is the wrench the environment exerts on the
                            tool) flips it for a controller that reports the reaction
``zero_ft_sensor``          ``zeroFtSensor``
``servo_cartesian``         ``initPeriod``; ``servoL(pose, v, a, dt, lookahead, gain)``;
                            ``waitPeriod``
``move_joints``             ``moveJ``; ``move_linear``: ``moveL`` (IK-checked first)
``set_free_drive``          ``teachMode`` / ``endTeachMode``
``set_gripper``             ``rtde_io.setStandardDigitalOut(pin, level)`` for each
                            gripper valve pin, then wait ``gripper_time_s``
``protective_stop``         ``triggerProtectiveStop``; state: ``isProtectiveStopped``
``reset_protective_stop``   dashboard ``closeSafetyPopup`` + ``unlockProtectiveStop``,
                            then ``reuploadScript``
==========================  ===========================================================

The TCP offset is set on the controller with ``setTcp`` at connect, so ur_rtde's TCP
pose is ``T_base_tcp``.
"""

from __future__ import annotations

import importlib
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from timbertwin.errors import ConfigurationError, ProtectiveStopError, RobotError
from timbertwin.robot.base import Robot, SafetyStatus
from timbertwin.robot.ur10e import check_joints, inverse_kinematics
from timbertwin.spatial import FloatArray, Pose


@dataclass(frozen=True)
class URConfig:
    """Connection and tool settings of a real UR.

    Attributes:
        host: IP address or host name of the controller.
        base_pose: ``T_world_base`` of the robot in the cell.
        tcp_in_flange: ``T_flange_tcp`` sent with ``setTcp``.
        frequency_hz: RTDE frequency (e-series: 500 Hz).
        servo_lookahead_s: ``servoL`` lookahead time [s] (0.03-0.2).
        servo_gain: ``servoL`` gain (100-2000).
        gripper_pins: standard digital outputs driving the gripper valves.
        gripper_closed_level: output level that closes the grippers.
        gripper_time_s: time the pneumatic grippers need to open or close [s].
        tcp_force_sign: +1 if ``getActualTCPForce`` is the wrench on the tool (see the
            module docstring); check once with a known weight on the robot.
    """

    host: str
    base_pose: Pose = field(default_factory=Pose)
    tcp_in_flange: Pose = field(default_factory=lambda: Pose([0.0, 0.0, 0.2]))
    frequency_hz: float = 500.0
    servo_lookahead_s: float = 0.1
    servo_gain: float = 300.0
    gripper_pins: tuple[int, ...] = (0, 1)
    gripper_closed_level: bool = True
    gripper_time_s: float = 0.3
    tcp_force_sign: float = 1.0

    def __post_init__(self) -> None:
        if not isinstance(self.host, str) or not self.host:
            raise ConfigurationError("URConfig.host must be a non-empty host name or IP")
        if not 0.03 <= self.servo_lookahead_s <= 0.2:
            raise ConfigurationError(
                f"URConfig.servo_lookahead_s must be in [0.03, 0.2] s, got {self.servo_lookahead_s}"
            )
        if not 100 <= self.servo_gain <= 2000:
            raise ConfigurationError(
                f"URConfig.servo_gain must be in [100, 2000], got {self.servo_gain}"
            )
        if self.tcp_force_sign not in (1.0, -1.0):
            raise ConfigurationError("URConfig.tcp_force_sign must be +1 or -1")
        if not all(0 <= p <= 7 for p in self.gripper_pins) or not self.gripper_pins:
            raise ConfigurationError("URConfig.gripper_pins must be standard outputs 0..7")
        if not 0 < self.frequency_hz <= 500:
            raise ConfigurationError("URConfig.frequency_hz must be in (0, 500]")


def _import(name: str) -> Any:
    try:
        return importlib.import_module(name)
    except ImportError as e:
        raise RobotError(
            f"the UR backend needs ur_rtde (module {name!r} not found): "
            f"pip install 'timbertwin[ur]' or pip install ur-rtde"
        ) from e


class URRobot(Robot):
    """A real UR e-series robot over RTDE (see the module docstring for the mapping).

    Args:
        config: connection and tool settings.
        sleep: the function used to wait for the grippers (injectable for tests).
    """

    def __init__(self, config: URConfig, sleep: Callable[[float], None] = time.sleep) -> None:
        if not isinstance(config, URConfig):
            raise ConfigurationError(f"config must be a URConfig, got {type(config).__name__}")
        self.config = config
        self.control_period_s = 1.0 / config.frequency_hz
        self._sleep = sleep
        self._c: Any = None
        self._r: Any = None
        self._io: Any = None
        self._servoing = False
        self._free_drive = False
        self._stop_reason = ""
        self._R_world_base = config.base_pose.rotation_matrix
        self._T_base_world = config.base_pose.inverse()

    # --- lifecycle ----------------------------------------------------------------
    def connect(self) -> None:
        """Open the receive, control and IO interfaces and set the TCP."""
        if self._c is not None:
            return
        rtde_receive = _import("rtde_receive")
        rtde_control = _import("rtde_control")
        rtde_io = _import("rtde_io")
        host, f = self.config.host, self.config.frequency_hz
        try:
            self._r = rtde_receive.RTDEReceiveInterface(host, f)
            self._c = rtde_control.RTDEControlInterface(host, f)
            self._io = rtde_io.RTDEIOInterface(host)
        except Exception as e:  # ur_rtde raises RuntimeError on connection problems
            self._c = self._r = self._io = None
            raise RobotError(f"cannot connect to the UR controller at {host!r}: {e}") from e
        self._c.setTcp(self.config.tcp_in_flange.as_ur().tolist())
        self._t0 = float(self._r.getTimestamp())

    def disconnect(self) -> None:
        """Stop servoing / teach mode, stop the script and close; safe to call twice."""
        if self._c is None:
            return
        try:
            if self._servoing:
                self._c.servoStop()
            if self._free_drive:
                self._c.endTeachMode()
            self._c.stopScript()
        finally:
            for iface in (self._c, self._r, self._io):
                if hasattr(iface, "disconnect"):
                    iface.disconnect()
            self._c = self._r = self._io = None
            self._servoing = self._free_drive = False

    def _need(self) -> Any:
        if self._c is None:
            raise RobotError("URRobot is not connected: use `with URRobot(config) as robot:`")
        return self._c

    # --- state --------------------------------------------------------------------
    def get_time(self) -> float:
        """Controller time [s] since connect (``getTimestamp``)."""
        self._need()
        return float(self._r.getTimestamp()) - self._t0

    def get_tcp_pose(self) -> Pose:
        """``T_world_tcp`` from ``getActualTCPPose`` (axis-angle, base frame)."""
        self._need()
        return self.config.base_pose @ Pose.from_ur(self._r.getActualTCPPose())

    def get_joint_positions(self) -> FloatArray:
        """``getActualQ`` (6,) [rad]."""
        self._need()
        return np.asarray(self._r.getActualQ(), dtype=np.float64)

    def get_joint_velocities(self) -> FloatArray:
        """``getActualQd`` (6,) [rad/s]."""
        self._need()
        return np.asarray(self._r.getActualQd(), dtype=np.float64)

    def get_wrench_ext(self) -> FloatArray:
        """``wrench_ext`` (6,) at the TCP, world frame, from ``getActualTCPForce``."""
        self._need()
        w = np.asarray(self._r.getActualTCPForce(), dtype=np.float64)
        if w.shape != (6,):
            raise RobotError(f"getActualTCPForce returned shape {w.shape}, expected (6,)")
        R = self._R_world_base
        return self.config.tcp_force_sign * np.concatenate([R @ w[:3], R @ w[3:]])

    def zero_ft_sensor(self) -> None:
        """``zeroFtSensor``."""
        self._need().zeroFtSensor()

    def get_safety_status(self) -> SafetyStatus:
        """Protective stop from ``isProtectiveStopped`` (and the reason we triggered)."""
        self._need()
        if bool(self._r.isProtectiveStopped()):
            reason = self._stop_reason or f"UR safety mode {self._r.getSafetyMode()}"
            return SafetyStatus(True, reason, self.get_time())
        return SafetyStatus()

    # --- motion -------------------------------------------------------------------
    def _check_can_move(self) -> Any:
        c = self._need()
        st = self.get_safety_status()
        if st.protective_stop:
            raise ProtectiveStopError(f"UR protective stop: {st.reason}")
        if self._free_drive:
            raise RobotError("free drive is on: call set_free_drive(False) before moving")
        return c

    def _stop_servo(self) -> None:
        if self._servoing:
            self._c.servoStop()
            self._servoing = False

    def servo_cartesian(self, T_world_tcp: Pose) -> None:
        """One ``servoL`` period: ``initPeriod``, ``servoL``, ``waitPeriod``."""
        c = self._check_can_move()
        pose = (self._T_base_world @ T_world_tcp).as_ur().tolist()
        t_start = c.initPeriod()
        ok = c.servoL(
            pose,
            0.0,
            0.0,
            self.control_period_s,
            self.config.servo_lookahead_s,
            self.config.servo_gain,
        )
        self._servoing = True
        c.waitPeriod(t_start)
        if ok is False:
            raise RobotError("servoL was refused by the controller")

    def move_joints(
        self, joints: FloatArray, speed_rad_s: float = 1.05, acceleration_rad_s2: float = 1.4
    ) -> None:
        """``moveJ`` (blocking); joints are checked against the limits first."""
        c = self._check_can_move()
        q = check_joints(joints, "move_joints target")
        self._stop_servo()
        if c.moveJ(q.tolist(), float(speed_rad_s), float(acceleration_rad_s2)) is False:
            raise RobotError("moveJ failed (see the controller log)")

    def inverse_kinematics(self, T_world_tcp: Pose) -> FloatArray:
        """UR10e closed-form IK for ``T_world_tcp``, the solution nearest the measured joints."""
        T_base_flange = self._T_base_world @ T_world_tcp @ self.config.tcp_in_flange.inverse()
        return inverse_kinematics(T_base_flange, q_near=self.get_joint_positions())

    def move_linear(
        self, T_world_tcp: Pose, speed_m_s: float = 0.25, acceleration_m_s2: float = 1.2
    ) -> None:
        """``moveL`` (blocking); the goal is IK-checked first (UnreachableError)."""
        c = self._check_can_move()
        T_base_tcp = self._T_base_world @ T_world_tcp
        inverse_kinematics(
            T_base_tcp @ self.config.tcp_in_flange.inverse(), q_near=self.get_joint_positions()
        )
        self._stop_servo()
        if (
            c.moveL(T_base_tcp.as_ur().tolist(), float(speed_m_s), float(acceleration_m_s2))
            is False
        ):
            raise RobotError("moveL failed (see the controller log)")

    def set_free_drive(self, enabled: bool) -> None:
        """``teachMode`` / ``endTeachMode``."""
        c = self._need()
        if bool(enabled) == self._free_drive:
            return
        if enabled:
            self._stop_servo()
            c.teachMode()
        else:
            c.endTeachMode()
        self._free_drive = bool(enabled)

    def set_gripper(self, closed: bool) -> None:
        """Set every gripper valve output, then wait ``gripper_time_s``."""
        self._need()
        level = self.config.gripper_closed_level if closed else not self.config.gripper_closed_level
        for pin in self.config.gripper_pins:
            if self._io.setStandardDigitalOut(int(pin), bool(level)) is False:
                raise RobotError(f"setting digital output {pin} failed")
        self._sleep(self.config.gripper_time_s)

    def protective_stop(self, reason: str = "requested") -> None:
        """``triggerProtectiveStop``."""
        c = self._need()
        self._stop_reason = reason
        self._servoing = False
        c.triggerProtectiveStop()

    def reset_protective_stop(self) -> None:
        """Unlock through the dashboard server, then re-upload the control script."""
        c = self._need()
        dashboard_client = _import("dashboard_client")
        dash = dashboard_client.DashboardClient(self.config.host)
        dash.connect()
        try:
            dash.closeSafetyPopup()
            dash.unlockProtectiveStop()
        finally:
            dash.disconnect()
        c.reuploadScript()
        self._stop_reason = ""
