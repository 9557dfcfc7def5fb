"""What a robot swept in a step's physics, and how close two sweeps came.

Two robots work at the same time when the shared-zone reservation lets them
(:class:`~timbertwin.design.schedule.Dispatcher`); the zones are a plan-view
reservation, conservative by construction. This module checks the reservation against
what the physics did: each step's arm (the UR10e and its tool as the link model's
spheres, :func:`~timbertwin.robot.ur10e_links.ur10e_link_spheres`) at every read of
its motion log (:attr:`SimRobot.motion_log <timbertwin.robot.sim.robot.SimRobot.motion_log>`)
and the stud it held (points on its pieces every :data:`STUD_SPACING_M`), in the world
frame, kept on a grid of :data:`VOXEL_M` (each point's radius grown by the cell's
half-diagonal, so the reduction never makes a sweep smaller). :func:`clearance` is the
least distance between two sweeps' surfaces: the closest two robots working at the
same time came, whenever in their steps (a swept volume, not a time-aligned distance:
the two steps' physics ran one after another).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from timbertwin.spatial import FloatArray, Pose

__all__ = ["STUD_SPACING_M", "VOXEL_M", "Sweep", "clearance", "stud_points", "sweep_of"]

VOXEL_M = 0.02
STUD_SPACING_M = 0.05


@dataclass(frozen=True)
class Sweep:
    """Points (n, 3) [m, world] and their radii (n,) [m] a step's robot swept."""

    points_m: FloatArray
    radii_m: FloatArray

    def __len__(self) -> int:
        return len(self.radii_m)


def stud_points(pieces: Iterable[Any], spacing_m: float = STUD_SPACING_M) -> FloatArray:
    """Points on a stud's convex pieces (stud frame): every vertex and points along
    each segment between two vertices of a piece at most ``spacing_m`` apart."""
    from timbertwin.design.collision import piece_vertices

    out = []
    for p in pieces:
        V = np.asarray(piece_vertices(p), float)
        out.append(V)
        for i in range(len(V)):
            for j in range(i + 1, len(V)):
                n = math.ceil(float(np.linalg.norm(V[j] - V[i])) / spacing_m)
                if n > 1:
                    s = np.linspace(0.0, 1.0, n + 1)[1:-1, None]
                    out.append(V[i] + s * (V[j] - V[i]))
    return np.concatenate(out) if out else np.zeros((0, 3))


def _voxel(points: FloatArray, radii: FloatArray, voxel_m: float) -> Sweep:
    if len(points) == 0:
        return Sweep(np.zeros((0, 3)), np.zeros(0))
    key = np.floor(points / voxel_m).astype(np.int64)
    order = np.lexsort((key[:, 2], key[:, 1], key[:, 0]))
    key, radii = key[order], radii[order]
    new = np.ones(len(key), bool)
    new[1:] = np.any(key[1:] != key[:-1], axis=1)
    starts = np.flatnonzero(new)
    rmax = np.maximum.reduceat(radii, starts)
    centres = np.asarray((key[starts] + 0.5) * voxel_m, dtype=np.float64)
    grow = 0.5 * math.sqrt(3.0) * voxel_m
    return Sweep(centres, rmax + grow)


def sweep_of(
    log: Sequence[tuple[float, Sequence[float], str | None, Pose | None]],
    T_world_base: Pose,
    stud_pieces: Mapping[str, Any],
    *,
    spheres: Any = None,
    voxel_m: float = VOXEL_M,
) -> Sweep:
    """The sweep of one step's motion log (the robot's base at ``T_world_base``; the
    held studs' pieces by name, stud frame)."""
    from timbertwin.robot.ur10e_links import ur10e_link_spheres

    if not log:
        return Sweep(np.zeros((0, 3)), np.zeros(0))
    spheres = spheres or ur10e_link_spheres()
    q = np.array([e[1] for e in log], float)
    C = spheres.centres_base(q).reshape(-1, 3)
    pts = [T_world_base.transform_points(C)]
    rad = [np.tile(spheres.radius_m, len(q))]
    cache: dict[str, FloatArray] = {}
    for _, _, name, T in log:
        if name is None or T is None or name not in stud_pieces:
            continue
        if name not in cache:
            cache[name] = stud_points(stud_pieces[name])
        P = (T_world_base @ T).transform_points(cache[name])
        pts.append(np.asarray(P, float).reshape(-1, 3))
        rad.append(np.zeros(len(cache[name])))
    return _voxel(np.concatenate(pts), np.concatenate(rad), voxel_m)


def clearance(a: Sweep, b: Sweep, chunk: int = 256) -> float:
    """The least distance between the surfaces of two sweeps [m] (negative: they
    overlap); ``inf`` if either is empty."""
    if len(a) == 0 or len(b) == 0:
        return math.inf
    best = math.inf
    for i in range(0, len(a), chunk):
        P, r = a.points_m[i : i + chunk], a.radii_m[i : i + chunk]
        d = np.linalg.norm(P[:, None, :] - b.points_m[None, :, :], axis=2)
        best = min(best, float(np.min(d - r[:, None] - b.radii_m[None, :])))
    return best
