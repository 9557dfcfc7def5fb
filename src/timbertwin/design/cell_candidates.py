"""Candidate base poses for the cell proposal (:mod:`.cell_proposal`), and its screen.

Along every table edge and outside it (:func:`edge_candidates`), on the tables for the
proposal's fallback (:func:`table_candidates`), and the screening slack of each
candidate for each step's motion (:func:`screen_slack`). Plan-view geometry only: which
candidates the robot really follows is the motion check's question.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from timbertwin.design.reciprocal import ReciprocalStructure
from timbertwin.design.truss_pose import SCREEN_REACH_M
from timbertwin.spatial import FloatArray, Pose

BoolArray = npt.NDArray[np.bool_]

#: Spacing of the candidate base positions along the table edges and outwards [m].
PROPOSE_GRID_M = 0.05

#: Distances of the candidate bases outside a table edge [m]: from 0.05 m (clamped to
#: the edge, the paper cell's) to 0.85 m (beside the table, still reaching 0.4 m in).
PROPOSE_OFFSETS_M = tuple(round(0.05 + PROPOSE_GRID_M * k, 6) for k in range(17))


@dataclass(frozen=True)
class Candidates:
    """Candidate bases (M,): plan position, yaw facing the table, the edge and offset."""

    xy: FloatArray  # (M, 2) [m]
    yaw_rad: FloatArray  # (M,)
    edge: tuple[str, ...]  # "y = 0.000": the table edge's line ("table 2": on a table)
    offset_m: FloatArray  # (M,)


def edge_candidates(tables: FloatArray) -> Candidates:
    """Positions along every table edge, outside it and off every table, in a fixed order
    (table, edge counterclockwise from the lower one, along the edge, outwards)."""
    xy, yaw, edge, off = [], [], [], []
    d = np.array(PROPOSE_OFFSETS_M)
    for x0, y0, x1, y1 in tables:
        corners = np.array([(x0, y0), (x1, y0), (x1, y1), (x0, y1)])  # counterclockwise
        for e in range(4):
            a, b = corners[e], corners[(e + 1) % 4]
            length = float(np.linalg.norm(b - a))
            u = (b - a) / length
            n_out = np.array([u[1], -u[0]])
            facing = math.atan2(-n_out[1], -n_out[0]) - 0.5 * math.pi  # base y axis inwards
            if facing <= -math.pi + 1e-9:
                facing += 2.0 * math.pi
            s = np.arange(0.0, length + 1e-9, PROPOSE_GRID_M)
            P = a + s[:, None, None] * u + d[None, :, None] * n_out  # (S, D, 2)
            xy.append(np.round(P.reshape(-1, 2), 6))
            yaw.append(np.full(len(s) * len(d), facing))
            line = f"x = {a[0]:.3f}" if abs(u[0]) < 0.5 else f"y = {a[1]:.3f}"
            edge += [line] * (len(s) * len(d))
            off.append(np.tile(d, len(s)))
    P, Y, O = np.concatenate(xy), np.concatenate(yaw), np.concatenate(off)
    _, first = np.unique(P, axis=0, return_index=True)
    keep = np.sort(first)
    keep = keep[~inside_any(P[keep], tables)]
    return Candidates(P[keep], Y[keep], tuple(edge[k] for k in keep), O[keep])


def table_candidates(tables: FloatArray, centre_xy: FloatArray) -> Candidates:
    """Positions every :data:`PROPOSE_GRID_M` on the tables (their edges included), in a
    fixed order (table, x, y), each base's y axis towards ``centre_xy`` (the truss's plan
    centre; yaw 0 at the centre itself). ``edge`` names the table, ``offset_m`` is 0."""
    xy, which = [], []
    for t, (x0, y0, x1, y1) in enumerate(tables):
        xs = x0 + np.arange(0.0, x1 - x0 + 1e-9, PROPOSE_GRID_M)
        ys = y0 + np.arange(0.0, y1 - y0 + 1e-9, PROPOSE_GRID_M)
        g = np.stack(np.meshgrid(xs, ys, indexing="ij"), -1).reshape(-1, 2)
        xy.append(np.round(g, 6))
        which += [t] * len(g)
    P = np.concatenate(xy)
    _, first = np.unique(P, axis=0, return_index=True)
    keep = np.sort(first)
    P = P[keep]
    v = centre_xy[None] - P
    towards = np.arctan2(v[:, 1], v[:, 0]) - 0.5 * math.pi  # base y axis to the centre
    yaw = np.where(np.hypot(v[:, 0], v[:, 1]) > 1e-9, towards, 0.0)
    yaw = np.where(yaw <= -math.pi + 1e-9, yaw + 2.0 * math.pi, yaw)
    names = tuple(f"table {which[k] + 1}" for k in keep)
    return Candidates(P, yaw, names, np.zeros(len(P)))


def inside_any(p: FloatArray, tables: FloatArray) -> BoolArray:
    """(M,) True where a plan point (M, 2) lies on a table (its edges included)."""
    eps = 1e-9
    on = np.zeros(len(p), dtype=bool)
    for x0, y0, x1, y1 in tables:
        in_x = (p[:, 0] > x0 - eps) & (p[:, 0] < x1 + eps)
        on |= in_x & (p[:, 1] > y0 - eps) & (p[:, 1] < y1 + eps)
    return on


def inside_outline(xy: FloatArray, structure: ReciprocalStructure) -> bool:
    """Whether a plan point (2,), truss frame, lies inside the convex hull of the studs'
    ends (a base there is ringed by studs once they are built)."""
    from scipy.spatial import Delaunay

    a = np.array([s.start_m for s in structure.studs])
    d = np.array([s.direction for s in structure.studs])
    L = np.array([s.length_m for s in structure.studs])
    hull = Delaunay(np.concatenate([a, a + L[:, None] * d]))
    return bool(hull.find_simplex(np.asarray(xy, dtype=float)[None])[0] >= 0)


def rot(yaw: FloatArray) -> FloatArray:
    """(M, 2, 2) plan rotations."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)


def screen_slack(cand_xy: FloatArray, motions: list[list[tuple[str, Pose]]]) -> FloatArray:
    """(M, K) least slack of step k's TCP positions in the screening annulus of
    candidate m [m]; >= 0: the step passes the screen."""
    pts = [np.array([T.position[:2] for _, T in m]) for m in motions]
    sizes = [len(p) for p in pts]
    P = np.concatenate(pts)  # (N, 2)
    r_lo, r_hi = SCREEN_REACH_M
    # min over a step of min(r_hi - d, d - r_lo) = min(r_hi - max d, min d - r_lo): the
    # extremes of the squared distances per step, one square root each (the same numbers
    # as from the distances themselves: the root and the subtraction are monotonic)
    dx = P[None, :, 0] - cand_xy[:, None, 0]
    dy = P[None, :, 1] - cand_xy[:, None, 1]
    d2 = dx * dx + dy * dy  # (M, N)
    starts = np.cumsum([0, *sizes[:-1]])
    d_max = np.sqrt(np.maximum.reduceat(d2, starts, axis=1))
    d_min = np.sqrt(np.minimum.reduceat(d2, starts, axis=1))
    return np.asarray(np.minimum(r_hi - d_max, d_min - r_lo))
