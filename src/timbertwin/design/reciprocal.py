"""From a Michell net to a reciprocal structure of straight timber studs (Fig. 1B/C).

Every net member becomes one straight stud parallel to its chord. Along each net
line the studs are shifted sideways by ``±offset_m``, alternating, and extended by
``overhang_m`` past their free end nodes, so that at a node with members of both
families the studs do not meet in a point but lap past each other: each stud of one
family crosses each stud of the other family near the node (a "#" of four
crossings at an inner node), and every crossing becomes an interlocking cross-lap
joint (Larsen 2007, reciprocal frames). Studs of the same family never cross; they
pass side by side. At a support the studs stop short of the pin on a support plate
(a hub), far enough from each other not to touch; they are screwed to it.

All studs lie in one slab of height ``height_m`` on the plane ``z = 0`` of the truss
frame (half-lap notches make both studs of a crossing flush).

Validation refuses, naming the stud or joint: a stud shorter or longer than the
gripper takes (0.25-1.5 m, paper section 4.2), a crossing shallower than the
joint's minimum angle or too close to a stud end for its notch, and a layout in
which two studs that do not share a joint overlap (self-intersecting).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np

from timbertwin.design.layout import (
    Layout,
    LayoutError,
    LayoutRules,
    layout_at_offset,
    rect_overlap,
)
from timbertwin.design.michell import Family, MichellNet
from timbertwin.design.structure import member_forces
from timbertwin.errors import DesignError
from timbertwin.spatial import FloatArray, Pose


@dataclass(frozen=True, eq=False)
class Stud:
    """One straight timber stud, its axis from ``start_m`` to ``end_m`` (2,) [m].

    Attributes:
        index: position in :attr:`ReciprocalStructure.studs`.
        member: the net member it follows.
        family: ``"alpha"`` or ``"beta"``.
        start_m, end_m: axis end points in the truss plane [m].
        width_m, height_m: section [m] (width in the plane, height along z).
        on_support: per end, the support node it is screwed to (or -1).
        force_n: axial force of its member under the design load [N], tension > 0.
    """

    index: int
    member: int
    family: Family
    start_m: FloatArray
    end_m: FloatArray
    width_m: float
    height_m: float
    on_support: tuple[int, int]
    force_n: float

    @property
    def name(self) -> str:
        """``"S07"``: the id used in plans, tables and messages."""
        return f"S{self.index:02d}"

    @property
    def length_m(self) -> float:
        """Stud length [m]."""
        return float(np.linalg.norm(self.end_m - self.start_m))

    @property
    def direction(self) -> FloatArray:
        """Unit axis direction (2,)."""
        d = self.end_m - self.start_m
        return np.asarray(d / np.linalg.norm(d))

    @property
    def centre_m(self) -> FloatArray:
        """Axis midpoint (2,) [m]."""
        return np.asarray(0.5 * (self.start_m + self.end_m))

    @cached_property
    def T_truss_stud(self) -> Pose:
        """Stud frame in the truss frame: origin at the box centre (``z = h/2``),
        x along the axis, z normal to the slab."""
        d = self.direction
        return Pose.from_frame(
            [*self.centre_m, 0.5 * self.height_m], [d[0], d[1], 0.0], [-d[1], d[0], 0.0]
        )

    def corners_m(self, grow_m: float = 0.0) -> FloatArray:
        """The plan outline (4, 2) [m], optionally grown by ``grow_m`` on every side."""
        d = self.direction
        nrm = np.array([-d[1], d[0]])
        a = self.start_m - grow_m * d
        b = self.end_m + grow_m * d
        h = 0.5 * self.width_m + grow_m
        return np.array([a - h * nrm, b - h * nrm, b + h * nrm, a + h * nrm])


@dataclass(frozen=True, eq=False)
class Crossing:
    """Where two studs of different families cross: one cross-lap joint.

    Attributes:
        index: position in :attr:`ReciprocalStructure.crossings`.
        studs: the two stud indices (lower index first).
        node: the net node the crossing belongs to.
        point_m: intersection of the two axes (2,) [m].
        angle_rad: angle between the axes, in (0, π/2].
        along_m: distance of the point from each stud's start along its axis [m].
    """

    index: int
    studs: tuple[int, int]
    node: int
    point_m: FloatArray
    angle_rad: float
    along_m: tuple[float, float]

    @property
    def name(self) -> str:
        """``"J03"``."""
        return f"J{self.index:02d}"


@dataclass(frozen=True, eq=False)
class ReciprocalStructure:
    """Studs and crossings of a reciprocal truss, with the net it came from;
    ``adjustments``: what the layout changed from the requested offset and overhang."""

    net: MichellNet
    studs: tuple[Stud, ...]
    crossings: tuple[Crossing, ...]
    hub_radius_m: dict[int, float]
    tip_force_n: FloatArray
    width_m: float
    height_m: float
    adjustments: tuple[str, ...] = ()

    def crossings_of(self, stud: int) -> list[Crossing]:
        """The crossings on one stud."""
        return [c for c in self.crossings if stud in c.studs]

    @property
    def total_length_m(self) -> float:
        """Sum of stud lengths [m]."""
        return float(sum(s.length_m for s in self.studs))

    @property
    def total_volume_m3(self) -> float:
        """Timber volume before notching [m³]."""
        return self.total_length_m * self.width_m * self.height_m


def _rect_overlap(p: FloatArray, q: FloatArray) -> bool:
    """Separating-axis test of two convex quadrilaterals (4, 2): True if they overlap."""
    return rect_overlap(p, q)


#: Sideways offsets the resolver tries [m]: from the requested one outwards in steps
#: of ``OFFSET_STEP_M`` within ``OFFSET_SEARCH_M`` (tuned on the tuning grid of
#: benchmarks/design_grid.py; docs/design.md).
OFFSET_SEARCH_M = (0.045, 0.100)
OFFSET_STEP_M = 0.005


def offset_candidates(offset_m: float) -> list[float]:
    """The requested offset first, then the search range nearest first [m]."""
    lo, hi = OFFSET_SEARCH_M
    grid = np.arange(lo, hi + 1e-9, OFFSET_STEP_M)
    others = sorted(
        (float(g) for g in grid if abs(g - offset_m) > 1e-6), key=lambda g: abs(g - offset_m)
    )
    return [offset_m, *others]


def _layout_at_some_offset(
    net: MichellNet, offset_m: float, overhang_m: float, rules: LayoutRules, resolve: bool
) -> Layout:
    """The layout at the requested offset or, resolving, at the nearest that settles it.

    Raises:
        DesignError: the first conflict at the requested offset (and that no offset of
            :data:`OFFSET_SEARCH_M` settles it).
    """
    first: LayoutError | None = None
    layout: Layout | None = None
    for off in offset_candidates(offset_m) if resolve else [offset_m]:
        try:
            layout = layout_at_offset(net, off, overhang_m, rules, resolve=resolve)
        except LayoutError as e:
            first = first or e
            if e.net_level:
                break
            continue
        if off != offset_m:
            layout = replace(
                layout,
                notes=(
                    f"offset {1000 * offset_m:.0f} mm -> {1000 * off:.0f} mm "
                    f"({first}: at the requested offset)",
                    *layout.notes,
                ),
            )
        break
    if layout is None:
        assert first is not None
        if resolve and not first.net_level:
            lo, hi = OFFSET_SEARCH_M
            raise DesignError(
                f"{first} (at the requested offset; no offset in {1000 * lo:.0f}-"
                f"{1000 * hi:.0f} mm settles it)"
            )
        raise DesignError(str(first))
    return layout


def _studs_and_crossings(
    layout: Layout, forces: FloatArray, width_m: float, height_m: float
) -> tuple[list[Stud], list[Crossing]]:
    """The layout's lines as studs (with their axial forces [N]) and its crossings."""
    studs = [
        Stud(
            index=ln.member,
            member=ln.member,
            family=ln.family,
            start_m=ln.p0 + ln.t0 * ln.d,
            end_m=ln.p0 + ln.t1 * ln.d,
            width_m=width_m,
            height_m=height_m,
            on_support=ln.on_support,
            force_n=float(forces[ln.member]),
        )
        for ln in layout.lines
    ]
    crossings = [
        Crossing(
            index=k,
            studs=c.studs,
            node=c.node,
            point_m=c.point_m,
            angle_rad=c.angle_rad,
            along_m=(
                c.t[0] - layout.lines[c.studs[0]].t0,
                c.t[1] - layout.lines[c.studs[1]].t0,
            ),
        )
        for k, c in enumerate(layout.crossings)
    ]
    return studs, crossings


def reciprocal_structure(
    net: MichellNet,
    *,
    tip_force_n: tuple[float, float] = (0.0, -1000.0),
    width_m: float = 0.06,
    height_m: float = 0.06,
    offset_m: float = 0.055,
    overhang_m: float = 0.15,
    gap_m: float = 0.005,
    min_length_m: float = 0.25,
    max_length_m: float = 1.5,
    min_crossing_angle_rad: float = math.radians(60.0),
    min_end_distance_m: float = 0.025,
    min_joint_spacing_m: float = 0.095,
    resolve: bool = True,
) -> ReciprocalStructure:
    """The reciprocal stud structure of a net (paper Fig. 1B/C), validated.

    Args:
        net: the Michell net (its member forces give each stud's force).
        tip_force_n: design load at the tip (2,) [N].
        width_m, height_m: stud section [m] (60 mm × 60 mm, the joint's).
        offset_m: sideways shift of each stud from its chord, alternating along a line [m].
        overhang_m: extension past a free end node [m].
        gap_m: least clear distance between studs that do not share a joint [m].
        min_length_m, max_length_m: stud lengths the gripper takes [m].
        min_crossing_angle_rad: the joint's shallowest crossing angle.
        min_end_distance_m: wood left between a notch and the stud end [m].
        min_joint_spacing_m: least distance between two crossings along a stud, so that
            their notches (the joint's neck is about 90 mm long) do not overlap [m].
        resolve: settle conflicts (module :mod:`~timbertwin.design.layout`): extend or
            trim free overhangs, lengthen short studs, and try other offsets
            (:func:`offset_candidates`) when the requested one fails; what was changed
            is in :attr:`ReciprocalStructure.adjustments`. False: refuse at the first
            conflict with the parameters as given.

    Raises:
        DesignError: naming the stud or joint: too short / long, a crossing too
            shallow or too close to an end, two studs overlapping.
    """
    if not (width_m > 0 and height_m > 0 and offset_m >= 0 and overhang_m >= 0 and gap_m >= 0):
        raise DesignError("stud section must be > 0; offset, overhang and gap must be >= 0")
    forces = member_forces(net, tip_force_n)
    rules = LayoutRules(
        width_m=width_m,
        height_m=height_m,
        gap_m=gap_m,
        min_length_m=min_length_m,
        max_length_m=max_length_m,
        min_crossing_angle_rad=min_crossing_angle_rad,
        min_end_distance_m=min_end_distance_m,
        min_joint_spacing_m=min_joint_spacing_m,
    )
    layout = _layout_at_some_offset(net, offset_m, overhang_m, rules, resolve)
    studs, crossings = _studs_and_crossings(layout, forces, width_m, height_m)
    return ReciprocalStructure(
        net=net,
        studs=tuple(studs),
        crossings=tuple(crossings),
        hub_radius_m=layout.hub_radius_m,
        tip_force_n=np.asarray(tip_force_n, dtype=np.float64),
        width_m=width_m,
        height_m=height_m,
        adjustments=layout.notes,
    )
