"""The one robot interface that the digital twin uses; backends live beside it.

The method names and meanings mirror ur_rtde (``getActualTCPPose``, ``getActualQ``,
``getActualTCPForce``, ``zeroFtSensor``, ``servoL``, ``moveJ``, ``moveL``,
``teachMode``/``endTeachMode``, ``triggerProtectiveStop``), in timbertwin's
conventions: poses are :class:`~timbertwin.spatial.Pose` ``T_world_tcp``, wrenches are
``wrench_ext`` (force and torque the environment exerts on the tool, at the TCP, in
the world frame, ``[fx, fy, fz, mx, my, mz]`` in N and N·m), SI units throughout.

A backend is used as a context manager::

    with SimRobot() as robot:
        robot.zero_ft_sensor()
        robot.servo_cartesian(target)   # one 2 ms control period
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from types import TracebackType

import numpy as np

from timbertwin.errors import NotSupportedError
from timbertwin.spatial import FloatArray, Pose


@dataclass(frozen=True)
class SafetyStatus:
    """What the controller reports about its safety state.

    Attributes:
        protective_stop: True once a protective stop was triggered (until reset).
        reason: human-readable cause ("" when running normally).
        time_s: controller time [s] at which the stop happened (nan if none).
    """

    protective_stop: bool = False
    reason: str = ""
    time_s: float = float("nan")


class Robot(ABC):
    """Abstract robot: one arm with a wrist F/T sensor and a gripper tool.

    All poses are ``T_world_tcp``; ``world`` is the cell frame in which the robot base
    pose is known. Commands raise :class:`~timbertwin.errors.ProtectiveStopError` once
    the robot is protectively stopped, and
    :class:`~timbertwin.errors.UnreachableError` for a target the arm cannot reach
    (before anything moves).
    """

    #: control period of :meth:`servo_cartesian` [s] (UR e-series: 500 Hz).
    control_period_s: float = 0.002

    # --- lifecycle --------------------------------------------------------------
    @abstractmethod
    def connect(self) -> None:
        """Open the connection (or build the simulation)."""

    @abstractmethod
    def disconnect(self) -> None:
        """Stop motion and close the connection; safe to call twice."""

    def __enter__(self) -> Robot:
        self.connect()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.disconnect()

    # --- state (ur_rtde RTDEReceiveInterface) ----------------------------------
    @abstractmethod
    def get_time(self) -> float:
        """Controller time [s] since connect."""

    @abstractmethod
    def get_tcp_pose(self) -> Pose:
        """Measured ``T_world_tcp`` (``getActualTCPPose``)."""

    @abstractmethod
    def get_joint_positions(self) -> FloatArray:
        """Measured joint angles [rad], shape (6,) (``getActualQ``)."""

    @abstractmethod
    def get_joint_velocities(self) -> FloatArray:
        """Measured joint velocities [rad/s], shape (6,) (``getActualQd``)."""

    @abstractmethod
    def get_wrench_ext(self) -> FloatArray:
        """Filtered, zeroed ``wrench_ext`` [N, N·m], shape (6,) (``getActualTCPForce``)."""

    @abstractmethod
    def zero_ft_sensor(self) -> None:
        """Take the current reading as the zero (``zeroFtSensor``): removes tool weight."""

    @abstractmethod
    def get_safety_status(self) -> SafetyStatus:
        """Protective stop state."""

    # --- motion (ur_rtde RTDEControlInterface) ---------------------------------
    @abstractmethod
    def servo_cartesian(self, T_world_tcp: Pose) -> None:
        """Track a Cartesian target for one control period (``servoL`` + ``waitPeriod``).

        Blocks for :attr:`control_period_s` of controller time.
        """

    @abstractmethod
    def move_joints(
        self, joints: FloatArray, speed_rad_s: float = 1.05, acceleration_rad_s2: float = 1.4
    ) -> None:
        """Joint-space point-to-point move (``moveJ``), blocking until arrival."""

    @abstractmethod
    def move_linear(
        self, T_world_tcp: Pose, speed_m_s: float = 0.25, acceleration_m_s2: float = 1.2
    ) -> None:
        """Straight-line TCP move (``moveL``), blocking until arrival."""

    @abstractmethod
    def set_free_drive(self, enabled: bool) -> None:
        """Free drive / teach mode on or off (``teachMode`` / ``endTeachMode``)."""

    @abstractmethod
    def set_gripper(self, closed: bool) -> None:
        """Close (grasp) or open (release) both parallel grippers, blocking."""

    @abstractmethod
    def protective_stop(self, reason: str = "requested") -> None:
        """Trigger a protective stop (``triggerProtectiveStop``)."""

    @abstractmethod
    def reset_protective_stop(self) -> None:
        """Clear a protective stop so that motion commands are accepted again."""

    # --- control-rate forms (a backend may override them with faster ones) --------
    def get_tcp_matrix(self) -> FloatArray:
        """Measured ``T_world_tcp`` as a (4, 4) homogeneous matrix.

        The execution loop reads the pose this way every control period; a backend that
        has the matrix at hand (the simulated cell's forward kinematics) returns it
        without building a :class:`Pose`.
        """
        return np.asarray(self.get_tcp_pose().as_matrix(), dtype=np.float64)

    def servo_cartesian_pq(self, position: FloatArray, quat_wxyz: FloatArray) -> None:
        """:meth:`servo_cartesian` of ``Pose(position, quat_wxyz)``, same validation."""
        self.servo_cartesian(Pose(position, quat_wxyz))

    # --- optional capabilities: a backend that lacks one raises NotSupportedError ---
    def _not_supported(self, what: str) -> NotSupportedError:
        return NotSupportedError(f"{type(self).__name__} does not support {what}")

    def inverse_kinematics(self, T_world_tcp: Pose) -> FloatArray:
        """Joint angles (6,) [rad] that put the TCP at ``T_world_tcp``, nearest the current.

        Raises:
            NotSupportedError: the backend cannot solve IK.
            UnreachableError: no solution inside the joint limits.
        """
        raise self._not_supported("inverse_kinematics (a Cartesian PTP target)")

    def servo_joints(self, joints: FloatArray) -> None:
        """Track joint angles (6,) [rad] for one control period (``servoJ``)."""
        raise self._not_supported("servo_joints (servoJ)")

    def grasped_stud(self) -> str | None:
        """The name of the part held by the gripper, or None (a grip sensor's reading)."""
        raise self._not_supported("grasped_stud (telling what the gripper holds)")

    def step_idle(self, duration_s: float) -> None:
        """Hold the current state for ``duration_s`` [s] of controller time."""
        raise self._not_supported("step_idle (waiting in controller time)")

    # --- the simulated cell's extras (ground truth and the simulated human) ---------
    def true_wrench_ext(self) -> FloatArray:
        """The noise-free ``wrench_ext`` (6,) [N, N·m] (a simulation's ground truth)."""
        raise self._not_supported("true_wrench_ext (only a simulation has a noise-free wrench)")

    def apply_operator_wrench(self, wrench_world_at_tcp: FloatArray) -> None:
        """A simulated hand's wrench (6,) on the tool at the TCP, world frame, held."""
        raise self._not_supported("apply_operator_wrench (a simulated operator's hand)")

    # --- convenience ------------------------------------------------------------
    def get_tcp_pose_vector(self) -> FloatArray:
        """``getActualTCPPose`` in UR's own format ``[x, y, z, rx, ry, rz]``."""
        return np.asarray(self.get_tcp_pose().as_ur(), dtype=np.float64)
