"""Robots behind one interface: :class:`Robot`; backends ``sim`` (MuJoCo) and ``ur`` (RTDE)."""

from timbertwin.robot.base import Robot, SafetyStatus

__all__ = ["Robot", "SafetyStatus"]
