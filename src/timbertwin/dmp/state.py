"""The explicit, mutable integration state of a Cartesian DMP run (step-wise API)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from timbertwin.dmp import _checks
from timbertwin.spatial import FloatArray, Pose


@dataclass(eq=False)
class CartesianDMPState:
    """Where a Cartesian DMP run is: everything :meth:`CartesianDMP.step` reads and writes.

    Arrays are numpy float64 and are updated in place by ``step``; copy them to keep a
    history. The goal may be changed between steps (eq. 9 with a new ``g``); use
    :meth:`set_goal`, which picks the sign of the quaternion nearest the current one
    so that ``q`` and ``-q`` give the same motion.

    Attributes:
        t: time since the start of the run [s].
        s: phase ``exp(-alpha_s t / tau)`` (eq. 5).
        tau: time constant of this run [s] (the skill's, or a scaled one).
        position: TCP position [m], world frame, (3,).
        z: position velocity state ``z = tau dp/dt`` [m], (3,) (eq. 4).
        quat_wxyz: TCP orientation, world frame, (4,).
        eta: orientation velocity state ``eta = tau omega`` [rad], world frame, (3,).
        goal_position: attractor ``g_p`` [m], (3,).
        goal_quat_wxyz: attractor ``g_q``, (4,).
        forcing: rotated forcing term ``[R_p f_p(s), R_q f_q(s)]`` at ``t``, (6,);
            kept by ``step`` so that each step evaluates the basis once.
    """

    t: float
    s: float
    tau: float
    position: FloatArray
    z: FloatArray
    quat_wxyz: FloatArray
    eta: FloatArray
    goal_position: FloatArray
    goal_quat_wxyz: FloatArray
    forcing: FloatArray
    buffer: FloatArray = field(repr=False, default_factory=lambda: np.empty(0))

    @property
    def velocity(self) -> FloatArray:
        """TCP velocity [m/s], world frame, (3,)."""
        out: FloatArray = self.z / self.tau
        return out

    @property
    def angular_velocity(self) -> FloatArray:
        """TCP angular velocity [rad/s], world frame, (3,)."""
        out: FloatArray = self.eta / self.tau
        return out

    @property
    def pose(self) -> Pose:
        """``T_world_tcp`` of the state."""
        return Pose(self.position, self.quat_wxyz)

    def set_goal(self, position: ArrayLike, quat_wxyz: ArrayLike) -> None:
        """Change the attractor during execution (eq. 9 with a new goal).

        Args:
            position: new ``g_p`` [m], (3,).
            quat_wxyz: new ``g_q``, (4,); flipped to the sign nearest the current goal.
        """
        p = _checks.vector(position, 3, "goal position")
        q = _checks.unit_quat(quat_wxyz, "goal quat_wxyz")
        if float(np.dot(q, self.goal_quat_wxyz)) < 0.0:
            q = -q
        self.goal_position[:] = p
        self.goal_quat_wxyz[:] = q

    def copy(self) -> CartesianDMPState:
        """An independent copy (arrays copied)."""
        return CartesianDMPState(
            self.t,
            self.s,
            self.tau,
            self.position.copy(),
            self.z.copy(),
            self.quat_wxyz.copy(),
            self.eta.copy(),
            self.goal_position.copy(),
            self.goal_quat_wxyz.copy(),
            self.forcing.copy(),
            self.buffer.copy(),
        )
