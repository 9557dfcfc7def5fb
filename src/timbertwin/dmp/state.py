"""The explicit, mutable integration state of a Cartesian DMP run (step-wise API)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from timbertwin.dmp import _checks
from timbertwin.spatial import FloatArray, Pose

# Layout of the state vector: one read and one write per step.
_P, _Z, _Q, _ETA, _GP, _GQ, _F = (
    slice(0, 3),
    slice(3, 6),
    slice(6, 10),
    slice(10, 13),
    slice(13, 16),
    slice(16, 20),
    slice(20, 26),
)
SIZE = 26


def _view(sl: slice, doc: str) -> property:
    def get(self: CartesianDMPState) -> FloatArray:
        return self.vector[sl]

    def set_(self: CartesianDMPState, value: ArrayLike) -> None:
        self.vector[sl] = value

    return property(get, set_, doc=doc)


class CartesianDMPState:
    """Where a Cartesian DMP run is: everything :meth:`CartesianDMP.step` reads and writes.

    The arrays are views into one float64 vector (:attr:`vector`) that ``step`` updates
    in place; assigning to an attribute copies into it. Copy them to keep a history.
    The goal may be changed between steps (eq. 9 with a new ``g``); :meth:`set_goal`
    picks the quaternion sign nearest the current goal, so that ``q`` and ``-q`` give
    the same motion.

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
        forcing: rotated forcing terms ``[R_p f_p(s), R_q f_q(s)]`` at ``t``, (6,); kept
            by ``step`` so that each step evaluates the basis once.
    """

    position = _view(_P, "TCP position [m], world frame, (3,).")
    z = _view(_Z, "Position velocity state z = tau dp/dt [m], (3,).")
    quat_wxyz = _view(_Q, "TCP orientation quat_wxyz, world frame, (4,).")
    eta = _view(_ETA, "Orientation velocity state eta = tau omega [rad], (3,).")
    goal_position = _view(_GP, "Attractor g_p [m], (3,).")
    goal_quat_wxyz = _view(_GQ, "Attractor g_q, (4,).")
    forcing = _view(_F, "Rotated forcing terms at t, (6,).")

    def __init__(
        self,
        t: float,
        s: float,
        tau: float,
        position: ArrayLike,
        z: ArrayLike,
        quat_wxyz: ArrayLike,
        eta: ArrayLike,
        goal_position: ArrayLike,
        goal_quat_wxyz: ArrayLike,
        forcing: ArrayLike,
        n_basis: int,
    ) -> None:
        self.t = float(t)
        self.s = float(s)
        self.tau = float(tau)
        self.vector: FloatArray = np.empty(SIZE)
        self.position = position
        self.z = z
        self.quat_wxyz = quat_wxyz
        self.eta = eta
        self.goal_position = goal_position
        self.goal_quat_wxyz = goal_quat_wxyz
        self.forcing = forcing
        #: Scratch space of the basis evaluation, (K,).
        self.buffer: FloatArray = np.empty(n_basis)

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
        self.goal_position = p
        self.goal_quat_wxyz = q

    def copy(self) -> CartesianDMPState:
        """An independent copy."""
        out = CartesianDMPState.__new__(CartesianDMPState)
        out.t, out.s, out.tau = self.t, self.s, self.tau
        out.vector = self.vector.copy()
        out.buffer = self.buffer.copy()
        return out

    def __repr__(self) -> str:
        return (
            f"CartesianDMPState(t={self.t:.6g}, s={self.s:.6g}, tau={self.tau:.6g}, "
            f"position={self.position.tolist()}, quat_wxyz={self.quat_wxyz.tolist()})"
        )
