"""Planar convex polygons: clipping, arcs, lead-ins, extrusion (the joint profile, stud slots).

The joint is a 2-D profile extruded along a stud's width, so every convex piece is a
convex polygon clipped by half-planes and then extruded into a prism. Polygons are
``(K, 2)`` arrays of vertices in counter-clockwise order, in metres, in the plane
named by the caller (``(y, z)`` of the inserted stud, ``(x, z)`` of the receiving one).
"""

from __future__ import annotations

import numpy as np

from timbertwin.spatial import FloatArray

HalfPlane = tuple[FloatArray, float]
"""``(n, b)``: the closed half-plane ``{p : n . p <= b}``, ``n`` (2,) a unit normal."""


def rectangle(lo: tuple[float, float], hi: tuple[float, float]) -> FloatArray:
    """The axis-aligned rectangle ``[lo, hi]`` as a counter-clockwise polygon (4, 2)."""
    (x0, y0), (x1, y1) = lo, hi
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=np.float64)


def circle_polygon(radius_m: float, n: int, phase_rad: float = 0.0) -> FloatArray:
    """Regular n-gon inscribed in the circle of ``radius_m`` about the origin, (n, 2)."""
    a = phase_rad + 2.0 * np.pi * np.arange(n) / n
    return np.stack([radius_m * np.cos(a), radius_m * np.sin(a)], axis=1)


def clip(poly: FloatArray, n: FloatArray, b: float) -> FloatArray:
    """Clip a convex polygon (K, 2) to the half-plane ``n . p <= b`` (Sutherland-Hodgman).

    Returns the clipped polygon (K', 2), possibly empty (0, 2).
    """
    if len(poly) == 0:
        return poly
    return dedupe(clip_signed(poly, poly @ n - b))


def clip_signed(poly: FloatArray, s: FloatArray) -> FloatArray:
    """Clip a convex polygon (K, 2) to where an affine function ``s`` is <= 0.

    ``s`` (K,) holds the function's values at the vertices (a half-plane's signed
    distances); an edge whose ends have strictly opposite signs is cut where ``s``
    interpolates to 0. Returns the clipped polygon (K', 2), possibly empty (0, 2); a
    cut through a vertex repeats it (:func:`clip` drops repeats).
    """
    if len(poly) == 0:
        return poly
    out: list[FloatArray] = []
    k = len(poly)
    for i in range(k):
        p, q = poly[i], poly[(i + 1) % k]
        sp, sq = s[i], s[(i + 1) % k]
        if sp <= 0.0:
            out.append(p)
        if (sp < 0.0 < sq) or (sq < 0.0 < sp):
            out.append(p + (q - p) * (sp / (sp - sq)))
    if not out:
        return np.zeros((0, 2))
    return np.array(out)


def clip_all(poly: FloatArray, planes: list[HalfPlane]) -> FloatArray:
    """Clip a convex polygon by every half-plane in ``planes``."""
    for n, b in planes:
        poly = clip(poly, n, b)
    return poly


def dedupe(poly: FloatArray, tol_m: float = 1e-9) -> FloatArray:
    """Drop consecutive (cyclic) vertices closer than ``tol_m``."""
    if len(poly) < 2:
        return poly
    keep = [poly[0]]
    for p in poly[1:]:
        if np.linalg.norm(p - keep[-1]) > tol_m:
            keep.append(p)
    if len(keep) > 1 and np.linalg.norm(keep[0] - keep[-1]) <= tol_m:
        keep.pop()
    return np.array(keep)


def area(poly: FloatArray) -> float:
    """Signed area [m^2] (positive for counter-clockwise)."""
    if len(poly) < 3:
        return 0.0
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(x @ np.roll(y, -1) - y @ np.roll(x, -1))


def line_normal_through(p1: FloatArray, p2: FloatArray, away_from: FloatArray) -> HalfPlane:
    """Half-plane bounded by the line p1-p2 that excludes the point ``away_from``."""
    t = p2 - p1
    n = np.array([-t[1], t[0]]) / np.linalg.norm(t)
    if n @ (away_from - p1) < 0.0:
        n = -n
    return n, float(n @ p1)


def corner_cut(
    corner: FloatArray,
    u1: FloatArray,
    u2: FloatArray,
    size_m: float,
    kind: str,
    n_segments: int = 6,
) -> list[HalfPlane]:
    """Half-planes that chamfer or fillet a convex corner of a solid's profile.

    Args:
        corner: the corner (2,).
        u1, u2: unit vectors (2,) along the two boundary edges, pointing away from the corner.
        size_m: lead-in size [m], the distance from the corner to where the cut meets
            each edge (tangent length of the fillet).
        kind: ``"chamfer"`` (one straight cut) or ``"fillet"`` (circumscribed arc of
            ``n_segments`` tangent cuts).
        n_segments: number of straight segments approximating the fillet arc.

    Returns:
        Half-planes to intersect the corner's convex pieces with.
    """
    if size_m <= 0.0:
        return []
    p1, p2 = corner + size_m * u1, corner + size_m * u2
    if kind == "chamfer":
        return [line_normal_through(p1, p2, corner)]
    bis = u1 + u2
    bis = bis / np.linalg.norm(bis)
    half = 0.5 * float(np.arccos(np.clip(u1 @ u2, -1.0, 1.0)))
    centre = corner + bis * size_m / np.cos(half)
    # Arc from p1 to p2 about centre; tangent cuts at the inner sample angles.
    a1 = np.arctan2(*(p1 - centre)[::-1])
    a2 = np.arctan2(*(p2 - centre)[::-1])
    da = (a2 - a1 + np.pi) % (2.0 * np.pi) - np.pi
    planes: list[HalfPlane] = []
    for k in range(n_segments):
        a = a1 + da * (k + 0.5) / n_segments
        n = np.array([np.cos(a), np.sin(a)])
        radius = float(np.linalg.norm(p1 - centre))
        # Tangent cuts at the middles of n equal sub-arcs: a circumscribed polygon.
        planes.append((n, float(n @ centre) + radius))
    return planes


def extrude(poly: FloatArray, axis: int, lo_m: float, hi_m: float) -> FloatArray:
    """A prism's vertices (2K, 3): the polygon's plane is the other two axes, in order.

    ``axis`` 0 extrudes a ``(y, z)`` polygon along x, 1 an ``(x, z)`` polygon along y,
    2 an ``(x, y)`` polygon along z.
    """
    k = len(poly)
    out = np.zeros((2 * k, 3))
    others = [i for i in range(3) if i != axis]
    for j, h in enumerate((lo_m, hi_m)):
        out[j * k : (j + 1) * k, others[0]] = poly[:, 0]
        out[j * k : (j + 1) * k, others[1]] = poly[:, 1]
        out[j * k : (j + 1) * k, axis] = h
    return out


def rotate2(v: FloatArray, angle_rad: float) -> FloatArray:
    """Rotate 2-D vectors (..., 2) counter-clockwise by ``angle_rad``."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.asarray(v @ np.array([[c, s], [-s, c]]), dtype=np.float64)
