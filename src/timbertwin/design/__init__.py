"""Design: the truss, its studs and cross-lap joints, and the assembly plan."""

from timbertwin.design.cell import ExecutionCellSpec, RobotSpec, paper_cell
from timbertwin.design.geometry import Box, ConvexHull, ConvexPiece, transform_piece
from timbertwin.design.ground_structure import ground_structure_for_net, ground_structure_lp
from timbertwin.design.michell import MichellNet, fan_angle_for_span, hencky_net, spiral_net
from timbertwin.design.placement import JointPlacement
from timbertwin.design.plan import AssemblyPlan, AssemblyStep, JointRecord, StudRecord
from timbertwin.design.planner import PlannedDesign, PlanOptions, plan_design
from timbertwin.design.reciprocal import Crossing, ReciprocalStructure, Stud, reciprocal_structure
from timbertwin.design.structure import (
    STRENGTH_CLASSES,
    StressCheck,
    layout_volume_m3,
    member_forces,
    stress_check,
)

__all__ = [
    "STRENGTH_CLASSES",
    "AssemblyPlan",
    "AssemblyStep",
    "Box",
    "ConvexHull",
    "ConvexPiece",
    "Crossing",
    "ExecutionCellSpec",
    "JointPlacement",
    "JointRecord",
    "MichellNet",
    "PlanOptions",
    "PlannedDesign",
    "ReciprocalStructure",
    "RobotSpec",
    "StressCheck",
    "Stud",
    "StudRecord",
    "fan_angle_for_span",
    "ground_structure_for_net",
    "ground_structure_lp",
    "hencky_net",
    "layout_volume_m3",
    "member_forces",
    "paper_cell",
    "plan_design",
    "reciprocal_structure",
    "spiral_net",
    "stress_check",
    "transform_piece",
]
