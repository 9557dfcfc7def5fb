"""Rigid poses: a frozen, validated ``Pose(position, quat_wxyz)``.

``T_a_b = Pose(...)`` is the pose of frame b expressed in frame a; composition
follows the frame names: ``T_a_c = T_a_b @ T_b_c``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from timbertwin.errors import ConfigurationError
from timbertwin.spatial.quaternion import (
    UNIT_NORM_EXACT,
    UNIT_NORM_TOLERANCE,
    FloatArray,
    check_quat_wxyz,
    matrix_from_quat_wxyz,
    quat_angle,
    quat_canonical,
    quat_conj,
    quat_mul,
    quat_rotate,
    quat_wxyz_from_matrix,
    quat_wxyz_from_rotvec,
    rotvec_from_quat_wxyz,
)


@dataclass(frozen=True, eq=False)
class Pose:
    """A rigid transform: ``position`` [m] ``(3,)`` and orientation ``quat_wxyz`` ``(4,)``.

    The quaternion is renormalised if its norm is within
    :data:`~timbertwin.spatial.quaternion.UNIT_NORM_TOLERANCE` of one and refused
    otherwise. Arrays are copied and made read-only.
    """

    position: FloatArray
    quat_wxyz: FloatArray

    def __init__(self, position: ArrayLike = (0.0, 0.0, 0.0), quat_wxyz: ArrayLike = (1, 0, 0, 0)):
        try:
            p = np.array(position, dtype=np.float64)
            q = np.asarray(quat_wxyz, dtype=np.float64)
        except (TypeError, ValueError) as e:
            raise ConfigurationError(
                f"Pose needs numeric position (3,) and quat_wxyz (4,): {e}"
            ) from None
        if p.shape != (3,):
            raise ConfigurationError(f"Pose.position must have shape (3,), got {p.shape}")
        x, y, z = p.tolist()
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
            raise ConfigurationError(f"Pose.position must be finite, got {p.tolist()}")
        if q.shape != (4,):
            raise ConfigurationError(f"Pose.quat_wxyz must have shape (4,), got {q.shape}")
        # scalar fast path of check_quat_wxyz (poses are built at the control rate)
        qw, qx, qy, qz = q.tolist()
        n = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        if not (math.isfinite(n) and abs(n - 1.0) <= UNIT_NORM_TOLERANCE):
            q = check_quat_wxyz(q, name="Pose.quat_wxyz")  # raises with the message
        q = (
            q.copy()
            if abs(n - 1.0) <= UNIT_NORM_EXACT
            else np.array([qw / n, qx / n, qy / n, qz / n])
        )
        p.setflags(write=False)
        q.setflags(write=False)
        object.__setattr__(self, "position", p)
        object.__setattr__(self, "quat_wxyz", q)

    # --- construction ---------------------------------------------------------
    @classmethod
    def identity(cls) -> Pose:
        """The identity transform."""
        return cls()

    @classmethod
    def from_matrix(cls, T: ArrayLike) -> Pose:
        """From a homogeneous 4x4 matrix."""
        m = np.asarray(T, dtype=np.float64)
        if m.shape != (4, 4):
            raise ConfigurationError(f"homogeneous matrix must have shape (4, 4), got {m.shape}")
        if not np.allclose(m[3], [0, 0, 0, 1], atol=1e-9):
            raise ConfigurationError(
                f"last row of a homogeneous matrix must be [0 0 0 1], got {m[3]}"
            )
        return cls(m[:3, 3], quat_wxyz_from_matrix(m[:3, :3]))

    @classmethod
    def from_rotation_matrix(cls, position: ArrayLike, R: ArrayLike) -> Pose:
        """From a position [m] and a 3x3 rotation matrix."""
        return cls(position, quat_wxyz_from_matrix(R))

    @classmethod
    def from_ur(cls, pose_vector: ArrayLike) -> Pose:
        """From UR's pose vector ``[x, y, z, rx, ry, rz]`` (m, axis-angle rad)."""
        v = np.asarray(pose_vector, dtype=np.float64)
        if v.shape != (6,):
            raise ConfigurationError(f"UR pose vector must have shape (6,), got {v.shape}")
        return cls(v[:3], quat_wxyz_from_rotvec(v[3:]))

    @classmethod
    def from_frame(cls, origin: ArrayLike, x_axis: ArrayLike, y_axis: ArrayLike) -> Pose:
        """From a frame given as origin, x axis and y axis (COMPAS / Rhino style).

        The axes are orthonormalised (Gram-Schmidt, x kept); they must not be parallel.
        """
        x = np.asarray(x_axis, dtype=np.float64)
        y = np.asarray(y_axis, dtype=np.float64)
        if x.shape != (3,) or y.shape != (3,):
            raise ConfigurationError("frame axes must have shape (3,)")
        nx = np.linalg.norm(x)
        if nx < 1e-12:
            raise ConfigurationError("frame x axis must be non-zero")
        x = x / nx
        y = y - x * float(x @ y)
        ny = np.linalg.norm(y)
        if ny < 1e-9 * max(float(np.linalg.norm(y_axis)), 1e-300):
            raise ConfigurationError("frame x and y axes must not be parallel")
        y = y / ny
        z = np.cross(x, y)
        return cls(origin, quat_wxyz_from_matrix(np.stack([x, y, z], axis=1)))

    # --- views ----------------------------------------------------------------
    @property
    def rotation_matrix(self) -> FloatArray:
        """3x3 rotation matrix."""
        return matrix_from_quat_wxyz(self.quat_wxyz)

    def as_matrix(self) -> FloatArray:
        """Homogeneous 4x4 matrix."""
        m = np.eye(4)
        m[:3, :3] = self.rotation_matrix
        m[:3, 3] = self.position
        return m

    def as_ur(self) -> FloatArray:
        """UR's pose vector ``[x, y, z, rx, ry, rz]`` (m, axis-angle rad)."""
        return np.concatenate([self.position, rotvec_from_quat_wxyz(self.quat_wxyz)])

    def as_frame(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(origin, x_axis, y_axis)`` (COMPAS / Rhino frame)."""
        R = self.rotation_matrix
        return self.position.copy(), R[:, 0].copy(), R[:, 1].copy()

    # --- algebra --------------------------------------------------------------
    def __matmul__(self, other: Pose) -> Pose:
        """Composition ``T_a_c = T_a_b @ T_b_c``."""
        if not isinstance(other, Pose):
            return NotImplemented
        return Pose(
            self.position + quat_rotate(self.quat_wxyz, other.position),
            quat_mul(self.quat_wxyz, other.quat_wxyz),
        )

    def inverse(self) -> Pose:
        """``T_b_a`` from ``T_a_b``."""
        qi = quat_conj(self.quat_wxyz)
        return Pose(-quat_rotate(qi, self.position), qi)

    def transform_points(self, points: ArrayLike) -> FloatArray:
        """Map points ``(..., 3)`` from the child frame into the parent frame."""
        pts = np.asarray(points, dtype=np.float64)
        return np.asarray(self.position + quat_rotate(self.quat_wxyz, pts), dtype=np.float64)

    def rotate_vectors(self, vectors: ArrayLike) -> FloatArray:
        """Rotate free vectors ``(..., 3)`` from the child frame into the parent frame."""
        return quat_rotate(self.quat_wxyz, np.asarray(vectors, dtype=np.float64))

    def distance(self, other: Pose) -> tuple[float, float]:
        """``(translation [m], rotation angle [rad])`` between two poses (q and -q alike)."""
        return (
            float(np.linalg.norm(self.position - other.position)),
            float(quat_angle(self.quat_wxyz, other.quat_wxyz)),
        )

    def isclose(self, other: Pose, *, atol_m: float = 1e-9, atol_rad: float = 1e-9) -> bool:
        """True when both the translation and the rotation between the poses are small."""
        d, a = self.distance(other)
        return d <= atol_m and a <= atol_rad

    # --- serialisation --------------------------------------------------------
    def to_dict(self) -> dict[str, list[float]]:
        """Plain dict ``{"position": [...], "quat_wxyz": [...]}``, exact in JSON."""
        return {"position": self.position.tolist(), "quat_wxyz": self.quat_wxyz.tolist()}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Pose:
        """Inverse of :meth:`to_dict`."""
        try:
            return cls(d["position"], d["quat_wxyz"])
        except (KeyError, TypeError) as e:
            raise ConfigurationError(
                f"a pose dict needs keys 'position' (3 floats) and 'quat_wxyz' (4 floats): {e}"
            ) from e

    def __repr__(self) -> str:
        p = ", ".join(f"{v:.6g}" for v in self.position)
        q = ", ".join(f"{v:.6g}" for v in quat_canonical(self.quat_wxyz))
        return f"Pose(position=[{p}], quat_wxyz=[{q}])"
