"""Solids as unions of convex pieces: one definition for physics and for fabrication.

A MuJoCo mesh geom collides as its convex hull, so every concave part (a notched
stud, a cross-lap joint) is described here as a union of convex pieces. The same
pieces give the MuJoCo collision geoms (``timbertwin.robot.sim``) and, by boolean
union / difference, the watertight solids for fabrication (``manifold3d``).

All coordinates are in metres, in the frame of the part that owns the pieces.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from timbertwin.errors import DesignError
from timbertwin.spatial import FloatArray, Pose


@dataclass(frozen=True, eq=False)
class Box:
    """A box of half sizes ``half_extents_m`` (3,) [m] at ``pose`` in the part frame."""

    half_extents_m: FloatArray
    pose: Pose = field(default_factory=Pose)
    name: str = ""

    def __post_init__(self) -> None:
        h = np.array(self.half_extents_m, dtype=np.float64)
        if h.shape != (3,) or not np.all(np.isfinite(h)) or np.any(h <= 0):
            raise DesignError(f"box {self.name!r}: half extents must be 3 positive values, got {h}")
        h.setflags(write=False)
        object.__setattr__(self, "half_extents_m", h)

    def vertices(self) -> FloatArray:
        """The 8 corners (8, 3) in the part frame."""
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        return self.pose.transform_points(signs * self.half_extents_m)


@dataclass(frozen=True, eq=False)
class ConvexHull:
    """The convex hull of ``vertices_m`` (N, 3) [m], given in the part frame."""

    vertices_m: FloatArray
    name: str = ""

    def __post_init__(self) -> None:
        v = np.array(self.vertices_m, dtype=np.float64)
        if v.ndim != 2 or v.shape[1] != 3 or v.shape[0] < 4 or not np.all(np.isfinite(v)):
            raise DesignError(
                f"convex piece {self.name!r}: vertices must be finite, shape (N >= 4, 3); "
                f"got {v.shape}"
            )
        v.setflags(write=False)
        object.__setattr__(self, "vertices_m", v)

    def vertices(self) -> FloatArray:
        """The vertices (N, 3) in the part frame."""
        return np.asarray(self.vertices_m)


ConvexPiece = Box | ConvexHull


def transform_piece(piece: ConvexPiece, T: Pose) -> ConvexPiece:
    """The same piece expressed in a parent frame: ``T`` maps part frame to parent."""
    if isinstance(piece, Box):
        return Box(piece.half_extents_m, T @ piece.pose, piece.name)
    return ConvexHull(T.transform_points(piece.vertices_m), piece.name)


def pieces_bounds(pieces: list[ConvexPiece] | tuple[ConvexPiece, ...]) -> FloatArray:
    """Axis-aligned bounds ``[[xmin, ymin, zmin], [xmax, ymax, zmax]]`` of a union."""
    if not pieces:
        raise DesignError("a solid needs at least one convex piece")
    pts = np.concatenate([p.vertices() for p in pieces], axis=0)
    return np.stack([pts.min(axis=0), pts.max(axis=0)])


def as_points(points: ArrayLike) -> FloatArray:
    """Points (N, 3) as float64, checked."""
    a = np.asarray(points, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != 3:
        raise DesignError(f"points must have shape (N, 3), got {a.shape}")
    return a
