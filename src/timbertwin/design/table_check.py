"""The cell as an obstacle: every insertion path stays above the table top and clear of
the support blocks."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from timbertwin.design.cell import ExecutionCellSpec
from timbertwin.design.collision import PreparedSolid, piece_vertices, prepare, swept_collision
from timbertwin.design.geometry import Box
from timbertwin.design.placement import JointPlacement
from timbertwin.design.reciprocal import ReciprocalStructure
from timbertwin.design.stud_geometry import StudGeometry, stud_geometry
from timbertwin.errors import DesignError
from timbertwin.spatial import FloatArray, Pose

if TYPE_CHECKING:
    from timbertwin.design.plan import AssemblyPlan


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
            # rounded up to the next millimetre: a gap just short of the clearance must
            # not suggest the support height already set
            need = math.ceil((cell.support_height_m + clearance_m - gap) * 1e3 - 1e-9) / 1e3
            need = max(need, cell.support_height_m + 1e-3)
            where = (
                f"goes {-gap * 1e3:.1f} mm below"
                if gap < 0
                else f"passes only {gap * 1e3:.1f} mm above"
            )
            raise DesignError(
                f"stud {structure.studs[i].name} ({how}) {where} the table top at path sample "
                f"{k} of {len(low)}; {clearance_m * 1e3:.1f} mm is needed while it moves: lift "
                f"the truss on supports of at least {need:.3f} m (cell support_height_m, "
                f"`timbertwin design --support-height-mm`, now {cell.support_height_m:.3f} m) "
                f"or raise T_world_truss"
            )
        worst = min(worst, float(low[:-1].min()))
    return worst


#: A support block reaches this far [m] beyond its hub radius, under the ends of the
#: studs screwed to the hub (they rest on it). A model of the jig, not tuned.
SUPPORT_BLOCK_OVERLAP_M = 0.05


def support_blocks(structure: ReciprocalStructure, cell: ExecutionCellSpec) -> list[Box]:
    """The support blocks in the truss frame: under each support hub a square block
    (half side hub radius + :data:`SUPPORT_BLOCK_OVERLAP_M`) from the table top up to the
    slab's underside (truss z = 0); none without supports."""
    h = cell.support_height_m
    if h <= 0.0:
        return []
    out = []
    for k, r in sorted(structure.hub_radius_m.items()):
        x, y = structure.net.nodes_m[k]
        half = r + SUPPORT_BLOCK_OVERLAP_M
        name = f"support block {structure.net.labels[k]}"
        box = Box(np.array([half, half, 0.5 * h]), Pose((x, y, -0.5 * h)), name=name)
        out.append(box)
    return out


def check_supports(
    structure: ReciprocalStructure,
    prepared: list[PreparedSolid],
    paths: Mapping[int, FloatArray],
    primary: Mapping[int, JointPlacement | None],
    cell: ExecutionCellSpec,
    tolerance_m: float = 1e-4,
) -> int:
    """No stud hits a support block along its insertion path (:func:`support_blocks`).

    Returns:
        The number of path samples checked.

    Raises:
        DesignError: a stud's path hits a block; names the stud, the support and the sample.
    """
    blocks = support_blocks(structure, cell)
    if not blocks:
        return 0
    static = prepare(blocks, tolerance_m=tolerance_m)
    n = 0
    for i, solid in enumerate(prepared):
        hit = swept_collision(solid, paths[i], static, Pose())
        n += len(paths[i])
        if hit is not None:
            jp = primary.get(i)
            how = f"interlocking at {jp.name}" if jp is not None else "dropping"
            raise DesignError(
                f"stud {structure.studs[i].name} ({how}) hits the {hit.tag_static} at path "
                f"sample {hit.sample} of {len(paths[i])} ({hit.tag_moving})"
            )
    return n


def _structure_of_plan(plan: AssemblyPlan) -> ReciprocalStructure:
    """The plan's structure rebuilt from its design parameters (``plan.design``), checked
    to give the plan's own studs (names, lengths, poses within 1 µm).

    Raises:
        DesignError: the design parameters are missing or do not rebuild the studs.
    """
    from timbertwin.design.michell import hencky_net, spiral_net
    from timbertwin.design.reciprocal import reciprocal_structure

    d = plan.design
    keys = ("layout", "size_m", "fan_angle_rad", "subdivisions", "offset_m", "overhang_m")
    missing = [k for k in keys if k not in d]
    if missing or not plan.studs:
        raise DesignError(
            f"the plan's design parameters lack {missing or 'studs'}: its structure (and so "
            "where its supports stand) cannot be rebuilt"
        )
    make = hencky_net if d["layout"] == "hencky" else spiral_net
    net = make(float(d["size_m"]), float(d["fan_angle_rad"]), int(d["subdivisions"]))
    why = "no stud matched"
    for resolve in (True, False):  # the command resolves layout conflicts unless told not to
        try:
            st = reciprocal_structure(
                net,
                tip_force_n=tuple(d.get("tip_force_n", (0.0, -1000.0))),
                width_m=float(plan.studs[0].width_m),
                height_m=float(plan.studs[0].height_m),
                offset_m=float(d["offset_m"]),
                overhang_m=float(d["overhang_m"]),
                resolve=resolve,
            )
        except DesignError as e:
            why = str(e)
            continue
        if len(st.studs) == len(plan.studs) and all(
            s.name == r.name
            and abs(s.length_m - r.length_m) < 1e-6
            and (plan.T_world_truss @ s.T_truss_stud).isclose(
                r.T_world_stud, atol_m=1e-6, atol_rad=1e-6
            )
            for s, r in zip(st.studs, plan.studs, strict=True)
        ):
            return st
        why = "the rebuilt studs differ from the plan's"
    raise DesignError(
        f"the plan's design parameters do not rebuild its studs ({why}): where its supports "
        "stand cannot be told"
    )


def plan_support_blocks(plan: AssemblyPlan) -> dict[str, Box]:
    """The plan's support blocks in the world frame, by the name its studs and steps use
    (``"support B"``): :func:`support_blocks` of the plan's structure (rebuilt from
    ``plan.design`` and checked against the plan's studs), placed by ``T_world_truss``.
    Empty if no stud is screwed to a support.

    Raises:
        DesignError: a stud names a support but the structure cannot be rebuilt.
    """
    named = {name for s in plan.studs for name in s.supports}
    if not named:
        return {}
    st = _structure_of_plan(plan)
    out: dict[str, Box] = {}
    for box in support_blocks(st, plan.cell):
        name = "support " + box.name.removeprefix("support block ")
        out[name] = Box(box.half_extents_m, plan.T_world_truss @ box.pose, name=name)
    unknown = named - set(out)
    if unknown:
        raise DesignError(f"the plan's studs name supports its structure lacks: {sorted(unknown)}")
    return out


def plan_stud_geometries(
    plan: AssemblyPlan, *, layered_clearance_m: float | None = None
) -> dict[str, StudGeometry]:
    """Every stud of the plan notched as designed (:func:`stud_geometry`), by name, in its
    stud frame: the plan's structure rebuilt from ``plan.design`` (as for its supports)
    and each of the plan's joints placed on its crossing with the plan's kind and
    receiving stud. The joint is the design's (``plan.design["clearance_m"]``, the
    studs' section); the layered slots' play ``layered_clearance_m`` defaults to the
    planner's (:class:`~timbertwin.design.options.PlanOptions`).

    Checked: each joint's frame is the plan's (within 1 µm / 1 µrad).

    Raises:
        DesignError: the structure cannot be rebuilt, or a joint does not match it.
    """
    from timbertwin.design.joint import CrossLapJoint
    from timbertwin.design.options import PlanOptions
    from timbertwin.design.placement import JointKind, place_joint

    st = _structure_of_plan(plan)
    idx = {s.name: i for i, s in enumerate(st.studs)}
    by_pair = {frozenset(c.studs): c for c in st.crossings}
    s0 = plan.studs[0]
    joint = CrossLapJoint(
        width_m=float(s0.width_m),
        height_m=float(s0.height_m),
        clearance_m=float(plan.design.get("clearance_m", CrossLapJoint().clearance_m)),
    )
    play = PlanOptions().layered_clearance_m if layered_clearance_m is None else layered_clearance_m
    on: dict[int, list[Any]] = {i: [] for i in range(len(st.studs))}
    for j in plan.joints:
        a, b = idx.get(j.receiving), idx.get(j.inserted)
        cr = by_pair.get(frozenset((a, b))) if a is not None and b is not None else None
        if cr is None or a is None or j.kind not in ("interlocking", "layered"):
            raise DesignError(f"joint {j.name} of the plan is not a crossing of its structure")
        kind: JointKind = "interlocking" if j.kind == "interlocking" else "layered"
        jp = place_joint(st, cr, a, kind)
        if not (plan.T_world_truss @ jp.T_truss_joint).isclose(
            j.T_world_joint, atol_m=1e-6, atol_rad=1e-6
        ):
            raise DesignError(f"joint {j.name}: the rebuilt structure places it elsewhere")
        on[a].append(jp)
        on[cr.studs[0] if cr.studs[1] == a else cr.studs[1]].append(jp)
    return {
        s.name: stud_geometry(st, i, on[i], joint, layered_clearance_m=play)
        for i, s in enumerate(st.studs)
    }
