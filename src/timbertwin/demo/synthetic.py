"""Generated demonstrations for tests, benchmarks and examples (pure numpy).

:func:`minimum_jerk_demo` moves the TCP from a start to a goal pose along a
minimum-jerk profile (Flash & Hogan 1985)
``s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5``, ``tau = (t - t_start) / duration``:

* position ``p(t) = (1 - s) p_start + s p_goal``;
* orientation ``q(t) = exp(r(t) / 2) * q_start`` with the rotation vector
  ``r(t) = s r_total + 4 s (1 - s) k |r_total| w``, where
  ``r_total = 2 log(q_goal * conj(q_start))`` (shortest), ``w`` a unit vector
  perpendicular to ``r_total`` and ``k = tan(axis_tilt) / 4``. The instantaneous
  rotation axis thus starts tilted by ``axis_tilt_deg`` from ``r_total`` and turns
  smoothly onto it, and the path ends exactly at ``q_goal``.

Velocity and acceleration are zero at both ends, like a hand-guided motion that starts
and stops at rest.
"""

from __future__ import annotations

import math

import numpy as np

from timbertwin.demo.demonstration import MIN_SAMPLES, DemoMetadata, Demonstration
from timbertwin.errors import ConfigurationError
from timbertwin.spatial import (
    FloatArray,
    Pose,
    quat_error,
    quat_exp,
    quat_mul,
    quat_wxyz_from_axis_angle,
)

#: Default start: 0.55 m in front of the base, tool pointing down (180 deg about x).
DEFAULT_START = Pose((0.55, -0.25, 0.35), (0.0, 1.0, 0.0, 0.0))
#: Default goal offset from the start [m] when no goal is given.
DEFAULT_OFFSET_M = (0.15, 0.35, -0.20)


def minimum_jerk(tau: FloatArray) -> FloatArray:
    """Minimum-jerk profile ``10 tau^3 - 15 tau^4 + 6 tau^5`` of ``tau`` clipped to [0, 1]."""
    x = np.clip(np.asarray(tau, dtype=np.float64), 0.0, 1.0)
    return np.asarray(x**3 * (10.0 + x * (-15.0 + 6.0 * x)), dtype=np.float64)


def _unit_perpendicular(v: FloatArray, rng: np.random.Generator | None) -> FloatArray:
    n = float(np.linalg.norm(v))
    v_hat = v / n if n > 1e-9 else np.array([0.0, 0.0, 1.0])
    e = np.eye(3)[int(np.argmin(np.abs(v_hat)))] if rng is None else rng.normal(size=3)
    w = np.cross(v_hat, e)
    if np.linalg.norm(w) < 1e-6:  # rng drew a vector parallel to v: fall back
        w = np.cross(v_hat, np.eye(3)[int(np.argmin(np.abs(v_hat)))])
    return np.asarray(w / np.linalg.norm(w), dtype=np.float64)


def minimum_jerk_demo(
    duration_s: float = 2.0,
    n_samples: int = 1000,
    start: Pose | None = None,
    goal: Pose | None = None,
    rotation_deg: float = 120.0,
    rng: np.random.Generator | None = None,
    *,
    axis_tilt_deg: float = 30.0,
    still_start_s: float = 0.0,
    still_end_s: float = 0.0,
    noise_position_m: float = 0.0,
    noise_angle_rad: float = 0.0,
    metadata: DemoMetadata | None = None,
) -> Demonstration:
    """A minimum-jerk demonstration from ``start`` to ``goal`` (see the module docstring).

    Args:
        duration_s: duration [s] of the motion, ``> 0``.
        n_samples: number of samples, uniformly spaced over the whole recording
            (``still_start_s + duration_s + still_end_s``), ``>= 3``.
        start: start pose ``T_world_tcp``; default :data:`DEFAULT_START`.
        goal: goal pose ``T_world_tcp``. Default: the start moved by
            :data:`DEFAULT_OFFSET_M` and rotated by ``rotation_deg`` about the world z
            axis (about a random axis when ``rng`` is given). When ``goal`` is given its
            orientation is the end orientation and ``rotation_deg`` is not used.
        rotation_deg: total rotation [deg] of the default goal.
        rng: randomises the default goal's rotation axis and the axis tilt direction;
            needed for noise. ``None``: deterministic.
        axis_tilt_deg: initial tilt [deg] of the rotation axis, ``0 <= . < 90``.
        still_start_s: time [s] at rest at the start before the motion, ``>= 0``.
        still_end_s: time [s] at rest at the goal after the motion, ``>= 0``.
        noise_position_m: standard deviation [m] of white noise added to positions.
        noise_angle_rad: standard deviation [rad] of white rotation noise per axis.
        metadata: default ``DemoMetadata(source="synthetic-minimum-jerk", robot="none",
            frame="world", extra={parameters})``.

    Returns:
        The demonstration (no joints, no wrench); without noise its first and last
        samples equal ``start`` and ``goal``.

    Raises:
        ConfigurationError: a parameter out of range, or noise without ``rng``.
    """
    for name, value in (("still_start_s", still_start_s), ("still_end_s", still_end_s)):
        if not math.isfinite(value) or value < 0.0:
            raise ConfigurationError(f"{name} must be a finite number >= 0, got {value!r}")
    if not math.isfinite(duration_s) or duration_s <= 0.0:
        raise ConfigurationError(f"duration_s must be a finite number > 0, got {duration_s!r}")
    if not isinstance(n_samples, int | np.integer) or n_samples < MIN_SAMPLES:
        raise ConfigurationError(f"n_samples must be an int >= {MIN_SAMPLES}, got {n_samples!r}")
    if not math.isfinite(rotation_deg):
        raise ConfigurationError(f"rotation_deg must be finite, got {rotation_deg!r}")
    if not math.isfinite(axis_tilt_deg) or not 0.0 <= axis_tilt_deg < 90.0:
        raise ConfigurationError(f"axis_tilt_deg must be in [0, 90), got {axis_tilt_deg!r}")
    for name, value in (
        ("noise_position_m", noise_position_m),
        ("noise_angle_rad", noise_angle_rad),
    ):
        if not math.isfinite(value) or value < 0.0:
            raise ConfigurationError(f"{name} must be a finite number >= 0, got {value!r}")
        if value > 0.0 and rng is None:
            raise ConfigurationError(f"{name} > 0 needs an rng (numpy.random.Generator)")
    for name, pose in (("start", start), ("goal", goal)):
        if pose is not None and not isinstance(pose, Pose):
            raise ConfigurationError(f"{name} must be a Pose or None, got {type(pose).__name__}")

    p_start = DEFAULT_START if start is None else start
    requested_deg = None
    if goal is None:
        requested_deg = float(rotation_deg)
        axis = np.array([0.0, 0.0, 1.0]) if rng is None else rng.normal(size=3)
        q_rot = quat_wxyz_from_axis_angle(axis, math.radians(rotation_deg))
        goal = Pose(
            p_start.position + np.asarray(DEFAULT_OFFSET_M),
            quat_mul(q_rot, p_start.quat_wxyz),
        )

    total = still_start_s + duration_s + still_end_s
    t = np.linspace(0.0, total, int(n_samples))
    s = minimum_jerk((t - still_start_s) / duration_s)[:, None]
    position = (1.0 - s) * p_start.position + s * goal.position

    r_total = quat_error(goal.quat_wxyz, p_start.quat_wxyz)
    k = math.tan(math.radians(axis_tilt_deg)) / 4.0
    w = _unit_perpendicular(r_total, rng)
    r = s * r_total + 4.0 * s * (1.0 - s) * k * float(np.linalg.norm(r_total)) * w
    quat = quat_mul(quat_exp(0.5 * r), p_start.quat_wxyz)
    at_start = s[:, 0] == 0.0
    at_goal = s[:, 0] == 1.0
    quat[at_start] = p_start.quat_wxyz
    q_goal = goal.quat_wxyz
    if np.any(at_goal) and float(quat[at_goal][0] @ q_goal) < 0.0:
        q_goal = -q_goal
    quat[at_goal] = q_goal

    if rng is not None and noise_position_m > 0.0:
        position = position + rng.normal(scale=noise_position_m, size=position.shape)
    if rng is not None and noise_angle_rad > 0.0:
        noise = rng.normal(scale=noise_angle_rad, size=(t.shape[0], 3))
        quat = quat_mul(quat_exp(0.5 * noise), quat)

    if metadata is None:
        metadata = DemoMetadata(
            source="synthetic-minimum-jerk",
            robot="none",
            frame="world",
            extra={
                "duration_s": float(duration_s),
                "rotation_deg": requested_deg
                if requested_deg is not None
                else math.degrees(float(np.linalg.norm(r_total))),
                "axis_tilt_deg": float(axis_tilt_deg),
                "still_start_s": float(still_start_s),
                "still_end_s": float(still_end_s),
                "noise_position_m": float(noise_position_m),
                "noise_angle_rad": float(noise_angle_rad),
            },
        )
    return Demonstration(t=t, position=position, quat_wxyz=quat, metadata=metadata)
