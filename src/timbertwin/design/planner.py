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

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from timbertwin.design.cell import (
    ExecutionCellSpec,
    MotionCheck,
    ReachCheck,
    motion_from_reach,
    paper_cell,
)
from timbertwin.design.cell_proposal import CellProposal, propose_cell
from timbertwin.design.collision import prepare
from timbertwin.design.insertion import StudSolids, choose_insertions, rank_studs
from timbertwin.design.joint import CrossLapJoint
from timbertwin.design.obstacles import StepObstacles, step_obstacles
from timbertwin.design.options import PlanOptions
from timbertwin.design.paths import check_joint_path
from timbertwin.design.placement import JointPlacement
from timbertwin.design.plan import AssemblyPlan
from timbertwin.design.precedence import precedence_edges, topological_order
from timbertwin.design.reciprocal import ReciprocalStructure
from timbertwin.design.records import AssemblyStep, JointRecord, StudRecord
from timbertwin.design.steps import grasp, make_steps, step_motions
from timbertwin.design.structure import stress_check
from timbertwin.design.stud_geometry import StudGeometry
from timbertwin.design.table_check import check_supports, check_table, support_blocks
from timbertwin.design.truss_pose import (
    Placement,
    default_placement,
    default_T_world_truss,
    placement_pose,
    rank_placements,
)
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


def _steps(
    structure: ReciprocalStructure,
    d: _Decisions,
    records: tuple[StudRecord, ...],
    cell: ExecutionCellSpec,
    T_world_truss: Pose,
    reach: ReachCheck | Mapping[str, ReachCheck] | None,
    motion: MotionCheck | Mapping[str, MotionCheck] | None,
    opt: PlanOptions,
    motions: list[tuple[tuple[Pose, ...], list[tuple[str, Pose]]]] | None = None,
    obstacles: StepObstacles | None = None,
) -> tuple[AssemblyStep, ...]:
    return make_steps(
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
        opt,
        motion,
        motions=motions,
        obstacles=obstacles,
    )


def _step_points(
    structure: ReciprocalStructure, d: _Decisions, opt: PlanOptions
) -> list[FloatArray]:
    """Per step (in order), the TCP positions its reach check samples, truss frame (n, 3)."""
    M = grasp(structure.height_m).as_matrix()
    out = []
    for i in d.order:
        P = (d.paths[i] @ M)[:, :3, 3]
        idx = np.unique(np.linspace(0, len(P) - 1, opt.reach_samples).round().astype(int))
        out.append(np.vstack([P[idx], P[-1] + np.array([0.0, 0.0, opt.retreat_m])]))
    return out


#: Placements the auto placement checks with the real reach check, best screened first.
AUTO_PLACE_TRIES = 4


def _auto_place(
    structure: ReciprocalStructure,
    d: _Decisions,
    records_at: Callable[[Pose], tuple[StudRecord, ...]],
    cell: ExecutionCellSpec,
    reach: ReachCheck | Mapping[str, ReachCheck] | None,
    motion: MotionCheck | Mapping[str, MotionCheck] | None,
    opt: PlanOptions,
) -> tuple[Pose, tuple[AssemblyStep, ...], dict[str, Any]]:
    """The best screened placements, then the default one, through the real reach check:
    the first with every step reachable, else the one with the fewest unreachable steps
    (the earlier on a tie). ``feasible`` counts the placements that keep the supports on
    the tables and the bases clear; with none, only the default is checked."""
    ranked, screened = rank_placements(structure, cell, _step_points(structure, d, opt))
    # the default placement last: the search never does worse than not searching
    tries = [*ranked[:AUTO_PLACE_TRIES], default_placement(structure, cell)]
    best: tuple[int, Placement, Pose, tuple[AssemblyStep, ...]] | None = None
    checked = 0
    for pl in tries:
        checked += 1
        Tw = placement_pose(structure, cell, pl)
        steps = _steps(structure, d, records_at(Tw), cell, Tw, reach, motion, opt)
        bad = sum(1 for s in steps if s.robot is None)
        if best is None or bad < best[0]:
            best = (bad, pl, Tw, steps)
        if bad == 0:
            break
    assert best is not None
    bad, pl, Tw, steps = best
    info = {"mode": "auto", **pl.to_dict(), "screened": screened, "feasible": len(ranked)}
    info["checked"] = checked
    info["unreachable_steps"] = bad
    return Tw, steps, info


def _one_motion_check(
    reach: ReachCheck | Mapping[str, ReachCheck] | None,
    motion: MotionCheck | Mapping[str, MotionCheck] | None,
    place: str,
) -> MotionCheck:
    """The one motion check every proposed robot is checked by (``propose_robots``)."""
    if place != "default":
        raise DesignError(
            "propose_robots places robots around the truss where it lies, place='auto' "
            "moves the truss for the cell's robots: ask for one of them"
        )
    if isinstance(motion, Mapping) or (motion is None and isinstance(reach, Mapping)):
        raise DesignError(
            "propose_robots needs one motion (or reach) check for every robot, not one per "
            "robot name"
        )
    if motion is not None:
        return motion
    if reach is None or isinstance(reach, Mapping):
        raise DesignError(
            "propose_robots needs a motion or reach check (without one every pose is "
            "reachable and any robot would do)"
        )
    return motion_from_reach(reach)


def _decide(
    structure: ReciprocalStructure,
    joint: CrossLapJoint,
    cell: ExecutionCellSpec,
    opt: PlanOptions,
    T_world_truss: Pose,
) -> tuple[_Decisions, StudSolids, list[StudGeometry], dict[str, int], float]:
    """Insertions, the table and support checks, precedence and order; the counts of
    what was checked and the least gap to the table [m]."""
    blocks = support_blocks(structure, cell)
    obstacles = prepare(blocks, tolerance_m=opt.tolerance_m) if blocks else None
    solids = StudSolids(structure, joint, opt, obstacles=obstacles)
    n_joint_checks = check_joint_path(joint, opt.path_samples, opt.tolerance_m)
    order_rank = rank_studs(structure)
    ins = choose_insertions(solids, order_rank)
    n = len(structure.studs)
    geoms = [solids.geometry(i) for i in range(n)]
    paths = {i: ins.by_stud[i].path for i in order_rank}
    primary = {i: ins.by_stud[i].primary for i in order_rank}
    clear_m, tol_m = opt.table_clearance_m, opt.tolerance_m
    gap = check_table(structure, geoms, paths, primary, T_world_truss, cell, clear_m, tol_m)
    prepared = [solids.prepared(g) for g in geoms]
    n_support = check_supports(structure, prepared, paths, primary, cell, tol_m)
    edges, n_block = precedence_edges(structure, solids.decided, paths, prepared)
    rank = {s: k for k, s in enumerate(order_rank)}
    order = topological_order(n, edges, rank, [s.name for s in structure.studs])
    modes = {i: ins.by_stud[i].mode for i in order_rank}
    checks = {
        "joint_path_samples": n_joint_checks,
        "pair_sweeps": ins.pair_sweeps + n_block,
        "precedence_edges": len(edges),
        "table_samples": sum(len(p) for p in paths.values()),
        "support_samples": n_support,
    }
    d = _Decisions(solids.decided, modes, primary, paths, edges, order)
    return d, solids, geoms, checks, gap


def plan_design(
    structure: ReciprocalStructure,
    joint: CrossLapJoint | None = None,
    *,
    cell: ExecutionCellSpec | None = None,
    T_world_truss: Pose | None = None,
    reach: ReachCheck | Mapping[str, ReachCheck] | None = None,
    motion: MotionCheck | Mapping[str, MotionCheck] | None = None,
    options: PlanOptions | None = None,
    design: Mapping[str, Any] | None = None,
    place: Literal["default", "auto"] = "default",
    propose_robots: bool = False,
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
        motion: ``follow(T_base_tcp_seq) -> (k, why)``, one for all robots or per robot
            name: checks each step's motion as a whole (one IK branch, ...) where given;
            ``reach`` is then not used for that robot.
        options: planner settings.
        design: parameters to record in the plan.
        place: ``"auto"``: search where the truss lies (plan centre and yaw on the
            tables, :mod:`timbertwin.design.truss_pose`) so that every step is
            reachable, recorded in the plan's ``design["placement"]``; ``T_world_truss``
            must then be None.
        propose_robots: replace the cell's robots by the ones the planner proposes
            (:mod:`timbertwin.design.cell_proposal`: UR10e bases on or beside the
            tables' edges, chosen so that every step's motion is followed) and plan
            with them; needs one ``motion`` (or ``reach``) check for all robots and
            ``place="default"``. The plan's ``cell`` is the proposed one, its
            ``design["cell_proposal"]`` the search's counts, and
            ``PlannedDesign.extras["cell_proposal"]`` the :class:`CellProposal`.

    Raises:
        DesignError: a stud cannot be inserted without collision, a path comes too
            close to the table, or the precedence graph has a cycle (names the studs).
    """
    opt = options or PlanOptions()
    joint = joint or CrossLapJoint(width_m=structure.width_m, height_m=structure.height_m)
    _check_section(structure, joint)
    cell = cell or paper_cell()
    if place not in ("default", "auto"):
        raise DesignError(f"place must be 'default' or 'auto', got {place!r}")
    if place == "auto" and T_world_truss is not None:
        raise DesignError("place='auto' searches T_world_truss: do not give one")
    if propose_robots:
        follow = _one_motion_check(reach, motion, place)
    Tw = T_world_truss if T_world_truss is not None else default_T_world_truss(structure, cell)
    d, solids, geoms, checks, gap = _decide(structure, joint, cell, opt, Tw)
    design_record = dict(design or {})

    def records_at(T: Pose) -> tuple[StudRecord, ...]:
        return stud_records(structure, T, opt.strength)

    proposal: CellProposal | None = None
    if place == "auto":
        Tw, steps, design_record["placement"] = _auto_place(
            structure, d, records_at, cell, reach, motion, opt
        )
    elif propose_robots:
        made = step_motions(structure, d.paths, d.order, Tw, opt, d.primary)
        motions = [m for _, m in made]
        records = records_at(Tw)
        obstacles = step_obstacles(cell, structure, Tw, records, d.order)
        T_stud_tcp = grasp(structure.height_m)
        proposal = propose_cell(
            cell, structure, Tw, motions, T_stud_tcp, follow, obstacles=obstacles
        )
        cell = proposal.cell
        studs = structure.studs
        unreached = [studs[d.order[k]].name for k in proposal.unreached]
        design_record["cell_proposal"] = proposal.info | {"unreached_steps": unreached}
        motion_kept = proposal.motion
        steps = _steps(structure, d, records, cell, Tw, None, motion_kept, opt, made, obstacles)
    else:
        steps = _steps(structure, d, records_at(Tw), cell, Tw, reach, motion, opt)
    names = [s.name for s in structure.studs]
    plan = AssemblyPlan(
        studs=records_at(Tw),
        joints=joint_records(structure, d.decided, Tw),
        steps=steps,
        precedence=tuple((names[a], names[b]) for a, b in d.edges),
        order=tuple(names[i] for i in d.order),
        cell=cell,
        T_world_truss=Tw,
        design=design_record,
        checks=checks,
    )
    n = len(names)
    return PlannedDesign(
        structure=structure,
        joint=joint,
        placements=tuple(solids.decided[c.index] for c in structure.crossings),
        geometries=tuple(geoms),
        modes=tuple(d.modes[i] for i in range(n)),
        paths=tuple(d.paths[i] for i in range(n)),
        plan=plan,
        extras={"table_clearance_m": gap, **({"cell_proposal": proposal} if proposal else {})},
    )
