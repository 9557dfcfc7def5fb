"""The stud layout of a reciprocal structure at one sideways offset, and its conflicts.

:func:`layout_at_offset` puts every net member's stud on its offset line
(``reciprocal.py`` explains the alternating shift) and finds the crossings; with
``resolve`` it then settles the conflicts it can settle without changing the net:

* a notch too close to a free stud end: that end is extended until the notch fits
  (``min_end_distance_m`` of wood past it);
* two studs without a joint that overlap (typically the overhangs of two studs meeting
  at a node): the free ends of both are trimmed to the least overhang their notches
  need (plus ``trim_margin_m``);
* a stud shorter than the gripper takes: its free ends are extended; one longer:
  its free ends are trimmed to what its notches need.

What it cannot settle (a crossing too shallow, a notch too close to a support hub,
two notches closer than ``min_joint_spacing_m``, a stud still too long or short) is
raised as a :class:`LayoutError`, with ``net_level`` set when no offset can help.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from timbertwin.design.michell import Family, MichellNet
from timbertwin.errors import DesignError
from timbertwin.spatial import FloatArray

#: Extra wood left past a notch when an overhang is trimmed to clear another stud [m]
#: (tuned on the tuning grid of benchmarks/design_grid.py; docs/design.md).
TRIM_MARGIN_M = 0.005


class LayoutError(DesignError):
    """A conflict the layout could not settle; ``net_level``: no offset settles it."""

    def __init__(self, message: str, *, net_level: bool = False) -> None:
        super().__init__(message)
        self.net_level = net_level


@dataclass(frozen=True)
class LayoutRules:
    """The joint's and the gripper's rules for a layout (SI units)."""

    width_m: float
    height_m: float
    gap_m: float
    min_length_m: float
    max_length_m: float
    min_crossing_angle_rad: float
    min_end_distance_m: float
    min_joint_spacing_m: float


@dataclass(frozen=True)
class StudLine:
    """A stud's axis line ``p0 + t d`` and its extent ``[t0, t1]`` on it."""

    member: int
    family: Family
    p0: FloatArray
    d: FloatArray
    t0: float
    t1: float
    on_support: tuple[int, int]


@dataclass(frozen=True)
class CrossingPoint:
    """A crossing of two studs (member indices, lower first) at a node."""

    studs: tuple[int, int]
    node: int
    point_m: FloatArray
    angle_rad: float
    t: tuple[float, float]  # line parameters on each stud's line


@dataclass(frozen=True)
class Layout:
    """The resolved layout: stud lines, crossings, hubs and what was changed."""

    lines: tuple[StudLine, ...]
    crossings: tuple[CrossingPoint, ...]
    hub_radius_m: dict[int, float]
    notes: tuple[str, ...]


def _parity(net: MichellNet, m: int, fam: Family) -> int:
    a = net.labels[int(net.members[m, 0])]
    if "," not in a:  # fan ray from a pin: the line's chord before (i, 0) or (0, j)
        return -1
    i, j = map(int, a.split(","))
    return i if fam == "alpha" else j


def quad(a: FloatArray, b: FloatArray, width: float) -> FloatArray:
    """The rectangle (4, 2) of width ``width`` about the segment ``a``-``b``."""
    d = (b - a) / np.linalg.norm(b - a)
    n = np.array([-d[1], d[0]]) * 0.5 * width
    return np.array([a - n, b - n, b + n, a + n])


def rect_overlap(p: FloatArray, q: FloatArray) -> bool:
    """Separating-axis test of two convex quadrilaterals (4, 2): True if they overlap."""
    pp = [(float(x), float(y)) for x, y in p]
    qq = [(float(x), float(y)) for x, y in q]
    for poly in (pp, qq):
        for k in range(4):
            (x0, y0), (x1, y1) = poly[k], poly[(k + 1) % 4]
            ax, ay = y0 - y1, x1 - x0
            a = [x * ax + y * ay for x, y in pp]
            b = [x * ax + y * ay for x, y in qq]
            if max(a) <= min(b) or max(b) <= min(a):
                return False
    return True


def _hubs(
    net: MichellNet,
    ends: dict[int, list[tuple[int, int]]],
    axes: list[tuple[FloatArray, FloatArray]],
    rules: LayoutRules,
) -> dict[int, float]:
    """Per support node, the radius where its studs stop, clear of one another."""
    hub: dict[int, float] = {}
    r0 = 0.5 * rules.width_m + rules.gap_m
    for s in net.supports.tolist():
        members = ends.get(s, [])

        def clear(k: int, s: int = s, members: list[tuple[int, int]] = members) -> bool:
            r = r0 + 0.005 * k
            polys = []
            for m, which in members:
                p0, d = axes[m]
                start = p0 + d * float((net.nodes_m[s] - p0) @ d)
                out = d if which == 0 else -d
                polys.append(
                    quad(start + out * r, start + out * (r + 0.3), rules.width_m + rules.gap_m)
                )
            return not any(rect_overlap(a, b) for a, b in itertools.combinations(polys, 2))

        # the least k in 5 mm steps (studs leaving a pin diverge: clear stays clear)
        hi = 1
        while hi < 400 and not clear(hi):
            hi *= 2
        lo, hi = (-1, 0) if clear(0) else (hi // 2, min(hi, 399))
        while hi - lo > 1:
            mid = (lo + hi) // 2
            lo, hi = (lo, mid) if clear(mid) else (mid, hi)
        hub[int(s)] = r0 + 0.005 * hi
    return hub


def _name(m: int) -> str:
    return f"S{m:02d}"


def _member_ends(net: MichellNet) -> dict[int, list[tuple[int, int]]]:
    """node -> [(member, 0 start | 1 end)]."""
    ends: dict[int, list[tuple[int, int]]] = {}
    for m, (a, b) in enumerate(net.members):
        ends.setdefault(int(a), []).append((m, 0))
        ends.setdefault(int(b), []).append((m, 1))
    return ends


def _axes(net: MichellNet, offset_m: float) -> list[tuple[FloatArray, FloatArray]]:
    """Per member its stud's axis ``(point, direction)``: the chord shifted sideways by
    ``offset_m``, alternating along each net line."""
    axes: list[tuple[FloatArray, FloatArray]] = []
    for m, (a, b) in enumerate(net.members):
        p, q = net.nodes_m[a], net.nodes_m[b]
        d = (q - p) / np.linalg.norm(q - p)
        sign = 1.0 if _parity(net, m, net.families[m]) % 2 == 0 else -1.0
        axes.append((p + sign * offset_m * np.array([-d[1], d[0]]), d))
    return axes


def _nominal_extents(
    net: MichellNet,
    axes: list[tuple[FloatArray, FloatArray]],
    hub: dict[int, float],
    overhang_m: float,
    supports: set[int],
) -> tuple[FloatArray, FloatArray, list[tuple[int, int]]]:
    """``t0, t1`` along each axis: the hub at a support, the overhang past a free node;
    and per member the support node at each end (or -1)."""
    t0 = np.zeros(net.n_members)
    t1 = np.zeros(net.n_members)
    for m, (a, b) in enumerate(net.members):
        p0, d = axes[m]
        ta = float((net.nodes_m[a] - p0) @ d)
        tb = float((net.nodes_m[b] - p0) @ d)
        t0[m] = ta + hub[int(a)] if int(a) in supports else ta - overhang_m
        t1[m] = tb - hub[int(b)] if int(b) in supports else tb + overhang_m
    on_support = [
        (int(a) if int(a) in supports else -1, int(b) if int(b) in supports else -1)
        for a, b in net.members
    ]
    return t0, t1, on_support


def _notch_extents(
    crossings: list[CrossingPoint], n: int, rules: LayoutRules
) -> tuple[FloatArray, FloatArray]:
    """The extent ``lo, hi`` each stud's notches need on its line."""
    lo = np.full(n, np.inf)
    hi = np.full(n, -np.inf)
    for c in crossings:
        need = 0.5 * rules.width_m / math.sin(c.angle_rad) + rules.min_end_distance_m
        for m, t in zip(c.studs, c.t, strict=True):
            lo[m] = min(lo[m], t - need)
            hi[m] = max(hi[m], t + need)
    return lo, hi


def _extend_for_notches(
    t0: FloatArray,
    t1: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    on_support: list[tuple[int, int]],
    notes: list[str],
) -> None:
    """Free ends extended (in place) until every notch fits."""
    n = len(t0)
    extended = [
        _name(m)
        for m in range(n)
        if (on_support[m][0] < 0 and lo[m] < t0[m]) or (on_support[m][1] < 0 and hi[m] > t1[m])
    ]
    for m in range(n):
        if on_support[m][0] < 0:
            t0[m] = min(t0[m], lo[m])
        if on_support[m][1] < 0:
            t1[m] = max(t1[m], hi[m])
    if extended:
        notes.append(f"overhang extended for the notch on {', '.join(extended)}")


def _trim_overlaps(
    axes: list[tuple[FloatArray, FloatArray]],
    t0: FloatArray,
    t1: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    on_support: list[tuple[int, int]],
    pairs: set[tuple[int, int]],
    rules: LayoutRules,
    notes: list[str],
) -> None:
    """Free ends of overlapping studs trimmed (in place) to what their notches need."""
    trimmed: set[int] = set()
    for _ in range(4):
        bad = _overlaps(axes, t0, t1, pairs, rules.gap_m, rules.width_m)
        changed = False
        for x, y in bad:
            for m in (x, y):
                new0 = lo[m] - TRIM_MARGIN_M if on_support[m][0] < 0 else t0[m]
                new1 = hi[m] + TRIM_MARGIN_M if on_support[m][1] < 0 else t1[m]
                if new0 > t0[m] + 1e-9 or new1 < t1[m] - 1e-9:
                    t0[m], t1[m] = max(t0[m], new0), min(t1[m], new1)
                    trimmed.add(m)
                    changed = True
        if not changed:
            break
    if trimmed:
        notes.append(
            "overhang trimmed to clear a neighbour on "
            + ", ".join(_name(m) for m in sorted(trimmed))
        )


def _refuse_overlaps(
    axes: list[tuple[FloatArray, FloatArray]],
    t0: FloatArray,
    t1: FloatArray,
    pairs: set[tuple[int, int]],
    rules: LayoutRules,
) -> None:
    bad = _overlaps(axes, t0, t1, pairs, rules.gap_m, rules.width_m)
    if bad:
        x, y = bad[0]
        where = np.mean(
            [axes[m][0] + axes[m][1] * t for m in (x, y) for t in (t0[m], t1[m])], axis=0
        )
        raise LayoutError(
            f"studs {_name(x)} and {_name(y)} overlap without a joint near "
            f"({where[0]:.2f}, {where[1]:.2f}) m: the layout self-intersects "
            f"(clear gap {rules.gap_m * 1000:.0f} mm needed; change offset, overhang, "
            "fan angle or subdivisions)"
        )


def layout_at_offset(
    net: MichellNet,
    offset_m: float,
    overhang_m: float,
    rules: LayoutRules,
    *,
    resolve: bool,
) -> Layout:
    """Stud lines and crossings at one offset (see the module docstring).

    Raises:
        LayoutError: a conflict that is not settled (names the stud or joint).
    """
    supports = set(net.supports.tolist())
    ends = _member_ends(net)
    axes = _axes(net, offset_m)
    hub = _hubs(net, ends, axes, rules)
    t0, t1, on_support = _nominal_extents(net, axes, hub, overhang_m, supports)
    if not resolve:
        _check_lengths(t0, t1, rules, on_support=None)
    crossings = _crossings(net, axes, ends, supports, rules)
    lo, hi = _notch_extents(crossings, net.n_members, rules)
    notes: list[str] = []
    if resolve:
        _extend_for_notches(t0, t1, lo, hi, on_support, notes)
    _check_end_room(crossings, t0, t1, rules, axes)
    _check_spacing(crossings, t0, net.n_members, rules)
    pairs = {c.studs for c in crossings}
    if resolve:
        _trim_overlaps(axes, t0, t1, lo, hi, on_support, pairs, rules, notes)
        _fit_lengths(t0, t1, lo, hi, on_support, rules, notes)
    _check_lengths(t0, t1, rules, on_support=on_support)
    _refuse_overlaps(axes, t0, t1, pairs, rules)
    lines = tuple(
        StudLine(
            member=m,
            family=net.families[m],
            p0=axes[m][0],
            d=axes[m][1],
            t0=float(t0[m]),
            t1=float(t1[m]),
            on_support=on_support[m],
        )
        for m in range(net.n_members)
    )
    return Layout(lines, tuple(crossings), hub, tuple(notes))


def _fit_lengths(
    t0: FloatArray,
    t1: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    on_support: list[tuple[int, int]],
    rules: LayoutRules,
    notes: list[str],
) -> None:
    """Extend short studs' free ends, trim long studs' free ends to their notches."""
    grown, cut = [], []
    for m in range(len(t0)):
        free = [k for k in (0, 1) if on_support[m][k] < 0]
        length = t1[m] - t0[m]
        if length < rules.min_length_m and free:
            add = (rules.min_length_m - length + 1e-6) / len(free)
            if 0 in free:
                t0[m] -= add
            if 1 in free:
                t1[m] += add
            grown.append(_name(m))
        elif length > rules.max_length_m and free:
            if 0 in free:
                t0[m] = max(t0[m], lo[m] - TRIM_MARGIN_M)
            if 1 in free:
                t1[m] = min(t1[m], hi[m] + TRIM_MARGIN_M)
            cut.append(_name(m))
    if grown:
        notes.append(f"lengthened to the gripper's least length: {', '.join(grown)}")
    if cut:
        notes.append(f"overhang trimmed to the gripper's greatest length: {', '.join(cut)}")


def _check_lengths(
    t0: FloatArray, t1: FloatArray, rules: LayoutRules, on_support: list[tuple[int, int]] | None
) -> None:
    for m in range(len(t0)):
        length = float(t1[m] - t0[m])
        if not rules.min_length_m <= length <= rules.max_length_m:
            raise LayoutError(
                f"stud {_name(m)} (net member {m}) is {length:.3f} m long; the gripper takes "
                f"studs of {rules.min_length_m:g}-{rules.max_length_m:g} m: change the "
                "subdivisions, fan angle or size",
                net_level=on_support is not None,
            )


def _crossings(
    net: MichellNet,
    axes: list[tuple[FloatArray, FloatArray]],
    ends: dict[int, list[tuple[int, int]]],
    supports: set[int],
    rules: LayoutRules,
) -> list[CrossingPoint]:
    out: list[CrossingPoint] = []
    for node in range(net.n_nodes):
        if node in supports:
            continue
        here = [m for m, _ in ends.get(node, [])]
        for x, y in itertools.product(here, here):
            if x >= y or net.families[x] == net.families[y]:
                continue
            (px, ux), (py, uy) = axes[x], axes[y]
            cos = abs(float(ux @ uy))
            angle = math.acos(min(cos, 1.0))
            if angle < rules.min_crossing_angle_rad:
                raise LayoutError(
                    f"joint J{len(out):02d} between studs {_name(x)} and {_name(y)} crosses at "
                    f"{math.degrees(angle):.1f}°, shallower than the joint allows "
                    f"({math.degrees(rules.min_crossing_angle_rad):.0f}°)",
                    net_level=True,
                )
            m2 = np.array([[ux[0], -uy[0]], [ux[1], -uy[1]]])
            s, t = np.linalg.solve(m2, py - px)
            out.append(
                CrossingPoint((x, y), node, np.asarray(px + s * ux), angle, (float(s), float(t)))
            )
    return out


def _check_end_room(
    crossings: list[CrossingPoint],
    t0: FloatArray,
    t1: FloatArray,
    rules: LayoutRules,
    axes: list[tuple[FloatArray, FloatArray]],
) -> None:
    for k, c in enumerate(crossings):
        need = 0.5 * rules.width_m / math.sin(c.angle_rad) + rules.min_end_distance_m
        for m, t in zip(c.studs, c.t, strict=True):
            room = min(t - t0[m], t1[m] - t)
            if room < need - 1e-9:
                raise LayoutError(
                    f"joint J{k:02d} between studs {_name(c.studs[0])} and {_name(c.studs[1])}: "
                    f"the crossing lies {room:.3f} m from an end of {_name(m)}; the notch needs "
                    f"{need:.3f} m (raise the overhang or lower the offset)"
                )


def _check_spacing(
    crossings: list[CrossingPoint], t0: FloatArray, n_members: int, rules: LayoutRules
) -> None:
    for m in range(n_members):
        along = sorted(
            (c.t[c.studs.index(m)] - t0[m], f"J{k:02d}")
            for k, c in enumerate(crossings)
            if m in c.studs
        )
        for (ta, na), (tb, nb) in itertools.pairwise(along):
            if tb - ta < rules.min_joint_spacing_m:
                raise LayoutError(
                    f"joints {na} and {nb} on stud {_name(m)} are {tb - ta:.3f} m apart; their "
                    f"notches need {rules.min_joint_spacing_m:.3f} m (raise the offset)"
                )


def _overlaps(
    axes: list[tuple[FloatArray, FloatArray]],
    t0: FloatArray,
    t1: FloatArray,
    pairs: set[tuple[int, int]],
    gap_m: float,
    width_m: float,
) -> list[tuple[int, int]]:
    """Pairs of studs without a joint whose outlines (grown by ``gap_m / 2``) overlap."""
    g = 0.5 * gap_m
    polys = []
    for m, (p0, d) in enumerate(axes):
        polys.append(quad(p0 + (t0[m] - g) * d, p0 + (t1[m] + g) * d, width_m + gap_m))
    centres = np.array([p.mean(axis=0) for p in polys])
    radii = np.array(
        [0.5 * math.hypot(t1[m] - t0[m] + gap_m, width_m + gap_m) for m in range(len(axes))]
    )
    out = []
    for x in range(len(axes)):
        near = np.flatnonzero(np.linalg.norm(centres - centres[x], axis=1) < radii + radii[x])
        for y in (int(k) for k in near):
            if y > x and (x, y) not in pairs and rect_overlap(polys[x], polys[y]):
                out.append((x, y))
    return out
