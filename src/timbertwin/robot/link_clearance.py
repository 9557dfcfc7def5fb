"""The clearance of the UR10e's link spheres from boxes: the planner's arm check.

A sphere of radius ``r`` centred at ``c`` keeps ``clearance_m`` from a box if the
distance from ``c`` to the box (``c`` in the box frame, clamped to the box's half
extents: the nearest point of the box) is at least ``r + clearance_m``. All samples x
spheres x boxes are tested at once in numpy (:func:`first_link_hit`,
:func:`samples_clear`); the spheres are :mod:`timbertwin.robot.ur10e_links`'.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from timbertwin.design.geometry import BoxObstacles
from timbertwin.robot.ur10e_links import LinkSpheres, link_frames
from timbertwin.spatial import FloatArray

BoolArray = npt.NDArray[np.bool_]

#: Clearance every link sphere keeps from every obstacle [m]. Chosen a priori, not
#: tuned: cuRobo's UR10e configuration pads its collision spheres by 0.02 m
#: (``collision_sphere_buffer: 0.02`` in NVlabs/curobo
#: ``src/curobo/content/configs/robot/ur10e.yml``); it covers what the spheres do not
#: model (link shapes beyond the cylinders, cables) and tracking error. The motion
#: between the checked poses is not covered by it (docs/design.md, "Reachability").
LINK_CLEARANCE_M = 0.02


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


@dataclass(frozen=True, eq=False)
class ArmPoses:
    """The arm at joints ``q`` (K, 6) [rad], posed once for any number of checks.

    Attributes:
        q: (K, 6) joints [rad].
        T: (K, G, 4, 4) the DH frame of each sphere group (``T_base_frame``).
        C: (K, G, 3) the groups' bounding-sphere centres in the base frame [m].
        lo, hi: (3,) bounds of all the groups' bounding spheres over the K samples [m].
    """

    q: FloatArray
    T: FloatArray
    C: FloatArray
    lo: FloatArray
    hi: FloatArray

    @classmethod
    def of(cls, spheres: LinkSpheres, q: FloatArray) -> ArmPoses:
        """Pose ``spheres`` at joints ``q`` (K, 6) [rad]."""
        q = np.asarray(q, dtype=np.float64).reshape(-1, 6)
        T = link_frames(q)[:, spheres.group_frame]
        C = (T[..., :3, :3] @ spheres.bound_centre_m[None, :, :, None])[..., 0] + T[..., :3, 3]
        r = spheres.bound_radius_m[None, :, None]
        if len(q) == 0:
            return cls(q, T, C, np.zeros(3), np.zeros(3))
        return cls(q, T, C, (C - r).min(axis=(0, 1)), (C + r).max(axis=(0, 1)))


def _too_close(
    spheres: LinkSpheres, q: FloatArray | ArmPoses, obstacles: BoxObstacles, clearance_m: float
) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.intp], npt.NDArray[np.intp], FloatArray]:
    """Every (sample, sphere, box) closer than ``clearance_m``: their indices and gaps
    [m] (sphere surface to box; negative inside), for joints ``q`` (K, 6) [rad].

    All samples x spheres x boxes at once, in two phases with the same exact test:
    first each group's bounding sphere against the boxes (those whose axis-aligned
    bounds meet the motion's), then the spheres of the (sample, group, box) triples that
    come too close. The distance from a centre to a box: the centre in the box frame,
    clamped to the half extents, is the nearest point of the box. Kinds a sphere
    ignores are skipped.
    """
    none = np.zeros(0, dtype=np.intp)
    B = len(obstacles)
    arm = q if isinstance(q, ArmPoses) else ArmPoses.of(spheres, q)
    if B == 0 or len(arm.q) == 0:
        return none, none, none, np.zeros(0)
    T, C = arm.T, arm.C
    K, G = C.shape[:2]
    # the boxes whose axis-aligned bounds meet those of the whole motion's groups
    lo, hi = arm.lo - clearance_m, arm.hi + clearance_m
    ext = obstacles.aabb_half_m  # (B, 3)
    c_b = obstacles.centre_m
    live = np.nonzero(np.all((c_b + ext > lo) & (c_b - ext < hi), axis=1))[0]
    if len(live) == 0:
        return none, none, none, np.zeros(0)
    # broad phase: (K, G, B) by one product of the centres with every box's axes
    R, c_b, h_b = obstacles.rotation[live], c_b[live], obstacles.half_m[live]
    B = len(live)
    off = np.einsum("bi,bij->bj", c_b, R).reshape(3 * B)
    e = C.reshape(K * G, 3) @ R.transpose(1, 0, 2).reshape(3, 3 * B) - off
    np.abs(e, out=e)
    e -= h_b.reshape(3 * B)
    np.maximum(e, 0.0, out=e)
    e *= e
    e3 = e.reshape(K, G, B, 3)
    d2 = e3[..., 0] + e3[..., 1] + e3[..., 2]
    lim = spheres.bound_radius_m + clearance_m
    cand = d2 < (lim * lim)[None, :, None]
    exempt = _exempt(spheres, obstacles)
    if exempt is not None:
        cand &= ~exempt[None][:, :, live]
    k, g, bl = np.nonzero(cand)
    if len(k) == 0:
        return none, none, none, np.zeros(0)
    # narrow phase: the spheres of each (k, g, b)
    start = spheres.group_start
    count = start[g + 1] - start[g]
    rep = np.repeat(np.arange(len(k)), count)
    s = start[g][rep] + (np.arange(len(rep)) - np.repeat(np.cumsum(count) - count, count))
    k, g, bl = k[rep], g[rep], bl[rep]
    Tk = T[k, g]  # (P, 4, 4)
    P = (Tk[:, :3, :3] @ spheres.centre_m[s][:, :, None])[:, :, 0] + Tk[:, :3, 3]
    local = (R[bl].transpose(0, 2, 1) @ (P - c_b[bl])[:, :, None])[:, :, 0]
    inner = h_b[bl] - np.abs(local)
    e = np.maximum(-inner, 0.0)
    e *= e
    dist = np.sqrt(e[:, 0] + e[:, 1] + e[:, 2])
    depth = np.minimum(np.minimum(inner[:, 0], inner[:, 1]), inner[:, 2])
    # a centre inside the box: the sphere is in it by its radius and the centre's depth
    gap = np.where(depth > 0.0, -depth, dist) - spheres.radius_m[s]
    near = gap < clearance_m
    return k[near], s[near], live[bl[near]], gap[near]


def samples_clear(
    spheres: LinkSpheres, q: FloatArray | ArmPoses, obstacles: BoxObstacles, clearance_m: float
) -> BoolArray:
    """(K,) True where every sphere keeps ``clearance_m`` from every obstacle (boxes in
    the base frame) at joints ``q`` (K, 6) [rad] (:func:`first_link_hit`'s test)."""
    arm = q if isinstance(q, ArmPoses) else ArmPoses.of(spheres, q)
    k, _, _, _ = _too_close(spheres, arm, obstacles, clearance_m)
    out = np.ones(len(arm.q), dtype=bool)
    out[k] = False
    return out


def first_link_hit(
    spheres: LinkSpheres, q: FloatArray | ArmPoses, obstacles: BoxObstacles, clearance_m: float
) -> LinkHit | None:
    """The first joint vector of ``q`` (K, 6) [rad] (or :class:`ArmPoses`) at which a
    sphere comes closer than ``clearance_m`` to an obstacle (boxes in the base frame),
    or None; at that sample the sphere with the smallest gap (the deepest) is named.

    All samples x spheres x boxes at once (:func:`_too_close`: a sphere-group broad
    phase, then the distance of each centre to each box by clamping it in the box frame).
    """
    k, s, b, gap = _too_close(spheres, q, obstacles, clearance_m)
    if len(k) == 0:
        return None
    k0 = int(k.min())
    j = int(np.argmin(np.where(k == k0, gap, np.inf)))
    return LinkHit(k0, spheres.link[s[j]], obstacles.names[b[j]], float(gap[j]), clearance_m)


def _exempt(spheres: LinkSpheres, obstacles: BoxObstacles) -> BoolArray | None:
    """(G, B) True where group g ignores the kind of box b; None if nowhere (kept per
    sequence of kinds)."""
    key = obstacles.kinds
    if key not in spheres.exempt_kept:
        if len(spheres.exempt_kept) > 256:
            spheres.exempt_kept.clear()
        spheres.exempt_kept[key] = _exempt_of(spheres, obstacles)
    return spheres.exempt_kept[key]


def _exempt_of(spheres: LinkSpheres, obstacles: BoxObstacles) -> BoolArray | None:
    st = spheres.group_start[:-1]
    group_ignores = [spheres.ignores[int(i)] for i in st]
    kinds = {k for ig in group_ignores for k in ig} & set(obstacles.kinds)
    if not kinds:
        return None
    box_kind = np.array(obstacles.kinds)
    out = np.zeros((len(st), len(box_kind)), dtype=bool)
    for kind in kinds:
        out |= np.array([kind in ig for ig in group_ignores])[:, None] & (box_kind == kind)
    return out
