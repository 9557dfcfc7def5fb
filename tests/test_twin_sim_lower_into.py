"""The place step's motions into and out of a seat: turned in free air, straight down."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from timbertwin.spatial import Pose, quat_wxyz_from_axis_angle
from timbertwin.twin.sim.place_cell import lift_out, lower_into, lower_stud


@dataclass
class _Status:
    protective_stop: bool = False
    reason: str = ""


@dataclass
class _Arm:
    """A robot that goes where it is told and records it (no contact, no force)."""

    T: Pose
    control_period_s: float = 0.002
    poses: list[Pose] = field(default_factory=list)

    def get_tcp_pose(self) -> Pose:
        return self.T

    def servo_cartesian(self, T: Pose) -> None:
        self.T = T
        self.poses.append(T)

    def get_safety_status(self) -> _Status:
        return _Status()

    def get_wrench_ext(self) -> np.ndarray:
        return np.zeros(6)

    def step_idle(self, seconds: float) -> None:
        pass


def _turned(deg: float, p: tuple[float, float, float]) -> Pose:
    return Pose(p, quat_wxyz_from_axis_angle((0.0, 0.0, 1.0), math.radians(deg)))


def test_the_stud_is_turned_over_its_seat_and_lowered_straight_into_it():
    start = _turned(0.0, (0.5, 0.2, 0.3))
    goal = _turned(0.33, (0.5004, 0.1998, 0.2))  # the grasp's yaw, corrected at the look
    arm = _Arm(start)
    out = lower_into(arm, goal)
    assert out["reached"]
    dp, da = arm.T.distance(goal)
    assert dp < 1e-9 and da < 1e-9
    below = [T for T in arm.poses if T.position[2] < start.position[2] - 1e-9]
    assert below, "it went down"
    for T in below:  # every pose on the way down is the seat's turn, over the seat
        assert T.distance(goal)[1] < 1e-9
        assert np.allclose(T.position[:2], goal.position[:2], atol=1e-9)
    # the one straight move it replaces spreads the turn over the way down: a third of
    # the turn is still to come a third of the way above the seat
    arm2 = _Arm(start)
    lower_stud(arm2, goal)
    low = [T for T in arm2.poses if T.position[2] < 0.2 + 0.034]
    assert math.degrees(low[0].distance(goal)[1]) > 0.1


def test_the_turn_is_no_faster_than_the_limit():
    start = _turned(0.0, (0.5, 0.2, 0.3))
    goal = _turned(5.0, (0.5, 0.2, 0.3))  # a turn on the spot
    arm = _Arm(start)
    lower_stud(arm, goal, turn_speed_rad_s=0.1)
    assert len(arm.poses) * arm.control_period_s >= math.radians(5.0) / 0.1 - 1e-9


def test_the_stud_is_lifted_straight_out_before_it_is_turned_back():
    seat = _turned(0.33, (0.5004, 0.1998, 0.2))
    start = _turned(0.0, (0.5, 0.2, 0.3))
    arm = _Arm(seat)
    out = lift_out(arm, start)
    assert not out["stopped_by"]
    assert arm.T.distance(start)[0] < 1e-9
    for T in arm.poses:
        if T.position[2] < start.position[2] - 1e-9:  # still on the way up
            assert T.distance(seat)[1] < 1e-9
            assert np.allclose(T.position[:2], seat.position[:2], atol=1e-9)
