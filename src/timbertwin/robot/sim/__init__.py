"""The simulated cell: a UR10e on a table, studs from data, on MuJoCo (pinned 4.0.1).

``SimRobot`` implements :class:`timbertwin.robot.Robot`; the cell is described by frozen
values (:class:`SimSceneSpec`, :class:`SceneStud`, :class:`ToolSpec`, :class:`TableSpec`)
that do not need MuJoCo, so they are imported eagerly; ``SimRobot`` itself imports
mujoco on first use.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from timbertwin.robot.sim.cell import (
    DEFAULT_STOCK_POSE,
    Fixture,
    SceneStud,
    SimSceneSpec,
    TableSpec,
    ToolSpec,
    box_stud,
    check_stud_above_table,
    top_grasp_in_stud,
)
from timbertwin.robot.sim.sensor import SensorSpec

if TYPE_CHECKING:
    from timbertwin.robot.sim.robot import SimRobot, WrenchLimit

__all__ = [
    "DEFAULT_STOCK_POSE",
    "Fixture",
    "SceneStud",
    "SensorSpec",
    "SimRobot",
    "SimSceneSpec",
    "TableSpec",
    "ToolSpec",
    "WrenchLimit",
    "box_stud",
    "check_stud_above_table",
    "top_grasp_in_stud",
]


def __getattr__(name: str) -> Any:
    if name in ("SimRobot", "WrenchLimit"):
        from timbertwin.robot.sim import robot

        return getattr(robot, name)
    raise AttributeError(f"module 'timbertwin.robot.sim' has no attribute {name!r}")
