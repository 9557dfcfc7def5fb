"""Disturbance profiles of randomized campaigns, fixed in code and documented.

The robot knows only the nominal poses; the physics of the simulated cell gets the
disturbed ones. Profile ``paper`` reproduces the error sources that the article
names for its 7 failures in 100 hardware executions (section 6.2: a stud misplaced on
the table, a misaligned grasp, manufacturing imperfections, plus sensor noise):

========================  ==================================================
placement of the          uniform ±1.5 mm in x and y, ±0.5° in yaw (joint frame)
receiving stud
grasp offset              ±1 mm along the stud, ±0.5 mm across, ±0.5° about the
                          vertical (tool z)
clearance                 0.5 mm nominal, ±0.2 mm manufacturing variation per joint
friction (wood on wood)   uniform 0.3 – 0.6
F/T sensor                white noise σ = 1.5 N and 0.05 N·m, plus a bias drift
                          (linear, rate uniform ±0.2 N/s and ±0.005 N·m/s per axis,
                          starting at zero when the sensor is zeroed)
========================  ==================================================

Profile ``stress`` doubles every range (half-widths, σ and drift rates) about the
same centres; ``none`` has no disturbance at all.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from timbertwin.errors import ConfigurationError
from timbertwin.spatial import FloatArray, Pose, quat_wxyz_from_axis_angle


@dataclass(frozen=True, kw_only=True)
class DisturbanceProfile:
    """Ranges of the disturbances (half-widths of uniform distributions unless noted)."""

    name: str
    placement_xy_m: float
    placement_yaw_rad: float
    grasp_along_m: float
    grasp_across_m: float
    grasp_yaw_rad: float
    clearance_nominal_m: float
    clearance_variation_m: float
    friction_centre: float
    friction_half_width: float
    noise_force_n: float  # standard deviation
    noise_torque_nm: float  # standard deviation
    bias_drift_force_n_s: float
    bias_drift_torque_nm_s: float

    def __post_init__(self) -> None:
        for k in self.__dataclass_fields__:
            if k == "name":
                continue
            v = getattr(self, k)
            if not (np.isfinite(v) and v >= 0):
                raise ConfigurationError(f"DisturbanceProfile.{k} must be >= 0, got {v}")
        if self.clearance_variation_m >= self.clearance_nominal_m:
            raise ConfigurationError("clearance variation must stay below the nominal clearance")
        if self.friction_half_width >= self.friction_centre:
            raise ConfigurationError("friction range must stay positive")

    def scaled(self, factor: float, name: str) -> DisturbanceProfile:
        """Every range multiplied by ``factor`` about the same centres."""
        kw = {
            k: getattr(self, k) * factor
            for k in self.__dataclass_fields__
            if k not in ("name", "clearance_nominal_m", "friction_centre")
        }
        return replace(self, name=name, **kw)

    def to_dict(self) -> dict[str, Any]:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}

    def draw(self, rng: np.random.Generator) -> Disturbance:
        """One draw of every disturbance (the order of draws is fixed: reproducible)."""
        u = rng.uniform(-1.0, 1.0, size=8)
        placement = Pose(
            [u[0] * self.placement_xy_m, u[1] * self.placement_xy_m, 0.0],
            quat_wxyz_from_axis_angle([0, 0, 1], u[2] * self.placement_yaw_rad),
        )
        # grasp offset in the inserted stud's frame: along = its y axis (the stud axis),
        # across = x; rotation about the tool's vertical.
        grasp = Pose(
            [u[4] * self.grasp_across_m, u[3] * self.grasp_along_m, 0.0],
            quat_wxyz_from_axis_angle([0, 0, 1], u[5] * self.grasp_yaw_rad),
        )
        clearance = self.clearance_nominal_m + u[6] * self.clearance_variation_m
        friction = self.friction_centre + u[7] * self.friction_half_width
        drift = np.concatenate(
            [
                rng.uniform(-1, 1, 3) * self.bias_drift_force_n_s,
                rng.uniform(-1, 1, 3) * self.bias_drift_torque_nm_s,
            ]
        )
        return Disturbance(
            placement_error=placement,
            grasp_offset=grasp,
            clearance_m=float(clearance),
            friction=float(friction),
            noise_force_n=self.noise_force_n,
            noise_torque_nm=self.noise_torque_nm,
            bias_drift_per_s=drift,
        )


@dataclass(frozen=True, kw_only=True, eq=False)
class Disturbance:
    """One drawn set of disturbances for one execution."""

    placement_error: Pose
    grasp_offset: Pose
    clearance_m: float
    friction: float
    noise_force_n: float
    noise_torque_nm: float
    bias_drift_per_s: FloatArray

    def to_dict(self) -> dict[str, Any]:
        return {
            "placement_error": self.placement_error.to_dict(),
            "grasp_offset": self.grasp_offset.to_dict(),
            "clearance_m": self.clearance_m,
            "friction": self.friction,
            "noise_force_n": self.noise_force_n,
            "noise_torque_nm": self.noise_torque_nm,
            "bias_drift_per_s": [float(v) for v in self.bias_drift_per_s],
        }


PAPER = DisturbanceProfile(
    name="paper",
    placement_xy_m=1.5e-3,
    placement_yaw_rad=float(np.deg2rad(0.5)),
    grasp_along_m=1.0e-3,
    grasp_across_m=0.5e-3,
    grasp_yaw_rad=float(np.deg2rad(0.5)),
    clearance_nominal_m=0.5e-3,
    clearance_variation_m=0.2e-3,
    friction_centre=0.45,
    friction_half_width=0.15,
    noise_force_n=1.5,
    noise_torque_nm=0.05,
    bias_drift_force_n_s=0.2,
    bias_drift_torque_nm_s=0.005,
)

STRESS = PAPER.scaled(2.0, "stress")

NONE = DisturbanceProfile(
    name="none",
    placement_xy_m=0.0,
    placement_yaw_rad=0.0,
    grasp_along_m=0.0,
    grasp_across_m=0.0,
    grasp_yaw_rad=0.0,
    clearance_nominal_m=0.5e-3,
    clearance_variation_m=0.0,
    friction_centre=0.45,
    friction_half_width=0.0,
    noise_force_n=0.0,
    noise_torque_nm=0.0,
    bias_drift_force_n_s=0.0,
    bias_drift_torque_nm_s=0.0,
)

PROFILES: dict[str, DisturbanceProfile] = {p.name: p for p in (PAPER, STRESS, NONE)}


def get_profile(name: str) -> DisturbanceProfile:
    """The named profile (``paper``, ``stress``, ``none``)."""
    try:
        return PROFILES[name]
    except KeyError:
        raise ConfigurationError(
            f"unknown disturbance profile {name!r}; choose one of {sorted(PROFILES)}"
        ) from None
