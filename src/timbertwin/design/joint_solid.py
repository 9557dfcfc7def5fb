"""Watertight solids from convex pieces (manifold3d) and mesh export (trimesh).

Both libraries are optional (``timbertwin[design]``) and imported here only.

A manifold is closed by vertex *index*; a mesh file (STL) keeps only positions, and
its readers merge equal positions. A union can leave edges far shorter than any
feature (the 1 µm welds, the 2-D offsets that close slivers), and then two vertices
that the manifold keeps apart share one position in the file: the mesh read back is
not watertight. manifold3d 3.5 left such edges about 1e-8 m long (just apart in
float32); manifold3d 4 (its own 2-D engine instead of Clipper2, a relative precision
of float epsilon, Boolean results not simplified) leaves some at exactly zero length.
:func:`export_ready` collapses every edge shorter than ``EXPORT_RESOLUTION_M`` in
both versions before a solid is meshed.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from timbertwin.design.geometry import Box, ConvexPiece
from timbertwin.errors import DesignError
from timbertwin.spatial import FloatArray, Pose, quat_angle, quat_identity

EXPORT_RESOLUTION_M = 1e-6
"""Edges shorter than this are collapsed before export [m] (1 µm: ten times float32's
resolution over the workspace, far below any fabrication tolerance)."""


def manifold3d_module() -> Any:
    """The ``manifold3d`` module (an optional dependency), or a ``DesignError`` saying
    how to install it."""
    try:
        import manifold3d
    except ImportError as e:  # pragma: no cover - depends on the installation
        raise DesignError("solids need manifold3d: pip install 'timbertwin[design]'") from e
    return manifold3d


def piece_to_manifold(piece: ConvexPiece, weld_m: float = 0.0) -> Any:
    """One convex piece as a ``manifold3d.Manifold`` in its part frame.

    ``weld_m`` [m] grows the piece so that pieces which only touch (a shared face)
    overlap and fuse in a union: a box by ``weld_m`` on every face, a hull by pushing
    every vertex that far outwards from its centroid.
    """
    m3d = manifold3d_module()
    if isinstance(piece, Box):
        cube = m3d.Manifold.cube(tuple(2.0 * piece.half_extents_m + 2.0 * weld_m), True)
        return cube.transform(piece.pose.as_matrix()[:3, :])
    v = np.asarray(piece.vertices(), dtype=np.float64)
    if weld_m > 0.0:
        r = v - v.mean(axis=0)
        v = v + weld_m * r / np.maximum(np.linalg.norm(r, axis=1, keepdims=True), 1e-12)
    return m3d.Manifold.hull_points(v)


def _prism(piece: ConvexPiece) -> tuple[int, float, float, FloatArray] | None:
    """``(axis, lo, hi, polygon)`` if the piece is a right prism along a frame axis."""
    if isinstance(piece, Box):
        if float(quat_angle(piece.pose.quat_wxyz, quat_identity())) > 1e-12:
            return None
        c, h = piece.pose.position, piece.half_extents_m
        return (
            0,
            c[0] - h[0],
            c[0] + h[0],
            np.array(
                [
                    [c[1] - h[1], c[2] - h[2]],
                    [c[1] + h[1], c[2] - h[2]],
                    [c[1] + h[1], c[2] + h[2]],
                    [c[1] - h[1], c[2] + h[2]],
                ]
            ),
        )
    v = piece.vertices()
    for axis in range(3):
        levels = np.unique(np.round(v[:, axis], 12))
        if len(levels) == 2:
            others = [i for i in range(3) if i != axis]
            low = v[np.isclose(v[:, axis], levels[0], atol=1e-12)][:, others]
            high = v[np.isclose(v[:, axis], levels[1], atol=1e-12)][:, others]
            if low.shape == high.shape and np.allclose(low, high, atol=1e-12):
                return axis, float(levels[0]), float(levels[1]), _ccw_hull(low)
    return None


def _ccw_hull(points: FloatArray) -> FloatArray:
    """Counter-clockwise convex hull (K, 2) of planar points (monotone chain)."""
    pts = sorted({(float(x), float(y)) for x, y in points})

    def half(seq: list[tuple[float, float]]) -> list[tuple[float, float]]:
        out: list[tuple[float, float]] = []
        for p in seq:
            while len(out) >= 2:
                (ax, ay), (bx, by) = out[-2], out[-1]
                if (bx - ax) * (p[1] - ay) - (by - ay) * (p[0] - ax) > 0:
                    break
                out.pop()
            out.append(p)
        return out

    lower, upper = half(pts), half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


# Maps extruded (X, Y, Z = along the extrusion) to the part frame, per prism axis:
# axis 0: (y, z) polygon -> x = Z; axis 1: (x, z) polygon -> y = -Z (keeps handedness);
# axis 2: (x, y) polygon -> z = Z.
_PRISM_AXES = {
    0: np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]),
    1: np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]),
    2: np.eye(3),
}


def pieces_to_manifold(pieces: list[ConvexPiece], weld_m: float = 1e-6) -> Any:
    """The union of convex pieces as one watertight ``manifold3d.Manifold``.

    Exactly touching convex hulls would stay separate shells in a 3-D union, so prisms
    along the same frame axis with the same extent are united exactly in 2-D
    (``CrossSection``) and extruded; when several shells remain, each prism is lengthened
    and every other hull grown by ``weld_m`` [m] (1 µm, far below any fabrication
    tolerance) so that they fuse with their neighbours.
    """
    if not pieces:
        raise DesignError("a solid needs at least one convex piece")
    m3d = manifold3d_module()
    groups: dict[tuple[int, float, float], list[FloatArray]] = {}
    parts = []
    for p in pieces:
        pr = _prism(p)
        if pr is None:
            parts.append(piece_to_manifold(p, weld_m))
            continue
        axis, lo, hi, poly = pr
        key = (axis, round(lo, 12), round(hi, 12))
        groups.setdefault(key, []).append(poly)
    # Several shells: lengthen each prism by weld_m at both ends so that end faces fuse.
    grow = weld_m if len(groups) + len(parts) > 1 else 0.0
    for (axis, lo, hi), polys in groups.items():
        cs = m3d.CrossSection.batch_boolean(
            [m3d.CrossSection([q.tolist()]) for q in polys], m3d.OpType.Add
        )
        if weld_m > 0.0 and len(polys) > 1:  # close slivers between neighbours (morphological)
            cs = cs.offset(weld_m, m3d.JoinType.Miter).offset(-weld_m, m3d.JoinType.Miter)
        lo_g, hi_g = lo - grow, hi + grow
        solid = m3d.Manifold.extrude(cs, hi_g - lo_g)
        R = _PRISM_AXES[axis]
        t = R @ np.array([0.0, 0.0, -hi_g if axis == 1 else lo_g])
        parts.append(solid.transform(np.concatenate([R, t[:, None]], axis=1)))
    solid = m3d.Manifold.batch_boolean(parts, m3d.OpType.Add)
    if solid.status() != m3d.Error.NoError:
        raise DesignError(f"the union of {len(pieces)} pieces failed: {solid.status()}")
    return solid


def export_ready(solid: Any, resolution_m: float = EXPORT_RESOLUTION_M) -> Any:
    """The solid with every edge shorter than ``resolution_m`` [m] collapsed.

    ``as_original`` first drops the relations to the input pieces, so that edges between
    faces that came from different pieces may collapse too (manifold3d keeps those
    otherwise). Works with manifold3d 3.5 and 4.
    """
    m3d = manifold3d_module()
    out = solid.as_original().simplify(resolution_m)
    if out.status() != m3d.Error.NoError or out.is_empty():
        raise DesignError(f"simplifying a solid at {resolution_m} m failed: {out.status()}")
    return out


def mesh_arrays(solid: Any, T: Pose | None = None) -> tuple[FloatArray, np.ndarray]:
    """``(vertices (V, 3) [m], triangles (F, 3))`` of a manifold (float64), moved by ``T``."""
    mesh = solid.to_mesh64()
    v = np.asarray(mesh.vert_properties, dtype=np.float64)[:, :3]
    f = np.asarray(mesh.tri_verts, dtype=np.int64)
    if T is not None:
        v = T.transform_points(v)
    return v, f


def manifold_to_trimesh(solid: Any, T: Pose | None = None) -> Any:
    """A manifold, made :func:`export_ready`, as a ``trimesh.Trimesh`` [m], moved by ``T``."""
    try:
        import trimesh
    except ImportError as e:  # pragma: no cover
        raise DesignError("mesh export needs trimesh: pip install 'timbertwin[design]'") from e
    verts, faces = mesh_arrays(export_ready(solid), T)
    return trimesh.Trimesh(vertices=verts, faces=faces, process=True)
