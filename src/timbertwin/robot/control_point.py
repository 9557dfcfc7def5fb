"""A robot controlled at another point of its tool: the TCP moved by a fixed transform.

What ur_rtde's ``setTcp`` does on a real UR, without touching the robot's own TCP: a
:class:`ControlPoint` wraps a connected robot and presents every pose, motion command
and wrench at ``T_tcp_point`` from its TCP. A skill taught with the gripper over a
joint's crossing runs unchanged on a stud the plan grasps elsewhere along it: its poses
are those of the point over the crossing, and the wrench is the wrist's, moved to that
point (the same force; the torque about the point, ``M_point = M_tcp + (p_tcp -
p_point) × F``). Everything else (the gripper, the sensor's zero, the simulation's
studs) is the wrapped robot's.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from timbertwin.spatial import FloatArray, Pose

__all__ = ["ControlPoint"]


class ControlPoint:
    """``robot`` controlled at ``T_tcp_point`` (the point's pose in the TCP frame)."""

    def __init__(self, robot: Any, T_tcp_point: Pose) -> None:
        self.robot = robot
        self.T_tcp_point = T_tcp_point
        self._M = np.asarray(T_tcp_point.as_matrix(), dtype=np.float64)
        self._T_point_tcp = T_tcp_point.inverse()

    def __getattr__(self, name: str) -> Any:
        return getattr(self.robot, name)

    # --- poses ------------------------------------------------------------------
    def get_tcp_matrix(self) -> FloatArray:
        return np.asarray(self.robot.get_tcp_matrix() @ self._M, dtype=np.float64)

    def get_tcp_pose(self) -> Pose:
        T: Pose = self.robot.get_tcp_pose() @ self.T_tcp_point
        return T

    def get_tcp_pose_vector(self) -> FloatArray:
        return np.asarray(self.get_tcp_pose().as_ur(), dtype=np.float64)

    @property
    def tcp_in_flange(self) -> Pose:
        T: Pose = self.robot.tcp_in_flange @ self.T_tcp_point
        return T

    # --- motion -----------------------------------------------------------------
    def servo_cartesian(self, T_world_tcp: Pose) -> None:
        self.robot.servo_cartesian(T_world_tcp @ self._T_point_tcp)

    def servo_cartesian_pq(self, position: FloatArray, quat_wxyz: FloatArray) -> None:
        T = Pose(position, quat_wxyz) @ self._T_point_tcp
        self.robot.servo_cartesian_pq(T.position, T.quat_wxyz)

    def move_linear(
        self, T_world_tcp: Pose, speed_m_s: float = 0.25, acceleration_m_s2: float = 1.2
    ) -> None:
        self.robot.move_linear(T_world_tcp @ self._T_point_tcp, speed_m_s, acceleration_m_s2)

    def inverse_kinematics(self, T_world_tcp: Pose) -> FloatArray:
        q: FloatArray = self.robot.inverse_kinematics(T_world_tcp @ self._T_point_tcp)
        return q

    # --- the wrench at the point ------------------------------------------------
    def _moved(self, w: FloatArray) -> FloatArray:
        T = self.robot.get_tcp_matrix()
        r = T[:3, :3] @ self._M[:3, 3]  # TCP to the point, world frame
        w = np.asarray(w, dtype=np.float64)
        out = w.copy()
        out[3:] = w[3:] - np.cross(r, w[:3])
        return out

    def get_wrench_ext(self) -> FloatArray:
        return self._moved(self.robot.get_wrench_ext())

    def true_wrench_ext(self, *args: Any, **kwargs: Any) -> FloatArray:
        return self._moved(self.robot.true_wrench_ext(*args, **kwargs))

    def apply_operator_wrench(self, wrench_world_at_tcp: FloatArray) -> None:
        """A wrench at the point, given to the robot at its TCP."""
        T = self.robot.get_tcp_matrix()
        r = T[:3, :3] @ self._M[:3, 3]
        w = np.asarray(wrench_world_at_tcp, dtype=np.float64).copy()
        w[3:] = w[3:] + np.cross(r, w[:3])
        self.robot.apply_operator_wrench(w)
