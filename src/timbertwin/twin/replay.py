"""Eq. 2 on any backend: replay a recorded joint trajectory and record the wrench.

After the kinesthetic recording (eq. 1) the joint trajectory is replayed in position
control from the same start and the measured, zeroed ``wrench_ext`` is recorded on the
same time vector; :func:`retrace` drives a recording backwards (a disassembly) to bring
the part back to its start in the same cell.
"""

from __future__ import annotations

import numpy as np

from timbertwin.demo import Demonstration
from timbertwin.errors import (
    ConfigurationError,
    DemonstrationError,
    NotSupportedError,
    ProtectiveStopError,
)
from timbertwin.robot.base import Robot
from timbertwin.spatial import FloatArray, Pose

__all__ = ["replay_wrench", "retrace"]


def _servo_joints(robot: Robot, q: FloatArray, pose: Pose) -> None:
    try:
        robot.servo_joints(q)
    except NotSupportedError:
        robot.servo_cartesian(pose)


def replay_wrench(robot: Robot, demo: Demonstration, *, zero_ft_sensor: bool = True) -> FloatArray:
    """Eq. 2: replay the recorded joint trajectory in position control, record the wrench.

    The robot is moved to the first recorded joints (``move_joints``), the F/T sensor
    zeroed there, and the joints are sent one control period each (``servo_joints``
    where the backend has it, else ``servo_cartesian`` of the recorded TCP pose).

    Args:
        robot: a connected robot holding the part at the demonstration's start, the
            parts in the same places as during the recording.
        demo: a demonstration sampled at the control rate (joints used if present).
        zero_ft_sensor: zero the sensor at the start pose (removes the part's weight).

    Returns:
        ``wrench_ext`` (T, 6) [N, N·m], world frame, one row per sample of ``demo``.

    Raises:
        DemonstrationError: the demonstration is not sampled at the control period.
        ProtectiveStopError: the replay was stopped (the message says when).
    """
    dt = float(robot.control_period_s)
    steps = np.diff(demo.t)
    if not np.allclose(steps, dt, rtol=1e-6, atol=1e-9):
        raise DemonstrationError(
            f"replay needs a demonstration sampled every {dt * 1e3:.1f} ms (the control "
            f"period); got steps of {steps.min() * 1e3:.3f}–{steps.max() * 1e3:.3f} ms: "
            "use demo.resampled(1 / dt) first"
        )
    if demo.joints is not None:
        robot.move_joints(np.asarray(demo.joints[0]))
    else:
        robot.move_linear(demo.pose_at(0))
    if zero_ft_sensor:
        robot.zero_ft_sensor()
    n = demo.n_samples
    wrench = np.empty((n, 6))
    wrench[0] = robot.get_wrench_ext()
    for i in range(1, n):
        q = demo.joints[i] if demo.joints is not None else np.zeros(6)
        try:
            _servo_joints(robot, np.asarray(q), demo.pose_at(i))
        except ProtectiveStopError as e:
            raise ProtectiveStopError(
                f"the replay of the demonstration stopped at t = {demo.t[i]:.2f} s: {e}"
            ) from e
        wrench[i] = robot.get_wrench_ext()
    return wrench


def retrace(robot: Robot, demo: Demonstration, *, stride: int = 1) -> None:
    """Drive the recorded trajectory backwards in position control (disassembly).

    Brings a robot that has just been taught back to the demonstration's start with the
    part, so that the same cell can be used for the replay.
    """
    if stride < 1:
        raise ConfigurationError(f"stride must be >= 1, got {stride}")
    for i in range(demo.n_samples - 1, -1, -stride):
        q = demo.joints[i] if demo.joints is not None else np.zeros(6)
        _servo_joints(robot, np.asarray(q), demo.pose_at(i))
