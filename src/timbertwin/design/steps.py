"""Plan records and steps: world poses, operations and the robot that does each step."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from timbertwin.design.cell import ExecutionCellSpec, ReachCheck, always_reachable
from timbertwin.design.plan import AssemblyPlan, AssemblyStep, JointRecord, StudRecord
from timbertwin.design.reciprocal import ReciprocalStructure
from timbertwin.design.structure import stress_check
from timbertwin.spatial import FloatArray, Pose, format_position, quat_wxyz_from_matrix

if TYPE_CHECKING:
    from timbertwin.design.placement import JointPlacement
    from timbertwin.design.planner import PlanOptions
    from timbertwin.design.stud_geometry import StudGeometry


def default_T_world_truss(structure: ReciprocalStructure, cell: ExecutionCellSpec) -> Pose:
    """Centre the studs' plan on the cell's tables (truss x along world x), the slab's
    underside on the support blocks (``z = table_height_m + support_height_m``)."""
    pts = np.concatenate([s.corners_m() for s in structure.studs])
    c_truss = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    if cell.tables_m:
        t = np.array(cell.tables_m)
        c_cell = np.array(
            [0.5 * (t[:, 0].min() + t[:, 2].max()), 0.5 * (t[:, 1].min() + t[:, 3].max())]
        )
    else:
        c_cell = np.zeros(2)
    return Pose((*(c_cell - c_truss), cell.slab_bottom_m))


def _poses(M: FloatArray) -> tuple[Pose, ...]:
    """Poses of homogeneous matrices (K, 4, 4), the rotations converted in one batch."""
    q = quat_wxyz_from_matrix(M[:, :3, :3])
    return tuple(Pose(M[k, :3, 3], q[k]) for k in range(len(M)))


def _reach_for(reach: ReachCheck | Mapping[str, ReachCheck] | None, name: str) -> ReachCheck:
    if reach is None:
        return always_reachable
    if isinstance(reach, Mapping):
        return reach.get(name, always_reachable)
    return reach


def _assign(
    cell: ExecutionCellSpec,
    reach: ReachCheck | Mapping[str, ReachCheck] | None,
    named: list[tuple[str, Pose]],
    T_world_stud: Pose,
    T_stud_tcp: Pose,
    memo: dict[tuple[str, str], bool],
) -> tuple[str | None, Pose, str]:
    """First robot (nearest base first) reaching every pose; pick poses per robot feed.

    ``memo`` keeps each robot's answer for its pick poses (the same for every step)."""
    robots = sorted(
        cell.robots,
        key=lambda r: float(np.linalg.norm(r.T_world_base.position - T_world_stud.position)),
    )
    why: list[str] = []
    first_pick = robots[0].T_world_feed @ T_stud_tcp
    for r in robots:
        check = _reach_for(reach, r.name)
        pick = r.T_world_feed @ T_stud_tcp
        above = Pose((0.0, 0.0, 0.15)) @ pick
        # the farthest poses first: a robot that fails, fails early
        poses = [*named[::-1], ("pick", pick), ("above pick", above)]
        T_base_world = r.T_world_base.inverse()

        def ok(
            label: str,
            T: Pose,
            r_name: str = r.name,
            base: Pose = T_base_world,
            check: ReachCheck = check,
        ) -> bool:
            if "pick" not in label:
                return check(base @ T)
            key = (r_name, label)
            if key not in memo:
                memo[key] = check(base @ T)
            return memo[key]

        bad = next(((lb, T) for lb, T in poses if not ok(lb, T)), None)
        if bad is None:
            return r.name, pick, ""
        label, T = bad
        p = T.position
        rel = (T_base_world @ T).position
        why.append(
            f"{r.name} cannot reach the {label} pose: TCP at {format_position(p, 'world')}, "
            f"{float(np.hypot(rel[0], rel[1])):.3f} m from its base axis"
        )
    return None, first_pick, "; ".join(why)


def make_plan(
    structure: ReciprocalStructure,
    decided: dict[int, JointPlacement],
    geoms: list[StudGeometry],
    modes: dict[int, str],
    primary: dict[int, JointPlacement | None],
    paths: dict[int, FloatArray],
    edges: list[tuple[int, int]],
    order: list[int],
    cell: ExecutionCellSpec,
    T_world_truss: Pose | None,
    reach: ReachCheck | Mapping[str, ReachCheck] | None,
    opt: PlanOptions,
    design: dict[str, Any],
    checks: dict[str, int],
) -> AssemblyPlan:
    """Build the frozen plan from the planner's decisions."""
    from timbertwin.design.planner import grasp

    studs = structure.studs
    Tw = T_world_truss if T_world_truss is not None else default_T_world_truss(structure, cell)
    chords = structure.net.member_lengths()[[s.member for s in studs]]
    sc = stress_check(
        np.array([s.force_n for s in studs]),
        chords,
        width_m=structure.width_m,
        height_m=structure.height_m,
        strength=opt.strength,
    )
    labels = structure.net.labels
    records = tuple(
        StudRecord(
            name=s.name,
            family=s.family,
            length_m=s.length_m,
            width_m=s.width_m,
            height_m=s.height_m,
            T_world_stud=Tw @ s.T_truss_stud,
            force_n=s.force_n,
            stress_ratio=float(sc.ratio[i]),
            supports=tuple(f"support {labels[k]}" for k in s.on_support if k >= 0),
        )
        for i, s in enumerate(studs)
    )
    joints = tuple(
        JointRecord(
            name=jp.name,
            kind=jp.kind,
            receiving=studs[jp.receiving].name,
            inserted=studs[jp.inserted].name,
            T_world_joint=Tw @ jp.T_truss_joint,
            angle_rad=jp.angle_rad,
        )
        for jp in (decided[c.index] for c in structure.crossings)
    )
    T_stud_tcp = grasp(structure.height_m)
    M_world_truss, M_stud_tcp = Tw.as_matrix(), T_stud_tcp.as_matrix()
    memo: dict[tuple[str, str], bool] = {}
    steps = []
    for k, i in enumerate(order):
        mine = sorted((jp for jp in decided.values() if jp.inserted == i), key=lambda j: j.crossing)
        prim = primary[i]
        T_world_stud = Tw @ studs[i].T_truss_stud
        tcp_path = _poses(M_world_truss @ paths[i] @ M_stud_tcp)
        idx = np.unique(np.linspace(0, len(tcp_path) - 1, opt.reach_samples).round().astype(int))
        named = [(f"path sample {int(j)}", tcp_path[int(j)]) for j in idx]
        robot, pick, why = _assign(cell, reach, named, T_world_stud, T_stud_tcp, memo)
        screws = tuple(jp.name for jp in mine if jp.kind == "layered") + records[i].supports
        ops = ["pick", "approach", "insert_skill" if modes[i] == "insert_skill" else "place"]
        ops.append("release")
        if screws:
            ops.append("screw")
        steps.append(
            AssemblyStep(
                index=k,
                stud=studs[i].name,
                robot=robot,
                mode="insert_skill" if modes[i] == "insert_skill" else "place",
                receiving=tuple(studs[jp.receiving].name for jp in mine),
                joints=tuple(jp.name for jp in mine),
                primary_joint=prim.name if prim is not None else None,
                T_world_stud_target=T_world_stud,
                T_stud_tcp=T_stud_tcp,
                T_world_tcp_target=T_world_stud @ T_stud_tcp,
                T_world_tcp_pick=pick,
                T_world_tcp_approach=tcp_path[0],
                T_world_tcp_path=tcp_path,
                T_world_joints=tuple(Tw @ jp.T_truss_joint for jp in mine),
                screws=screws,
                services=tuple(ops),
                unreachable=why,
            )
        )
    return AssemblyPlan(
        studs=records,
        joints=joints,
        steps=tuple(steps),
        precedence=tuple((studs[a].name, studs[b].name) for a, b in edges),
        order=tuple(studs[i].name for i in order),
        cell=cell,
        T_world_truss=Tw,
        design=design,
        checks=checks,
    )
