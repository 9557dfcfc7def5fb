"""Each crossing as a placed joint: its frame, its roles and its kind.

A crossing of studs R (receiving, placed earlier) and I (inserted, placed later)
becomes one of two cross-lap joints:

* ``"interlocking"`` — the :class:`~timbertwin.design.joint.CrossLapJoint`: R is
  milled to a neck, I has a hole and an inclined channel; I enters tilted, slides
  down the channel and locks by a rotation about R's axis (the demonstrated skill).
  The joint is defined for studs at right angles, so only crossings within
  ``max_skew_rad`` of 90° can interlock.
* ``"layered"`` — a half-lap at any angle (a slot from the top of R and from the
  bottom of I, ``layered_clearance_m`` of play on each side), fixed by a screw, as
  in the layered assembly of Naboni et al. (2021). A stud that interlocks into one
  stud and drops into others at the same time needs these at its other crossings,
  because the locking rotation is about one receiving stud's axis only.

Joint frame J (as in :mod:`timbertwin.design.joint`): origin at the crossing centre
(mid-height of the slab), z normal to the slab, x along R; for an interlocking joint
the sign of x is chosen so that y points from the crossing into I's longer part,
which the locking rotation lifts during the approach.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from timbertwin.design.joint import CrossLapJoint
from timbertwin.design.reciprocal import Crossing, ReciprocalStructure, Stud
from timbertwin.errors import DesignError
from timbertwin.spatial import Pose

JointKind = Literal["interlocking", "layered"]


@dataclass(frozen=True, eq=False)
class JointPlacement:
    """A crossing as a joint in the structure.

    Attributes:
        crossing: index of the :class:`~timbertwin.design.reciprocal.Crossing`.
        kind: ``"interlocking"`` or ``"layered"``.
        receiving: the stud placed first (R).
        inserted: the stud inserted into it (I).
        T_truss_joint: the joint frame J in the truss frame.
        angle_rad: crossing angle in (0, π/2].
    """

    crossing: int
    kind: JointKind
    receiving: int
    inserted: int
    T_truss_joint: Pose
    angle_rad: float

    @property
    def name(self) -> str:
        """``"J03"``, the crossing's id."""
        return f"J{self.crossing:02d}"


def local_joint(joint: CrossLapJoint) -> CrossLapJoint:
    """The joint on short studs centred at the crossing: its pieces cover only the
    notched stretch of each stud, to be placed along the structure's long studs."""
    half_r = 0.5 * joint.width_m + joint.clearance_m + joint.lead_in_m + 0.0102
    half_i = joint.profile_half_length_m + joint.lead_in_m + 0.0102
    return replace(
        joint,
        receiving_length_m=2.0 * half_r,
        inserted_length_m=2.0 * half_i,
        receiving_offset_m=0.0,
        inserted_offset_m=0.0,
    )


def joint_frame(
    structure: ReciprocalStructure, crossing: Crossing, receiving: int, inserted: int
) -> Pose:
    """J in the truss frame: x along R, z up, y towards the longer part of I."""
    R: Stud = structure.studs[receiving]
    I: Stud = structure.studs[inserted]
    if {receiving, inserted} != set(crossing.studs):
        raise DesignError(
            f"joint {crossing.name} joins studs {crossing.studs}, not {receiving} and {inserted}"
        )
    along_i = crossing.along_m[crossing.studs.index(inserted)]
    long_dir = I.direction if along_i < 0.5 * I.length_m else -I.direction
    x = R.direction
    y = np.array([-x[1], x[0]])
    if float(y @ long_dir) < 0:
        x, y = -x, -y
    origin = [*crossing.point_m, 0.5 * structure.height_m]
    return Pose.from_frame(origin, [x[0], x[1], 0.0], [y[0], y[1], 0.0])


def skew_rad(angle_rad: float) -> float:
    """Deviation of a crossing angle from 90° [rad]."""
    return abs(0.5 * math.pi - angle_rad)


def place_joint(
    structure: ReciprocalStructure,
    crossing: Crossing,
    receiving: int,
    kind: JointKind,
) -> JointPlacement:
    """The placed joint of a crossing, given which stud receives and the joint kind."""
    a, b = crossing.studs
    if receiving not in (a, b):
        raise DesignError(f"stud {receiving} is not part of joint {crossing.name}")
    inserted = b if receiving == a else a
    return JointPlacement(
        crossing=crossing.index,
        kind=kind,
        receiving=receiving,
        inserted=inserted,
        T_truss_joint=joint_frame(structure, crossing, receiving, inserted),
        angle_rad=crossing.angle_rad,
    )
