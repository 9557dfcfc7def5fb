"""Collision tests between unions of convex pieces, along sampled rigid motions.

Each piece is tested with GJK (Gilbert, Johnson & Keerthi 1988) on its vertex set,
after an erosion by ``tolerance_m`` (exact for boxes, a scaling about the centroid
by the inradius for hulls), so that faces that touch by design (a stud resting in
its notch with zero clearance) do not count while a penetration deeper than the
tolerance does. A broad phase on axis-aligned boxes per sample keeps the number of
GJK calls small.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from timbertwin.design.geometry import Box, ConvexPiece
from timbertwin.errors import DesignError
from timbertwin.spatial import FloatArray, Pose, matrix_from_quat_wxyz

_EPS = 1e-12
#: Geometric tolerance [m] of GJK's degenerate cases (origin on a segment or triangle).
_TAU = 1e-9
#: Added to a piece's bounding-sphere radius in the broad phase [m]: far more than the
#: rounding of the transformed vertices, so that the sphere test never drops a piece
#: the box test keeps.
_SPHERE_MARGIN_M = 1e-6


@dataclass(frozen=True, eq=False)
class PreparedSolid:
    """Eroded piece vertices in the solid's own frame, with a tag per piece.

    Attributes:
        vertices: one ``(k, 3)`` array [m] per piece.
        tags: one label per piece (e.g. the feature it belongs to: ``"J03"``).
        tolerance_m: the erosion applied.
    """

    vertices: tuple[FloatArray, ...]
    tags: tuple[str, ...]
    tolerance_m: float
    #: Per piece, the least and greatest vertex coordinates (P, 3) [m], the centroid
    #: of its vertices (P, 3) [m] and the largest vertex distance from it (P,) [m].
    lo: FloatArray = field(init=False, repr=False)
    hi: FloatArray = field(init=False, repr=False)
    centres: FloatArray = field(init=False, repr=False)
    radii: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        v = self.vertices
        c = [p.mean(axis=0) for p in v]
        r = [float(np.sqrt(((p - cp) ** 2).sum(axis=1)).max()) for p, cp in zip(v, c, strict=True)]
        for name, value in (
            ("lo", np.array([p.min(axis=0) for p in v]).reshape(-1, 3)),
            ("hi", np.array([p.max(axis=0) for p in v]).reshape(-1, 3)),
            ("centres", np.array(c).reshape(-1, 3)),
            ("radii", np.array(r)),
        ):
            object.__setattr__(self, name, value)


_BOX_SIGNS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])


def piece_vertices(piece: ConvexPiece, half_extents_m: FloatArray | None = None) -> FloatArray:
    """The vertices (k, 3) of a piece in its part frame [m], as ``piece.vertices()``.

    A box's eight corners are computed from its rotation matrix directly (the plan
    asks for thousands); ``half_extents_m`` replaces the box's own (an eroded box).
    """
    if isinstance(piece, Box):
        h = piece.half_extents_m if half_extents_m is None else half_extents_m
        R = matrix_from_quat_wxyz(piece.pose.quat_wxyz)
        return np.asarray((_BOX_SIGNS * h) @ R.T + piece.pose.position)
    return piece.vertices()


def _inradius(v: FloatArray, c: FloatArray) -> float:
    from scipy.spatial import ConvexHull as _Hull

    try:
        eq = _Hull(v).equations
    except Exception as e:  # degenerate (flat) hull
        raise DesignError(f"a convex piece is degenerate (flat or collinear): {e}") from e
    return float(np.min(-(eq[:, :3] @ c + eq[:, 3])))


def _erode(
    p: ConvexPiece, tolerance_m: float, memo: dict[tuple[str, int, float], float] | None
) -> FloatArray:
    """A piece's vertices eroded by ``tolerance_m`` (see :func:`prepare`)."""
    if isinstance(p, Box):
        return piece_vertices(p, np.maximum(p.half_extents_m - tolerance_m, 1e-6))
    v = p.vertices()
    c = v.mean(axis=0)
    key = (p.name, v.shape[0], round(float(np.sum((v - c) ** 2)), 12))
    if memo is not None and key in memo:
        r = memo[key]
    else:
        r = _inradius(v, c)
        if memo is not None:
            memo[key] = r
    s = max(1.0 - tolerance_m / r, 0.05) if r > 0 else 1.0
    return np.asarray(c + (v - c) * s)


def prepare(
    pieces: Sequence[ConvexPiece],
    tags: Sequence[str] | None = None,
    tolerance_m: float = 1e-4,
    memo: dict[tuple[str, int, float], float] | None = None,
    *,
    piece_memo: dict[int, tuple[ConvexPiece, FloatArray]] | None = None,
) -> PreparedSolid:
    """Erode each piece by ``tolerance_m`` [m] for collision tests.

    Args:
        pieces: the convex pieces, in the solid's frame.
        tags: one label per piece (default: the pieces' names).
        tolerance_m: erosion [m].
        memo: optional cache of hull inradii, keyed by a rigid-motion invariant of
            the vertex set (name, count, sum of squared centroid distances), so that
            the same joint piece placed at many crossings is measured once.
        piece_memo: optional cache of the eroded vertices of each piece object (by
            ``id``, the piece kept with them), for calls with the same ``tolerance_m``
            and ``memo``: a piece shared by several solids is eroded once.
    """
    out: list[FloatArray] = []
    for p in pieces:
        if piece_memo is None:
            out.append(_erode(p, tolerance_m, memo))
            continue
        kept = piece_memo.get(id(p))
        if kept is None or kept[0] is not p:
            v = _erode(p, tolerance_m, memo)
            v.setflags(write=False)  # shared by every solid the piece is part of
            kept = piece_memo[id(p)] = (p, v)
        out.append(kept[1])
    tg = tuple(tags) if tags is not None else tuple(p.name for p in pieces)
    if len(tg) != len(out):
        raise DesignError("prepare: one tag per piece is needed")
    return PreparedSolid(tuple(out), tg, tolerance_m)


Vec = tuple[float, float, float]


def _sub(a: Vec, b: Vec) -> Vec:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _dot(a: Vec, b: Vec) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _cross(a: Vec, b: Vec) -> Vec:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _neg(a: Vec) -> Vec:
    return (-a[0], -a[1], -a[2])


def _triple(a: Vec, b: Vec, c: Vec) -> Vec:
    """``(a x b) x c``."""
    return _cross(_cross(a, b), c)


def gjk_intersect(a: FloatArray, b: FloatArray, max_iter: int = 40) -> bool:
    """True if the convex hulls of the point sets ``a`` (n, 3) and ``b`` (m, 3) intersect.

    GJK on the Minkowski difference ``a - b``; the simplex logic runs on Python
    floats (small-vector numpy calls cost more than the arithmetic). The boolean
    GJK can cycle when the pieces nearly touch; after ``max_iter`` iterations the
    question is settled exactly by a feasibility linear programme.
    """
    al, bl = a.tolist(), b.tolist()

    def support(d: Vec) -> Vec:
        pa = al[int(np.argmax(a @ d))]
        pb = bl[int(np.argmin(b @ d))]
        return (pa[0] - pb[0], pa[1] - pb[1], pa[2] - pb[2])

    ca, cb = a.mean(axis=0), b.mean(axis=0)
    d: Vec = (float(ca[0] - cb[0]), float(ca[1] - cb[1]), float(ca[2] - cb[2]))
    if _dot(d, d) < _EPS:
        d = (1.0, 0.0, 0.0)
    s = support(d)
    simplex = [s]
    d = _neg(s)
    if _dot(d, d) < _TAU * _TAU:
        return True  # the support point is the origin
    for _ in range(max_iter):
        if _dot(d, d) == 0.0:
            return True
        p = support(d)
        if _dot(p, d) <= 0.0:
            return False
        simplex.append(p)
        hit, simplex, d = _do_simplex(simplex)
        if hit:
            return True
    return _lp_intersect(a, b)  # GJK cycles on near-touching pieces: decide exactly


def _lp_intersect(a: FloatArray, b: FloatArray) -> bool:
    """Exact test: is there a point that is a convex combination of both vertex sets?"""
    from scipy.optimize import linprog

    n, m = len(a), len(b)
    A = np.zeros((5, n + m))
    A[:3, :n], A[:3, n:], A[3, :n], A[4, n:] = a.T, -b.T, 1.0, 1.0
    res = linprog(np.zeros(n + m), A_eq=A, b_eq=[0, 0, 0, 1, 1], bounds=(0, None), method="highs")
    return bool(res.status == 0)


def _do_simplex(s: list[Vec]) -> tuple[bool, list[Vec], Vec]:
    a = s[-1]
    ao = _neg(a)
    if len(s) == 2:
        b = s[0]
        ab = _sub(b, a)
        if _dot(ab, ao) > 0:
            d = _triple(ab, ao, ab)  # |d| = dist(origin, line) * |ab|^2
            ab2 = _dot(ab, ab)
            if _dot(d, d) <= _TAU * _TAU * ab2 * ab2:  # origin on the segment
                return True, s, d
            return False, [b, a], d
        if _dot(ao, ao) <= _TAU * _TAU:
            return True, [a], ao
        return False, [a], ao
    if len(s) == 3:
        c, b = s[0], s[1]
        ab, ac = _sub(b, a), _sub(c, a)
        abc = _cross(ab, ac)
        if _dot(_cross(abc, ac), ao) > 0:
            if _dot(ac, ao) > 0:
                return False, [c, a], _triple(ac, ao, ac)
            return _do_simplex([b, a])
        if _dot(_cross(ab, abc), ao) > 0:
            return _do_simplex([b, a])
        dist = _dot(abc, ao)
        if dist * dist <= _TAU * _TAU * _dot(abc, abc):
            return True, s, abc  # origin in the triangle's plane, inside it
        if dist > 0:
            return False, [c, b, a], abc
        return False, [b, c, a], _neg(abc)
    # tetrahedron: s = [d, c, b, a]
    dd, c, b = s[0], s[1], s[2]
    ab, ac, ad = _sub(b, a), _sub(c, a), _sub(dd, a)
    if _dot(_cross(ab, ac), ao) > 0:
        return _do_simplex([c, b, a])
    if _dot(_cross(ac, ad), ao) > 0:
        return _do_simplex([dd, c, a])
    if _dot(_cross(ad, ab), ao) > 0:
        return _do_simplex([b, dd, a])
    return True, s, ao


@dataclass(frozen=True)
class Contact:
    """The first collision found: sample index, piece tags of the two solids."""

    sample: int
    tag_moving: str
    tag_static: str


def poses_as_matrices(poses: Sequence[Pose]) -> FloatArray:
    """Homogeneous matrices (K, 4, 4) of a pose sequence."""
    out = np.zeros((len(poses), 4, 4))
    out[:, :3, :3] = matrix_from_quat_wxyz(np.array([p.quat_wxyz for p in poses]))
    out[:, :3, 3] = np.array([p.position for p in poses])
    out[:, 3, 3] = 1.0
    return out


def swept_collision(
    moving: PreparedSolid,
    T_world_moving: Sequence[Pose] | FloatArray,
    static: PreparedSolid,
    T_world_static: Pose,
    skip: Callable[[str, str], bool] | None = None,
) -> Contact | None:
    """The first collision of ``moving`` along its sampled poses with ``static``, or None.

    Args:
        moving: the solid that moves; its pieces are given in its own frame.
        T_world_moving: its sampled poses (K,) in a common frame, or their
            homogeneous matrices (K, 4, 4).
        static: the solid at rest.
        T_world_static: its pose in the same frame.
        skip: ``skip(tag_moving, tag_static)`` is True for piece pairs checked
            elsewhere (a joint's own pieces, checked in the joint frame).
    """
    M = (
        T_world_moving
        if isinstance(T_world_moving, np.ndarray)
        else poses_as_matrices(T_world_moving)
    )
    # Broad phase in the static solid's own frame, where its pieces (a stud's stretches)
    # are axis-aligned, so their boxes are tight; the moving solid's pieces are boxed
    # there per sample: a separating-axis test on the static frame's three axes.
    Rs, ts = T_world_static.rotation_matrix, T_world_static.position
    Ml = M.copy()
    Ml[:, :3, :3] = Rs.T @ M[:, :3, :3]
    Ml[:, :3, 3] = (M[:, :3, 3] - ts) @ Rs
    R, t = Ml[:, :3, :3], Ml[:, :3, 3]
    st_v = static.vertices
    st_lo, st_hi = static.lo, static.hi
    all_lo, all_hi = st_lo.min(axis=0), st_hi.max(axis=0)
    # a piece whose bounding sphere stays clear of the static solid's box at every
    # sample is not near it (the test below would say so too): not moved at all
    c = np.einsum("kij,pj->kpi", R, moving.centres) + t[:, None, :]  # (K, P, 3)
    r = moving.radii[None, :, None] + _SPHERE_MARGIN_M
    maybe = np.any(np.all((c - r <= all_hi) & (c + r >= all_lo), axis=2), axis=0).tolist()
    hits: list[tuple[int, int, int]] = []
    moved: dict[int, FloatArray] = {}
    for i, v in enumerate(moving.vertices):
        if not maybe[i]:
            continue
        w = np.einsum("kij,nj->kni", R, v) + t[:, None, :]  # (K, n, 3) in the static frame
        lo, hi = w.min(axis=1), w.max(axis=1)
        near = np.all((lo <= all_hi) & (hi >= all_lo), axis=1)
        if not np.any(near):
            continue
        moved[i] = w
        ov = np.all(
            (lo[:, None, :] <= st_hi[None, :, :]) & (hi[:, None, :] >= st_lo[None, :, :]), axis=2
        )  # (K, S)
        for k, j in zip(*np.nonzero(ov), strict=True):
            hits.append((int(k), i, int(j)))
    hits.sort()
    for k, i, j in hits:
        if skip is not None and skip(moving.tags[i], static.tags[j]):
            continue
        if gjk_intersect(moved[i][k], st_v[j]):
            return Contact(k, moving.tags[i], static.tags[j])
    return None
