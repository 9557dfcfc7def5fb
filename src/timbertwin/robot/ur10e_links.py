"""The UR10e's links as spheres on its DH frames (the model of the planner's arm check).

A standard cheap collision model: each link is a union of spheres fixed in its DH frame
(:mod:`timbertwin.robot.ur10e`), placed by forward kinematics (:func:`link_frames`);
the check against boxes is :mod:`timbertwin.robot.link_clearance`.

Geometry (:data:`UR10E_LINK_CYLINDERS`): the cylinders of the project's simulated
UR10e (``timbertwin.robot.sim.mjcf``: ``_LINK_GEOMS``, ``_LINK1_BODY_GEOM``, the base
housing; "UR10e-like sizes" in that module's words: upper-arm tube 108 mm, forearm
90 mm, wrist housings 92-94 mm, shoulder 150 mm, base 190 mm across), and of its tool
(``tool_xml``: the flange adapter and the beam that carries the two grippers; a box is
split into cells at most :data:`TOOL_CELL_M` wide across it, each taken as the
cylinder round it). For comparison, cuRobo's UR10e sphere set (NVlabs/curobo,
``src/curobo/content/configs/robot/spheres/ur10e.yml``) uses 0.05 m spheres on the
upper-arm tube at 0.18 m from the DH plane and on the forearm at 0.03 m, where the
cylinders here are 0.054 m at 0.176 m and 0.045 m at 0.039 m.

Each cylinder becomes a row of spheres (:func:`cylinder_spheres`) of radius
:data:`SPHERE_RADIUS_FACTOR` times its own, close enough that their union contains it.

Not modelled: the two gripper housings and their fingers (they hold the stud, 4-40 mm
above its top face; the held stud's sweep is checked by the planner), cables.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from timbertwin.errors import ConfigurationError
from timbertwin.robot import ur10e
from timbertwin.spatial import FloatArray

BoolArray = npt.NDArray[np.bool_]

#: Sphere radius over the radius of the cylinder it covers: 1.1 keeps the over-cover
#: at 10 % of a tube's radius (5 mm on the upper arm) with about two spheres per
#: diameter along the tube. A modelling choice, not tuned.
SPHERE_RADIUS_FACTOR = 1.1


@dataclass(frozen=True)
class LinkCylinder:
    """A cylinder of a link: ``name`` (as a message says it), the DH ``frame`` (0 = base
    .. 6 = flange) its axis ends ``p0_m``, ``p1_m`` [m] are given in, its ``radius_m``,
    and the obstacle kinds it is exempt from (``ignores``)."""

    name: str
    frame: int
    p0_m: tuple[float, float, float]
    p1_m: tuple[float, float, float]
    radius_m: float
    ignores: frozenset[str] = frozenset()


_ON_TABLE = frozenset({"table"})

#: The arm's cylinders (``timbertwin.robot.sim.mjcf``). The base housing and the
#: joint-1 housing (axisymmetric about the base axis, so fixed in frame 0) stand on the
#: robot's own table: they are exempt from tables, not from supports or studs.
UR10E_LINK_CYLINDERS: tuple[LinkCylinder, ...] = (
    LinkCylinder("base", 0, (0, 0, 0.0), (0, 0, 0.09), 0.095, _ON_TABLE),
    LinkCylinder("base", 0, (0, 0, 0.03), (0, 0, 0.13), 0.075, _ON_TABLE),
    LinkCylinder("shoulder", 1, (0, 0, -0.075), (0, 0, 0.23), 0.075),
    LinkCylinder("upper arm", 2, (0.575, 0, 0.176), (0.04, 0, 0.176), 0.054),
    LinkCylinder("elbow", 2, (0, 0, 0.0), (0, 0, 0.23), 0.062),
    LinkCylinder("forearm", 3, (0.52, 0, 0.039), (0.03, 0, 0.039), 0.045),
    LinkCylinder("wrist 1", 3, (0, 0, 0.0), (0, 0, 0.13), 0.047),
    LinkCylinder("wrist 2", 4, (0, 0, -0.055), (0, 0, 0.055), 0.046),
    LinkCylinder("wrist 2", 4, (0, -0.06, 0), (0, 0, 0), 0.046),
    LinkCylinder("wrist 3", 5, (0, 0, -0.055), (0, 0, 0.045), 0.046),
    LinkCylinder("wrist 3", 5, (0, 0.06, 0), (0, 0, 0), 0.046),
    LinkCylinder("flange", 6, (0, 0, -0.02), (0, 0, 0.0), 0.045),
)

#: The tool adapter's top and the beam's bottom above the flange [m] (``tool_xml``).
_TOOL_TOP_M = 0.13


#: Widest cell [m] a tool box is split into across its long axis, each cell covered as
#: the cylinder round it: the cylinders of the tool stand at most 7 mm proud of its
#: faces (the beam's 50 x 30 mm cross-section as one cylinder: 14 mm), the spheres
#: (:data:`SPHERE_RADIUS_FACTOR`) 2 mm more. Chosen from the geometry, to keep the
#: model's excess well under the check's clearance
#: (:data:`timbertwin.robot.link_clearance.LINK_CLEARANCE_M`); not tuned.
TOOL_CELL_M = 0.03


def box_cylinders(
    name: str, frame: int, centre: Sequence[float], half: Sequence[float], axis: int
) -> tuple[LinkCylinder, ...]:
    """Cylinders along ``axis`` (0, 1, 2) whose union contains the box of half extents
    ``half`` at ``centre`` (frame ``frame``): its cross-section split into a grid of
    cells at most :data:`TOOL_CELL_M` wide, a cylinder round each cell."""
    c, h = np.asarray(centre, dtype=np.float64), np.asarray(half, dtype=np.float64)
    across = [j for j in range(3) if j != axis]
    n = [max(1, math.ceil(2.0 * h[j] / TOOL_CELL_M - 1e-9)) for j in across]
    cell = [h[j] / n[i] for i, j in enumerate(across)]  # half sizes of a cell
    r = math.hypot(cell[0], cell[1])
    out = []
    for i0 in range(n[0]):
        for i1 in range(n[1]):
            p = c.copy()
            p[across[0]] += -h[across[0]] + (2 * i0 + 1) * cell[0]
            p[across[1]] += -h[across[1]] + (2 * i1 + 1) * cell[1]
            p0, p1 = p.copy(), p.copy()
            p0[axis] -= h[axis]
            p1[axis] += h[axis]
            a = (float(p0[0]), float(p0[1]), float(p0[2]))
            b = (float(p1[0]), float(p1[1]), float(p1[2]))
            out.append(LinkCylinder(name, frame, a, b, r))
    return tuple(out)


def tool_cylinders(gripper_spacing_m: float = 0.20) -> tuple[LinkCylinder, ...]:
    """The tool body in the flange frame (``tool_xml``): the adapter (a 60 mm square
    column from 10 to 130 mm) and the beam (``gripper_spacing_m + 0.08`` m long, 50 x 30
    mm, from 130 to 160 mm), as cylinders round their boxes (:func:`box_cylinders`)."""
    top = _TOOL_TOP_M
    half_x = 0.5 * gripper_spacing_m + 0.04
    adapter = box_cylinders("tool adapter", 6, (0, 0, 0.5 * (0.01 + top)), (0.03, 0.03, 0.06), 2)
    beam = box_cylinders("tool beam", 6, (0, 0, top + 0.015), (half_x, 0.025, 0.015), 0)
    return adapter + beam


def cylinder_spheres(
    p0: Sequence[float], p1: Sequence[float], radius_m: float, factor: float = SPHERE_RADIUS_FACTOR
) -> tuple[FloatArray, FloatArray]:
    """Spheres whose union contains the cylinder ``p0``-``p1`` of radius ``radius_m``.

    Spheres of radius ``R = factor * r`` cover the cylinder over an axial half-length
    ``h = sqrt(R^2 - r^2)`` about their centres; ``n = ceil(L / 2h)`` centres from
    ``p0 + h`` to ``p1 - h`` leave no gap (spacing ``<= 2h``). A cylinder shorter than
    ``2h`` gets one sphere at its middle of radius ``max(R, sqrt(r^2 + (L/2)^2))``.

    Returns:
        ``(centres (n, 3) [m], radii (n,) [m])`` in the frame of ``p0``, ``p1``.
    """
    if not (factor > 1.0 and radius_m > 0.0):
        raise ConfigurationError(f"need factor > 1 and radius > 0, got {factor}, {radius_m}")
    a, b = np.asarray(p0, dtype=np.float64), np.asarray(p1, dtype=np.float64)
    length = float(np.linalg.norm(b - a))
    big = factor * radius_m
    h = math.sqrt(big * big - radius_m * radius_m)
    if length <= 2.0 * h:
        r1 = max(big, math.hypot(radius_m, 0.5 * length))
        return (0.5 * (a + b))[None, :], np.array([r1])
    n = math.ceil(length / (2.0 * h))
    u = (b - a) / length
    t = np.linspace(h, length - h, n)
    return a + t[:, None] * u, np.full(n, big)


@dataclass(frozen=True, eq=False)
class LinkSpheres:
    """Spheres fixed in the DH frames of the arm, in groups (one per cylinder).

    Attributes:
        frame: (S,) DH frame (0..6) of each sphere.
        centre_m: (S, 3) centres in their frames [m].
        radius_m: (S,) radii [m].
        link: (S,) the link name of each sphere.
        ignores: (S,) the obstacle kinds each sphere is exempt from.
        group_start: (G + 1,) group g holds spheres ``group_start[g]:group_start[g+1]``
            (one frame, one link, one set of ignored kinds per group).

    Per group, :attr:`bound_centre_m` (G, 3) and :attr:`bound_radius_m` (G,) give a
    sphere round its spheres: the broad phase of :func:`first_link_hit`.
    """

    frame: npt.NDArray[np.intp]
    centre_m: FloatArray
    radius_m: FloatArray
    link: tuple[str, ...]
    ignores: tuple[frozenset[str], ...]
    group_start: npt.NDArray[np.intp]
    bound_centre_m: FloatArray = field(init=False, repr=False)
    bound_radius_m: FloatArray = field(init=False, repr=False)
    group_frame: npt.NDArray[np.intp] = field(init=False, repr=False)
    exempt_kept: dict[tuple[str, ...], BoolArray | None] = field(
        init=False, repr=False, default_factory=dict
    )

    def __post_init__(self) -> None:
        st = np.asarray(self.group_start)
        if st[0] != 0 or st[-1] != len(self.radius_m) or np.any(np.diff(st) <= 0):
            raise ConfigurationError("group_start must run from 0 to S in increasing steps")
        n = len(st) - 1
        bc, br = np.zeros((n, 3)), np.zeros(n)
        for g in range(n):
            sl = slice(int(st[g]), int(st[g + 1]))
            C, r = self.centre_m[sl], self.radius_m[sl]
            if len(set(self.frame[sl].tolist())) != 1 or len(set(self.ignores[sl])) != 1:
                raise ConfigurationError(f"group {g} mixes frames or ignored kinds")
            bc[g] = 0.5 * (C.min(axis=0) + C.max(axis=0))
            br[g] = float(np.max(np.linalg.norm(C - bc[g], axis=1) + r))
        object.__setattr__(self, "bound_centre_m", bc)
        object.__setattr__(self, "bound_radius_m", br)
        object.__setattr__(self, "group_frame", np.asarray(self.frame)[st[:-1]])

    @classmethod
    def from_cylinders(
        cls, cylinders: Sequence[LinkCylinder], factor: float = SPHERE_RADIUS_FACTOR
    ) -> LinkSpheres:
        """Spheres of each cylinder (:func:`cylinder_spheres`), a group per cylinder."""
        frame, centre, radius, link, ignores, start = [], [], [], [], [], [0]
        for c in cylinders:
            C, r = cylinder_spheres(c.p0_m, c.p1_m, c.radius_m, factor)
            frame += [c.frame] * len(r)
            centre.append(C)
            radius.append(r)
            link += [c.name] * len(r)
            ignores += [c.ignores] * len(r)
            start.append(start[-1] + len(r))
        return cls(
            np.array(frame, dtype=np.intp),
            np.concatenate(centre),
            np.concatenate(radius),
            tuple(link),
            tuple(ignores),
            np.array(start, dtype=np.intp),
        )

    def centres_base(self, q: FloatArray) -> FloatArray:
        """(K, S, 3) sphere centres in the base frame for joints ``q`` (K, 6) [rad]."""
        T = link_frames(q)[:, self.frame]  # (K, S, 4, 4)
        return (T[..., :3, :3] @ self.centre_m[None, :, :, None])[..., 0] + T[..., :3, 3]


def ur10e_link_spheres(gripper_spacing_m: float = 0.20) -> LinkSpheres:
    """The UR10e with the project's tool as spheres (module doc)."""
    return LinkSpheres.from_cylinders(UR10E_LINK_CYLINDERS + tool_cylinders(gripper_spacing_m))


_CA = np.cos(ur10e.DH_ALPHA_RAD)
_SA = np.sin(ur10e.DH_ALPHA_RAD)


def link_frames(q: FloatArray) -> FloatArray:
    """All DH frames ``T_base_i``, i = 0..6, for joints ``q`` (K, 6) [rad]: (K, 7, 4, 4).

    The product of the standard DH transforms ``Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``
    (:func:`timbertwin.robot.ik.fk_frames`) for K joint vectors at once.
    """
    q = np.asarray(q, dtype=np.float64).reshape(-1, 6)
    K = len(q)
    c, s = np.cos(q), np.sin(q)
    A = np.zeros((K, 6, 4, 4))
    A[:, :, 0, 0], A[:, :, 0, 1], A[:, :, 0, 2] = c, -s * _CA, s * _SA
    A[:, :, 1, 0], A[:, :, 1, 1], A[:, :, 1, 2] = s, c * _CA, -c * _SA
    A[:, :, 0, 3], A[:, :, 1, 3] = ur10e.DH_A_M * c, ur10e.DH_A_M * s
    A[:, :, 2, 1], A[:, :, 2, 2], A[:, :, 2, 3] = _SA, _CA, ur10e.DH_D_M
    A[:, :, 3, 3] = 1.0
    out = np.empty((K, 7, 4, 4))
    out[:, 0] = np.eye(4)
    out[:, 1] = A[:, 0]
    for i in range(1, 6):
        out[:, i + 1] = out[:, i] @ A[:, i]
    return out
