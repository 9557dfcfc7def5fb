"""``URRobot`` against a fake ur_rtde injected into ``sys.modules`` (no robot, no URSim).

This checks the mapping of every Robot method to ur_rtde calls and the frame / sign
conversions; it cannot show that a real controller accepts the calls.
"""

from __future__ import annotations

import math
import sys
import types
from typing import Any

import numpy as np
import pytest

from timbertwin.errors import (
    ConfigurationError,
    ProtectiveStopError,
    RobotError,
    UnreachableError,
)
from timbertwin.robot import URRobot
from timbertwin.robot.ur import URConfig
from timbertwin.robot.ur10e import READY_JOINTS_RAD, forward_kinematics
from timbertwin.spatial import Pose


class FakeState:
    def __init__(self) -> None:
        self.calls: list[tuple[Any, ...]] = []
        self.q = READY_JOINTS_RAD.copy()
        self.tcp = Pose([0.0, 0.0, 0.2])
        self.force = [1.0, 2.0, 3.0, 0.1, 0.2, 0.3]
        self.stopped = False
        self.t = 100.0


STATE = FakeState()


class FakeReceive:
    def __init__(self, host: str, freq: float) -> None:
        STATE.calls.append(("receive", host, freq))

    def getTimestamp(self) -> float:
        return STATE.t

    def getActualTCPPose(self) -> list[float]:
        return (forward_kinematics(STATE.q) @ STATE.tcp).as_ur().tolist()

    def getActualQ(self) -> list[float]:
        return STATE.q.tolist()

    def getActualQd(self) -> list[float]:
        return [0.0] * 6

    def getActualTCPForce(self) -> list[float]:
        return list(STATE.force)

    def isProtectiveStopped(self) -> bool:
        return STATE.stopped

    def getSafetyMode(self) -> int:
        return 3

    def disconnect(self) -> None:
        STATE.calls.append(("receive.disconnect",))


class FakeControl:
    def __init__(self, host: str, freq: float) -> None:
        STATE.calls.append(("control", host, freq))

    def __getattr__(self, name: str) -> Any:
        def record(*args: Any) -> Any:
            STATE.calls.append((name, *args))
            if name == "initPeriod":
                return 42
            if name == "triggerProtectiveStop":
                STATE.stopped = True
            return True

        return record


class FakeIO:
    def __init__(self, host: str) -> None:
        STATE.calls.append(("io", host))

    def setStandardDigitalOut(self, pin: int, level: bool) -> bool:
        STATE.calls.append(("setStandardDigitalOut", pin, level))
        return True


class FakeDashboard:
    def __init__(self, host: str) -> None:
        STATE.calls.append(("dashboard", host))

    def __getattr__(self, name: str) -> Any:
        def record(*args: Any) -> None:
            STATE.calls.append((name, *args))
            if name == "unlockProtectiveStop":
                STATE.stopped = False

        return record


@pytest.fixture
def fake_rtde(monkeypatch: pytest.MonkeyPatch) -> FakeState:
    global STATE
    STATE = FakeState()
    for name, attr, cls in (
        ("rtde_receive", "RTDEReceiveInterface", FakeReceive),
        ("rtde_control", "RTDEControlInterface", FakeControl),
        ("rtde_io", "RTDEIOInterface", FakeIO),
        ("dashboard_client", "DashboardClient", FakeDashboard),
    ):
        mod = types.ModuleType(name)
        setattr(mod, attr, cls)
        monkeypatch.setitem(sys.modules, name, mod)
    return STATE


def names(state: FakeState) -> list[str]:
    return [c[0] for c in state.calls]


def test_state_conversions(fake_rtde: FakeState) -> None:
    yaw = math.pi / 2
    base = Pose([1.0, 2.0, 0.0], [math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)])
    cfg = URConfig("10.0.0.2", base_pose=base)
    with URRobot(cfg) as robot:
        assert ("setTcp", [0.0, 0.0, 0.2, 0.0, 0.0, 0.0]) in fake_rtde.calls
        T = base @ forward_kinematics(fake_rtde.q) @ Pose([0, 0, 0.2])
        assert robot.get_tcp_pose().isclose(T, atol_m=1e-9, atol_rad=1e-6)
        np.testing.assert_allclose(robot.get_joint_positions(), fake_rtde.q)
        # base frame -> world: a quarter turn about z maps x to y
        np.testing.assert_allclose(robot.get_wrench_ext(), [-2, 1, 3, -0.2, 0.1, 0.3], atol=1e-12)
        fake_rtde.t = 101.5
        assert robot.get_time() == pytest.approx(1.5)
        robot.zero_ft_sensor()
        assert "zeroFtSensor" in names(fake_rtde)
    assert "stopScript" in names(fake_rtde)
    flipped = URRobot(URConfig("h", tcp_force_sign=-1.0))
    flipped.connect()
    np.testing.assert_allclose(flipped.get_wrench_ext(), -np.array(fake_rtde.force))


def test_motion_mapping(fake_rtde: FakeState) -> None:
    with URRobot(URConfig("h")) as robot:
        P = robot.get_tcp_pose()
        robot.servo_cartesian(P)
        servo = next(c for c in fake_rtde.calls if c[0] == "servoL")
        np.testing.assert_allclose(servo[1], P.as_ur(), atol=1e-12)
        assert servo[4:] == (0.002, 0.1, 300.0)
        assert ("waitPeriod", 42) in fake_rtde.calls
        robot.move_joints(READY_JOINTS_RAD)
        i = names(fake_rtde).index("moveJ")
        assert "servoStop" in names(fake_rtde)[:i]  # servoing is stopped first
        robot.move_linear(P)
        assert "moveL" in names(fake_rtde)
        robot.set_free_drive(True)
        with pytest.raises(RobotError, match="free drive is on"):
            robot.servo_cartesian(P)
        robot.set_free_drive(False)
        assert names(fake_rtde).count("teachMode") == 1
        assert names(fake_rtde).count("endTeachMode") == 1


def test_bad_goals_are_refused_before_sending(fake_rtde: FakeState) -> None:
    with URRobot(URConfig("h")) as robot:
        with pytest.raises(UnreachableError, match="joint 3 limits"):
            robot.move_joints(np.array([0, 0, 4.0, 0, 0, 0]))
        with pytest.raises(UnreachableError, match="outside the UR10e workspace"):
            robot.move_linear(Pose([3.0, 0, 0.3]))
        assert "moveJ" not in names(fake_rtde)
        assert "moveL" not in names(fake_rtde)


def test_gripper_and_protective_stop(fake_rtde: FakeState) -> None:
    waits: list[float] = []
    with URRobot(URConfig("h", gripper_pins=(2, 3)), sleep=waits.append) as robot:
        robot.set_gripper(True)
        robot.set_gripper(False)
        outs = [c for c in fake_rtde.calls if c[0] == "setStandardDigitalOut"]
        assert outs == [
            ("setStandardDigitalOut", 2, True),
            ("setStandardDigitalOut", 3, True),
            ("setStandardDigitalOut", 2, False),
            ("setStandardDigitalOut", 3, False),
        ]
        assert waits == [0.3, 0.3]
        robot.protective_stop("operator")
        st = robot.get_safety_status()
        assert st.protective_stop
        assert st.reason == "operator"
        with pytest.raises(ProtectiveStopError, match="operator"):
            robot.servo_cartesian(robot.get_tcp_pose())
        robot.reset_protective_stop()
        assert "unlockProtectiveStop" in names(fake_rtde)
        assert "reuploadScript" in names(fake_rtde)
        assert not robot.get_safety_status().protective_stop


def test_missing_ur_rtde_and_config_errors(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "rtde_receive", None)  # import fails
    with pytest.raises(RobotError, match=r"pip install 'timbertwin\[ur\]'"):
        URRobot(URConfig("h")).connect()
    with pytest.raises(RobotError, match="not connected"):
        URRobot(URConfig("h")).get_tcp_pose()
    with pytest.raises(ConfigurationError, match="servo_gain"):
        URConfig("h", servo_gain=5.0)
    with pytest.raises(ConfigurationError, match="host"):
        URConfig("")
