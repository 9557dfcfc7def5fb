"""Robots behind one interface: :class:`Robot`; backends ``sim`` (MuJoCo) and ``ur`` (RTDE).

``SimRobot`` (needs mujoco) and ``URRobot`` (needs ur_rtde only when it connects) are
loaded on first access, so importing :mod:`timbertwin.robot` needs neither.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from timbertwin.robot.base import Robot, SafetyStatus

if TYPE_CHECKING:
    from timbertwin.robot.sim.robot import SimRobot
    from timbertwin.robot.ur import URRobot

__all__ = ["Robot", "SafetyStatus", "SimRobot", "URRobot"]


def __getattr__(name: str) -> Any:
    if name == "SimRobot":
        from timbertwin.robot.sim.robot import SimRobot

        return SimRobot
    if name == "URRobot":
        from timbertwin.robot.ur import URRobot

        return URRobot
    raise AttributeError(f"module 'timbertwin.robot' has no attribute {name!r}")
