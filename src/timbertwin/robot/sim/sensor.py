"""The simulated wrist force/torque sensor: bias, noise, low-pass, zeroing, ``wrench_ext``.

MuJoCo's ``force`` / ``torque`` sensors at the ``ft_sensor`` site (the flange) report the
wrench that the arm (parent) exerts on the tool subtree, in the site frame; it includes
the tool's weight and inertia and, through the grasp weld, the grasped stud's weight
and the contact forces on it (verified for mujoco 4.0.1 in ``test_robot_sim_sensor``).

Pipeline at every control tick (500 Hz), ``S`` = MuJoCo reading in the sensor frame:

1. ``m = S + bias + drift * t + n``, ``n ~ N(0, diag(noise^2))`` (white, per sample),
   ``t`` the time since connect (a linear bias drift, as a warming strain gauge);
2. ``y = Butterworth_2(m)`` at ``cutoff_hz`` (bilinear transform, pre-warped);
3. ``z = y - y0`` where ``y0`` is the filtered reading at the last ``zero_ft_sensor``
   (as UR's ``zeroFtSensor``: the tool's weight at that orientation is removed);
4. ``wrench_ext`` (environment on the tool, at the TCP, world frame):
   ``F = -R z_F``, ``M = -R z_M + (p_sensor - p_tcp) x F``. The minus sign: at rest the
   parent's force balances gravity and the external force, so a change of the
   parent's force is minus the external one.

Zeroing removes the payload's weight only at the orientation where it was done; like a
real UR without a payload model, reorienting afterwards leaves a part of the weight in
the reading (zero again after grasping and before each insertion).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from operator import add as _add
from operator import mul as _mul
from operator import sub as _sub

import numpy as np

from timbertwin.errors import ConfigurationError
from timbertwin.spatial import FloatArray


@dataclass(frozen=True)
class SensorSpec:
    """Noise and filter of the simulated wrist F/T sensor.

    Defaults follow the UR10e datasheet (F/T precision 5.0 N / 0.2 N·m, read as two
    standard deviations of the raw 500 Hz samples).

    Attributes:
        noise_force_n: standard deviation of the white noise per force axis [N].
        noise_torque_nm: standard deviation per torque axis [N·m].
        bias_force_n: constant offset in the sensor frame [N], (3,).
        bias_torque_nm: constant offset in the sensor frame [N·m], (3,).
        bias_drift_force_n_s: linear drift of the bias, sensor frame [N/s], (3,).
        bias_drift_torque_nm_s: linear drift of the torque bias [N·m/s], (3,).
        cutoff_hz: -3 dB frequency of the 2nd-order Butterworth low-pass [Hz]; None
            disables the filter.
    """

    noise_force_n: float = 2.5
    noise_torque_nm: float = 0.1
    bias_force_n: tuple[float, float, float] = (0.0, 0.0, 0.0)
    bias_torque_nm: tuple[float, float, float] = (0.0, 0.0, 0.0)
    cutoff_hz: float | None = 20.0
    bias_drift_force_n_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    bias_drift_torque_nm_s: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        for n in ("noise_force_n", "noise_torque_nm"):
            v = float(getattr(self, n))
            if not math.isfinite(v) or v < 0:
                raise ConfigurationError(f"SensorSpec.{n} must be >= 0, got {v}")
        for n in (
            "bias_force_n",
            "bias_torque_nm",
            "bias_drift_force_n_s",
            "bias_drift_torque_nm_s",
        ):
            b = np.asarray(getattr(self, n), dtype=float)
            if b.shape != (3,) or not np.all(np.isfinite(b)):
                raise ConfigurationError(f"SensorSpec.{n} must be 3 finite numbers")
        if self.cutoff_hz is not None and not (0 < float(self.cutoff_hz) < 250):
            raise ConfigurationError(
                f"SensorSpec.cutoff_hz must be in (0, 250) Hz (below Nyquist at 500 Hz) or "
                f"None, got {self.cutoff_hz}"
            )

    @classmethod
    def ideal(cls) -> SensorSpec:
        """No noise, no bias, no filter: the sensor equals MuJoCo's reading."""
        return cls(noise_force_n=0.0, noise_torque_nm=0.0, cutoff_hz=None)


def butterworth2(cutoff_hz: float, dt_s: float) -> tuple[FloatArray, FloatArray]:
    """Coefficients ``(b (3,), a (3,))`` of a 2nd-order low-pass, ``a[0] = 1``.

    Bilinear transform of ``H(s) = w^2 / (s^2 + sqrt(2) w s + w^2)`` with the cutoff
    pre-warped: ``K = tan(pi fc dt)``.
    """
    K = math.tan(math.pi * cutoff_hz * dt_s)
    norm = 1.0 / (1.0 + math.sqrt(2.0) * K + K * K)
    b0 = K * K * norm
    b = np.array([b0, 2.0 * b0, b0])
    a = np.array([1.0, 2.0 * (K * K - 1.0) * norm, (1.0 - math.sqrt(2.0) * K + K * K) * norm])
    return b, a


class LowPass:
    """A 2nd-order Butterworth (direct form II transposed) on (6,) vectors; None = pass.

    The state is kept in Python floats (six values per tap): at 500 Hz a numpy
    operation on a (6,) array costs more than the arithmetic itself.
    """

    def __init__(self, cutoff_hz: float | None, dt_s: float) -> None:
        self._on = cutoff_hz is not None
        self._b, self._a = butterworth2(cutoff_hz, dt_s) if cutoff_hz else (np.ones(3), np.ones(3))
        self._b0, self._b1, self._b2 = self._b.tolist()
        _, self._a1, self._a2 = self._a.tolist()
        self._z1 = [0.0] * 6
        self._z2 = [0.0] * 6
        self._y = [0.0] * 6

    @property
    def y(self) -> FloatArray:
        """The last output (6,) (a new array)."""
        return np.array(self._y)

    @property
    def y_list(self) -> list[float]:
        """The last output as 6 floats (the filter's own list: do not modify)."""
        return self._y

    def reset(self, value: FloatArray) -> None:
        """Start at steady state ``value`` (6,)."""
        x = np.asarray(value, dtype=np.float64).tolist()
        b1, b2, a1, a2 = self._b1, self._b2, self._a1, self._a2
        # steady state of DF-II transposed with input = output = x
        self._z2 = [(b2 - a2) * v for v in x]
        self._z1 = [(b1 - a1) * v + z for v, z in zip(x, self._z2, strict=True)]
        self._y = list(x)

    def update(self, x: FloatArray) -> FloatArray:
        """Filter one sample (6,); returns the output (6,) (also kept in ``self.y``)."""
        return np.array(self.update_list(np.asarray(x, dtype=np.float64).tolist()))

    def update_list(self, x: list[float]) -> list[float]:
        """:meth:`update` on 6 Python floats; returns the filter's output list."""
        if not self._on:
            self._y = list(x)
            return self._y
        b0, b1, b2, a1, a2 = self._b0, self._b1, self._b2, self._a1, self._a2
        y = [b0 * v + z for v, z in zip(x, self._z1, strict=True)]
        self._z1 = [b1 * v - a1 * u + z for v, u, z in zip(x, y, self._z2, strict=True)]
        self._z2 = [b2 * v - a2 * u for v, u in zip(x, y, strict=True)]
        self._y = y
        return y


class FTSensor:
    """State of the simulated sensor (filter, zero offset); see the module docstring."""

    def __init__(self, spec: SensorSpec, dt_s: float, rng: np.random.Generator) -> None:
        self.spec = spec
        self._rng = rng
        self._bias = np.concatenate([spec.bias_force_n, spec.bias_torque_nm]).astype(float)
        self._sigma = np.array([spec.noise_force_n] * 3 + [spec.noise_torque_nm] * 3)
        self._noisy = bool(np.any(self._sigma > 0))
        self._drift = np.concatenate(
            [spec.bias_drift_force_n_s, spec.bias_drift_torque_nm_s]
        ).astype(float)
        self._drifting = bool(np.any(self._drift != 0))
        self._bias_l = self._bias.tolist()
        self._sigma_l = self._sigma.tolist()
        self._drift_l = self._drift.tolist()
        self._dt = dt_s
        self._t = 0.0
        self.filter = LowPass(spec.cutoff_hz, dt_s)
        self._zero_l = [0.0] * 6

    def start(self, raw_sensor_frame: FloatArray) -> None:
        """Initialise the filter at the current raw reading (no transient at connect)."""
        self.filter.reset(raw_sensor_frame + self._bias)

    def update(self, raw_sensor_frame: FloatArray) -> FloatArray:
        """One 500 Hz sample: returns the filtered reading in the sensor frame (6,)."""
        raw = np.asarray(raw_sensor_frame, dtype=np.float64).tolist()
        return np.array(self.update_list(raw))

    def update_list(self, raw: list[float]) -> list[float]:
        """:meth:`update` on 6 Python floats; returns the filter's output list."""
        m = list(map(_add, raw, self._bias_l))
        if self._drifting:
            self._t += self._dt
            t = self._t
            m = [v + d * t for v, d in zip(m, self._drift_l, strict=True)]
        if self._noisy:
            n = self._rng.standard_normal(6).tolist()
            m = list(map(_add, m, map(_mul, self._sigma_l, n)))
        return self.filter.update_list(m)

    @property
    def zero(self) -> FloatArray:
        """The filtered reading at the last :meth:`set_zero` (6,), sensor frame."""
        return np.array(self._zero_l)

    @zero.setter
    def zero(self, value: FloatArray) -> None:
        self._zero_l = np.asarray(value, dtype=np.float64).reshape(6).tolist()

    def set_zero(self) -> None:
        """``zeroFtSensor``: the current filtered reading becomes the zero."""
        self._zero_l = list(self.filter.y_list)

    def reading(self) -> FloatArray:
        """Filtered, zeroed reading in the sensor frame (6,) (parent-on-tool convention)."""
        return np.array(self.reading_list())

    def reading_list(self) -> list[float]:
        """:meth:`reading` as 6 Python floats."""
        return list(map(_sub, self.filter.y_list, self._zero_l))


def wrench_ext_from_sensor(
    reading_sensor_frame: FloatArray,
    R_world_sensor: FloatArray,
    p_world_sensor: FloatArray,
    p_world_tcp: FloatArray,
) -> FloatArray:
    """``wrench_ext`` (6,) [N, N·m] at the TCP in the world frame from a zeroed reading.

    Args:
        reading_sensor_frame: ``[F, M]`` (6,) the parent exerts on the tool, sensor frame.
        R_world_sensor: (3, 3) orientation of the sensor frame.
        p_world_sensor: (3,) [m] sensor origin; p_world_tcp: (3,) [m] TCP.
    """
    F = -(R_world_sensor @ reading_sensor_frame[:3])
    r = p_world_sensor - p_world_tcp
    M = -(R_world_sensor @ reading_sensor_frame[3:])
    M[0] += r[1] * F[2] - r[2] * F[1]
    M[1] += r[2] * F[0] - r[0] * F[2]
    M[2] += r[0] * F[1] - r[1] * F[0]
    return np.concatenate([F, M])
