"""From a reciprocal structure to a collision-checked assembly plan.

1. Rank the studs outwards from the supports (breadth first over the crossings);
   at every crossing the earlier stud receives, the later one is inserted.
2. For each stud, in rank order, choose how it goes in: interlock at one crossing
   with a stud already in place (the crossing nearest 90°, the demonstrated skill),
   its other such crossings becoming layered half-laps, or drop straight down
   (every crossing layered), whichever first moves collision-free through its
   receiving studs; otherwise the design is refused, naming the stud and joint.
3. With every notch known, sweep each stud's insertion path against every other
   stud: a stud whose path would hit another must go before it (a precedence edge).
   The precedence graph holds these edges and one per crossing (R before I); the
   order is a topological sort of it, so every stud is inserted only into studs in
   place and its path is clear of everything built before it.
4. Check every insertion path against the table: the plane ``z = table top`` of the
   cell; the tilted approach of an interlocking stud dips its short end below the
   slab, so the slab rests on support blocks (``ExecutionCellSpec.support_height_m``); a path
   that still comes within ``table_clearance_m`` of the table top is refused.
5. Assign each step to the first robot of the cell that reaches all its poses.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from timbertwin.design.cell import ExecutionCellSpec, ReachCheck, paper_cell
from timbertwin.design.collision import (
    PreparedSolid,
    piece_vertices,
    poses_as_matrices,
    prepare,
    swept_collision,
)
from timbertwin.design.joint import CrossLapJoint
from timbertwin.design.placement import (
    JointKind,
    JointPlacement,
    local_joint,
    place_joint,
    skew_rad,
)
from timbertwin.design.plan import AssemblyPlan
from timbertwin.design.reciprocal import ReciprocalStructure
from timbertwin.design.steps import default_T_world_truss, make_plan
from timbertwin.design.stud_geometry import StudGeometry, stud_geometry
from timbertwin.errors import DesignError
from timbertwin.spatial import FloatArray, Pose

#: The grasp: TCP on the stud's top face at its centre, tool z into the stud, x along it
#: (the two grippers, 0.2 m apart, straddle the centre).
_R_STUD_TCP = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])


def grasp(height_m: float) -> Pose:
    """``T_stud_tcp`` for a stud of that height."""
    return Pose.from_rotation_matrix((0.0, 0.0, 0.5 * height_m), _R_STUD_TCP)


@dataclass(frozen=True)
class PlanOptions:
    """Planner settings (SI units).

    Attributes:
        path_samples: samples of the joint's insertion path that are collision-checked.
        drop_samples: samples of a straight drop.
        drop_height_m: a placed stud starts this far above its target [m].
        layered_clearance_m: play per side in a layered half-lap slot [m].
        max_skew_rad: a crossing interlocks only within this of 90°.
        tolerance_m: penetration below this does not count as a collision [m].
        reach_samples: path samples checked for reachability (plus pick and target).
        strength: timber strength class for the stress ratios.
        table_clearance_m: least height of a moving stud above the table top [m].
    """

    path_samples: int = 24
    drop_samples: int = 6
    drop_height_m: float = 0.10
    layered_clearance_m: float = 0.002
    max_skew_rad: float = math.radians(1.0)
    tolerance_m: float = 1e-4
    reach_samples: int = 6
    strength: str = "C24"
    table_clearance_m: float = 0.01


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


def _rank(structure: ReciprocalStructure) -> list[int]:
    n = len(structure.studs)
    adj: dict[int, set[int]] = {i: set() for i in range(n)}
    for c in structure.crossings:
        a, b = c.studs
        adj[a].add(b)
        adj[b].add(a)
    depth = {i: 0 for i, s in enumerate(structure.studs) if max(s.on_support) >= 0}
    frontier = sorted(depth)
    while frontier:
        nxt = []
        for i in frontier:
            for j in sorted(adj[i]):
                if j not in depth:
                    depth[j] = depth[i] + 1
                    nxt.append(j)
        frontier = nxt
    missing = [structure.studs[i].name for i in range(n) if i not in depth]
    if missing:
        raise DesignError(f"studs {missing} are connected neither to a support nor to a stud")
    return sorted(range(n), key=lambda i: (depth[i], i))


def _skill_path(
    structure: ReciprocalStructure, loc: CrossLapJoint, jp: JointPlacement, local_path: FloatArray
) -> FloatArray:
    """``T_truss_stud`` (K, 4, 4) along the joint's path ``T_joint_inserted`` (K, 4, 4)."""
    T_truss_stud = structure.studs[jp.inserted].T_truss_stud
    T_stud_i = T_truss_stud.inverse() @ jp.T_truss_joint @ loc.T_joint_inserted_final
    M = jp.T_truss_joint.as_matrix() @ local_path @ T_stud_i.inverse().as_matrix()
    M[-1] = T_truss_stud.as_matrix()  # exact target
    return np.asarray(M)


def _drop_path(T_truss_stud: Pose, height_m: float, n: int) -> FloatArray:
    M = np.repeat(T_truss_stud.as_matrix()[None], n, axis=0)
    M[:, 2, 3] += (1.0 - np.linspace(0.0, 1.0, n)) * height_m
    return M


def _skip_for(jp: JointPlacement | None) -> Any:
    if jp is None or jp.kind != "interlocking":
        return None
    hole, neck = f"{jp.name}:hole", f"{jp.name}:neck"
    return lambda a, b: a == hole and b == neck


def _prep(g: StudGeometry, tol: float, memo: dict[tuple[str, int, float], float]) -> PreparedSolid:
    return prepare(g.collision_pieces, g.collision_tags, tol, memo)


def check_joint_path(joint: CrossLapJoint, n: int = 24, tolerance_m: float = 1e-4) -> int:
    """Sweep the joint's inserted pieces along its path against its receiving pieces.

    Returns:
        The number of path samples checked.

    Raises:
        DesignError: the joint's own insertion path collides (names the phase sample).
    """
    loc = local_joint(joint)
    moving = prepare(loc.inserted_pieces(), tolerance_m=tolerance_m)
    static = prepare(loc.receiving_pieces(), tolerance_m=tolerance_m)
    path = loc.insertion_path(n)
    hit = swept_collision(moving, path.poses, static, loc.T_joint_receiving)
    if hit is not None:
        raise DesignError(
            f"the joint's insertion path collides at sample {hit.sample} of {n} "
            f"(phase {int(path.phase[hit.sample])}): {hit.tag_moving} hits {hit.tag_static}"
        )
    return n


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
        DesignError: a stud cannot be inserted without collision, or the precedence
            graph has a cycle (names the studs).
    """
    opt = options or PlanOptions()
    joint = joint or CrossLapJoint(width_m=structure.width_m, height_m=structure.height_m)
    if (
        abs(joint.width_m - structure.width_m) > 1e-9
        or abs(joint.height_m - structure.height_m) > 1e-9
    ):
        raise DesignError(
            f"joint section {joint.width_m} x {joint.height_m} m differs from the studs' "
            f"{structure.width_m} x {structure.height_m} m"
        )
    cell = cell or paper_cell()
    loc = local_joint(joint)
    local_pieces = (loc.receiving_pieces(), loc.inserted_pieces())
    local_path = poses_as_matrices(loc.insertion_path(opt.path_samples).poses)
    memo: dict[tuple[str, int, float], float] = {}
    prep_cache: dict[int, PreparedSolid] = {}

    def prep(g: StudGeometry) -> PreparedSolid:
        if id(g) not in prep_cache:
            prep_cache[id(g)] = _prep(g, opt.tolerance_m, memo)
        return prep_cache[id(g)]

    n_joint_checks = check_joint_path(joint, opt.path_samples, opt.tolerance_m)
    studs = structure.studs
    order_rank = _rank(structure)
    rank = {s: k for k, s in enumerate(order_rank)}
    decided: dict[int, JointPlacement] = {}
    modes: dict[int, str] = {}
    primary: dict[int, JointPlacement | None] = {}
    paths: dict[int, FloatArray] = {}
    on_stud: dict[int, list[int]] = {i: [] for i in range(len(studs))}
    for cr0 in structure.crossings:
        for s in cr0.studs:
            on_stud[s].append(cr0.index)

    cache: dict[tuple[int, frozenset[tuple[int, str, int]]], StudGeometry] = {}

    def geom(i: int, extra: dict[int, JointPlacement] | None = None) -> StudGeometry:
        pl = [decided[c] for c in on_stud[i] if c in decided]
        if extra:
            pl = [p for p in pl if p.crossing not in extra] + [
                p for k, p in extra.items() if k in on_stud[i]
            ]
        key = (i, frozenset((p.crossing, p.kind, p.receiving) for p in pl))
        if key not in cache:
            cache[key] = _geom(i, pl)
        return cache[key]

    def _geom(i: int, pl: list[JointPlacement]) -> StudGeometry:
        return stud_geometry(
            structure,
            i,
            pl,
            joint,
            layered_clearance_m=opt.layered_clearance_m,
            local_pieces=local_pieces,
            local=loc,
        )

    n_checks = 0
    for s in order_rank:
        earlier = [
            c
            for c in on_stud[s]
            if rank[next(x for x in structure.crossings[c].studs if x != s)] < rank[s]
        ]
        cands = sorted(
            (c for c in earlier if skew_rad(structure.crossings[c].angle_rad) <= opt.max_skew_rad),
            key=lambda c: skew_rad(structure.crossings[c].angle_rad),
        )
        options_tried: list[str] = []
        chosen = False
        for prim in [*cands, None]:
            trial: dict[int, JointPlacement] = {}
            for c in earlier:
                cr = structure.crossings[c]
                recv = next(x for x in cr.studs if x != s)
                kind: JointKind = "interlocking" if c == prim else "layered"
                trial[c] = place_joint(structure, cr, recv, kind)
            if prim is None:
                path = _drop_path(studs[s].T_truss_stud, opt.drop_height_m, opt.drop_samples)
            else:
                path = _skill_path(structure, loc, trial[prim], local_path)
            moving = prep(geom(s, trial))
            hit_msg = ""
            for c in earlier:
                recv = trial[c].receiving
                static = prep(geom(recv, trial))
                skip = _skip_for(trial[prim] if prim is not None else None)
                hit = swept_collision(moving, path, static, studs[recv].T_truss_stud, skip)
                n_checks += 1
                if hit is not None:
                    hit_msg = (
                        f"{f'interlocking at J{prim:02d}' if prim is not None else 'dropping'}"
                        f": {hit.tag_moving} hits {studs[recv].name} ({hit.tag_static}) at "
                        f"sample {hit.sample}"
                    )
                    break
            if not hit_msg:
                decided.update(trial)
                modes[s] = "place" if prim is None else "insert_skill"
                primary[s] = trial[prim] if prim is not None else None
                paths[s] = path
                chosen = True
                break
            options_tried.append(hit_msg)
        if not chosen:
            into = [studs[trial[c].receiving].name for c in earlier]
            raise DesignError(
                f"stud {studs[s].name} cannot be inserted into {into} without collision: "
                + "; ".join(options_tried)
            )
    geoms = [geom(i) for i in range(len(studs))]
    Tw = T_world_truss if T_world_truss is not None else default_T_world_truss(structure, cell)
    table_gap_m = check_table(
        structure, geoms, paths, primary, Tw, cell, opt.table_clearance_m, opt.tolerance_m
    )
    prepared = [prep(g) for g in geoms]
    edges, n_block = _precedence(structure, decided, paths, prepared, primary, rank, opt)
    n_checks += n_block
    order = _topological(len(studs), edges, rank, [s.name for s in studs])
    plan = make_plan(
        structure,
        decided,
        geoms,
        modes,
        primary,
        paths,
        edges,
        order,
        cell,
        Tw,
        reach,
        opt,
        dict(design or {}),
        {
            "joint_path_samples": n_joint_checks,
            "pair_sweeps": n_checks,
            "precedence_edges": len(edges),
            "table_samples": sum(len(p) for p in paths.values()),
        },
    )
    return PlannedDesign(
        structure=structure,
        joint=joint,
        placements=tuple(decided[c.index] for c in structure.crossings),
        geometries=tuple(geoms),
        modes=tuple(modes[i] for i in range(len(studs))),
        paths=tuple(paths[i] for i in range(len(studs))),
        plan=plan,
        extras={"table_clearance_m": table_gap_m},
    )


def check_table(
    structure: ReciprocalStructure,
    geoms: list[StudGeometry],
    paths: Mapping[int, FloatArray],
    primary: Mapping[int, JointPlacement | None],
    T_world_truss: Pose,
    cell: ExecutionCellSpec,
    clearance_m: float,
    tolerance_m: float = 1e-4,
) -> float:
    """Every stud along its insertion path stays ``clearance_m`` above the table top.

    The table is the plane ``z = cell.table_height_m`` (world frame); the lowest point of
    a stud's convex pieces at a path sample is the lowest of their vertices (exact for
    convex pieces).

    Args:
        structure: the structure (stud names).
        geoms: final geometry per stud (stud frame).
        paths: per stud, ``T_truss_stud`` along its path (K, 4, 4).
        primary: per stud, its interlocking joint or None (for the message).
        T_world_truss: where the truss lies.
        cell: the cell (table height, support height for the message).
        clearance_m: least allowed gap [m] while the stud moves (all samples but the
            last); at its target a stud may rest on the table (within ``tolerance_m``).
        tolerance_m: penetration of the table below this does not count [m].

    Returns:
        The least gap [m] between a moving stud (before its last sample) and the table.

    Raises:
        DesignError: a path comes closer than ``clearance_m`` (or goes below the table);
            names the stud, the sample and the support height that would clear it.
    """
    M = T_world_truss.as_matrix()
    worst = math.inf
    for i, g in enumerate(geoms):
        v = np.concatenate([piece_vertices(p) for p in g.collision_pieces])
        W = M @ paths[i]  # (K, 4, 4) T_world_stud
        z = np.einsum("kj,nj->kn", W[:, 2, :3], v) + W[:, 2, 3][:, None]  # (K, n)
        low = z.min(axis=1) - cell.table_height_m
        # moving samples keep the clearance; at rest (the last) a stud may sit on the table
        short = low - np.where(np.arange(len(low)) < len(low) - 1, clearance_m, -tolerance_m)
        k = int(np.argmin(short))
        if short[k] < 0.0:
            jp = primary.get(i)
            how = f"interlocking at {jp.name}" if jp is not None else "dropping"
            gap = float(low[k])
            need = cell.support_height_m + clearance_m - gap
            where = f"goes {-gap:.3f} m below" if gap < 0 else f"passes only {gap:.3f} m above"
            raise DesignError(
                f"stud {structure.studs[i].name} ({how}) {where} the table top at path sample "
                f"{k} of {len(low)}; {clearance_m:.3f} m is needed while it moves: lift the truss "
                f"on supports of at least {need:.3f} m (cell support_height_m, now "
                f"{cell.support_height_m:.3f} m) or raise T_world_truss"
            )
        worst = min(worst, float(low[:-1].min()))
    return worst


def _aabb(g: PreparedSolid, poses: FloatArray) -> FloatArray:
    pts = np.concatenate(g.vertices)
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    corners = np.array(
        [
            [pts[:, 0].min(), pts[:, 1].min(), pts[:, 2].min()],
            [pts[:, 0].max(), pts[:, 1].max(), pts[:, 2].max()],
        ]
    )
    box = np.array(
        [
            [corners[i, 0], corners[j, 1], corners[k, 2]]
            for i in (0, 1)
            for j in (0, 1)
            for k in (0, 1)
        ]
    )
    w = np.einsum("kij,nj->kni", poses[:, :3, :3], box) + poses[:, None, :3, 3]
    lo = np.minimum(lo, w.min(axis=(0, 1)))
    hi = np.maximum(hi, w.max(axis=(0, 1)))
    return np.stack([lo, hi])


def _precedence(
    structure: ReciprocalStructure,
    decided: dict[int, JointPlacement],
    paths: dict[int, FloatArray],
    prepared: list[PreparedSolid],
    primary: dict[int, JointPlacement | None],
    rank: dict[int, int],
    opt: PlanOptions,
) -> tuple[list[tuple[int, int]], int]:
    studs = structure.studs
    n = len(studs)
    edges = {(jp.receiving, jp.inserted) for jp in decided.values()}
    partners = {(jp.receiving, jp.inserted): jp for jp in decided.values()}
    swept = [_aabb(prepared[i], paths[i]) for i in range(n)]
    final = [_aabb(prepared[i], studs[i].T_truss_stud.as_matrix()[None]) for i in range(n)]
    checks = 0
    for s in range(n):
        for b in range(n):
            if b == s or (s, b) in partners or (b, s) in partners:
                # (s, b): b is inserted into s later, never in s's way; (b, s): checked when
                # s was placed, against b with fewer notches (a superset of its final solid)
                continue
            if np.any(swept[s][0] > final[b][1]) or np.any(swept[s][1] < final[b][0]):
                continue
            hit = swept_collision(prepared[s], paths[s], prepared[b], studs[b].T_truss_stud)
            checks += 1
            if hit is not None:
                edges.add((s, b))
    return sorted(edges), checks


def _topological(
    n: int, edges: list[tuple[int, int]], rank: dict[int, int], names: list[str]
) -> list[int]:
    indeg = [0] * n
    out: dict[int, list[int]] = {i: [] for i in range(n)}
    for a, b in edges:
        out[a].append(b)
        indeg[b] += 1
    heap = [(rank[i], i) for i in range(n) if indeg[i] == 0]
    heapq.heapify(heap)
    order: list[int] = []
    while heap:
        _, i = heapq.heappop(heap)
        order.append(i)
        for j in out[i]:
            indeg[j] -= 1
            if indeg[j] == 0:
                heapq.heappush(heap, (rank[j], j))
    if len(order) < n:
        stuck = [names[i] for i in range(n) if indeg[i] > 0]
        raise DesignError(
            f"the precedence graph has a cycle among studs {stuck}: each must go in before "
            "another of them (insertion paths block each other)"
        )
    return order
