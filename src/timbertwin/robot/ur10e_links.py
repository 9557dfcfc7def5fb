"""The UR10e's links as spheres, and their clearance from boxes (the planner's arm check).

A standard cheap collision model: each link is a union of spheres fixed in its DH frame
(:mod:`timbertwin.robot.ur10e`), placed by forward kinematics; an obstacle is an
oriented box; a sphere of radius ``r`` centred at ``c`` keeps ``clearance_m`` from a box
if the distance from ``c`` to the box (``c`` in the box frame, clamped to the box's half
extents: the nearest point) is at least ``r + clearance_m``.

Geometry (:data:`UR10E_LINK_CYLINDERS`): the cylinders of the project's simulated
UR10e (``timbertwin.robot.sim.mjcf``: ``_LINK_GEOMS``, ``_LINK1_BODY_GEOM``, the base
housing; tube and housing diameters of the real arm's size: upper-arm tube 108 mm,
forearm 90 mm, wrist housings 92-94 mm, shoulder 150 mm, base 190 mm), and of its tool
(``tool_xml``: the flange adapter and the beam that carries the two grippers; a box is
taken as the cylinder round it, the half-diagonal of its cross-section as radius). For
comparison, cuRobo's UR10e sphere set (NVlabs/curobo,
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
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from timbertwin.design.geometry import BoxObstacles
from timbertwin.errors import ConfigurationError
from timbertwin.robot import ur10e
from timbertwin.spatial import FloatArray

#: Clearance every link sphere keeps from every obstacle [m]. Chosen a priori, not
#: tuned: cuRobo's UR10e configuration pads its collision spheres by 0.02 m
#: (``collision_sphere_buffer: 0.02`` in NVlabs/curobo
#: ``src/curobo/content/configs/robot/ur10e.yml``); it covers what the spheres do not
#: model (link shapes beyond the cylinders, cables) and tracking error. The motion
#: between the checked poses is not covered by it (docs/design.md, "Reachability").
LINK_CLEARANCE_M = 0.02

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


def tool_cylinders(gripper_spacing_m: float = 0.20) -> tuple[LinkCylinder, ...]:
    """The tool body in the flange frame (``tool_xml``): the adapter (a 60 mm square
    column from 10 to 130 mm) and the beam (``gripper_spacing_m + 0.08`` m long, 50 x 30
    mm, from 130 to 160 mm), each as the cylinder round its box."""
    top = _TOOL_TOP_M
    half_x = 0.5 * gripper_spacing_m + 0.04
    z = top + 0.015
    return (
        LinkCylinder("tool adapter", 6, (0, 0, 0.01), (0, 0, top), math.hypot(0.03, 0.03)),
        LinkCylinder("tool beam", 6, (-half_x, 0, z), (half_x, 0, z), math.hypot(0.025, 0.015)),
    )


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
    """Spheres fixed in the DH frames of the arm.

    Attributes:
        frame: (S,) DH frame (0..6) of each sphere.
        centre_m: (S, 3) centres in their frames [m].
        radius_m: (S,) radii [m].
        link: (S,) the link name of each sphere.
        ignores: (S,) the obstacle kinds each sphere is exempt from.
    """

    frame: npt.NDArray[np.intp]
    centre_m: FloatArray
    radius_m: FloatArray
    link: tuple[str, ...]
    ignores: tuple[frozenset[str], ...]

    @classmethod
    def from_cylinders(
        cls, cylinders: Sequence[LinkCylinder], factor: float = SPHERE_RADIUS_FACTOR
    ) -> LinkSpheres:
        frame, centre, radius, link, ignores = [], [], [], [], []
        for c in cylinders:
            C, r = cylinder_spheres(c.p0_m, c.p1_m, c.radius_m, factor)
            frame += [c.frame] * len(r)
            centre.append(C)
            radius.append(r)
            link += [c.name] * len(r)
            ignores += [c.ignores] * len(r)
        return cls(
            np.array(frame, dtype=np.intp),
            np.concatenate(centre),
            np.concatenate(radius),
            tuple(link),
            tuple(ignores),
        )

    def centres_base(self, q: FloatArray) -> FloatArray:
        """(K, S, 3) sphere centres in the base frame for joints ``q`` (K, 6) [rad]."""
        T = link_frames(q)[:, self.frame]  # (K, S, 4, 4)
        return np.einsum("ksij,sj->ksi", T[..., :3, :3], self.centre_m) + T[..., :3, 3]



def ur10e_link_spheres(gripper_spacing_m: float = 0.20) -> LinkSpheres:
    """The UR10e with the project's tool as spheres (module doc)."""
    return LinkSpheres.from_cylinders(UR10E_LINK_CYLINDERS + tool_cylinders(gripper_spacing_m))


def link_frames(q: FloatArray) -> FloatArray:
    """All DH frames ``T_base_i``, i = 0..6, for joints ``q`` (K, 6) [rad]: (K, 7, 4, 4).

    The product of the standard DH transforms ``Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``
    (:func:`timbertwin.robot.ik.fk_frames`) for K joint vectors at once.
    """
    q = np.asarray(q, dtype=np.float64).reshape(-1, 6)
    K = len(q)
    out = np.empty((K, 7, 4, 4))
    out[:, 0] = np.eye(4)
    ct, st = np.cos(q), np.sin(q)
    for i in range(6):
        a, d, al = ur10e.DH_A_M[i], ur10e.DH_D_M[i], ur10e.DH_ALPHA_RAD[i]
        ca, sa = math.cos(al), math.sin(al)
        A = np.zeros((K, 4, 4))
        c, s = ct[:, i], st[:, i]
        A[:, 0, 0], A[:, 0, 1], A[:, 0, 2], A[:, 0, 3] = c, -s * ca, s * sa, a * c
        A[:, 1, 0], A[:, 1, 1], A[:, 1, 2], A[:, 1, 3] = s, c * ca, -c * sa, a * s
        A[:, 2, 1], A[:, 2, 2], A[:, 2, 3] = sa, ca, d
        A[:, 3, 3] = 1.0
        out[:, i + 1] = out[:, i] @ A
    return out


@dataclass(frozen=True)
class LinkHit:
    """The first sample at which a link comes too close to an obstacle.

    Attributes:
        sample: index of the joint vector (the pose) [0-based].
        link: the link (``"upper arm"``); obstacle: the box (``"stud S07"``).
        gap_m: distance from the sphere's surface to the box [m] (negative: inside it).
        clearance_m: the clearance that was needed [m].
    """

    sample: int
    link: str
    obstacle: str
    gap_m: float
    clearance_m: float

    def why(self) -> str:
        """``"upper arm meets stud S07 (12 mm into it; 20 mm clearance needed)"``."""
        if self.gap_m < 0.0:
            how = f"{-1000.0 * self.gap_m:.0f} mm into it"
        else:
            how = f"{1000.0 * self.gap_m:.0f} mm from it"
        need = f"{1000.0 * self.clearance_m:.0f} mm clearance needed"
        return f"{self.link} meets {self.obstacle} ({how}; {need})"


def first_link_hit(
    spheres: LinkSpheres, q: FloatArray, obstacles: BoxObstacles, clearance_m: float
) -> LinkHit | None:
    """The first joint vector of ``q`` (K, 6) at which a sphere comes closer than
    ``clearance_m`` to an obstacle (boxes in the base frame), or None.

    All samples x spheres x boxes at once: the centres in every box frame by one matrix
    product, the distance to a box from the excess over its half extents
    (``max(|p| - h, 0)``, the clamp to the box). At the first such sample the pair with
    the smallest gap is named; kinds a sphere ignores are skipped.
    """
    B = len(obstacles)
    q = np.asarray(q, dtype=np.float64).reshape(-1, 6)
    if B == 0 or len(q) == 0:
        return None
    C = spheres.centres_base(q)  # (K, S, 3)
    K, S = C.shape[:2]
    R = obstacles.rotation  # (B, 3, 3), columns: box axes in the base frame
    R_all = R.transpose(1, 0, 2).reshape(3, 3 * B)
    offset = np.einsum("bi,bij->bj", obstacles.centre_m, R).reshape(3 * B)
    local = (C.reshape(K * S, 3) @ R_all - offset).reshape(K, S, B, 3)
    excess = np.maximum(np.abs(local) - obstacles.half_m, 0.0)
    d2 = np.einsum("ksbi,ksbi->ksb", excess, excess)
    reach = spheres.radius_m + clearance_m  # (S,)
    near = d2 < (reach * reach)[None, :, None]
    kinds = set(obstacles.kinds)
    for kind in {k for ig in spheres.ignores for k in ig} & kinds:
        exempt = np.array([kind in ig for ig in spheres.ignores])[:, None] & (
            np.array(obstacles.kinds) == kind
        )[None, :]
        near &= ~exempt[None]
    hit_k = np.nonzero(near.any(axis=(1, 2)))[0]
    if len(hit_k) == 0:
        return None
    k = int(hit_k[0])
    gap = np.sqrt(d2[k]) - spheres.radius_m[:, None]  # (S, B)
    gap = np.where(near[k], gap, np.inf)
    s, b = np.unravel_index(int(np.argmin(gap)), gap.shape)
    inside = bool(np.all(np.abs(local[k, s, b]) <= obstacles.half_m[b]))
    g = float(gap[s, b])
    if inside:  # centre inside the box: the sphere is in it by at least its radius
        g = -float(spheres.radius_m[s] + np.min(obstacles.half_m[b] - np.abs(local[k, s, b])))
    return LinkHit(k, spheres.link[s], obstacles.names[b], g, clearance_m)
