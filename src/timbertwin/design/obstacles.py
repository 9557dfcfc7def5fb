"""What a robot's links must keep clear of during a step: oriented boxes, per step.

The design layer knows no kinematics: it lists the obstacles of each step as boxes
(:class:`BoxObstacles`) and hands them, in the robot's base frame, to an injected
motion check that can test the robot's own links against them
(:class:`~timbertwin.design.cell.ArmMotion`). Per step the obstacles are

- the table tops (:func:`table_boxes`: each ``tables_m`` rectangle as a slab
  :data:`TABLE_TOP_THICKNESS_M` thick under ``z = table_height_m``),
- the support blocks (:func:`~timbertwin.design.table_check.support_blocks`),
- the studs built before the step, each its full box ``length x width x height`` at
  its target (notches not cut out: conservative).

The stud the robot holds is not an obstacle (its sweep is checked by the planner's
stud collision checks), nor are the grippers that hold it (the motion check's link
model leaves them out).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from timbertwin.design.cell import ExecutionCellSpec
from timbertwin.design.geometry import Box, BoxObstacles
from timbertwin.design.reciprocal import ReciprocalStructure
from timbertwin.design.records import StudRecord
from timbertwin.design.table_check import support_blocks
from timbertwin.errors import DesignError
from timbertwin.spatial import Pose

#: Thickness of a table top as an obstacle [m]: the simulated cell's table plate
#: (``timbertwin.robot.sim.TableSpec.thickness_m``, 0.04 m). Only the plate is an
#: obstacle: the space under a table top is free (its legs are not modelled).
TABLE_TOP_THICKNESS_M = 0.04


def table_boxes(cell: ExecutionCellSpec) -> BoxObstacles:
    """The cell's table tops in the world: slabs :data:`TABLE_TOP_THICKNESS_M` thick,
    their top faces at ``z = table_height_m`` (``"table 1"``, ``"table 2"``, ...)."""
    boxes = []
    t = TABLE_TOP_THICKNESS_M
    z = cell.table_height_m - 0.5 * t
    for k, (x0, y0, x1, y1) in enumerate(cell.tables_m, start=1):
        half = np.array([0.5 * (x1 - x0), 0.5 * (y1 - y0), 0.5 * t])
        boxes.append(Box(half, Pose((0.5 * (x0 + x1), 0.5 * (y0 + y1), z)), name=f"table {k}"))
    return BoxObstacles.from_boxes(boxes, "table")


def stud_boxes(records: Sequence[StudRecord]) -> BoxObstacles:
    """The studs at their targets in the world, each its full box (``"stud S07"``)."""
    boxes = [
        Box(
            0.5 * np.array([r.length_m, r.width_m, r.height_m]),
            r.T_world_stud,
            name=f"stud {r.name}",
        )
        for r in records
    ]
    return BoxObstacles.from_boxes(boxes, "stud")


@dataclass(frozen=True, eq=False)
class StepObstacles:
    """The obstacles of every step in the world: ``fixed`` (tables, support blocks),
    then the studs in plan order; step ``k`` sees the fixed ones and the first ``k``
    studs (:meth:`of_step`); the pick at a feed sees all of them (:meth:`all`)."""

    fixed: BoxObstacles
    studs_in_order: BoxObstacles

    def of_step(self, k: int) -> BoxObstacles:
        """Tables, supports and the studs built before step ``k`` (0-based)."""
        if not 0 <= k <= len(self.studs_in_order):
            raise DesignError(f"step index {k} outside 0..{len(self.studs_in_order)}")
        return self.fixed.concat(self.studs_in_order.first(k))

    def all(self) -> BoxObstacles:
        """Tables, supports and every stud (the finished truss: the most there will be)."""
        return self.fixed.concat(self.studs_in_order)


def step_obstacles(
    cell: ExecutionCellSpec,
    structure: ReciprocalStructure,
    T_world_truss: Pose,
    records: Sequence[StudRecord],
    order: Sequence[int],
) -> StepObstacles:
    """The obstacles of each step of a plan (module doc), in the world frame.

    Args:
        cell: the cell (tables, table and support heights).
        structure: the structure (its support hubs give the support blocks).
        T_world_truss: where the truss lies.
        records: the stud records (their target poses and sizes), by stud index.
        order: stud indices in execution order.
    """
    blocks = BoxObstacles.from_boxes(support_blocks(structure, cell), "support", T_world_truss)
    fixed = table_boxes(cell).concat(blocks)
    return StepObstacles(fixed, stud_boxes([records[i] for i in order]))
