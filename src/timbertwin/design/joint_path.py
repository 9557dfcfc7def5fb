"""The ideal insertion path of a joint: sampled poses with the phases of the paper's Fig. 8.

An :class:`InsertionPath` is the pose of the inserted stud's frame in the joint frame,
``T_joint_inserted(u)``, sampled on a path parameter ``u`` in ``[0, 1]``, each sample
labelled with its :class:`JointPhase` (approach, alignment, interlocking, final; the
four phases of Kramberger et al. 2022, Fig. 8).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from timbertwin.errors import DesignError
from timbertwin.spatial import FloatArray, Pose, quat_make_continuous, quat_slerp


class JointPhase(enum.IntEnum):
    """The four phases of a joint assembly (paper, Fig. 8)."""

    APPROACH = 0
    """From the start pose, clear of the joint, to the entry of the lead-in."""
    ALIGNMENT = 1
    """Straight along the inclined channel until the stud is seated on the neck."""
    INTERLOCKING = 2
    """Rotation about the neck's axis from the inclined pose to the final pose."""
    FINAL = 3
    """At rest in the final (assembled, locked) pose."""


def smoothstep5(tau: ArrayLike) -> FloatArray:
    """Quintic minimum-jerk time scaling ``10 t^3 - 15 t^4 + 6 t^5`` on [0, 1]."""
    t = np.clip(np.asarray(tau, dtype=np.float64), 0.0, 1.0)
    return np.asarray(t**3 * (10.0 - 15.0 * t + 6.0 * t * t), dtype=np.float64)


@dataclass(frozen=True, eq=False)
class InsertionPath:
    """``T_joint_inserted`` sampled along a path parameter.

    Attributes:
        u: path parameter (n,), strictly increasing from 0 to 1.
        position: positions (n, 3) [m] of the inserted stud's frame in the joint frame.
        quat_wxyz: orientations (n, 4) of the inserted stud's frame in the joint frame
            (continuous: no sign flips between samples).
        phase: phase labels (n,) as ints of :class:`JointPhase`.
    """

    u: FloatArray
    position: FloatArray
    quat_wxyz: FloatArray
    phase: np.ndarray

    def __post_init__(self) -> None:
        u = np.array(self.u, dtype=np.float64)
        p = np.array(self.position, dtype=np.float64)
        q = np.array(self.quat_wxyz, dtype=np.float64)
        ph = np.array(self.phase, dtype=np.int64)
        n = len(u)
        if u.ndim != 1 or n < 2:
            raise DesignError(f"InsertionPath.u must have shape (n >= 2,), got {u.shape}")
        if p.shape != (n, 3) or q.shape != (n, 4) or ph.shape != (n,):
            raise DesignError(
                "InsertionPath needs position (n, 3), quat_wxyz (n, 4), phase (n,) for "
                f"n = {n} samples; got {p.shape}, {q.shape}, {ph.shape}"
            )
        if not (abs(u[0]) < 1e-12 and abs(u[-1] - 1.0) < 1e-12 and np.all(np.diff(u) > 0)):
            raise DesignError("InsertionPath.u must increase strictly from 0 to 1")
        if not np.all(np.abs(np.linalg.norm(q, axis=1) - 1.0) < 1e-6):
            raise DesignError("InsertionPath.quat_wxyz must hold unit quaternions")
        valid = {int(x) for x in JointPhase}
        if not set(ph.tolist()) <= valid:
            raise DesignError(f"InsertionPath.phase values must be in {sorted(valid)}")
        q = quat_make_continuous(q)
        for a in (u, p, q, ph):
            a.setflags(write=False)
        object.__setattr__(self, "u", u)
        object.__setattr__(self, "position", p)
        object.__setattr__(self, "quat_wxyz", q)
        object.__setattr__(self, "phase", ph)

    def __len__(self) -> int:
        return len(self.u)

    @property
    def poses(self) -> list[Pose]:
        """The samples as a list of ``T_joint_inserted`` poses."""
        return [Pose(p, q) for p, q in zip(self.position, self.quat_wxyz, strict=True)]

    def pose_at(self, u: float) -> Pose:
        """``T_joint_inserted`` at ``u`` in [0, 1] (linear / slerp between samples)."""
        if not np.isfinite(u) or u < 0.0 or u > 1.0:
            raise DesignError(f"path parameter u must be in [0, 1], got {u}")
        i = int(np.clip(np.searchsorted(self.u, u, side="right") - 1, 0, len(self.u) - 2))
        w = (u - self.u[i]) / (self.u[i + 1] - self.u[i])
        p = (1.0 - w) * self.position[i] + w * self.position[i + 1]
        q = quat_slerp(self.quat_wxyz[i], self.quat_wxyz[i + 1], w)
        return Pose(p, q)

    def phase_at(self, u: float) -> JointPhase:
        """The phase of the sample at or just before ``u``."""
        i = int(np.clip(np.searchsorted(self.u, u, side="right") - 1, 0, len(self.u) - 1))
        return JointPhase(int(self.phase[i]))

    def phase_range(self, phase: JointPhase) -> tuple[float, float]:
        """``(u_first, u_last)`` of the samples labelled ``phase``."""
        idx = np.flatnonzero(self.phase == int(phase))
        if len(idx) == 0:
            raise DesignError(f"the path has no samples in phase {phase.name}")
        return float(self.u[idx[0]]), float(self.u[idx[-1]])

    def reversed(self) -> InsertionPath:
        """The disassembly path: the same poses in reverse order, ``u' = 1 - u``."""
        return InsertionPath(
            1.0 - self.u[::-1], self.position[::-1], self.quat_wxyz[::-1], self.phase[::-1]
        )

    def transformed(self, T_world_joint: Pose) -> InsertionPath:
        """The same path expressed in another frame: samples become ``T_world_inserted``."""
        poses = [T_world_joint @ p for p in self.poses]
        return InsertionPath(
            self.u,
            np.stack([p.position for p in poses]),
            np.stack([p.quat_wxyz for p in poses]),
            self.phase,
        )
