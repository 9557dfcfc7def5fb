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

from timbertwin.design import polygon
from timbertwin.design.geometry import Box, ConvexHull, ConvexPiece
from timbertwin.design.joint import CrossLapJoint
from timbertwin.design.placement import JointPlacement, local_joint, skew_rad
from timbertwin.design.reciprocal import ReciprocalStructure
from timbertwin.errors import DesignError
from timbertwin.spatial import Pose, quat_mul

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


@dataclass(frozen=True, eq=False)
class _Notch:
    """A notch's stretch: the feature, its detailed and collision pieces, clip boxes."""

    feature: StudFeature
    pieces: list[ConvexPiece]
    collision_pieces: list[ConvexPiece]
    clips: list[Box | None]


#: Notches made, by (stud, crossing, kind, receiving stud) (see :func:`stud_geometry`).
NotchMemo = dict[tuple[int, int, str, int], _Notch]


@dataclass(frozen=True, eq=False)
class _Context:
    """What every notch of one stud needs: the stud, the local joint and its pieces."""

    structure: ReciprocalStructure
    stud: int
    T_stud_truss: Pose
    loc: CrossLapJoint
    recv_pieces: list[ConvexPiece]
    ins_pieces: list[ConvexPiece]
    layered_clearance_m: float


def _neck(ctx: _Context, jp: JointPlacement, T_stud_joint: Pose, xc: float) -> _Notch:
    """Interlocking, R side: the local joint's receiving pieces at the crossing."""
    half_r = 0.5 * ctx.loc.receiving_length_m
    det = _transform_all(ctx.recv_pieces, T_stud_joint @ ctx.loc.T_joint_receiving)
    f = StudFeature(jp.name, "neck", xc - half_r, xc + half_r, xc, jp.angle_rad)
    return _Notch(f, det, det, [None] * len(det))


def _hole(ctx: _Context, jp: JointPlacement, T_stud_joint: Pose, xc: float) -> _Notch:
    """Interlocking, I side: the hole and channel pieces (one box for collisions)."""
    st = ctx.structure.studs[ctx.stud]
    w, h = st.width_m, st.height_m
    T = T_stud_joint @ ctx.loc.T_joint_inserted_final
    sk = skew_rad(jp.angle_rad)
    e = ctx.loc.profile_half_length_m / math.cos(sk) + 0.5 * w * math.tan(sk)
    det = _transform_all([p for p in ctx.ins_pieces if not p.name.startswith("inserted_arm")], T)
    clip = _box(xc - e, xc + e, w, -0.5 * h, 0.5 * h, "clip")
    f = StudFeature(jp.name, "hole", xc - e, xc + e, xc, jp.angle_rad)
    coarse: list[ConvexPiece] = [_box(xc - e, xc + e, w, -0.5 * h, 0.5 * h, jp.name)]
    return _Notch(f, det, coarse, [clip if sk > 1e-9 else None] * len(det))


def _slot(ctx: _Context, jp: JointPlacement, T_stud_joint: Pose, xc: float) -> _Notch:
    """Layered: the kept half of the section, and the cut half minus the partner's band."""
    st = ctx.structure.studs[ctx.stud]
    w, h = st.width_m, st.height_m
    top = jp.receiving == ctx.stud
    other = ctx.structure.studs[jp.inserted if top else jp.receiving]
    u3 = ctx.T_stud_truss.rotate_vectors([*other.direction, 0.0])
    u = np.array([u3[0], u3[1]]) / math.hypot(u3[0], u3[1])
    n = np.array([-u[1], u[0]])
    c = np.array([xc, float(T_stud_joint.position[1])])
    sin = max(math.sin(jp.angle_rad), 1e-6)
    hb = 0.5 * other.width_m + ctx.layered_clearance_m
    e = hb / sin + 0.5 * w * abs(math.cos(jp.angle_rad)) / sin
    z_cut = (0.0, 0.5 * h) if top else (-0.5 * h, 0.0)
    z_keep = (-0.5 * h, 0.0) if top else (0.0, 0.5 * h)
    tag = f"{jp.name}:slot"
    pcs: list[ConvexPiece] = [_box(xc - e, xc + e, w, *z_keep, tag)]
    rect = polygon.rectangle((xc - e, -0.5 * w), (xc + e, 0.5 * w))
    for sgn in (1.0, -1.0):
        # keep the side of the band's edge away from the partner: sgn n . p >= sgn n . c + hb
        # (signed distances by 1-D dot products, a cut through a corner kept repeated: the
        # vertex sets fix the hull centroids, hence the eroded and the welded pieces)
        m, c0 = sgn * n, float(sgn * n @ c) + hb
        poly = polygon.clip_signed(rect, np.array([c0 - float(m @ v) for v in rect]))
        if polygon.area(poly) > 1e-7:
            pcs.append(ConvexHull(polygon.extrude(poly, 2, *z_cut), name=tag))
    kind: FeatureKind = "slot_top" if top else "slot_bottom"
    f = StudFeature(jp.name, kind, xc - e, xc + e, xc, jp.angle_rad)
    return _Notch(f, pcs, pcs, [None] * len(pcs))


def _notch(ctx: _Context, jp: JointPlacement) -> _Notch:
    T_stud_joint = ctx.T_stud_truss @ jp.T_truss_joint
    xc = float(T_stud_joint.position[0])
    if jp.kind == "interlocking":
        make = _neck if jp.receiving == ctx.stud else _hole
        return make(ctx, jp, T_stud_joint, xc)
    return _slot(ctx, jp, T_stud_joint, xc)


def _assemble(
    st_name: str, stud: int, L: float, w: float, h: float, notches: list[_Notch]
) -> StudGeometry:
    """Body boxes between the notches' stretches, from one end to the other."""
    pieces: list[ConvexPiece] = []
    tags: list[str] = []
    cpieces: list[ConvexPiece] = []
    ctags: list[str] = []
    clips: list[Box | None] = []

    def body(x0: float, x1: float) -> None:
        b = _box(x0, x1, w, -0.5 * h, 0.5 * h, "body")
        pieces.append(b)
        cpieces.append(b)
        tags.append("body")
        ctags.append("body")
        clips.append(None)

    x = -0.5 * L
    for nt in notches:
        f = nt.feature
        if f.x0_m < x - 1e-9:
            where = "the stud's end" if not pieces or x == -0.5 * L else "the previous notch"
            raise DesignError(
                f"joint {f.joint} on stud {st_name}: its notch ({f.kind}, "
                f"{f.x0_m + 0.5 * L:.3f}-{f.x1_m + 0.5 * L:.3f} m from the start) overlaps "
                f"{where}; move the crossings apart (offset, overhang, subdivisions)"
            )
        if f.x0_m - x > 1e-6:
            body(x, f.x0_m)
        tag = f"{f.joint}:{f.kind}"
        pieces += nt.pieces
        tags += [tag] * len(nt.pieces)
        clips += nt.clips
        cpieces += nt.collision_pieces
        ctags += [tag] * len(nt.collision_pieces)
        x = f.x1_m
    if x > 0.5 * L + 1e-9:
        raise DesignError(
            f"the last notch on stud {st_name} runs {x - 0.5 * L:.3f} m past its end; "
            "raise the overhang"
        )
    if 0.5 * L - x > 1e-6:
        body(x, 0.5 * L)
    return StudGeometry(
        stud=stud,
        length_m=L,
        features=tuple(nt.feature for nt in notches),
        pieces=tuple(pieces),
        tags=tuple(tags),
        collision_pieces=tuple(cpieces),
        collision_tags=tuple(ctags),
        clip_boxes=tuple(clips),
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
    notch_memo: NotchMemo | None = None,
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
        notch_memo: optional cache of the notches made, keyed by (stud, crossing, kind,
            receiving stud), which fix a placement (:func:`.placement.place_joint`), for
            the same joint, section and clearance: a stud whose placements change is
            rebuilt from the notches it already had.

    Raises:
        DesignError: two notches overlap on the stud, or one runs past its end.
    """
    st = structure.studs[stud]
    loc = local or local_joint(joint)
    recv, ins = local_pieces or (loc.receiving_pieces(), loc.inserted_pieces())
    ctx = _Context(structure, stud, st.T_truss_stud.inverse(), loc, recv, ins, layered_clearance_m)

    def notch(jp: JointPlacement) -> _Notch:
        if notch_memo is None:
            return _notch(ctx, jp)
        key = (stud, jp.crossing, jp.kind, jp.receiving)
        if key not in notch_memo:
            notch_memo[key] = _notch(ctx, jp)
        return notch_memo[key]

    notches = sorted((notch(jp) for jp in placements), key=lambda nt: nt.feature.x0_m)
    return _assemble(st.name, stud, st.length_m, st.width_m, st.height_m, notches)
