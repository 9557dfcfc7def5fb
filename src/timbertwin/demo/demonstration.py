"""The demonstration value: eq. 1 (kinematics) and eq. 2 (replayed wrench), validated.

A :class:`Demonstration` is a frozen value over float64 read-only arrays, sampled on a
strictly increasing time vector. Construction validates everything once (shapes,
finiteness, time, unit quaternions) and makes the quaternion path continuous, so any
code that receives a ``Demonstration`` can rely on it.
"""

from __future__ import annotations

import json
import types
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from timbertwin.errors import ConfigurationError, DemonstrationError
from timbertwin.spatial import (
    UNIT_NORM_TOLERANCE,
    FloatArray,
    Pose,
    check_quat_wxyz,
    quat_make_continuous,
)

#: Fewest samples a demonstration may have (a start, a goal and one sample between,
#: the least from which a velocity and an acceleration can be differenced).
MIN_SAMPLES = 3

#: Rows whose quaternion norm is within this of one are kept bit for bit (they are
#: unit to rounding error); rows up to :data:`UNIT_NORM_TOLERANCE` away are
#: renormalised, rows beyond are refused.
_EXACT_UNIT = 1e-12

#: Identifier and version written into every file and dict.
FORMAT_NAME = "timbertwin-demonstration"
FORMAT_VERSION = 1

_METADATA_FIELDS = ("source", "robot", "frame")


class SampleError(DemonstrationError):
    """A :class:`DemonstrationError` that concerns one sample (and possibly one column).

    Attributes:
        sample_index: index of the offending sample (0-based).
        column: index of the offending component within the array (or ``None``).
        array: name of the offending array (``"t"``, ``"position"``, ...).
    """

    def __init__(self, message: str, *, array: str, sample_index: int, column: int | None = None):
        super().__init__(message)
        self.array = array
        self.sample_index = sample_index
        self.column = column


def _check_text(name: str, value: object) -> str:
    if not isinstance(value, str):
        raise DemonstrationError(f"DemoMetadata.{name} must be a str, got {type(value).__name__}")
    if not value or value != value.strip() or any(c in value for c in "\r\n"):
        raise DemonstrationError(
            f"DemoMetadata.{name} must be a non-empty single line without leading or "
            f"trailing spaces, got {value!r}"
        )
    return value


@dataclass(frozen=True)
class DemoMetadata:
    """Where a demonstration comes from.

    Attributes:
        source: how it was recorded, e.g. ``"kinesthetic"``, ``"simulated-operator"``.
        robot: the robot, e.g. ``"UR10e"``.
        frame: the frame in which positions, orientations and the wrench are
            expressed, e.g. ``"world"`` or ``"base"``.
        extra: further JSON-able values (keys: letters, digits, ``_ . -``). Stored as
            a read-only deep copy; tuples become lists, as in JSON.
    """

    source: str = "unknown"
    robot: str = "unknown"
    frame: str = "world"
    extra: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in _METADATA_FIELDS:
            _check_text(name, getattr(self, name))
        if not isinstance(self.extra, Mapping):
            raise DemonstrationError(
                f"DemoMetadata.extra must be a mapping, got {type(self.extra).__name__}"
            )
        for key in self.extra:
            if (
                not isinstance(key, str)
                or not key
                or not all(c.isalnum() or c in "_.-" for c in key)
            ):
                raise DemonstrationError(
                    f"DemoMetadata.extra key {key!r} is not allowed: use a non-empty str of "
                    "letters, digits, '_', '.', '-'"
                )
        try:
            copied = json.loads(json.dumps(dict(self.extra), allow_nan=False))
        except (TypeError, ValueError) as e:
            raise DemonstrationError(
                f"DemoMetadata.extra must be JSON-able (str, finite numbers, bool, None, "
                f"lists, dicts): {e}"
            ) from e
        object.__setattr__(self, "extra", types.MappingProxyType(copied))

    def __hash__(self) -> int:
        return hash(
            (self.source, self.robot, self.frame, json.dumps(dict(self.extra), sort_keys=True))
        )

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able dict ``{"source", "robot", "frame", "extra"}``."""
        return {
            "source": self.source,
            "robot": self.robot,
            "frame": self.frame,
            "extra": json.loads(json.dumps(dict(self.extra))),
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> DemoMetadata:
        """Inverse of :meth:`to_dict`; missing keys take their defaults."""
        if not isinstance(d, Mapping):
            raise DemonstrationError(f"metadata must be a dict, got {type(d).__name__}")
        unknown = set(d) - {*_METADATA_FIELDS, "extra"}
        if unknown:
            raise DemonstrationError(
                f"unknown metadata keys {sorted(unknown)}; allowed: source, robot, frame, extra"
            )
        return cls(**dict(d))


def _series(name: str, x: ArrayLike, width: int | None, n: int | None) -> FloatArray:
    """Float64 read-only copy of a ``(T,)`` or ``(T, width)`` array, finite, length ``n``."""
    try:
        a = np.array(x, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise DemonstrationError(f"{name} must be an array of numbers: {e}") from e
    want = "(T,)" if width is None else f"(T, {width})"
    wrong_1d = width is None and a.ndim != 1
    wrong_2d = width is not None and (a.ndim != 2 or a.shape[1] != width)
    if wrong_1d or wrong_2d:
        raise DemonstrationError(f"{name} must have shape {want}, got shape {a.shape}")
    if n is not None and a.shape[0] != n:
        raise DemonstrationError(
            f"{name} has {a.shape[0]} samples but t has {n}: all arrays need the same length"
        )
    bad = ~np.isfinite(a)
    if np.any(bad):
        idx = np.argwhere(bad)[0]
        i = int(idx[0])
        col = None if width is None else int(idx[1])
        where = f"sample {i}" if col is None else f"sample {i}, component {col}"
        raise SampleError(
            f"{name} must be finite; got {a[tuple(idx)]} at {where}",
            array=name,
            sample_index=i,
            column=col,
        )
    return a


def _unit_quats(q: FloatArray, t: FloatArray) -> FloatArray:
    """Validate unit norm (renormalise within tolerance), then make signs continuous."""
    norm = np.linalg.norm(q, axis=1)
    off = np.abs(norm - 1.0)
    try:
        check_quat_wxyz(q, name="quat_wxyz", tolerance=UNIT_NORM_TOLERANCE, normalize=False)
    except ConfigurationError as e:
        i = int(np.argmax(off > UNIT_NORM_TOLERANCE))
        raise SampleError(
            f"quat_wxyz sample {i} (t = {t[i]:.6g} s) has norm {norm[i]:.6g}; a unit "
            f"quaternion is required: norms within {UNIT_NORM_TOLERANCE:g} of 1 are "
            "renormalised, others refused",
            array="quat_wxyz",
            sample_index=i,
        ) from e
    fix = off > _EXACT_UNIT
    if np.any(fix):
        q = q.copy()
        q[fix] /= norm[fix, None]
    return quat_make_continuous(q)


def _readonly(a: FloatArray) -> FloatArray:
    a = np.ascontiguousarray(a, dtype=np.float64)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Demonstration:
    """One kinesthetic demonstration, eq. 1 ``D = {p_i, q_i, joints_i, t_i}`` and eq. 2
    ``F = {F_i, M_i, t_i}`` on the same time vector.

    Attributes:
        t: sample times [s], shape ``(T,)``, finite, strictly increasing, ``T >= 3``.
        position: TCP position [m] in ``metadata.frame``, shape ``(T, 3)``.
        quat_wxyz: TCP orientation, unit quaternions scalar first, shape ``(T, 4)``.
            Norms within :data:`~timbertwin.spatial.UNIT_NORM_TOLERANCE` of one are
            renormalised, others refused; signs are flipped so that consecutive
            quaternions have a non-negative dot product (``q`` and ``-q`` are the
            same rotation; the DMP needs a continuous path).
        joints: joint angles [rad], shape ``(T, 6)``, or ``None``.
        wrench: ``wrench_ext`` (force the environment exerts on the tool, at the TCP,
            in ``metadata.frame``) ``[fx, fy, fz, mx, my, mz]`` [N, N·m], shape
            ``(T, 6)``, or ``None``; recorded by replaying the joints (eq. 2).
        metadata: :class:`DemoMetadata`.

    Arrays are stored as float64 read-only copies.

    Raises:
        DemonstrationError: on wrong shapes, mismatched lengths, too few samples,
            non-finite values, non-increasing time or non-unit quaternions; the message
            names the array and, where it applies, the sample index.
    """

    t: FloatArray
    position: FloatArray
    quat_wxyz: FloatArray
    joints: FloatArray | None = None
    wrench: FloatArray | None = None
    metadata: DemoMetadata = field(default_factory=DemoMetadata)

    def __post_init__(self) -> None:
        t = _series("t", self.t, None, None)
        n = t.shape[0]
        if n < MIN_SAMPLES:
            raise DemonstrationError(
                f"a demonstration needs at least {MIN_SAMPLES} samples, got {n}"
            )
        dt = np.diff(t)
        if np.any(dt <= 0.0):
            i = int(np.argmax(dt <= 0.0)) + 1
            raise SampleError(
                f"t must be strictly increasing; t[{i}] = {t[i]:.9g} s is not after "
                f"t[{i - 1}] = {t[i - 1]:.9g} s",
                array="t",
                sample_index=i,
            )
        position = _series("position", self.position, 3, n)
        quat = _unit_quats(_series("quat_wxyz", self.quat_wxyz, 4, n), t)
        joints = None if self.joints is None else _series("joints", self.joints, 6, n)
        wrench = None if self.wrench is None else _series("wrench", self.wrench, 6, n)
        if not isinstance(self.metadata, DemoMetadata):
            raise DemonstrationError(
                f"metadata must be a DemoMetadata, got {type(self.metadata).__name__}"
            )
        object.__setattr__(self, "t", _readonly(t))
        object.__setattr__(self, "position", _readonly(position))
        object.__setattr__(self, "quat_wxyz", _readonly(quat))
        object.__setattr__(self, "joints", None if joints is None else _readonly(joints))
        object.__setattr__(self, "wrench", None if wrench is None else _readonly(wrench))

    # --- views ------------------------------------------------------------------
    @property
    def n_samples(self) -> int:
        """Number of samples ``T``."""
        return int(self.t.shape[0])

    @property
    def duration_s(self) -> float:
        """``t[-1] - t[0]`` [s]."""
        return float(self.t[-1] - self.t[0])

    @property
    def start_pose(self) -> Pose:
        """Pose of the first sample (``T_frame_tcp`` at ``t[0]``)."""
        return Pose(self.position[0], self.quat_wxyz[0])

    @property
    def goal_pose(self) -> Pose:
        """Pose of the last sample, the DMP goal ``(g_p, g_q)`` of eq. 3."""
        return Pose(self.position[-1], self.quat_wxyz[-1])

    def pose_at(self, i: int) -> Pose:
        """Pose of sample ``i`` (negative indices count from the end)."""
        if not -self.n_samples <= i < self.n_samples:
            raise DemonstrationError(
                f"sample index {i} is out of range for {self.n_samples} samples"
            )
        return Pose(self.position[i], self.quat_wxyz[i])

    def is_uniform(self, rtol: float = 1e-6) -> bool:
        """True when all time steps equal their mean to ``rtol`` (relative)."""
        dt = np.diff(self.t)
        return bool(np.all(np.abs(dt - dt.mean()) <= rtol * dt.mean()))

    # --- derived demonstrations --------------------------------------------------
    def with_wrench(self, wrench: ArrayLike) -> Demonstration:
        """A copy with the replayed ``wrench_ext`` (eq. 2) attached, shape ``(T, 6)``."""
        return replace(self, wrench=np.asarray(wrench, dtype=np.float64))

    def with_joints(self, joints: ArrayLike) -> Demonstration:
        """A copy with joint angles [rad] ``(T, 6)`` attached."""
        return replace(self, joints=np.asarray(joints, dtype=np.float64))

    def with_metadata(self, metadata: DemoMetadata) -> Demonstration:
        """A copy with other metadata."""
        return replace(self, metadata=metadata)

    def resampled(self, rate_hz: float = 500.0, **kwargs: Any) -> Demonstration:
        """Uniformly resampled copy; see :func:`timbertwin.demo.preprocess.resample`."""
        from timbertwin.demo.preprocess import resample

        return resample(self, rate_hz, **kwargs)

    def filtered(self, cutoff_hz: float, order: int = 2) -> Demonstration:
        """Zero-phase low-pass copy; see :func:`timbertwin.demo.preprocess.lowpass`."""
        from timbertwin.demo.preprocess import lowpass

        return lowpass(self, cutoff_hz, order=order)

    def trimmed(
        self,
        speed_threshold_m_s: float = 0.005,
        angular_threshold_rad_s: float = 0.02,
        **kwargs: Any,
    ) -> Demonstration:
        """Copy without the still start and end; see :func:`timbertwin.demo.preprocess.trim`."""
        from timbertwin.demo.preprocess import trim

        return trim(self, speed_threshold_m_s, angular_threshold_rad_s, **kwargs)

    # --- serialisation -----------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able dict; :meth:`from_dict` restores it exactly (bit for bit).

        Keys: ``format``, ``version``, ``t``, ``position``, ``quat_wxyz``, ``joints``
        (list or ``None``), ``wrench`` (list or ``None``), ``metadata``.
        """
        return {
            "format": FORMAT_NAME,
            "version": FORMAT_VERSION,
            "t": self.t.tolist(),
            "position": self.position.tolist(),
            "quat_wxyz": self.quat_wxyz.tolist(),
            "joints": None if self.joints is None else self.joints.tolist(),
            "wrench": None if self.wrench is None else self.wrench.tolist(),
            "metadata": self.metadata.to_dict(),
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Demonstration:
        """Inverse of :meth:`to_dict` (validates like the constructor)."""
        if not isinstance(d, Mapping):
            raise DemonstrationError(f"a demonstration dict must be a dict, got {type(d).__name__}")
        if d.get("format", FORMAT_NAME) != FORMAT_NAME:
            raise DemonstrationError(
                f"dict format is {d.get('format')!r}, expected {FORMAT_NAME!r}"
            )
        version = d.get("version", FORMAT_VERSION)
        if version != FORMAT_VERSION:
            raise DemonstrationError(
                f"dict version {version!r} is not supported (this is version {FORMAT_VERSION})"
            )
        missing = [k for k in ("t", "position", "quat_wxyz") if k not in d]
        if missing:
            raise DemonstrationError(
                f"a demonstration dict needs keys t, position, quat_wxyz; missing {missing}"
            )
        return cls(
            t=d["t"],
            position=d["position"],
            quat_wxyz=d["quat_wxyz"],
            joints=d.get("joints"),
            wrench=d.get("wrench"),
            metadata=DemoMetadata.from_dict(d.get("metadata") or {}),
        )

    def __repr__(self) -> str:
        parts = [f"n_samples={self.n_samples}", f"duration_s={self.duration_s:.6g}"]
        parts.append(f"joints={'yes' if self.joints is not None else 'no'}")
        parts.append(f"wrench={'yes' if self.wrench is not None else 'no'}")
        m = self.metadata
        parts.append(f"source={m.source!r}, robot={m.robot!r}, frame={m.frame!r}")
        return f"Demonstration({', '.join(parts)})"
