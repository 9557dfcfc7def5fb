"""A long stud with several notches as a union of convex pieces.

The stud (frame: origin at its centre, x along it, z up) is cut into stretches
along x: one per joint, holding that joint's notch, and plain boxes in between.

* interlocking, R side (``"neck"``): the joint's receiving pieces on a short stud
  centred at the crossing (:func:`~timbertwin.design.placement.local_joint`);
* interlocking, I side (``"hole"``): the joint's inserted pieces likewise; for
  collision tests between different joints this stretch is one box (the hole and
  channel matter only against the joint's own neck, checked in the joint frame);
* layered (``"slot_top"`` on R, ``"slot_bottom"`` on I): the kept half of the
  section as a box, and the cut half minus the partner's band (two convex prisms).

The same pieces give the collision model and, united with manifold3d, the
fabrication solid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from timbertwin.design.geometry import Box, ConvexHull, ConvexPiece
from timbertwin.design.joint import CrossLapJoint
from timbertwin.design.placement import JointPlacement, local_joint, skew_rad
from timbertwin.design.reciprocal import ReciprocalStructure
from timbertwin.errors import DesignError
from timbertwin.spatial import FloatArray, Pose, quat_mul

FeatureKind = Literal["neck", "hole", "slot_top", "slot_bottom"]


@dataclass(frozen=True)
class StudFeature:
    """One notch on a stud, over ``x0_m..x1_m`` along the stud frame's x [m]."""

    joint: str
    kind: FeatureKind
    x0_m: float
    x1_m: float
    centre_x_m: float
    angle_rad: float


@dataclass(frozen=True, eq=False)
class StudGeometry:
    """A stud's notches and convex pieces (stud frame).

    Attributes:
        stud: stud index.
        length_m: stud length [m].
        features: the notches, sorted along x.
        pieces, tags: detailed convex pieces (fabrication) and their tags
            (``"body"`` or ``"J03:neck"`` ...).
        collision_pieces, collision_tags: the same with every hole stretch as one box.
        clip_boxes: per detailed piece, a box to intersect it with (hole pieces of a
            joint a little off 90° reach past the stud's sides) or None.
    """

    stud: int
    length_m: float
    features: tuple[StudFeature, ...]
    pieces: tuple[ConvexPiece, ...]
    tags: tuple[str, ...]
    collision_pieces: tuple[ConvexPiece, ...]
    collision_tags: tuple[str, ...]
    clip_boxes: tuple[Box | None, ...]


def _clip(poly: FloatArray, n: FloatArray, c: float) -> FloatArray:
    """Sutherland-Hodgman: keep ``n . p >= c`` of a convex polygon (k, 2)."""
    out: list[FloatArray] = []
    k = len(poly)
    for i in range(k):
        p, q = poly[i], poly[(i + 1) % k]
        dp, dq = float(n @ p) - c, float(n @ q) - c
        if dp >= 0:
            out.append(p)
        if dp * dq < 0:
            out.append(p + (q - p) * (dp / (dp - dq)))
    return np.array(out).reshape(-1, 2)


def _area(poly: FloatArray) -> float:
    if len(poly) < 3:
        return 0.0
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * abs(float(x @ np.roll(y, -1) - y @ np.roll(x, -1)))


def _prism(poly: FloatArray, z0: float, z1: float, name: str) -> ConvexHull:
    k = len(poly)
    v = np.concatenate([np.c_[poly, np.full(k, z0)], np.c_[poly, np.full(k, z1)]])
    return ConvexHull(v, name=name)


def _transform_all(pieces: list[ConvexPiece], T: Pose) -> list[ConvexPiece]:
    """``transform_piece`` of each piece by ``T`` (one rotation matrix for all of them)."""
    R, t, q = T.rotation_matrix, T.position, T.quat_wxyz
    out: list[ConvexPiece] = []
    for p in pieces:
        if isinstance(p, Box):
            pose = Pose(R @ p.pose.position + t, quat_mul(q, p.pose.quat_wxyz))
            out.append(Box(p.half_extents_m, pose, p.name))
        else:
            out.append(ConvexHull(p.vertices_m @ R.T + t, p.name))
    return out


def _box(x0: float, x1: float, w: float, z0: float, z1: float, name: str) -> Box:
    return Box(
        np.array([0.5 * (x1 - x0), 0.5 * w, 0.5 * (z1 - z0)]),
        Pose((0.5 * (x0 + x1), 0.0, 0.5 * (z0 + z1))),
        name=name,
    )


def stud_geometry(
    structure: ReciprocalStructure,
    stud: int,
    placements: list[JointPlacement],
    joint: CrossLapJoint,
    *,
    layered_clearance_m: float = 0.002,
    local_pieces: tuple[list[ConvexPiece], list[ConvexPiece]] | None = None,
    local: CrossLapJoint | None = None,
) -> StudGeometry:
    """The notched stud as convex pieces, from the placed joints on it.

    Args:
        structure: the reciprocal structure.
        stud: index of the stud.
        placements: the placed joints that involve this stud.
        joint: the interlocking joint definition (section from ``structure``).
        layered_clearance_m: play on each side of a layered half-lap slot [m].
        local_pieces: the local joint's (receiving, inserted) pieces if already made.
        local: ``local_joint(joint)`` if already made.

    Raises:
        DesignError: two notches overlap on the stud, or one runs past its end.
    """
    st = structure.studs[stud]
    L, w, h = st.length_m, st.width_m, st.height_m
    T_stud_truss = st.T_truss_stud.inverse()
    loc = local or local_joint(joint)
    half_r = 0.5 * loc.receiving_length_m
    half_i = loc.profile_half_length_m  # the hole and channel pieces; arms are body
    recv_pieces, ins_pieces = local_pieces or (loc.receiving_pieces(), loc.inserted_pieces())
    feats: list[tuple[StudFeature, list[ConvexPiece], list[ConvexPiece], list[Box | None]]] = []
    for jp in placements:
        T_stud_joint = T_stud_truss @ jp.T_truss_joint
        xc = float(T_stud_joint.position[0])
        name = jp.name
        if jp.kind == "interlocking" and jp.receiving == stud:
            T = T_stud_joint @ loc.T_joint_receiving
            det = _transform_all(recv_pieces, T)
            f = StudFeature(name, "neck", xc - half_r, xc + half_r, xc, jp.angle_rad)
            feats.append((f, det, det, [None] * len(det)))
        elif jp.kind == "interlocking":
            T = T_stud_joint @ loc.T_joint_inserted_final
            sk = skew_rad(jp.angle_rad)
            e = half_i / math.cos(sk) + 0.5 * w * math.tan(sk)
            det = _transform_all(
                [p for p in ins_pieces if not p.name.startswith("inserted_arm")], T
            )
            clip = _box(xc - e, xc + e, w, -0.5 * h, 0.5 * h, "clip")
            f = StudFeature(name, "hole", xc - e, xc + e, xc, jp.angle_rad)
            coarse: list[ConvexPiece] = [_box(xc - e, xc + e, w, -0.5 * h, 0.5 * h, name)]
            feats.append((f, det, coarse, [clip if sk > 1e-9 else None] * len(det)))
        else:
            other = structure.studs[jp.inserted if jp.receiving == stud else jp.receiving]
            u3 = T_stud_truss.rotate_vectors([*other.direction, 0.0])
            u = np.array([u3[0], u3[1]]) / math.hypot(u3[0], u3[1])
            n = np.array([-u[1], u[0]])
            c = np.array([xc, float(T_stud_joint.position[1])])
            sin = max(math.sin(jp.angle_rad), 1e-6)
            hb = 0.5 * other.width_m + layered_clearance_m
            e = hb / sin + 0.5 * w * abs(math.cos(jp.angle_rad)) / sin
            top = jp.receiving == stud
            z_cut = (0.0, 0.5 * h) if top else (-0.5 * h, 0.0)
            z_keep = (-0.5 * h, 0.0) if top else (0.0, 0.5 * h)
            tag = f"{name}:slot"
            pcs: list[ConvexPiece] = [_box(xc - e, xc + e, w, *z_keep, tag)]
            rect = np.array(
                [[xc - e, -0.5 * w], [xc + e, -0.5 * w], [xc + e, 0.5 * w], [xc - e, 0.5 * w]]
            )
            for sgn in (1.0, -1.0):
                poly = _clip(rect, sgn * n, float(sgn * n @ c) + hb)
                if _area(poly) > 1e-7:
                    pcs.append(_prism(poly, *z_cut, tag))
            kind: FeatureKind = "slot_top" if top else "slot_bottom"
            feats.append(
                (
                    StudFeature(name, kind, xc - e, xc + e, xc, jp.angle_rad),
                    pcs,
                    pcs,
                    [None] * len(pcs),
                )
            )
    feats.sort(key=lambda t: t[0].x0_m)
    pieces: list[ConvexPiece] = []
    tags: list[str] = []
    cpieces: list[ConvexPiece] = []
    ctags: list[str] = []
    clips: list[Box | None] = []
    x = -0.5 * L
    for f, det, coarse, clip_list in feats:
        if f.x0_m < x - 1e-9:
            where = "the stud's end" if not pieces or x == -0.5 * L else "the previous notch"
            raise DesignError(
                f"joint {f.joint} on stud {st.name}: its notch ({f.kind}, "
                f"{f.x0_m + 0.5 * L:.3f}-{f.x1_m + 0.5 * L:.3f} m from the start) overlaps "
                f"{where}; move the crossings apart (offset, overhang, subdivisions)"
            )
        if f.x0_m - x > 1e-6:
            b = _box(x, f.x0_m, w, -0.5 * h, 0.5 * h, "body")
            pieces.append(b)
            cpieces.append(b)
            tags.append("body")
            ctags.append("body")
            clips.append(None)
        tag = f"{f.joint}:{f.kind}"
        pieces += det
        tags += [tag] * len(det)
        clips += clip_list
        cpieces += coarse
        ctags += [tag] * len(coarse)
        x = f.x1_m
    if x > 0.5 * L + 1e-9:
        raise DesignError(
            f"the last notch on stud {st.name} runs {x - 0.5 * L:.3f} m past its end; "
            "raise the overhang"
        )
    if 0.5 * L - x > 1e-6:
        b = _box(x, 0.5 * L, w, -0.5 * h, 0.5 * h, "body")
        pieces.append(b)
        cpieces.append(b)
        tags.append("body")
        ctags.append("body")
        clips.append(None)
    return StudGeometry(
        stud=stud,
        length_m=L,
        features=tuple(f for f, *_ in feats),
        pieces=tuple(pieces),
        tags=tuple(tags),
        collision_pieces=tuple(cpieces),
        collision_tags=tuple(ctags),
        clip_boxes=tuple(clips),
    )
