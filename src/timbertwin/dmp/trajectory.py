"""Rollout results: plain frozen containers of sampled trajectories."""

from __future__ import annotations

from dataclasses import dataclass

from timbertwin.spatial import FloatArray


@dataclass(frozen=True, eq=False)
class PositionTrajectory:
    """A rollout of a :class:`~timbertwin.dmp.PositionDMP`.

    Attributes:
        t: time [s], (N,), starting at 0.
        y: position (N, n) (the unit of the demonstration, m for a TCP).
        yd: velocity (N, n) [unit/s].
        ydd: acceleration (N, n) [unit/s^2].
    """

    t: FloatArray
    y: FloatArray
    yd: FloatArray
    ydd: FloatArray


@dataclass(frozen=True, eq=False)
class QuaternionTrajectory:
    """A rollout of a :class:`~timbertwin.dmp.QuaternionDMP`.

    Attributes:
        t: time [s], (N,).
        quat_wxyz: orientation (N, 4), sign-continuous along time.
        angular_velocity: world frame [rad/s], (N, 3).
        angular_acceleration: world frame [rad/s^2], (N, 3).
    """

    t: FloatArray
    quat_wxyz: FloatArray
    angular_velocity: FloatArray
    angular_acceleration: FloatArray


@dataclass(frozen=True, eq=False)
class CartesianTrajectory:
    """A rollout of a :class:`~timbertwin.dmp.CartesianDMP` (TCP in the world frame).

    Attributes:
        t: time [s], (N,).
        position: [m], (N, 3).
        quat_wxyz: (N, 4), sign-continuous along time.
        velocity: [m/s], (N, 3).
        angular_velocity: world frame [rad/s], (N, 3).
        acceleration: [m/s^2], (N, 3).
        angular_acceleration: world frame [rad/s^2], (N, 3).
    """

    t: FloatArray
    position: FloatArray
    quat_wxyz: FloatArray
    velocity: FloatArray
    angular_velocity: FloatArray
    acceleration: FloatArray
    angular_acceleration: FloatArray


@dataclass(frozen=True, eq=False)
class CartesianTrajectoryBatch:
    """Rollouts of one skill to B goals (:meth:`CartesianDMP.rollout_batch`).

    Attributes:
        t: time [s], (N,).
        position: [m], (B, N, 3).
        quat_wxyz: (B, N, 4).
        velocity: [m/s], (B, N, 3).
        angular_velocity: world frame [rad/s], (B, N, 3).
    """

    t: FloatArray
    position: FloatArray
    quat_wxyz: FloatArray
    velocity: FloatArray
    angular_velocity: FloatArray
