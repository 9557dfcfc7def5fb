"""Localizing a released stud: the cell's vision check after the gripper opens.

The paper's cell localizes the trusses by vision. Here that measurement closes the one
blind spot the probe verdict has (docs/twin.md, "What the verdict cannot see"): a stud
that is held seated and locked, passes the probe, and then turns on the release, when
the gripper no longer holds the turn. Only a measurement after the release sees it.

A measurement is each stud's world pose with independent noise, ``noise_position_m``
per axis and ``noise_angle_rad`` per axis of a small rotation (1 σ; 0.3 mm / 0.1° by
default, the figure the whole-truss issue states for vision localization). The released
stud's pose relative to its receiving stud, both measured, is compared in the joint
frame with the *design* joint's seated limits (:class:`SeatedLimits`, the ground truth's
definition with the drawn clearance), narrowed by ``guard_sigmas`` standard deviations
of the relative measurement: the twin rejects when unsure. Only the turn and the tilt
are judged: the relative position's noise (0.42 mm at 1 σ) is of the order of the
joint's play (0.3-0.7 mm), so a guard band would leave nothing; the seat's position is
judged by the TCP's pose and the extraction probe before the release.

Nothing here is tuned: the noise is the stated sensor, the guard is three standard
deviations, the limits are the ground truth's (docs/twin.md, "Tuning protocol").
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from timbertwin.design.joint import CrossLapJoint
from timbertwin.errors import ConfigurationError
from timbertwin.spatial import Pose, quat_error, quat_wxyz_from_rotvec

#: *Seated* (docs/twin.md, "Ground truth"), fixed before any constant of the twin was
#: tuned: the hole centre within ``c + SEATED_MARGIN_M`` of its design position on each
#: axis of the joint frame; the tilt within ``2c / w + atan(lead_in / 2 / lever)``; the
#: interlocking turn within ``SEATED_TURN_SHARE`` of the lock angle. See
#: :class:`SeatedLimits`.
SEATED_MARGIN_M = 0.5e-3
SEATED_TURN_SHARE = 0.1


@dataclass(frozen=True)
class SeatedLimits:
    """The tolerances of *seated* for one joint (see ``SEATED_MARGIN_M``).

    The hole is ``c`` wider than the neck and the shoulders are ``c`` from I's sides, so
    the hole centre may lie ``c`` off, plus 0.5 mm, the paper's CNC tolerance with which
    the next joint's parts are made; I's axis may tilt by the play ``2c / w`` (the hole
    is ``w`` long) plus the tilt that moves I's far end (``lever`` from the crossing, where
    the next joint or a support is) by half the lead-in that guides the next joint in;
    the turn must be complete within 10 % of the lock angle (the round hole itself does
    not hold the turn: in the structure the supports and the screw do).

    Attributes:
        offset_m: largest distance of I's hole centre from the design's, per axis of J [m].
        tilt_rad: largest tilt of I's axes about J's y and z [rad].
        turn_rad: largest error of the interlocking turn, about J's x (the neck) [rad].
    """

    offset_m: float
    tilt_rad: float
    turn_rad: float

    @classmethod
    def for_joint(cls, joint: CrossLapJoint) -> SeatedLimits:
        c = joint.clearance_m
        lever = 0.5 * joint.inserted_length_m + abs(joint.inserted_offset_m)
        return cls(
            offset_m=c + SEATED_MARGIN_M,
            tilt_rad=2.0 * c / joint.width_m + math.atan(0.5 * joint.lead_in_m / lever),
            turn_rad=SEATED_TURN_SHARE * joint.lock_angle_rad,
        )

    def to_dict(self) -> dict[str, float]:
        return {
            "offset_mm": self.offset_m * 1e3,
            "tilt_deg": math.degrees(self.tilt_rad),
            "turn_deg": math.degrees(self.turn_rad),
        }


def relative_deviation(T_r_i: Pose, joint: CrossLapJoint) -> dict[str, float]:
    """I's deviation from its design pose, given I's pose in R's frame, in the joint frame.

    ``dx_mm, dy_mm, dz_mm``: the hole centre's offset from the design's (x along R's
    neck axis); ``radial_mm``: its distance from the neck axis; ``turn_deg``: the rotation
    about the neck axis (the interlocking turn's error), ``tilt_y_deg``, ``tilt_z_deg``:
    about J's y and z; ``position_error_mm``, ``angle_error_deg``: the whole relative
    pose's distance from the design (I's origin).
    """
    T_j_i = joint.T_joint_receiving @ T_r_i
    hole = (T_j_i @ Pose((0.0, joint.inserted_offset_m, 0.0))).position
    rot = quat_error(T_j_i.quat_wxyz, joint.T_joint_inserted_final.quat_wxyz)
    d_m, d_rad = T_r_i.distance(joint.T_joint_receiving.inverse() @ joint.T_joint_inserted_final)
    return {
        "dx_mm": float(hole[0] * 1e3),
        "dy_mm": float(hole[1] * 1e3),
        "dz_mm": float(hole[2] * 1e3),
        "radial_mm": float(np.hypot(hole[1], hole[2]) * 1e3),
        "turn_deg": float(math.degrees(rot[0])),
        "tilt_y_deg": float(math.degrees(rot[1])),
        "tilt_z_deg": float(math.degrees(rot[2])),
        "position_error_mm": float(d_m * 1e3),
        "angle_error_deg": float(math.degrees(d_rad)),
    }


def is_seated(dev: dict[str, float], limits: SeatedLimits) -> bool:
    """*Seated* from :func:`relative_deviation` and the joint's :class:`SeatedLimits`."""
    off = limits.offset_m * 1e3
    return (
        max(abs(dev["dx_mm"]), abs(dev["dy_mm"]), abs(dev["dz_mm"])) <= off
        and math.hypot(dev["tilt_y_deg"], dev["tilt_z_deg"]) <= math.degrees(limits.tilt_rad)
        and abs(dev["turn_deg"]) <= math.degrees(limits.turn_rad)
    )


@dataclass(frozen=True, kw_only=True)
class LocalizationConfig:
    """The vision localization of released studs, and how its verdict guards its noise.

    Attributes:
        noise_position_m: 1 σ of a stud's measured position, per world axis [m].
        noise_angle_rad: 1 σ of a stud's measured orientation, per axis of a small
            rotation [rad].
        guard_sigmas: the verdict's limits are the seated limits narrowed by this many
            standard deviations of the relative measurement (two studs measured).
    """

    noise_position_m: float = 0.3e-3
    noise_angle_rad: float = math.radians(0.1)
    guard_sigmas: float = 3.0

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ConfigurationError(f"LocalizationConfig.{name} must be >= 0, got {v}")

    @property
    def relative_angle_sigma_rad(self) -> float:
        """1 σ of the relative orientation of two measured studs, per axis [rad]."""
        return math.sqrt(2.0) * self.noise_angle_rad

    def to_dict(self) -> dict[str, float]:
        return {k: float(getattr(self, k)) for k in self.__dataclass_fields__}


def measure_pose(T_world_stud: Pose, config: LocalizationConfig, rng: np.random.Generator) -> Pose:
    """One simulated vision measurement of a stud's world pose (the stated noise)."""
    dp = rng.normal(0.0, config.noise_position_m, 3)
    dr = rng.normal(0.0, config.noise_angle_rad, 3)
    return Pose(T_world_stud.position + dp, quat_wxyz_from_rotvec(dr)) @ Pose(
        (0.0, 0.0, 0.0), T_world_stud.quat_wxyz
    )


@dataclass(frozen=True)
class LocalizationCheck:
    """The verdict of one localization: is the released stud still seated, as measured."""

    ok: bool
    deviation: dict[str, float]  # measured, relative_deviation
    limits: dict[str, float]  # the narrowed limits the check used (turn_deg, tilt_deg)
    reasons: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return {
            "ok": self.ok,
            "deviation": dict(self.deviation),
            "limits": dict(self.limits),
            "reasons": list(self.reasons),
        }


def check_localized(
    T_world_receiving: Pose,
    T_world_inserted: Pose,
    design_joint: CrossLapJoint,
    config: LocalizationConfig,
) -> LocalizationCheck:
    """Judge two *measured* stud poses against the design joint's seated turn and tilt.

    The limits are :class:`SeatedLimits` of ``design_joint`` (the drawn clearance: the
    twin does not know this pair's) minus ``guard_sigmas`` times the relative
    measurement's angle σ.
    """
    dev = relative_deviation(T_world_receiving.inverse() @ T_world_inserted, design_joint)
    lim = SeatedLimits.for_joint(design_joint)
    guard = math.degrees(config.guard_sigmas * config.relative_angle_sigma_rad)
    turn_lim = math.degrees(lim.turn_rad) - guard
    tilt_lim = math.degrees(lim.tilt_rad) - guard
    reasons = []
    if abs(dev["turn_deg"]) > turn_lim:
        reasons.append(
            f"the released stud turned: measured turn {dev['turn_deg']:+.2f}° beyond "
            f"{turn_lim:.2f}°"
        )
    tilt = math.hypot(dev["tilt_y_deg"], dev["tilt_z_deg"])
    if tilt > tilt_lim:
        reasons.append(f"the released stud tilted: measured {tilt:.2f}° beyond {tilt_lim:.2f}°")
    return LocalizationCheck(
        ok=not reasons,
        deviation=dev,
        limits={"turn_deg": turn_lim, "tilt_deg": tilt_lim},
        reasons=tuple(reasons),
    )
