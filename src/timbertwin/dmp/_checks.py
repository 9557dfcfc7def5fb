"""Input validation shared by the DMP classes (one check per public entry point)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from timbertwin.errors import ConfigurationError, DemonstrationError
from timbertwin.spatial import FloatArray, check_quat_wxyz, quat_make_continuous


def positive(value: float, name: str) -> float:
    """``value`` as a float, refused unless finite and > 0."""
    v = float(value)
    if not math.isfinite(v) or v <= 0.0:
        raise ConfigurationError(f"{name} must be a finite number > 0, got {value!r}")
    return v


def non_negative(value: float, name: str) -> float:
    """``value`` as a float, refused unless finite and >= 0."""
    v = float(value)
    if not math.isfinite(v) or v < 0.0:
        raise ConfigurationError(f"{name} must be a finite number >= 0, got {value!r}")
    return v


def n_basis(value: int) -> int:
    """Number of basis functions per dimension: an int >= 2."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or int(value) < 2:
        raise ConfigurationError(f"n_basis must be an integer >= 2, got {value!r}")
    return int(value)


def demo_time(t: ArrayLike) -> FloatArray:
    """Demonstration time vector [s], shape (T,), finite, strictly increasing, T >= 3."""
    a = np.asarray(t, dtype=np.float64)
    if a.ndim != 1:
        raise DemonstrationError(f"t must have shape (T,), got shape {a.shape}")
    if a.shape[0] < 3:
        raise DemonstrationError(f"a demonstration needs at least 3 samples, got {a.shape[0]}")
    if not np.all(np.isfinite(a)):
        raise DemonstrationError("t contains non-finite values")
    if np.any(np.diff(a) <= 0.0):
        i = int(np.argmax(np.diff(a) <= 0.0))
        raise DemonstrationError(
            f"t must be strictly increasing; t[{i + 1}] = {a[i + 1]!r} <= t[{i}] = {a[i]!r}"
        )
    return a


def demo_values(y: ArrayLike, n_samples: int, name: str, width: int | None) -> FloatArray:
    """Demonstrated values, shape (T, n) (or (T, width) when ``width`` is given), finite."""
    a = np.asarray(y, dtype=np.float64)
    if width is None and a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2 or a.shape[0] != n_samples or a.shape[1] < 1:
        want = f"(T, {width})" if width is not None else "(T,) or (T, n)"
        raise DemonstrationError(
            f"{name} must have shape {want} with T = {n_samples} (the length of t), "
            f"got shape {a.shape}"
        )
    if width is not None and a.shape[1] != width:
        raise DemonstrationError(f"{name} must have shape (T, {width}), got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise DemonstrationError(f"{name} contains non-finite values")
    return a


def demo_quaternions(q: ArrayLike, n_samples: int) -> FloatArray:
    """Unit quaternions (T, 4), renormalised, made sign-continuous along time."""
    a = demo_values(q, n_samples, "quat_wxyz", 4)
    try:
        a = check_quat_wxyz(a, name="quat_wxyz")
    except ConfigurationError as e:
        raise DemonstrationError(str(e)) from e
    return quat_make_continuous(a)


def unit_quat(q: ArrayLike, name: str) -> FloatArray:
    """A unit quaternion (4,); renormalised only if its norm is off by more than 1e-15.

    Leaving an already unit quaternion bit-for-bit unchanged makes serialisation
    round trips exact.
    """
    a = np.asarray(q, dtype=np.float64)
    if a.shape != (4,):
        raise ConfigurationError(f"{name} must have shape (4,), got shape {a.shape}")
    a = check_quat_wxyz(a, name=name, normalize=False)
    n = float(np.linalg.norm(a))
    return a / n if abs(n - 1.0) > 1e-15 else a


def vector(x: ArrayLike, n: int, name: str) -> FloatArray:
    """A finite float vector of shape (n,)."""
    a = np.asarray(x, dtype=np.float64)
    if a.shape != (n,):
        raise ConfigurationError(f"{name} must have shape ({n},), got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ConfigurationError(f"{name} must be finite, got {a.tolist()}")
    return a


def n_steps(duration: float, dt: float) -> int:
    """Number of samples ``round(duration / dt) + 1`` of a rollout (t = 0, dt, ..., duration)."""
    return round(duration / dt) + 1
