"""Where the truss lies in the cell: ``T_world_truss``."""

from __future__ import annotations

import numpy as np

from timbertwin.design.cell import ExecutionCellSpec
from timbertwin.design.reciprocal import ReciprocalStructure
from timbertwin.spatial import Pose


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
