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

import itertools
import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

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
    """Studs and crossings of a reciprocal truss, with the net it came from."""

    net: MichellNet
    studs: tuple[Stud, ...]
    crossings: tuple[Crossing, ...]
    hub_radius_m: dict[int, float]
    tip_force_n: FloatArray
    width_m: float
    height_m: float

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
    for poly in (p, q):
        for k in range(4):
            e = poly[(k + 1) % 4] - poly[k]
            ax = np.array([-e[1], e[0]])
            a, b = p @ ax, q @ ax
            if a.max() <= b.min() or b.max() <= a.min():
                return False
    return True


def _line_intersection(p: FloatArray, u: FloatArray, q: FloatArray, v: FloatArray) -> FloatArray:
    m = np.array([[u[0], -v[0]], [u[1], -v[1]]])
    st = np.linalg.solve(m, q - p)
    return np.asarray(st)


def _parity(net: MichellNet, m: int, fam: Family) -> int:
    a = net.labels[int(net.members[m, 0])]
    if "," not in a:  # fan ray from a pin: the line's chord before (i, 0) or (0, j)
        return -1
    i, j = map(int, a.split(","))
    return i if fam == "alpha" else j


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

    Raises:
        DesignError: naming the stud or joint: too short / long, a crossing too
            shallow or too close to an end, two studs overlapping.
    """
    if not (width_m > 0 and height_m > 0 and offset_m >= 0 and overhang_m >= 0 and gap_m >= 0):
        raise DesignError("stud section must be > 0; offset, overhang and gap must be >= 0")
    forces = member_forces(net, tip_force_n)
    supports = set(net.supports.tolist())
    ends: dict[int, list[tuple[int, int]]] = {}  # node -> [(member, 0 start | 1 end)]
    for m, (a, b) in enumerate(net.members):
        ends.setdefault(int(a), []).append((m, 0))
        ends.setdefault(int(b), []).append((m, 1))
    lines: list[tuple[FloatArray, FloatArray]] = []
    for m, (a, b) in enumerate(net.members):
        p, q = net.nodes_m[a], net.nodes_m[b]
        d = (q - p) / np.linalg.norm(q - p)
        sign = 1.0 if _parity(net, m, net.families[m]) % 2 == 0 else -1.0
        shift = sign * offset_m * np.array([-d[1], d[0]])
        lines.append((p + shift, d))
    # hub radius at each support: studs stop there, clear of one another
    hub: dict[int, float] = {}
    for s in supports:
        members = ends.get(s, [])
        r = 0.5 * width_m + gap_m
        for _ in range(400):
            polys = []
            for m, which in members:
                p0, d = lines[m]
                node = net.nodes_m[s]
                start = p0 + d * float((node - p0) @ d)
                out = d if which == 0 else -d
                polys.append(_quad(start + out * r, start + out * (r + 0.3), width_m + gap_m))
            if not any(
                _rect_overlap(polys[x], polys[y])
                for x in range(len(polys))
                for y in range(x + 1, len(polys))
            ):
                break
            r += 0.005
        hub[s] = r
    studs: list[Stud] = []
    for m, (a, b) in enumerate(net.members):
        p0, d = lines[m]
        ta = float((net.nodes_m[a] - p0) @ d)
        tb = float((net.nodes_m[b] - p0) @ d)
        ta = ta + hub[int(a)] if int(a) in supports else ta - overhang_m
        tb = tb - hub[int(b)] if int(b) in supports else tb + overhang_m
        studs.append(
            Stud(
                index=m,
                member=m,
                family=net.families[m],
                start_m=p0 + ta * d,
                end_m=p0 + tb * d,
                width_m=width_m,
                height_m=height_m,
                on_support=(
                    int(a) if int(a) in supports else -1,
                    int(b) if int(b) in supports else -1,
                ),
                force_n=float(forces[m]),
            )
        )
    for st in studs:
        if not min_length_m <= st.length_m <= max_length_m:
            raise DesignError(
                f"stud {st.name} (net member {st.member}, {st.family}) is {st.length_m:.3f} m "
                f"long; the gripper takes studs of {min_length_m:g}-{max_length_m:g} m: "
                "change the subdivisions, fan angle or size"
            )
    crossings = _crossings(net, studs, ends, supports, min_crossing_angle_rad, min_end_distance_m)
    for st in studs:
        along = sorted(
            (c.along_m[c.studs.index(st.index)], c.name) for c in crossings if st.index in c.studs
        )
        for (ta, na), (tb, nb) in itertools.pairwise(along):
            if tb - ta < min_joint_spacing_m:
                raise DesignError(
                    f"joints {na} and {nb} on stud {st.name} are {tb - ta:.3f} m apart; their "
                    f"notches need {min_joint_spacing_m:.3f} m (raise the offset)"
                )
    crossing_pairs = {c.studs for c in crossings}
    _check_overlaps(studs, crossing_pairs, gap_m)
    return ReciprocalStructure(
        net=net,
        studs=tuple(studs),
        crossings=tuple(crossings),
        hub_radius_m=hub,
        tip_force_n=np.asarray(tip_force_n, dtype=np.float64),
        width_m=width_m,
        height_m=height_m,
    )


def _quad(a: FloatArray, b: FloatArray, width: float) -> FloatArray:
    d = (b - a) / np.linalg.norm(b - a)
    n = np.array([-d[1], d[0]]) * 0.5 * width
    return np.array([a - n, b - n, b + n, a + n])


def _crossings(
    net: MichellNet,
    studs: list[Stud],
    ends: dict[int, list[tuple[int, int]]],
    supports: set[int],
    min_angle: float,
    min_end: float,
) -> list[Crossing]:
    out: list[Crossing] = []
    for node in range(net.n_nodes):
        if node in supports:
            continue
        here = [m for m, _ in ends.get(node, [])]
        for x in here:
            for y in here:
                if x >= y or studs[x].family == studs[y].family:
                    continue
                sx, sy = studs[x], studs[y]
                name = f"J{len(out):02d}"
                cos = abs(float(sx.direction @ sy.direction))
                angle = math.acos(min(cos, 1.0))
                if angle < min_angle:
                    raise DesignError(
                        f"joint {name} between studs {sx.name} and {sy.name} crosses at "
                        f"{math.degrees(angle):.1f}°, shallower than the joint allows "
                        f"({math.degrees(min_angle):.0f}°)"
                    )
                st = _line_intersection(sx.start_m, sx.direction, sy.start_m, sy.direction)
                point = sx.start_m + st[0] * sx.direction
                # the notch of the partner spans width / sin(angle) along each stud
                need = 0.5 * sx.width_m / math.sin(angle) + min_end
                for stud, t in ((sx, st[0]), (sy, st[1])):
                    room = min(t, stud.length_m - t)
                    if room < need:
                        raise DesignError(
                            f"joint {name} between studs {sx.name} and {sy.name}: the crossing "
                            f"lies {room:.3f} m from an end of {stud.name}; the notch needs "
                            f"{need:.3f} m (raise the overhang or lower the offset)"
                        )
                out.append(
                    Crossing(
                        index=len(out),
                        studs=(x, y),
                        node=node,
                        point_m=np.asarray(point),
                        angle_rad=angle,
                        along_m=(float(st[0]), float(st[1])),
                    )
                )
    return out


def _check_overlaps(studs: list[Stud], crossing_pairs: set[tuple[int, int]], gap_m: float) -> None:
    polys = [s.corners_m(0.5 * gap_m) for s in studs]
    centres = np.array([s.centre_m for s in studs])
    radii = np.array([0.5 * math.hypot(s.length_m + gap_m, s.width_m + gap_m) for s in studs])
    for x in range(len(studs)):
        near = np.flatnonzero(np.linalg.norm(centres - centres[x], axis=1) < radii + radii[x])
        for y in (int(k) for k in near):
            if y <= x or (x, y) in crossing_pairs:
                continue
            if _rect_overlap(polys[x], polys[y]):
                where = 0.5 * (centres[x] + centres[y])
                raise DesignError(
                    f"studs {studs[x].name} and {studs[y].name} overlap without a joint near "
                    f"({where[0]:.2f}, {where[1]:.2f}) m: the layout self-intersects "
                    f"(clear gap {gap_m * 1000:.0f} mm needed; change offset, overhang, "
                    "fan angle or subdivisions)"
                )
