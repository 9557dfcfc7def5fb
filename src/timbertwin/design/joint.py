"""The interlocking cross-lap joint: one parametric definition as a union of convex pieces.

Frames (all right-handed, metres):

* joint frame J: origin at the crossing centre (mid-height of both studs), z normal to
  the layer (up on the table), x along the receiving stud R, y along the inserted stud I.
* R's frame: origin at its centre, x along it, z up; bottom face at ``z = -height/2``.
  ``T_joint_receiving`` is a translation by ``-receiving_offset_m`` along x.
* I's frame: origin at its centre, y along it, z up (out of its top face), x across it;
  in the final pose it is parallel to J (``T_joint_inserted_final``).

Geometry (docs/joint.md). In the crossing R is milled down to a *neck*: a cylinder of
radius ``neck_radius_m`` about J's x axis with two flats ``neck_width_m`` apart, parallel
to the approach direction. I has a round *hole* of radius ``neck_radius_m + clearance_m``
about its x axis and a straight *channel* of width ``neck_width_m + 2 clearance_m`` from the
hole to its bottom face, inclined by ``lock_angle_rad - approach_angle_rad`` from I's -z,
with a chamfered or filleted mouth. I enters tilted by ``lock_angle_rad`` about J's x axis
(so that the channel is parallel to the flats), slides along the channel until the neck
sits in the hole, then rotates about J's x axis to the final pose. There the channel is
turned away from the flats: the neck is wider than the channel in every translation
direction, so every translation is blocked (within the clearance); only the reversed
rotation releases it.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from timbertwin.design import polygon as jp
from timbertwin.design.geometry import Box, ConvexHull, ConvexPiece
from timbertwin.design.joint_path import InsertionPath, JointPhase, smoothstep5
from timbertwin.design.joint_solid import manifold_to_trimesh, pieces_to_manifold
from timbertwin.errors import DesignError
from timbertwin.spatial import FloatArray, Pose, quat_wxyz_from_axis_angle

__all__ = ["CrossLapJoint", "InsertionPath", "JointPhase"]

_MIN_WALL_M = 0.003
_MIN_LOCK_MARGIN_M = 0.001


@dataclass(frozen=True)
class CrossLapJoint:
    """An interlocking cross-lap joint between a receiving stud R and an inserted stud I.

    Attributes:
        width_m: stud width [m] (horizontal, across the stud), both studs.
        height_m: stud height [m] (vertical, normal to the layer), both studs.
        clearance_m: gap [m] between mating surfaces in the final pose (CNC tolerance).
        lead_in: ``"chamfer"`` or ``"fillet"``, the shape of the entry edges.
        lead_in_m: size of the lead-in at the channel mouth and R's shoulders [m]
            (tangent length): lateral errors up to about this are guided in.
        lock_angle_rad: the interlocking rotation about J's x axis [rad]; I approaches
            tilted by this angle.
        approach_angle_rad: inclination of the straight approach/alignment direction from
            J's -z, towards +y [rad] (0: straight down).
        neck_radius_m: radius of R's neck [m]; ``None``: 0.3 min(width, height).
        neck_width_m: R's neck width across its flats [m]; ``None``: ``neck_radius_m``.
        receiving_length_m, inserted_length_m: stud lengths [m].
        receiving_offset_m: crossing position along R from its centre (x) [m].
        inserted_offset_m: crossing position along I from its centre (y) [m].
        n_arc_segments: segments approximating the hole's circle (even, >= 12).
        neck_corner_m: lead-in [m] on the neck's four flat-to-arc corners, so that the
            interlocking rotation tolerates a stud short of its seat (about this much).
        n_lead_in_segments: segments approximating a fillet lead-in.
        approach_distance_m: length of the approach phase [m].
    """

    width_m: float = 0.06
    height_m: float = 0.06
    clearance_m: float = 0.0005
    lead_in: Literal["chamfer", "fillet"] = "chamfer"
    lead_in_m: float = 0.004
    lock_angle_rad: float = float(np.deg2rad(20.0))
    approach_angle_rad: float = 0.0
    neck_radius_m: float | None = None
    neck_width_m: float | None = None
    receiving_length_m: float = 0.5
    inserted_length_m: float = 0.5
    receiving_offset_m: float = 0.0
    inserted_offset_m: float = 0.0
    n_arc_segments: int = 32
    n_lead_in_segments: int = 4
    neck_corner_m: float = 0.002
    approach_distance_m: float = 0.1

    def __post_init__(self) -> None:
        def bad(name: str, why: str) -> DesignError:
            return DesignError(f"CrossLapJoint.{name} = {getattr(self, name)!r}: {why}")

        for name in ("width_m", "height_m"):
            v = getattr(self, name)
            if not (np.isfinite(v) and 0.02 <= v <= 0.5):
                raise bad(name, "must be a stud dimension between 0.02 and 0.5 m")
        if not (np.isfinite(self.clearance_m) and 0.0 < self.clearance_m <= 0.003):
            raise bad("clearance_m", "must be in (0, 0.003] m (CNC tolerance; 0.5 mm typical)")
        if self.lead_in not in ("chamfer", "fillet"):
            raise bad("lead_in", "must be 'chamfer' or 'fillet'")
        if not (np.isfinite(self.lead_in_m) and 0.0 <= self.lead_in_m <= 0.25 * self.width_m):
            raise bad("lead_in_m", f"must be in [0, width/4 = {0.25 * self.width_m:.4g}] m")
        if not (np.isfinite(self.lock_angle_rad) and np.deg2rad(5) <= self.lock_angle_rad):
            raise bad("lock_angle_rad", "must be >= 5 deg (the rotation that locks the stud)")
        if self.lock_angle_rad > np.deg2rad(60):
            raise bad("lock_angle_rad", "must be <= 60 deg")
        if not (np.isfinite(self.approach_angle_rad) and abs(self.approach_angle_rad) <= 0.8):
            raise bad("approach_angle_rad", "must be within +-0.8 rad of vertical")
        if abs(self.approach_angle_rad - self.lock_angle_rad) > np.deg2rad(50):
            raise bad(
                "approach_angle_rad",
                "the channel (lock angle - approach angle) must lie within 50 deg of vertical",
            )
        if not (isinstance(self.n_arc_segments, int) and self.n_arc_segments >= 12):
            raise bad("n_arc_segments", "must be an even integer >= 12")
        if self.n_arc_segments % 2:
            raise bad("n_arc_segments", "must be even (the channel walls are segment boundaries)")
        if not (isinstance(self.n_lead_in_segments, int) and 1 <= self.n_lead_in_segments <= 16):
            raise bad("n_lead_in_segments", "must be an integer in [1, 16]")
        if not (np.isfinite(self.approach_distance_m) and 0.0 < self.approach_distance_m <= 1.0):
            raise bad("approach_distance_m", "must be in (0, 1] m")
        if not (np.isfinite(self.neck_corner_m) and 0.0 <= self.neck_corner_m <= 0.005):
            raise bad("neck_corner_m", "must be in [0, 0.005] m")
        r, a = self.neck_r, self.neck_a
        if not (np.isfinite(r) and r > 0):
            raise bad("neck_radius_m", "must be positive")
        if r + self.clearance_m + _MIN_WALL_M > 0.5 * self.height_m:
            raise bad(
                "neck_radius_m",
                f"hole radius {r + self.clearance_m:.4g} m leaves less than "
                f"{_MIN_WALL_M} m of wall in a stud of height {self.height_m} m",
            )
        if not (np.isfinite(a) and 0.2 * r <= a < 1.8 * r):
            raise bad("neck_width_m", f"must be in [0.2, 1.8) x neck radius ({r:.4g} m)")
        margin = self.lock_margin_m
        if margin < _MIN_LOCK_MARGIN_M:
            raise DesignError(
                f"CrossLapJoint: with lock_angle_rad = {self.lock_angle_rad:.4g} the neck is only "
                f"{margin * 1e3:.2f} mm wider than the channel in the final pose (needs >= "
                f"{_MIN_LOCK_MARGIN_M * 1e3:.1f} mm): increase lock_angle_rad or reduce "
                "neck_width_m"
            )
        y0 = self.profile_half_length_m
        for name, length, offset, half in (
            ("receiving", self.receiving_length_m, self.receiving_offset_m, self._shoulder_x),
            ("inserted", self.inserted_length_m, self.inserted_offset_m, y0),
        ):
            if not (np.isfinite(length) and np.isfinite(offset)):
                raise DesignError(f"CrossLapJoint: {name} length and offset must be finite")
            if abs(offset) + half + self.lead_in_m + 0.01 > 0.5 * length:
                raise DesignError(
                    f"CrossLapJoint.{name}_length_m = {length}: the crossing (half length "
                    f"{half + self.lead_in_m:.4g} m at offset {offset} m) needs 10 mm of stud "
                    "on each side"
                )

    # --- derived dimensions -----------------------------------------------------
    @property
    def neck_r(self) -> float:
        """R's neck radius [m]."""
        if self.neck_radius_m is not None:
            return float(self.neck_radius_m)
        return 0.3 * min(self.width_m, self.height_m)

    @property
    def neck_a(self) -> float:
        """R's neck width across the flats [m]."""
        return float(self.neck_width_m) if self.neck_width_m is not None else self.neck_r

    @property
    def hole_radius_m(self) -> float:
        """I's hole radius [m]."""
        return self.neck_r + self.clearance_m

    @property
    def channel_half_width_m(self) -> float:
        """Half the width of I's channel [m]."""
        return 0.5 * self.neck_a + self.clearance_m

    @property
    def _shoulder_x(self) -> float:
        """Distance from the crossing centre to R's shoulder faces [m]."""
        return 0.5 * self.width_m + self.clearance_m

    @property
    def _d2(self) -> FloatArray:
        """Channel direction (hole centre to mouth) in I's (y, z) plane."""
        return jp.rotate2(np.array([0.0, -1.0]), self.approach_angle_rad - self.lock_angle_rad)

    @property
    def _m2(self) -> FloatArray:
        """Unit normal of the channel walls in I's (y, z) plane (d2 turned by +90 deg)."""
        return jp.rotate2(np.array([1.0, 0.0]), self.approach_angle_rad - self.lock_angle_rad)

    @property
    def approach_direction(self) -> FloatArray:
        """Unit direction (3,) of the approach and alignment motion of I in J."""
        v = jp.rotate2(np.array([0.0, -1.0]), self.approach_angle_rad)
        return np.array([0.0, v[0], v[1]])

    def neck_polygon(self) -> FloatArray:
        """R's neck cross-section (K, 2) in J's (y, z) plane [m] (inscribed arcs)."""
        r, half = self.neck_r, 0.5 * self.neck_a
        n = jp.rotate2(np.array([1.0, 0.0]), self.approach_angle_rad)
        t = np.array([-n[1], n[0]])
        poly = jp.clip_all(jp.circle_polygon(r, 96), [(n, half), (-n, half)])
        # Lead-in on the four flat-to-arc corners: lets the rotation start with the neck
        # off the hole centre (stud not fully inserted) without catching on the arcs.
        s = float(np.sqrt(r * r - half * half))
        cuts: list[jp.HalfPlane] = []
        for sn in (1.0, -1.0):
            for st in (1.0, -1.0):
                corner = sn * half * n + st * s * t
                tangent = np.array([-corner[1], corner[0]]) / r  # arc tangent, CCW
                along_arc = tangent if tangent @ (sn * n) < 0 else -tangent
                cuts += jp.corner_cut(
                    corner, -st * t, along_arc, self.neck_corner_m, self.lead_in, 3
                )
        return jp.clip_all(poly, cuts)

    @property
    def lock_margin_m(self) -> float:
        """How much wider [m] the neck is than the channel across it, in the final pose."""
        support = float(np.max(np.abs(self.neck_polygon() @ self._m2)))
        return support - self.channel_half_width_m

    def _mouth_corners(self) -> tuple[FloatArray, FloatArray]:
        """The channel mouth corners on I's bottom face, on the +m and -m side, (2,) each."""
        d, m, w = self._d2, self._m2, self.channel_half_width_m
        out = []
        for s in (1.0, -1.0):
            t = (-0.5 * self.height_m - s * w * m[1]) / d[1]
            out.append(s * w * m + t * d)
        return out[0], out[1]

    @property
    def profile_half_length_m(self) -> float:
        """Half length [m] along I of the region holding the hole and channel pieces."""
        cp, cm = self._mouth_corners()
        reach = max(abs(float(cp[0])), abs(float(cm[0]))) + self.lead_in_m + 0.002
        return max(0.5 * self.width_m, self.hole_radius_m + _MIN_WALL_M, reach)

    # --- frames -----------------------------------------------------------------
    @property
    def T_joint_receiving(self) -> Pose:
        """Pose of R's frame in the joint frame."""
        return Pose((-self.receiving_offset_m, 0.0, 0.0))

    @property
    def T_joint_inserted_final(self) -> Pose:
        """Pose of I's frame in the joint frame, assembled."""
        return Pose((0.0, -self.inserted_offset_m, 0.0))

    @property
    def T_inserted_tcp(self) -> Pose:
        """The grasp: TCP on I's top face at its centre, tool z into the stud, x along it."""
        R = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
        return Pose.from_rotation_matrix((0.0, 0.0, 0.5 * self.height_m), R)

    def T_joint_inserted(self, tilt_rad: float, hole_centre: FloatArray) -> Pose:
        """I's pose in J with its hole centre at ``hole_centre`` (3,), tilted about J's x."""
        q = quat_wxyz_from_axis_angle(np.array([1.0, 0.0, 0.0]), tilt_rad)
        return Pose(hole_centre, q) @ Pose((0.0, -self.inserted_offset_m, 0.0))

    @property
    def entry_distance_m(self) -> float:
        """Distance [m] of the hole centre from the neck axis when the neck enters the mouth."""
        cp, cm = self._mouth_corners()
        t = max(float(cp @ self._d2), float(cm @ self._d2))
        return t + self.neck_r + self.lead_in_m + 0.002

    # --- pieces -----------------------------------------------------------------
    def receiving_pieces(self) -> list[ConvexPiece]:
        """R as convex pieces in R's frame: two arms (shoulder lead-ins) and the neck."""
        h, s, xc = 0.5 * self.height_m, self._shoulder_x, self.receiving_offset_m
        half_len, hw = 0.5 * self.receiving_length_m, 0.5 * self.width_m
        pieces: list[ConvexPiece] = []
        for side, name in ((1.0, "arm_pos"), (-1.0, "arm_neg")):
            x_in, x_out = xc + side * s, side * half_len
            lo, hi = min(x_in, x_out), max(x_in, x_out)
            poly = jp.rectangle((lo, -h), (hi, h))
            cut = jp.corner_cut(
                np.array([x_in, h]),
                np.array([0.0, -1.0]),
                np.array([side, 0.0]),
                self.lead_in_m,
                self.lead_in,
                self.n_lead_in_segments,
            )
            poly = jp.clip_all(poly, cut)
            pieces.append(ConvexHull(jp.extrude(poly, 1, -hw, hw), name=f"receiving_{name}"))
        neck = jp.extrude(self.neck_polygon(), 0, xc - s, xc + s)
        pieces.append(ConvexHull(neck, name="receiving_neck"))
        return pieces

    def inserted_profile(self) -> list[FloatArray]:
        """I's convex polygons (y, z) around the hole, in I's frame about the hole centre.

        The cut is the channel plus the region that the neck sweeps during the
        interlocking rotation: the disk of the hole radius intersected with the union of
        the neck's flat strips over the rotation. Outside the arcs, two V-shaped *teeth*
        reach in towards the neck's flats: in the final pose one face of each tooth
        faces a flat at the clearance (no lateral play, and a stop against rotating past
        the final pose); the other face continues the channel wall. The profile is cut
        into angular wedges about the hole centre, each one convex.
        """
        rh, w = self.hole_radius_m, self.channel_half_width_m
        d, na = self._d2, self._m2  # na: flats normal at the approach tilt (I's frame)
        n0 = jp.rotate2(np.array([1.0, 0.0]), self.approach_angle_rad)  # ... final pose
        y0, h = self.profile_half_length_m, 0.5 * self.height_m
        cp, cm = self._mouth_corners()
        cuts_p = jp.corner_cut(
            cp, -d, np.array([1.0, 0.0]), self.lead_in_m, self.lead_in, self.n_lead_in_segments
        )
        cuts_m = jp.corner_cut(
            cm, -d, np.array([-1.0, 0.0]), self.lead_in_m, self.lead_in, self.n_lead_in_segments
        )
        g, a0, acw = self.approach_angle_rad, self.lock_angle_rad, float(np.arccos(w / rh))
        th_m = float(np.arctan2(na[1], na[0]))
        breaks = [th_m, th_m + np.pi, th_m - 0.5 * np.pi]  # the +-m split, the channel axis
        for k in (0.0, np.pi):
            breaks += [g - acw + k, g - a0 + acw + k, g - 0.5 * a0 + k, g - a0 - acw + k]
        rel = np.unique(np.round(np.mod(np.array(breaks) - th_m, 2.0 * np.pi), 12))
        rel = np.append(rel, 2.0 * np.pi) if rel[0] == 0.0 else np.r_[0.0, rel, 2.0 * np.pi]
        d_max = 2.0 * np.pi / self.n_arc_segments
        # All wedge boundary angles in one array, so that neighbours share rays exactly.
        angles: list[float] = []
        kinds: list[str] = []
        for lo, hi in itertools.pairwise(rel):
            mid = th_m + 0.5 * (lo + hi)
            q = 0.999 * rh * np.array([np.cos(mid), np.sin(mid)])
            if abs(q @ na) <= w and q @ d >= 0.0:
                kind = "channel"
            elif q @ n0 >= w and q @ na >= w:
                kind = "tooth+"
            elif q @ n0 <= -w and q @ na <= -w:
                kind = "tooth-"
            else:
                kind = "arc"
            n_sub = int(np.ceil((hi - lo) / d_max - 1e-9)) if kind == "arc" else 1
            angles += [th_m + lo + (hi - lo) * j / n_sub for j in range(n_sub)]
            kinds += [kind] * n_sub
        angles.append(angles[0] + 2.0 * np.pi)
        rays = [np.array([np.cos(t), np.sin(t)]) for t in angles]
        rays[-1] = rays[0]
        rect = jp.rectangle((-y0, -h), (y0, h))
        polys = []
        for i, kind in enumerate(kinds):
            e0, e1 = rays[i], rays[i + 1]
            em = (e0 + e1) / np.linalg.norm(e0 + e1)
            planes: list[jp.HalfPlane] = [
                (np.array([e0[1], -e0[0]]), 0.0),
                (np.array([-e1[1], e1[0]]), 0.0),
            ]
            if kind == "arc":
                planes.append((-em, -rh))
            elif kind == "tooth+":
                planes += [(-n0, -w), (-na, -w)]
            elif kind == "tooth-":
                planes += [(n0, -w), (na, -w)]
            if em @ d > 0.0:  # the channel's half: stay outside its walls and lead-in
                planes += [(-na, -w), *cuts_p] if em @ na > 0.0 else [(na, -w), *cuts_m]
            poly = jp.clip_all(rect, planes)
            if len(poly) >= 3 and jp.area(poly) > 1e-9:
                polys.append(poly)
        return polys

    def inserted_pieces(self) -> list[ConvexPiece]:
        """I as convex pieces in I's frame: two arms and the pieces around hole and channel."""
        hw, h, yc = 0.5 * self.width_m, 0.5 * self.height_m, self.inserted_offset_m
        y0, half_len = self.profile_half_length_m, 0.5 * self.inserted_length_m
        pieces: list[ConvexPiece] = []
        for k, poly in enumerate(self.inserted_profile()):
            verts = jp.extrude(poly + np.array([yc, 0.0]), 0, -hw, hw)
            pieces.append(ConvexHull(verts, name=f"inserted_fan{k:02d}"))
        for side, name in ((1.0, "arm_pos"), (-1.0, "arm_neg")):
            lo, hi = sorted((yc + side * y0, side * half_len))
            pieces.append(
                Box(
                    np.array([hw, 0.5 * (hi - lo), h]),
                    Pose((0.0, 0.5 * (hi + lo), 0.0)),
                    name=f"inserted_{name}",
                )
            )
        return pieces

    # --- path -------------------------------------------------------------------
    def key_poses(self) -> dict[JointPhase, Pose]:
        """``T_joint_inserted`` at the start of each phase (FINAL: the final pose)."""
        v, a0 = self.approach_direction, self.lock_angle_rad
        s_entry = self.entry_distance_m
        return {
            JointPhase.APPROACH: self.T_joint_inserted(
                a0, -(s_entry + self.approach_distance_m) * v
            ),
            JointPhase.ALIGNMENT: self.T_joint_inserted(a0, -s_entry * v),
            JointPhase.INTERLOCKING: self.T_joint_inserted(a0, np.zeros(3)),
            JointPhase.FINAL: self.T_joint_inserted_final,
        }

    def insertion_path(
        self,
        n: int = 200,
        phase_fractions: tuple[float, float, float, float] = (0.3, 0.3, 0.3, 0.1),
    ) -> InsertionPath:
        """The ideal insertion path ``T_joint_inserted(u)``, u in [0, 1] (paper Fig. 8).

        Approach (straight, tilted by ``lock_angle_rad``) to the lead-in entry; alignment
        (straight along the channel) until the hole is centred on the neck; interlocking
        (rotation by ``-lock_angle_rad`` about J's x axis through the neck axis); final
        (rest). Each moving phase follows a quintic minimum-jerk profile, so the path
        stops at every phase boundary.

        Args:
            n: number of samples (>= 8).
            phase_fractions: share of ``u`` for the four phases (positive, summing to 1).

        Returns:
            The sampled path; ``path.u`` uniform on [0, 1].
        """
        fr = np.asarray(phase_fractions, dtype=np.float64)
        if not isinstance(n, int) or n < 8:
            raise DesignError(f"insertion_path: n must be an integer >= 8, got {n!r}")
        if fr.shape != (4,) or np.any(fr <= 0) or abs(fr.sum() - 1.0) > 1e-9:
            raise DesignError(
                f"insertion_path: phase_fractions must be 4 positive values summing to 1, got {fr}"
            )
        v, a0 = self.approach_direction, self.lock_angle_rad
        s_entry, s_start = self.entry_distance_m, self.entry_distance_m + self.approach_distance_m
        breaks = np.concatenate([[0.0], np.cumsum(fr)])
        breaks[-1] = 1.0
        u = np.linspace(0.0, 1.0, n)
        pos = np.zeros((n, 3))
        quat = np.zeros((n, 4))
        phase = np.zeros(n, dtype=np.int64)
        for i, ui in enumerate(u):
            k = int(np.clip(np.searchsorted(breaks, ui, side="right") - 1, 0, 3))
            tau = float(smoothstep5((ui - breaks[k]) / (breaks[k + 1] - breaks[k])))
            if k == 0:
                T = self.T_joint_inserted(a0, -(s_start + (s_entry - s_start) * tau) * v)
            elif k == 1:
                T = self.T_joint_inserted(a0, -(s_entry * (1.0 - tau)) * v)
            elif k == 2:
                T = self.T_joint_inserted(a0 * (1.0 - tau), np.zeros(3))
            else:
                T = self.T_joint_inserted_final
            pos[i], quat[i], phase[i] = T.position, T.quat_wxyz, k
        return InsertionPath(u, pos, quat, phase)

    # --- fabrication ------------------------------------------------------------
    def notch_features(self) -> list[dict[str, Any]]:
        """The milled features, one dict per feature, for a fabrication table (SI units)."""
        return [
            {
                "stud": "receiving",
                "feature": "neck",
                "position_m": self.receiving_offset_m,
                "axis": "x",
                "length_m": 2.0 * self._shoulder_x,
                "radius_m": self.neck_r,
                "width_across_flats_m": self.neck_a,
                "flats_inclination_rad": self.approach_angle_rad,
                "depth_from_top_m": 0.5 * self.height_m - self.neck_r,
                "depth_from_bottom_m": 0.5 * self.height_m - self.neck_r,
            },
            {
                "stud": "receiving",
                "feature": "shoulder lead-in",
                "position_m": self.receiving_offset_m,
                "shape": self.lead_in,
                "size_m": self.lead_in_m,
            },
            {
                "stud": "inserted",
                "feature": "hole",
                "position_m": self.inserted_offset_m,
                "axis": "x",
                "radius_m": self.hole_radius_m,
                "centre_height_m": 0.0,
            },
            {
                "stud": "inserted",
                "feature": "channel",
                "position_m": self.inserted_offset_m,
                "width_m": 2.0 * self.channel_half_width_m,
                "inclination_from_vertical_rad": self.lock_angle_rad - self.approach_angle_rad,
                "mouth_lead_in": self.lead_in,
                "mouth_lead_in_m": self.lead_in_m,
            },
        ]

    def receiving_solid(self) -> Any:
        """R as a watertight ``manifold3d.Manifold`` in R's frame (union of its pieces)."""
        return pieces_to_manifold(self.receiving_pieces())

    def inserted_solid(self) -> Any:
        """I as a watertight ``manifold3d.Manifold`` in I's frame (union of its pieces)."""
        return pieces_to_manifold(self.inserted_pieces())

    def to_trimesh(self, which: Literal["receiving", "inserted"], T: Pose | None = None) -> Any:
        """One stud's solid as a ``trimesh.Trimesh`` (for STL export), moved by ``T``."""
        if which == "receiving":
            solid = self.receiving_solid()
        elif which == "inserted":
            solid = self.inserted_solid()
        else:
            raise DesignError(f"to_trimesh: which must be 'receiving' or 'inserted', got {which!r}")
        return manifold_to_trimesh(solid, T)
