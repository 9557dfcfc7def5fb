"""The default-like truss planned in the paper's cell, and its simulated assembly cell.

``plan_default_truss()``: the Hencky truss (1.8 m, 35° fan, 2 subdivisions) planned in
the paper's cell with 0.1 m supports; ``assembly_cell(plan, **kw)``: a
:class:`~timbertwin.twin.sim.assembly.SimAssemblyCell` of it at the ``none`` profile,
with a skill that is never run (the cell needs only its joint).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

FAN = math.radians(35.0)
DESIGN = {
    "layout": "hencky",
    "size_m": 1.8,
    "fan_angle_rad": FAN,
    "subdivisions": 2,
    "offset_m": 0.065,
    "overhang_m": 0.15,
}


def plan_default_truss(interlock_grasp: str | None = None) -> Any:
    """The :class:`~timbertwin.design.planner.PlannedDesign` of :data:`DESIGN` (with the
    planner's default grasp, or ``interlock_grasp``)."""
    from timbertwin.design.cell import paper_cell
    from timbertwin.design.michell import hencky_net
    from timbertwin.design.options import PlanOptions
    from timbertwin.design.planner import plan_design
    from timbertwin.design.reciprocal import reciprocal_structure

    st = reciprocal_structure(hencky_net(1.8, FAN, 2), offset_m=0.065, overhang_m=0.15)
    opt = PlanOptions() if interlock_grasp is None else PlanOptions(interlock_grasp=interlock_grasp)
    return plan_design(st, cell=paper_cell(support_height_m=0.1), design=DESIGN, options=opt)


def assembly_cell(plan: Any, **kwargs: Any) -> Any:
    """A SimAssemblyCell of ``plan`` (profile ``none``, seed 0) with a skill never run."""
    from timbertwin.design.joint import CrossLapJoint
    from timbertwin.dmp import CartesianDMP
    from timbertwin.spatial import Pose
    from timbertwin.twin.sim.assembly import SimAssemblyCell
    from timbertwin.twin.sim.profiles import NONE
    from timbertwin.twin.skill import Skill, joint_params

    t = np.linspace(0.0, 1.0, 50)
    line = np.column_stack([t, np.zeros_like(t), np.zeros_like(t)])
    dmp = CartesianDMP.fit(t, line, np.tile([1.0, 0.0, 0.0, 0.0], (50, 1)), n_basis=5)
    skill = Skill(dmp, joint_params(CrossLapJoint()), Pose(), 1, 1)
    return SimAssemblyCell(plan, skill, profile=NONE, rng=np.random.default_rng(0), **kwargs)


def built_before(cell: Any, step: Any) -> None:
    """Every stud before ``step`` in the cell's plan, built at its design pose (drawn)."""
    from timbertwin.twin.sim.assembly import BuiltStud

    for s in cell.plan.steps[: step.index]:
        T = s.T_world_stud_target
        cell.built[s.stud] = BuiltStud(s.stud, s.index, "drawn", T, T)


class StudWatch:
    """The positions of a robot's stud at every control tick while in the ``with``."""

    def __init__(self, robot: Any, stud: str) -> None:
        self.robot, self.stud = robot, stud
        self.seen: list[Any] = []

    def __enter__(self) -> StudWatch:
        self._tick = tick = self.robot._tick

        def watch() -> None:
            tick()
            self.seen.append(self.robot.stud_pose(self.stud).position.copy())

        self.robot._tick = watch
        return self

    def __exit__(self, *exc: object) -> None:
        self.robot._tick = self._tick
