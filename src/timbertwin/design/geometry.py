"""Solids as unions of convex pieces: one definition for physics and for fabrication.

A MuJoCo mesh geom collides as its convex hull, so every concave part (a notched
stud, a cross-lap joint) is described here as a union of convex pieces. The same
pieces give the MuJoCo collision geoms (``timbertwin.robot.sim``) and, by boolean
union / difference, the watertight solids for fabrication (``manifold3d``).

All coordinates are in metres, in the frame of the part that owns the pieces.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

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


@dataclass(frozen=True, eq=False)
class BoxObstacles:
    """Oriented boxes in one frame.

    Attributes:
        names: per box, what it is (``"stud S07"``, ``"table 2"``, ``"support block A"``).
        kinds: per box, ``"table"``, ``"support"`` or ``"stud"`` (a link model may exempt
            a kind for a link: the robot's base from the table it stands on).
        centre_m: (B, 3) box centres [m].
        rotation: (B, 3, 3) box axes as columns (``R_frame_box``).
        half_m: (B, 3) half extents along the box axes [m].
    """

    names: tuple[str, ...]
    kinds: tuple[str, ...]
    centre_m: FloatArray
    rotation: FloatArray
    half_m: FloatArray

    def __post_init__(self) -> None:
        n = len(self.names)
        c = np.asarray(self.centre_m, dtype=np.float64).reshape(-1, 3)
        R = np.asarray(self.rotation, dtype=np.float64).reshape(-1, 3, 3)
        h = np.asarray(self.half_m, dtype=np.float64).reshape(-1, 3)
        if not len(c) == len(R) == len(h) == len(self.kinds) == n:
            raise DesignError(
                f"obstacles: {n} names, {len(c)} centres, {len(R)} rotations, {len(h)} half "
                "extents: they must agree"
            )
        if not (np.all(np.isfinite(c)) and np.all(np.isfinite(R)) and np.all(h > 0)):
            raise DesignError("obstacles: centres and rotations finite, half extents > 0")
        for a in (c, R, h):
            a.setflags(write=False)
        object.__setattr__(self, "centre_m", c)
        object.__setattr__(self, "rotation", R)
        object.__setattr__(self, "half_m", h)

    def __len__(self) -> int:
        return len(self.names)

    @cached_property
    def aabb_half_m(self) -> FloatArray:
        """(B, 3) half extents of each box's axis-aligned bounds in this frame [m]."""
        return np.asarray((np.abs(self.rotation) @ self.half_m[:, :, None])[:, :, 0])

    @classmethod
    def _of_checked(
        cls,
        names: tuple[str, ...],
        kinds: tuple[str, ...],
        centre_m: FloatArray,
        rotation: FloatArray,
        half_m: FloatArray,
    ) -> BoxObstacles:
        """Boxes made from checked ones (a subset, a union, a frame change): not
        checked again (read-only float64 arrays of the right shapes)."""
        out = object.__new__(cls)
        for name, v in (("names", names), ("kinds", kinds)):
            object.__setattr__(out, name, v)
        for name, a in (("centre_m", centre_m), ("rotation", rotation), ("half_m", half_m)):
            a.setflags(write=False)
            object.__setattr__(out, name, a)
        return out

    @classmethod
    def empty(cls) -> BoxObstacles:
        """No obstacles."""
        return cls((), (), np.zeros((0, 3)), np.zeros((0, 3, 3)), np.zeros((0, 3)))

    @classmethod
    def from_boxes(
        cls, boxes: Sequence[Box], kind: str, T_frame_part: Pose | None = None
    ) -> BoxObstacles:
        """Boxes of one ``kind`` given in a part frame, expressed in the frame
        ``T_frame_part`` maps to (default: the part frame)."""
        if not boxes:
            return cls.empty()
        M = np.eye(4) if T_frame_part is None else T_frame_part.as_matrix()
        P = np.stack([b.pose.as_matrix() for b in boxes])  # (B, 4, 4) T_part_box
        W = M @ P
        return cls(
            tuple(b.name for b in boxes),
            (kind,) * len(boxes),
            W[:, :3, 3],
            W[:, :3, :3],
            np.stack([b.half_extents_m for b in boxes]),
        )

    def concat(self, other: BoxObstacles) -> BoxObstacles:
        """These boxes, then ``other``'s (same frame)."""
        return BoxObstacles._of_checked(
            self.names + other.names,
            self.kinds + other.kinds,
            np.concatenate([self.centre_m, other.centre_m]),
            np.concatenate([self.rotation, other.rotation]),
            np.concatenate([self.half_m, other.half_m]),
        )

    def first(self, n: int) -> BoxObstacles:
        """The first ``n`` boxes."""
        return BoxObstacles._of_checked(
            self.names[:n], self.kinds[:n], self.centre_m[:n], self.rotation[:n], self.half_m[:n]
        )

    def transformed(self, T_new_old: Pose) -> BoxObstacles:
        """The same boxes in another frame: ``T_new_old`` maps this frame to the new one."""
        if not self.names:
            return self
        R, t = T_new_old.rotation_matrix, T_new_old.position
        rot = np.einsum("ij,bjk->bik", R, self.rotation)
        return BoxObstacles._of_checked(
            self.names, self.kinds, self.centre_m @ R.T + t, rot, self.half_m
        )

    def key(self) -> bytes:
        """The boxes as bytes (a memo key): equal bytes, equal obstacles."""
        names = "\x00".join(self.names + self.kinds).encode()
        return names + self.centre_m.tobytes() + self.rotation.tobytes() + self.half_m.tobytes()
