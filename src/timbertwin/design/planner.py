"""From a reciprocal structure to a collision-checked assembly plan.

1. Rank the studs outwards from the supports; for each, in rank order, choose how it
   goes in: interlock at one crossing or drop (:mod:`timbertwin.design.insertion`).
2. With every notch known, sweep each stud's path against the others: precedence
   edges and a topological order (:mod:`timbertwin.design.precedence`).
3. Check every insertion path against the table top: the tilted approach of an
   interlocking stud dips its short end below the slab, so the slab rests on support
   blocks (``ExecutionCellSpec.support_height_m``) (:mod:`timbertwin.design.table_check`).
4. Records, steps and the robot of each step (:mod:`timbertwin.design.steps`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from timbertwin.design.cell import ExecutionCellSpec, ReachCheck, paper_cell
from timbertwin.design.insertion import StudSolids, choose_insertions, rank_studs
from timbertwin.design.joint import CrossLapJoint
from timbertwin.design.options import PlanOptions
from timbertwin.design.paths import check_joint_path
from timbertwin.design.placement import JointPlacement
from timbertwin.design.plan import AssemblyPlan
from timbertwin.design.precedence import precedence_edges, topological_order
from timbertwin.design.reciprocal import ReciprocalStructure
from timbertwin.design.records import JointRecord, StudRecord
from timbertwin.design.steps import make_steps
from timbertwin.design.structure import stress_check
from timbertwin.design.stud_geometry import StudGeometry
from timbertwin.design.table_check import check_table
from timbertwin.design.truss_pose import default_T_world_truss
from timbertwin.errors import DesignError
from timbertwin.spatial import FloatArray, Pose

__all__ = ["PlanOptions", "PlannedDesign", "check_joint_path", "check_table", "plan_design"]


@dataclass(frozen=True, eq=False)
class PlannedDesign:
    """The design with its geometry: what fabrication, drawing and the plan share."""

    structure: ReciprocalStructure
    joint: CrossLapJoint
    placements: tuple[JointPlacement, ...]
    geometries: tuple[StudGeometry, ...]
    modes: tuple[str, ...]
    paths: tuple[FloatArray, ...]
    plan: AssemblyPlan
    extras: dict[str, Any] = field(default_factory=dict)


def _check_section(structure: ReciprocalStructure, joint: CrossLapJoint) -> None:
    if (
        abs(joint.width_m - structure.width_m) > 1e-9
        or abs(joint.height_m - structure.height_m) > 1e-9
    ):
        raise DesignError(
            f"joint section {joint.width_m} x {joint.height_m} m differs from the studs' "
            f"{structure.width_m} x {structure.height_m} m"
        )


def stud_records(
    structure: ReciprocalStructure, T_world_truss: Pose, strength: str
) -> tuple[StudRecord, ...]:
    """The studs in the world with their forces and stress ratios (``strength`` class)."""
    studs = structure.studs
    chords = structure.net.member_lengths()[[s.member for s in studs]]
    sc = stress_check(
        np.array([s.force_n for s in studs]),
        chords,
        width_m=structure.width_m,
        height_m=structure.height_m,
        strength=strength,
    )
    labels = structure.net.labels
    return tuple(
        StudRecord(
            name=s.name,
            family=s.family,
            length_m=s.length_m,
            width_m=s.width_m,
            height_m=s.height_m,
            T_world_stud=T_world_truss @ s.T_truss_stud,
            force_n=s.force_n,
            stress_ratio=float(sc.ratio[i]),
            supports=tuple(f"support {labels[k]}" for k in s.on_support if k >= 0),
        )
        for i, s in enumerate(studs)
    )


def joint_records(
    structure: ReciprocalStructure, decided: Mapping[int, JointPlacement], T_world_truss: Pose
) -> tuple[JointRecord, ...]:
    """The placed joints in the world, in crossing order."""
    studs = structure.studs
    return tuple(
        JointRecord(
            name=jp.name,
            kind=jp.kind,
            receiving=studs[jp.receiving].name,
            inserted=studs[jp.inserted].name,
            T_world_joint=T_world_truss @ jp.T_truss_joint,
            angle_rad=jp.angle_rad,
        )
        for jp in (decided[c.index] for c in structure.crossings)
    )


@dataclass(frozen=True, eq=False)
class _Decisions:
    """What the planner decided, by stud index: the input of the plan."""

    decided: dict[int, JointPlacement]
    modes: dict[int, str]
    primary: dict[int, JointPlacement | None]
    paths: dict[int, FloatArray]
    edges: list[tuple[int, int]]
    order: list[int]


def _assembly_plan(
    structure: ReciprocalStructure,
    d: _Decisions,
    cell: ExecutionCellSpec,
    T_world_truss: Pose,
    reach: ReachCheck | Mapping[str, ReachCheck] | None,
    opt: PlanOptions,
    design: dict[str, Any],
    checks: dict[str, int],
) -> AssemblyPlan:
    """The frozen plan from the planner's decisions."""
    studs = structure.studs
    records = stud_records(structure, T_world_truss, opt.strength)
    steps = make_steps(
        structure,
        d.decided,
        d.modes,
        d.primary,
        d.paths,
        d.order,
        records,
        cell,
        T_world_truss,
        reach,
        opt.reach_samples,
    )
    return AssemblyPlan(
        studs=records,
        joints=joint_records(structure, d.decided, T_world_truss),
        steps=steps,
        precedence=tuple((studs[a].name, studs[b].name) for a, b in d.edges),
        order=tuple(studs[i].name for i in d.order),
        cell=cell,
        T_world_truss=T_world_truss,
        design=design,
        checks=checks,
    )


def plan_design(
    structure: ReciprocalStructure,
    joint: CrossLapJoint | None = None,
    *,
    cell: ExecutionCellSpec | None = None,
    T_world_truss: Pose | None = None,
    reach: ReachCheck | Mapping[str, ReachCheck] | None = None,
    options: PlanOptions | None = None,
    design: Mapping[str, Any] | None = None,
) -> PlannedDesign:
    """Joints, notched studs, precedence, order and robot steps for a structure.

    Args:
        structure: the reciprocal structure (validated).
        joint: the interlocking joint (default: the 60 mm × 60 mm ``CrossLapJoint``
            with the structure's section).
        cell: the execution cell (default :func:`~timbertwin.design.cell.paper_cell`).
        T_world_truss: the truss frame in the world (default: centred on the tables).
        reach: ``reach(T_base_tcp) -> bool``, one for all robots or one per robot
            name (default: everything reachable).
        options: planner settings.
        design: parameters to record in the plan.

    Raises:
        DesignError: a stud cannot be inserted without collision, a path comes too
            close to the table, or the precedence graph has a cycle (names the studs).
    """
    opt = options or PlanOptions()
    joint = joint or CrossLapJoint(width_m=structure.width_m, height_m=structure.height_m)
    _check_section(structure, joint)
    cell = cell or paper_cell()
    solids = StudSolids(structure, joint, opt)
    n_joint_checks = check_joint_path(joint, opt.path_samples, opt.tolerance_m)
    order_rank = rank_studs(structure)
    ins = choose_insertions(solids, order_rank)
    n = len(structure.studs)
    geoms = [solids.geometry(i) for i in range(n)]
    paths = {i: ins.by_stud[i].path for i in order_rank}
    primary = {i: ins.by_stud[i].primary for i in order_rank}
    Tw = T_world_truss if T_world_truss is not None else default_T_world_truss(structure, cell)
    clear_m, tol_m = opt.table_clearance_m, opt.tolerance_m
    gap = check_table(structure, geoms, paths, primary, Tw, cell, clear_m, tol_m)
    prepared = [solids.prepared(g) for g in geoms]
    edges, n_block = precedence_edges(structure, solids.decided, paths, prepared)
    rank = {s: k for k, s in enumerate(order_rank)}
    order = topological_order(n, edges, rank, [s.name for s in structure.studs])
    modes = {i: ins.by_stud[i].mode for i in order_rank}
    checks = {
        "joint_path_samples": n_joint_checks,
        "pair_sweeps": ins.pair_sweeps + n_block,
        "precedence_edges": len(edges),
        "table_samples": sum(len(p) for p in paths.values()),
    }
    d = _Decisions(solids.decided, modes, primary, paths, edges, order)
    plan = _assembly_plan(structure, d, cell, Tw, reach, opt, dict(design or {}), checks)
    return PlannedDesign(
        structure=structure,
        joint=joint,
        placements=tuple(solids.decided[c.index] for c in structure.crossings),
        geometries=tuple(geoms),
        modes=tuple(d.modes[i] for i in range(n)),
        paths=tuple(d.paths[i] for i in range(n)),
        plan=plan,
        extras={"table_clearance_m": gap},
    )
