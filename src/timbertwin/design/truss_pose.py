"""Where the truss lies in the cell: ``T_world_truss``, by default or searched.

The search (``place="auto"`` in :func:`~timbertwin.design.planner.plan_design`)
screens every placement of a grid (plan centre on the tables, yaw) by a cheap reach
annulus around each robot base, keeps those whose robot bases stand clear of the studs
and whose supports lie on a table, and hands them, best first, to the real reach check.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from timbertwin.design.cell import ExecutionCellSpec
from timbertwin.design.reciprocal import ReciprocalStructure
from timbertwin.spatial import FloatArray, Pose, quat_wxyz_from_axis_angle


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


#: Screening annulus of the placement search [m]: a step is counted as reachable by a
#: robot if every TCP sample of it lies this far from the robot's base axis (plan view).
#: Only a filter: the candidates are then checked by the real reach check, best first.
#: 1.25 m is the UR10e's reach with its 0.20 m tool pointing down (docs/design.md,
#: "Cell"); 0.30 m keeps the wrist clear of the shoulder column. Chosen a priori.
SCREEN_REACH_M = (0.30, 1.25)

#: Least plan-view gap between a robot's base axis and any stud's side [m] (the base is
#: 0.19 m across).
BASE_CLEARANCE_M = 0.15


@dataclass(frozen=True)
class Placement:
    """Where the truss lies: its plan centre at ``(x_m, y_m)`` in the world, turned by
    ``yaw_rad`` about the world z axis, its slab on the supports."""

    x_m: float
    y_m: float
    yaw_rad: float

    def to_dict(self) -> dict[str, float]:
        return {"x_m": self.x_m, "y_m": self.y_m, "yaw_deg": math.degrees(self.yaw_rad)}


def _plan_centre(structure: ReciprocalStructure) -> FloatArray:
    pts = np.concatenate([s.corners_m() for s in structure.studs])
    return np.asarray(0.5 * (pts.min(axis=0) + pts.max(axis=0)))


def placement_pose(
    structure: ReciprocalStructure, cell: ExecutionCellSpec, placement: Placement
) -> Pose:
    """``T_world_truss`` of a placement."""
    c = _plan_centre(structure)
    q = quat_wxyz_from_axis_angle(np.array([0.0, 0.0, 1.0]), placement.yaw_rad)
    z = cell.slab_bottom_m
    return Pose((placement.x_m, placement.y_m, z), q) @ Pose((-c[0], -c[1], 0.0))


def default_placement(structure: ReciprocalStructure, cell: ExecutionCellSpec) -> Placement:
    """The default placement as a :class:`Placement` (centred on the tables, no yaw)."""
    T = default_T_world_truss(structure, cell)
    c = _plan_centre(structure)
    return Placement(float(T.position[0] + c[0]), float(T.position[1] + c[1]), 0.0)


def stud_gaps(points: FloatArray, structure: ReciprocalStructure) -> FloatArray:
    """Plan-view gap (M,) from each point (M, 2), truss frame, to the nearest stud's
    side [m]."""
    a = np.array([s.start_m for s in structure.studs])  # (S, 2)
    d = np.array([s.direction for s in structure.studs])
    L = np.array([s.length_m for s in structure.studs])
    hw = np.array([0.5 * s.width_m for s in structure.studs])
    rel = points[:, None, :] - a[None]  # (M, S, 2)
    t = np.clip(np.einsum("msk,sk->ms", rel, d), 0.0, L[None])
    closest = a[None] + t[..., None] * d[None]
    gap = np.linalg.norm(points[:, None, :] - closest, axis=2) - hw[None]
    return np.asarray(gap.min(axis=1))


def rank_placements(
    structure: ReciprocalStructure,
    cell: ExecutionCellSpec,
    step_points: list[FloatArray],
    *,
    yaw_step_rad: float = math.radians(15.0),
    grid_m: float = 0.10,
) -> tuple[list[Placement], int]:
    """Placements ordered by how many steps the screening annulus covers.

    Candidates: the truss's plan centre on a ``grid_m`` grid over the tables, every
    ``yaw_step_rad`` of yaw; kept if every robot base is ``BASE_CLEARANCE_M`` clear of
    the studs and every support node lies on a table. A step counts if one robot has
    all its TCP points (``step_points[k]`` (n, 3) in the truss frame) within
    :data:`SCREEN_REACH_M` of its base axis; ties go to the larger least slack.

    Returns:
        (candidates best first, the number of placements screened).
    """
    t = np.array(cell.tables_m) if cell.tables_m else np.array([[-1.0, -1.0, 1.0, 1.0]])
    xs = np.round(np.arange(t[:, 0].min(), t[:, 2].max() + 1e-9, grid_m), 9)
    ys = np.round(np.arange(t[:, 1].min(), t[:, 3].max() + 1e-9, grid_m), 9)
    C = np.array([(x, y) for x in xs for y in ys])  # (M, 2) plan centres
    c0 = _plan_centre(structure)
    bases = np.array([r.T_world_base.position[:2] for r in cell.robots])  # (R, 2)
    sup = structure.net.nodes_m[structure.net.supports] - c0  # (P, 2), centred
    pts = [p[:, :2] - c0 for p in step_points]
    sizes = [len(p) for p in pts]
    P = np.concatenate(pts)  # (N, 2)
    r_lo, r_hi = SCREEN_REACH_M
    scored: list[tuple[int, float, int, int]] = []
    yaws = np.arange(0.0, 2.0 * math.pi - 1e-9, yaw_step_rad)
    for iy, yaw in enumerate(yaws):
        c, s = math.cos(yaw), math.sin(yaw)
        R = np.array([[c, -s], [s, c]])
        # the bases in the truss frame, per candidate: R^T (b - centre) + c0
        Bt = np.einsum("ji,mrj->mri", R, bases[None] - C[:, None]) + c0  # (M, R, 2)
        clear = stud_gaps(Bt.reshape(-1, 2), structure).reshape(len(C), -1).min(axis=1)
        S = (sup @ R.T)[None] + C[:, None]  # (M, P, 2) supports in the world
        on = np.zeros(S.shape[:2], dtype=bool)
        for x0, y0, x1, y1 in t:
            on |= (S[..., 0] >= x0) & (S[..., 0] <= x1) & (S[..., 1] >= y0) & (S[..., 1] <= y1)
        keep = np.nonzero((clear >= BASE_CLEARANCE_M) & on.all(axis=1))[0]
        if len(keep) == 0:
            continue
        W = (P @ R.T)[None] + C[keep, None]  # (M', N, 2)
        dist = np.linalg.norm(W[:, :, None, :] - bases[None, None], axis=3)  # (M', N, R)
        slack = np.minimum(r_hi - dist, dist - r_lo)
        per_step = np.minimum.reduceat(slack, np.cumsum([0, *sizes[:-1]]), axis=1)  # (M', K, R)
        best = per_step.max(axis=2)  # (M', K): the better robot's least slack per step
        count = (best >= 0.0).sum(axis=1)
        least = best.min(axis=1)
        for j, m in enumerate(keep):
            scored.append((int(count[j]), float(least[j]), iy, int(m)))
    scored.sort(key=lambda x: (-x[0], -x[1]))
    out = [Placement(float(C[m, 0]), float(C[m, 1]), float(yaws[iy])) for _, _, iy, m in scored]
    return out, len(C) * len(yaws)
