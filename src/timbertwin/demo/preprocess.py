"""Preprocessing of a demonstration before the DMP is learned from it.

Three pure functions, each returning a new :class:`~timbertwin.demo.Demonstration`
with the same metadata (also reachable as its methods ``resampled``, ``filtered``,
``trimmed``):

* :func:`resample` — onto a uniform time grid: positions (and joints) linearly or by
  a cubic spline, quaternions by slerp between the bracketing samples, the wrench
  linearly;
* :func:`lowpass` — zero-phase Butterworth (``scipy.signal.sosfiltfilt``); the
  orientation is filtered as rotation vectors in the tangent space at a reference
  orientation (the normalised chordal mean) and mapped back, so it stays unit;
* :func:`trim` — removes the still start and end (operator holding the robot before
  pressing "record", or after the insertion).

Angular velocities follow section 5.2 of the paper,
``omega_i = 2 log(q_{i+1} * conj(q_i)) / dt_i`` (world frame, rad/s).

Bad parameters (rates, cut-offs, thresholds) raise
:class:`~timbertwin.errors.ConfigurationError`; a demonstration that cannot be
processed (too short, not uniformly sampled, never moves) raises
:class:`~timbertwin.errors.DemonstrationError`.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Literal

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.signal import butter, sosfiltfilt

from timbertwin.demo.demonstration import MIN_SAMPLES, Demonstration
from timbertwin.errors import ConfigurationError, DemonstrationError
from timbertwin.spatial import (
    FloatArray,
    quat_conj,
    quat_error,
    quat_exp,
    quat_log,
    quat_mul,
    quat_normalize,
    quat_slerp,
)

#: Largest rotation [rad] of any sample away from the reference orientation for which
#: :func:`lowpass` accepts to filter in a single tangent space (270 degrees).
MAX_TANGENT_ANGLE_RAD = 1.5 * math.pi


def _positive(name: str, value: float) -> float:
    v = float(value)
    if not math.isfinite(v) or v <= 0.0:
        raise ConfigurationError(f"{name} must be a finite number > 0, got {value!r}")
    return v


def interval_speeds(demo: Demonstration) -> tuple[FloatArray, FloatArray]:
    """Linear and angular speed over each sampling interval.

    Args:
        demo: the demonstration (``T`` samples).

    Returns:
        ``(speed_m_s, angular_speed_rad_s)``, each ``(T - 1,)``: ``|p_{i+1} - p_i| / dt_i``
        [m/s] and ``|2 log(q_{i+1} * conj(q_i))| / dt_i`` [rad/s].
    """
    dt = np.diff(demo.t)
    speed = np.linalg.norm(np.diff(demo.position, axis=0), axis=1) / dt
    omega = quat_error(demo.quat_wxyz[1:], demo.quat_wxyz[:-1])
    return speed, np.linalg.norm(omega, axis=1) / dt


def _time_grid(demo: Demonstration, rate_hz: float, keep_end: bool) -> FloatArray:
    t0, t1 = float(demo.t[0]), float(demo.t[-1])
    if keep_end:
        n = round(demo.duration_s * rate_hz) + 1
    else:
        n = math.floor(demo.duration_s * rate_hz * (1.0 + 1e-12)) + 1
    if n < MIN_SAMPLES:
        raise DemonstrationError(
            f"resampling {demo.duration_s:.6g} s at {rate_hz:g} Hz gives {n} samples; "
            f"at least {MIN_SAMPLES} are needed (raise rate_hz)"
        )
    if keep_end:
        grid = np.linspace(t0, t1, n)
        grid[-1] = t1
        return grid
    grid = t0 + np.arange(n) / rate_hz
    return np.asarray(np.minimum(grid, t1), dtype=np.float64)


def _slerp_at(t: FloatArray, q: FloatArray, t_new: FloatArray) -> FloatArray:
    idx = np.clip(np.searchsorted(t, t_new, side="right") - 1, 0, t.shape[0] - 2)
    u = (t_new - t[idx]) / (t[idx + 1] - t[idx])
    out = quat_slerp(q[idx], q[idx + 1], u)
    # Keep original samples exactly where the new grid hits them.
    lo = t_new == t[idx]
    hi = t_new == t[idx + 1]
    out[lo] = q[idx[lo]]
    out[hi] = q[idx[hi] + 1]
    return out


def _interp(
    t: FloatArray, y: FloatArray, t_new: FloatArray, method: Literal["linear", "cubic"]
) -> FloatArray:
    if method == "cubic":
        return np.asarray(CubicSpline(t, y, axis=0)(t_new), dtype=np.float64)
    return np.stack([np.interp(t_new, t, y[:, k]) for k in range(y.shape[1])], axis=1)


def resample(
    demo: Demonstration,
    rate_hz: float = 500.0,
    *,
    method: Literal["linear", "cubic"] = "linear",
    keep_end: bool = True,
) -> Demonstration:
    """Resample onto a uniform time grid.

    Args:
        demo: the demonstration.
        rate_hz: sampling rate [Hz] of the new grid.
        method: ``"linear"`` or ``"cubic"`` (not-a-knot spline) for positions and
            joints. Quaternions always use slerp between the bracketing samples and
            the wrench is always linear (a spline would overshoot on sensor noise).
        keep_end: ``True`` (default): ``round(duration * rate_hz) + 1`` samples
            spaced evenly from ``t[0]`` to exactly ``t[-1]``, so start and goal are
            kept (the step is within ``1 / (2 n)`` relative of ``1 / rate_hz``);
            ``False``: the step is exactly ``1 / rate_hz`` and the grid stops at the
            last multiple before ``t[-1]``.

    Returns:
        The resampled demonstration, same metadata.

    Raises:
        ConfigurationError: ``rate_hz`` not positive, unknown ``method``.
        DemonstrationError: the new grid would have fewer than 3 samples.
    """
    rate = _positive("rate_hz", rate_hz)
    if method not in ("linear", "cubic"):
        raise ConfigurationError(f"method must be 'linear' or 'cubic', got {method!r}")
    t_new = _time_grid(demo, rate, keep_end)
    t = demo.t
    return replace(
        demo,
        t=t_new,
        position=_interp(t, demo.position, t_new, method),
        quat_wxyz=_slerp_at(t, demo.quat_wxyz, t_new),
        joints=None if demo.joints is None else _interp(t, demo.joints, t_new, method),
        wrench=None if demo.wrench is None else _interp(t, demo.wrench, t_new, "linear"),
    )


def _reference_quat(q: FloatArray) -> FloatArray:
    mean = q.mean(axis=0)
    if np.linalg.norm(mean) < 0.1:
        return np.array(q[q.shape[0] // 2], dtype=np.float64)
    return quat_normalize(mean)


def lowpass(demo: Demonstration, cutoff_hz: float, *, order: int = 2) -> Demonstration:
    """Zero-phase Butterworth low-pass of every channel.

    The filter is ``scipy.signal.butter(order, cutoff_hz, fs=1/dt)`` applied forwards
    and backwards (``sosfiltfilt``, so the effective order is ``2 * order`` and there
    is no phase lag), with odd padding of ``3 / cutoff_hz`` seconds at both ends so
    that straight segments at the ends are kept. Positions, joints and the wrench
    are filtered per component.
    Orientations are mapped to rotation vectors ``r_i = 2 log(q_i * conj(q_ref))``
    around the reference ``q_ref`` (the normalised mean of the continuous
    quaternions), filtered, and mapped back ``q_i = exp(r_i / 2) * q_ref``.

    Args:
        demo: a uniformly sampled demonstration (see :func:`resample`).
        cutoff_hz: -3 dB frequency [Hz], ``0 < cutoff_hz < rate / 2``.
        order: Butterworth order, ``>= 1``.

    Returns:
        The filtered demonstration, same times and metadata.

    Raises:
        ConfigurationError: bad ``cutoff_hz`` or ``order``.
        DemonstrationError: not uniformly sampled, or the orientation strays more
            than :data:`MAX_TANGENT_ANGLE_RAD` from its mean.
    """
    if not isinstance(order, int) or isinstance(order, bool) or order < 1:
        raise ConfigurationError(f"order must be an int >= 1, got {order!r}")
    cutoff = _positive("cutoff_hz", cutoff_hz)
    if not demo.is_uniform():
        dt = np.diff(demo.t)
        raise DemonstrationError(
            "low-pass filtering needs a uniform time step; steps range from "
            f"{dt.min():.6g} s to {dt.max():.6g} s: call resampled() first"
        )
    fs = 1.0 / float(np.mean(np.diff(demo.t)))
    if cutoff >= 0.5 * fs:
        raise ConfigurationError(
            f"cutoff_hz must be below the Nyquist frequency {0.5 * fs:.6g} Hz "
            f"(sampling at {fs:.6g} Hz), got {cutoff:g}"
        )
    sos = butter(order, cutoff, btype="low", fs=fs, output="sos")
    # Odd extension at both ends (a straight continuation of the end slope), long
    # enough (3 / cutoff_hz, about 20 filter time constants) for the start-up
    # transient to die out before the data begin; shortened for short demonstrations.
    padlen = min(max(3 * (2 * len(sos) + 1), math.ceil(3.0 * fs / cutoff)), demo.n_samples - 1)

    def filt(y: FloatArray) -> FloatArray:
        return np.asarray(sosfiltfilt(sos, y, axis=0, padlen=padlen), dtype=np.float64)

    q_ref = _reference_quat(demo.quat_wxyz)
    r = 2.0 * quat_log(quat_mul(demo.quat_wxyz, quat_conj(q_ref)))
    worst = float(np.max(np.linalg.norm(r, axis=1)))
    if worst > MAX_TANGENT_ANGLE_RAD:
        raise DemonstrationError(
            f"the orientation moves {math.degrees(worst):.1f} deg away from its mean; "
            f"filtering in one tangent space allows at most "
            f"{math.degrees(MAX_TANGENT_ANGLE_RAD):.0f} deg: split the demonstration"
        )
    quat = quat_normalize(quat_mul(quat_exp(0.5 * filt(r)), q_ref))
    return replace(
        demo,
        position=filt(demo.position),
        quat_wxyz=quat,
        joints=None if demo.joints is None else filt(demo.joints),
        wrench=None if demo.wrench is None else filt(demo.wrench),
    )


def trim(
    demo: Demonstration,
    speed_threshold_m_s: float = 0.005,
    angular_threshold_rad_s: float = 0.02,
    *,
    margin_s: float = 0.0,
) -> Demonstration:
    """Remove the still start and end.

    An interval ``[t_i, t_{i+1}]`` *moves* when its linear speed exceeds
    ``speed_threshold_m_s`` or its angular speed exceeds ``angular_threshold_rad_s``
    (:func:`interval_speeds`). The result keeps the samples from the start of the
    first moving interval to the end of the last one (so it starts and ends at the
    last and first still sample), plus ``margin_s`` of the still parts on each side.
    Times are not shifted. Sensor noise can make still intervals look moving: filter
    first (:func:`lowpass`).

    Args:
        demo: the demonstration.
        speed_threshold_m_s: linear speed [m/s] above which the TCP moves, ``> 0``.
        angular_threshold_rad_s: angular speed [rad/s] above which it moves, ``> 0``.
        margin_s: still time [s] kept before and after the motion, ``>= 0``.

    Returns:
        The trimmed demonstration (joints and wrench trimmed alike), same metadata.

    Raises:
        ConfigurationError: non-positive thresholds or negative margin.
        DemonstrationError: nothing moves, or fewer than 3 samples would remain.
    """
    v_max = _positive("speed_threshold_m_s", speed_threshold_m_s)
    w_max = _positive("angular_threshold_rad_s", angular_threshold_rad_s)
    margin = float(margin_s)
    if not math.isfinite(margin) or margin < 0.0:
        raise ConfigurationError(f"margin_s must be a finite number >= 0, got {margin_s!r}")
    speed, omega = interval_speeds(demo)
    moving = (speed > v_max) | (omega > w_max)
    if not np.any(moving):
        raise DemonstrationError(
            f"the demonstration never moves: linear speed stays <= {v_max:g} m/s "
            f"(max {speed.max():.3g}) and angular speed <= {w_max:g} rad/s "
            f"(max {omega.max():.3g}); lower the thresholds"
        )
    first = int(np.argmax(moving))
    last = int(moving.shape[0] - 1 - np.argmax(moving[::-1])) + 1
    t = demo.t
    first = int(np.searchsorted(t, t[first] - margin, side="left"))
    last = int(np.searchsorted(t, t[last] + margin, side="right")) - 1
    if last - first + 1 < MIN_SAMPLES:
        raise DemonstrationError(
            f"only {last - first + 1} samples move (t = {t[first]:.6g} s to "
            f"{t[last]:.6g} s); at least {MIN_SAMPLES} are needed"
        )
    keep = slice(first, last + 1)
    return replace(
        demo,
        t=t[keep],
        position=demo.position[keep],
        quat_wxyz=demo.quat_wxyz[keep],
        joints=None if demo.joints is None else demo.joints[keep],
        wrench=None if demo.wrench is None else demo.wrench[keep],
    )
