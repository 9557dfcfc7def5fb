"""A fake :class:`~timbertwin.robot.base.Robot`: a rigid tool with a point contact model.

The "arm" is the TCP itself: the joint vector is ``T_world_tcp.as_ur()``
(``[x, y, z, rx, ry, rz]``), so forward kinematics is ``Pose.from_ur``. In position
control the tool tracks the commanded pose through a series spring (robot servo
stiffness in series with the contact stiffness), quasi-statically: the contact
wrench is computed from the commanded pose with the series stiffness, and the
measured pose is displaced by ``F / k_robot``. In free drive the tool is a
gravity-compensated mass-damper driven by the operator wrench plus the contact wrench.

The F/T sensor adds a bias, white noise drawn from the passed ``rng``, the tool's
inertial force ``-m a`` and a first-order low-pass, like a wrist sensor.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from timbertwin.errors import ProtectiveStopError, RobotError
from timbertwin.robot.base import Robot, SafetyStatus
from timbertwin.spatial import FloatArray, Pose, quat_exp, quat_mul, quat_normalize

#: contact model: (T_world_tcp, tcp linear velocity (3,) [m/s]) -> true wrench_ext (6,)
ContactModel = Callable[[Pose, FloatArray], FloatArray]


def constant_contact(wrench: FloatArray) -> ContactModel:
    """A contact model that always gives ``wrench`` (6,) as the true ``wrench_ext``."""

    def contact(T: Pose, v: FloatArray) -> FloatArray:
        return np.array(wrench, dtype=np.float64)

    return contact


@dataclass
class PegInHole:
    """A round peg (the TCP point) entering a vertical hole with a 45° chamfer.

    The hole axis is world ``-z`` through ``hole_xy`` (the *true* position, which the
    skill does not know); the hole opens at ``z_top`` with a chamfer of depth
    ``chamfer_m`` and ends at ``z_floor``. Radial penetration beyond ``clearance_m``
    (in the bore) or beyond the chamfer cone pushes the peg back with the series
    stiffness ``k_n_m``; Coulomb friction ``mu`` (smoothed) opposes axial motion.
    """

    hole_xy: tuple[float, float] = (0.0, 0.0)
    z_top: float = 0.0
    z_floor: float = -0.03
    clearance_m: float = 0.5e-3
    chamfer_m: float = 2e-3
    k_n_m: float = 2e4
    mu: float = 0.3

    def __call__(self, T_world_tcp: Pose, velocity: FloatArray) -> FloatArray:
        p = T_world_tcp.position
        w = np.zeros(6)
        d = p[:2] - np.asarray(self.hole_xy)
        r = float(np.hypot(d[0], d[1]))
        n_r = d / r if r > 1e-12 else np.zeros(2)
        normal_total = 0.0
        if p[2] < self.z_top + 1e-12 and p[2] > self.z_top - self.chamfer_m:
            # chamfer cone: allowed radius shrinks from clearance + chamfer to clearance
            allowed = self.clearance_m + (p[2] - (self.z_top - self.chamfer_m))
            pen = r - allowed
            if pen > 0:
                normal = self.k_n_m * pen / np.sqrt(2.0)  # 45° cone: normal penetration
                w[:2] -= normal / np.sqrt(2.0) * n_r
                w[2] += normal / np.sqrt(2.0)
                normal_total += normal
        elif p[2] <= self.z_top - self.chamfer_m:
            pen = r - self.clearance_m
            if pen > 0:
                fn = self.k_n_m * pen
                w[:2] -= fn * n_r
                normal_total += fn
        if p[2] < self.z_floor:
            fz = self.k_n_m * (self.z_floor - p[2])
            w[2] += fz
        if normal_total > 0:
            w[2] -= self.mu * normal_total * np.tanh(float(velocity[2]) / 1e-3)
        return w


class FakeRobot(Robot):
    """A kinematic robot for tests of the execution loop and the teaching code.

    Args:
        start: initial ``T_world_tcp``.
        contact: contact model giving the true ``wrench_ext`` (None: free space).
        rng: generator for the sensor noise (None: no noise).
        k_robot_n_m: servo stiffness of the arm in position control [N/m].
        noise_force_n, noise_torque_nm: white-noise standard deviations.
        bias: constant sensor bias (6,) [N, N·m] (removed by zeroing).
        cutoff_hz: first-order low-pass of the sensor reading.
        tool_mass_kg: mass seen by the sensor (inertial force ``-m a``) and the free-drive
            translational inertia.
        force_limit_n: protective stop above this true force magnitude.
        free_drive_damping: translational / rotational damping in free drive
            [N·s/m, N·m·s/rad].
    """

    def __init__(
        self,
        start: Pose,
        *,
        contact: ContactModel | None = None,
        rng: np.random.Generator | None = None,
        k_robot_n_m: float = 1e5,
        noise_force_n: float = 0.0,
        noise_torque_nm: float = 0.0,
        bias: FloatArray | None = None,
        cutoff_hz: float = 50.0,
        tool_mass_kg: float = 3.0,
        tool_inertia_kg_m2: float = 0.2,
        force_limit_n: float = 150.0,
        free_drive_damping: tuple[float, float] = (60.0, 2.0),
    ) -> None:
        self._start = start
        self.contact = contact
        self.rng = rng
        self.k_robot = k_robot_n_m
        self.noise = (noise_force_n, noise_torque_nm)
        self.bias = np.zeros(6) if bias is None else np.asarray(bias, dtype=np.float64)
        self.cutoff_hz = cutoff_hz
        self.mass = tool_mass_kg
        self.inertia = tool_inertia_kg_m2
        self.force_limit = force_limit_n
        self.fd_damping = free_drive_damping
        self.connected = False
        self.servo_calls = 0

    # --- lifecycle ----------------------------------------------------------------
    def connect(self) -> None:
        self._cmd = self._start
        self._pose = self._start
        self._vel = np.zeros(3)
        self._omega = np.zeros(3)
        self._acc = np.zeros(3)
        self._t = 0.0
        self._true = np.zeros(6)
        self._filtered = np.zeros(6)
        self._zero = np.zeros(6)
        self._free_drive = False
        self._operator = np.zeros(6)
        self._gripper_closed = True
        self._stop = SafetyStatus()
        self.connected = True

    def disconnect(self) -> None:
        self.connected = False

    # --- state ----------------------------------------------------------------------
    def get_time(self) -> float:
        return self._t

    def get_tcp_pose(self) -> Pose:
        return self._pose

    def get_joint_positions(self) -> FloatArray:
        return np.asarray(self._pose.as_ur(), dtype=np.float64)

    def get_joint_velocities(self) -> FloatArray:
        return np.concatenate([self._vel, self._omega])

    def get_wrench_ext(self) -> FloatArray:
        return self._filtered - self._zero

    def true_wrench_ext(self) -> FloatArray:
        """Noise-free external wrench (contacts, plus the operator's hand in free drive)."""
        return self._true.copy()

    def zero_ft_sensor(self) -> None:
        self._zero = self._filtered.copy()

    def get_safety_status(self) -> SafetyStatus:
        return self._stop

    # --- internals ------------------------------------------------------------------
    def _check_connected(self) -> None:
        if not self.connected:
            raise RobotError("FakeRobot is not connected: use it as a context manager")

    def _check(self) -> None:
        self._check_connected()
        if self._stop.protective_stop:
            raise ProtectiveStopError(f"protective stop: {self._stop.reason}")

    def _sense(self, dt: float) -> None:
        raw = self._true + self.bias
        raw[:3] -= self.mass * self._acc
        if self.rng is not None and (self.noise[0] > 0 or self.noise[1] > 0):
            raw[:3] += self.rng.normal(0.0, self.noise[0], 3)
            raw[3:] += self.rng.normal(0.0, self.noise[1], 3)
        a = 1.0 - np.exp(-2.0 * np.pi * self.cutoff_hz * dt)
        self._filtered = self._filtered + a * (raw - self._filtered)
        f = float(np.linalg.norm(self._true[:3]))
        if f > self.force_limit:
            self._stop = SafetyStatus(True, f"force {f:.0f} N above {self.force_limit} N", self._t)
            raise ProtectiveStopError(self._stop.reason)

    def _contact(self, pose: Pose, vel: FloatArray) -> FloatArray:
        if self.contact is None:
            return np.zeros(6)
        return np.asarray(self.contact(pose, vel), dtype=np.float64)

    # --- motion ---------------------------------------------------------------------
    def servo_cartesian(self, T_world_tcp: Pose) -> None:
        self._check()
        if self._free_drive:
            raise RobotError("servo_cartesian is refused in free drive")
        dt = self.control_period_s
        vel = (T_world_tcp.position - self._cmd.position) / dt
        self._acc = (vel - self._vel) / dt
        self._vel = vel
        self._cmd = T_world_tcp
        self._true = self._contact(T_world_tcp, vel)
        self._pose = Pose(
            T_world_tcp.position + self._true[:3] / self.k_robot, T_world_tcp.quat_wxyz
        )
        self._t += dt
        self.servo_calls += 1
        self._sense(dt)

    def move_joints(
        self, joints: FloatArray, speed_rad_s: float = 1.05, acceleration_rad_s2: float = 1.4
    ) -> None:
        self.move_linear(Pose.from_ur(np.asarray(joints, dtype=np.float64)))

    def move_linear(
        self, T_world_tcp: Pose, speed_m_s: float = 0.25, acceleration_m_s2: float = 1.2
    ) -> None:
        self._check()
        d = float(np.linalg.norm(T_world_tcp.position - self._pose.position))
        self._t += max(d / speed_m_s, self.control_period_s)
        self._cmd = self._pose = T_world_tcp
        self._vel[:] = 0.0
        self._acc[:] = 0.0
        self._true = self._contact(T_world_tcp, self._vel)
        for _ in range(50):  # let the sensor filter settle
            self._sense(self.control_period_s)

    def set_free_drive(self, enabled: bool) -> None:
        self._check()
        self._free_drive = bool(enabled)
        self._vel[:] = 0.0
        self._omega[:] = 0.0
        self._cmd = self._pose

    def apply_operator_wrench(self, wrench: FloatArray) -> None:
        """The operator's hand on the tool (6,), world frame, held until changed."""
        self._check_connected()
        self._operator = np.asarray(wrench, dtype=np.float64).copy()

    def step_idle(self, duration_s: float) -> None:
        """Advance time: free drive integrates the tool, position control holds."""
        self._check_connected()
        for _ in range(max(0, round(duration_s / self.control_period_s))):
            if self._free_drive:
                self._free_drive_tick()
            else:
                self._t += self.control_period_s
                self._sense(self.control_period_s)

    def _free_drive_tick(self) -> None:
        w = self._operator
        n_sub = 4
        h = self.control_period_s / n_sub
        d_lin, d_rot = self.fd_damping
        v0 = self._vel.copy()
        for _ in range(n_sub):
            ext = self._contact(self._pose, self._vel)
            self._true = ext + w  # like SimRobot: contacts and the operator's wrench
            acc = (w[:3] + ext[:3] - d_lin * self._vel) / self.mass
            alpha = (w[3:] + ext[3:] - d_rot * self._omega) / self.inertia
            self._vel = self._vel + h * acc
            self._omega = self._omega + h * alpha
            q = quat_normalize(quat_mul(quat_exp(0.5 * h * self._omega), self._pose.quat_wxyz))
            self._pose = Pose(self._pose.position + h * self._vel, q)
        self._acc = (self._vel - v0) / self.control_period_s
        self._cmd = self._pose
        self._t += self.control_period_s
        self._sense(self.control_period_s)

    def set_gripper(self, closed: bool) -> None:
        self._check()
        self._gripper_closed = bool(closed)

    def protective_stop(self, reason: str = "requested") -> None:
        self._stop = SafetyStatus(True, reason, self._t)

    def reset_protective_stop(self) -> None:
        self._stop = SafetyStatus()
