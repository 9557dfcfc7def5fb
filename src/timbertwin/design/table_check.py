"""The table as an obstacle: every insertion path stays above the table top."""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from timbertwin.design.cell import ExecutionCellSpec
from timbertwin.design.collision import piece_vertices
from timbertwin.design.placement import JointPlacement
from timbertwin.design.reciprocal import ReciprocalStructure
from timbertwin.design.stud_geometry import StudGeometry
from timbertwin.errors import DesignError
from timbertwin.spatial import FloatArray, Pose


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
