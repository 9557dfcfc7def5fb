"""Cartesian DMP: a position DMP and a quaternion DMP sharing one phase (eqs. 3-15)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from timbertwin.dmp import _checks, batch, serialization, stepping
from timbertwin.dmp.canonical import CanonicalSystem, RadialBasis
from timbertwin.dmp.integrate import (
    orientation_error,
    rollout_position,
    rollout_quaternion,
)
from timbertwin.dmp.modulation import paper_rotations, rigid_map
from timbertwin.dmp.position import PositionDMP
from timbertwin.dmp.quaternion import QuaternionDMP, align_quat_sign
from timbertwin.dmp.state import CartesianDMPState
from timbertwin.dmp.trajectory import CartesianTrajectory, CartesianTrajectoryBatch
from timbertwin.errors import ConfigurationError
from timbertwin.spatial import FloatArray, Pose, quat_mul

Method = Literal["rigid", "paper"]
_METHODS = ("rigid", "paper")


@dataclass(frozen=True, eq=False)
class CartesianDMP:
    """A TCP skill in the world frame: position + orientation DMPs on one phase.

    ``position`` and ``orientation`` hold what was learned (weights, the
    demonstration's start and goal, gains); the remaining fields say where this
    instance runs: its start, its goal, and the rotations ``R_p``, ``R_q`` applied to
    the forcing terms (eq. 9; identity for the learned skill). :meth:`modulated`
    returns a new instance; the learned part is shared.

    Attributes:
        position: the learned :class:`PositionDMP` (n = 3) in the training frame.
        orientation: the learned :class:`QuaternionDMP` in the training frame.
        start_position, goal_position: [m], world frame, (3,).
        start_quat_wxyz, goal_quat_wxyz: world frame, (4,).
        rotation_position, rotation_orientation: ``R_p``, ``R_q`` (3, 3).
    """

    position: PositionDMP
    orientation: QuaternionDMP
    start_position: FloatArray
    start_quat_wxyz: FloatArray
    goal_position: FloatArray
    goal_quat_wxyz: FloatArray
    rotation_position: FloatArray
    rotation_orientation: FloatArray
    # Derived in __post_init__: the step-wise API's constants and its explicit forcing
    # cache (stepping.StepKernel, stepping.ForcingCache); not part of the value.
    _kernel: stepping.StepKernel = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        pos, ori = self.position, self.orientation
        if pos.n_dims != 3:
            raise ConfigurationError(f"the position DMP must have 3 dimensions, got {pos.n_dims}")
        same = (
            pos.tau == ori.tau
            and pos.canonical.alpha_s == ori.canonical.alpha_s
            and np.array_equal(pos.rbf.centers, ori.rbf.centers)
            and np.array_equal(pos.rbf.widths, ori.rbf.widths)
        )
        if not same:
            raise ConfigurationError(
                "position and orientation DMPs must share tau, alpha_s and the basis"
            )
        for name in ("start_position", "goal_position"):
            object.__setattr__(self, name, _checks.vector(getattr(self, name), 3, name))
        for name in ("start_quat_wxyz", "goal_quat_wxyz"):
            object.__setattr__(self, name, _checks.unit_quat(getattr(self, name), name))
        for name in ("rotation_position", "rotation_orientation"):
            r = np.array(getattr(self, name), dtype=np.float64)
            if (
                r.shape != (3, 3)
                or not np.allclose(r.T @ r, np.eye(3), atol=1e-9)
                or np.linalg.det(r) < 0.0
            ):
                raise ConfigurationError(f"{name} must be a 3x3 rotation matrix")
            object.__setattr__(self, name, r)
        for name in serialization.ARRAY_FIELDS:
            getattr(self, name).setflags(write=False)
        kernel = stepping.StepKernel.of(pos, ori, self.rotation_position, self.rotation_orientation)
        object.__setattr__(self, "_kernel", kernel)

    # --- construction -------------------------------------------------------------
    @classmethod
    def fit(
        cls,
        t: ArrayLike,
        position: ArrayLike,
        quat_wxyz: ArrayLike,
        n_basis: int = 50,
        *,
        alpha_p: float = 25.0,
        beta_p: float = 6.25,
        alpha_q: float = 25.0,
        beta_q: float = 6.25,
        alpha_s: float = 4.0,
        regularization: float = 1e-10,
        overlap: float = 0.8,
    ) -> CartesianDMP:
        """Learn a skill from a kinesthetic demonstration (eq. 1) that starts and ends at rest.

        Args:
            t: sample times [s], (T,), strictly increasing.
            position: TCP positions [m], world frame, (T, 3).
            quat_wxyz: TCP orientations, (T, 4); signs may jump (made continuous).
            n_basis: Gaussians per dimension (eq. 8).
            alpha_p, beta_p, alpha_q, beta_q: gains of eq. 3; alpha_s: eq. 5.
            regularization, overlap: see :meth:`PositionDMP.fit`.

        Raises:
            DemonstrationError: malformed demonstration. ConfigurationError: parameters.
        """
        tt = _checks.demo_time(t)
        pos = PositionDMP.fit(
            tt,
            _checks.demo_values(position, tt.shape[0], "position", 3),
            n_basis,
            alpha=alpha_p,
            beta=beta_p,
            alpha_s=alpha_s,
            regularization=regularization,
            overlap=overlap,
        )
        ori = QuaternionDMP.fit(
            tt,
            quat_wxyz,
            n_basis,
            alpha=alpha_q,
            beta=beta_q,
            alpha_s=alpha_s,
            regularization=regularization,
            overlap=overlap,
        )
        ori = QuaternionDMP(
            ori.weights, ori.start, ori.goal, ori.tau, ori.alpha, ori.beta, pos.canonical, pos.basis
        )
        return cls(pos, ori, pos.start, ori.start, pos.goal, ori.goal, np.eye(3), np.eye(3))

    # --- views --------------------------------------------------------------------
    @property
    def tau(self) -> float:
        """Time constant = duration of the demonstration [s]."""
        return self.position.tau

    @property
    def canonical(self) -> CanonicalSystem:
        """The shared phase (eq. 5)."""
        return self.position.canonical

    @property
    def basis(self) -> RadialBasis:
        """The shared Gaussians (eq. 8)."""
        return self.position.rbf

    @property
    def start(self) -> Pose:
        """Start pose ``T_world_tcp`` of this instance."""
        return Pose(self.start_position, self.start_quat_wxyz)

    @property
    def goal(self) -> Pose:
        """Goal pose ``T_world_tcp`` of this instance."""
        return Pose(self.goal_position, self.goal_quat_wxyz)

    def forcing(self, s: ArrayLike) -> FloatArray:
        """Rotated forcing terms ``[R_p f_p(s), R_q f_q(s)]`` (eq. 9), (...,) -> (..., 6)."""
        feats = self.basis.features(s)
        return np.concatenate(
            [
                feats @ self.position.weights @ self.rotation_position.T,
                feats @ self.orientation.weights @ self.rotation_orientation.T,
            ],
            axis=-1,
        )

    # --- rollouts -----------------------------------------------------------------
    def rollout(
        self, dt: float = 0.002, tau: float | None = None, *, t_end: float | None = None
    ) -> CartesianTrajectory:
        """Integrate from rest at :attr:`start` to :attr:`goal` (eqs. 3-5, 9).

        Args:
            dt: step [s] (> 0).
            tau: time constant of the run [s]; ``None``: :attr:`tau`.
            t_end: last sample [s]; ``None``: ``tau``.

        Returns:
            Samples at ``t = 0, dt, ..., t_end``.
        """
        dt = _checks.positive(dt, "dt")
        tau = self.tau if tau is None else _checks.positive(tau, "tau")
        t_end = tau if t_end is None else _checks.positive(t_end, "t_end")
        t = np.arange(_checks.n_steps(t_end, dt), dtype=np.float64) * dt
        phi = self.forcing(self.canonical.phase(t, tau))
        pos, ori = self.position, self.orientation
        p, z = rollout_position(
            self.start_position,
            np.zeros(3),
            self.goal_position,
            phi[:, :3],
            dt=dt,
            tau=tau,
            alpha=pos.alpha,
            beta=pos.beta,
        )
        q, eta = rollout_quaternion(
            self.start_quat_wxyz,
            np.zeros(3),
            self.goal_quat_wxyz,
            phi[:, 3:],
            dt=dt,
            tau=tau,
            alpha=ori.alpha,
            beta=ori.beta,
        )
        tt = tau * tau
        acc = (pos.alpha * (pos.beta * (self.goal_position - p) - z) + phi[:, :3]) / tt
        err = orientation_error(self.goal_quat_wxyz, q)
        dw = (ori.alpha * (ori.beta * err - eta) + phi[:, 3:]) / tt
        return CartesianTrajectory(t, p, q, z / tau, eta / tau, acc, dw)

    def rollout_batch(
        self,
        goals_position: ArrayLike,
        goals_quat_wxyz: ArrayLike,
        dt: float = 0.002,
        method: Method = "rigid",
        *,
        tau: float | None = None,
        t_end: float | None = None,
    ) -> CartesianTrajectoryBatch:
        """Roll the skill out to B goals at once, each as ``modulated(goal, method).rollout()``.

        Args:
            goals_position: [m], world frame, (B, 3).
            goals_quat_wxyz: (B, 4).
            dt, tau, t_end: as :meth:`rollout`.
            method: ``"rigid"`` or ``"paper"`` (start ``p0 + p_T``, ``q_T q0``).

        Returns:
            Arrays of shape (B, N, ...); see :func:`timbertwin.dmp.batch.rollout_batch`.
        """
        return batch.rollout_batch(
            self, goals_position, goals_quat_wxyz, dt, method, tau=tau, t_end=t_end
        )

    # --- modulation (eqs. 9-15) -------------------------------------------------------
    def modulated(
        self, goal: Pose, method: Method = "rigid", *, start: Pose | None = None
    ) -> CartesianDMP:
        """The skill moved to a new goal pose (eqs. 9-15; docs/method.md, "Start pose").

        Always relative to the learned demonstration (modulating a modulated skill
        equals modulating the learned one).

        Args:
            goal: new goal ``T_world_tcp``.
            method: ``"rigid"``: re-pose the whole demonstration with the goal frame,
                ``T = T_goal_new @ inv(T_goal_train)``, ``R_p = R_q = R(q_T)`` (exactly
                equivariant). ``"paper"``: eqs. 9-15 as written.
            start: ``"paper"`` only: the actual start pose (default ``p0 + p_T``,
                ``q_T q0``). Its quaternion sign is aligned so that the motion turns the
                same way round as the demonstration.

        Raises:
            ConfigurationError: unknown method, or ``start`` given with ``"rigid"``.
        """
        _check_method(method)
        if not isinstance(goal, Pose):
            raise ConfigurationError(f"goal must be a Pose, got {type(goal).__name__}")
        pos, ori = self.position, self.orientation
        gq = goal.quat_wxyz
        r, q_t, trans = rigid_map(pos.goal, ori.goal, goal.position, gq)
        if method == "rigid":
            if start is not None:
                raise ConfigurationError(
                    "method='rigid' derives the start from the goal; pass start only with "
                    "method='paper'"
                )
            p0 = r @ pos.start + trans
            q0 = quat_mul(q_t, ori.start)
            r_p = r_q = r
        else:
            if start is None:
                p0 = pos.start + (goal.position - pos.goal)  # p0 + p_T (eq. 10)
                q0 = quat_mul(q_t, ori.start)  # q_T q0 (eq. 11)
            else:
                p0 = start.position
                q0 = align_quat_sign(start.quat_wxyz, gq, float(np.dot(ori.goal, ori.start)))
            r_p, r_q = paper_rotations(
                pos.start, ori.start, pos.goal, ori.goal, p0, q0, goal.position, gq
            )
        return CartesianDMP(pos, ori, p0, q0, goal.position, gq, r_p, r_q)

    # --- step-wise API --------------------------------------------------------------
    @property
    def step_kernel(self) -> stepping.StepKernel:
        """The constants of :meth:`step` (package-internal; see :mod:`.stepping`).

        It holds the DMP's one piece of mutable state, an explicit one-entry cache of
        the forcing (:class:`~timbertwin.dmp.stepping.ForcingCache`), which changes no
        number: :func:`dataclasses.replace` gives a copy with its own, empty cache.
        """
        return self._kernel

    def initial_state(
        self, start: Pose | None = None, *, tau: float | None = None
    ) -> CartesianDMPState:
        """A state at rest at ``t = 0`` (default start: :attr:`start`).

        Args:
            start: another start pose; its quaternion sign is aligned with the goal as
                in :func:`~timbertwin.dmp.quaternion.align_quat_sign`.
            tau: time constant of the run [s] (default :attr:`tau`).
        """
        tau = self.tau if tau is None else _checks.positive(tau, "tau")
        if start is None:
            p0, q0 = self.start_position.copy(), self.start_quat_wxyz.copy()
        else:
            ref = float(np.dot(self.orientation.goal, self.orientation.start))
            p0 = start.position.copy()
            q0 = align_quat_sign(start.quat_wxyz.copy(), self.goal_quat_wxyz, ref)
        return CartesianDMPState(
            0.0,
            1.0,
            tau,
            p0,
            np.zeros(3),
            q0,
            np.zeros(3),
            self.goal_position.copy(),
            self.goal_quat_wxyz.copy(),
            self.forcing(1.0),
            self.basis.n_basis,
        )

    def is_done(self, state: CartesianDMPState, settle: float = 0.0) -> bool:
        """True once ``state.t >= state.tau + settle`` [s]."""
        return state.t >= state.tau + settle

    def step(
        self, state: CartesianDMPState, dt: float, coupling: ArrayLike | None = None
    ) -> CartesianDMPState:
        """Advance ``state`` in place by ``dt`` [s] (the scheme of :mod:`.integrate`).

        Identical, up to rounding, to :meth:`rollout` at the same ``dt``.

        Args:
            state: from :meth:`initial_state`; updated in place and returned.
            dt: step [s] (> 0).
            coupling: ``[F_c, M_c]`` (6,) added to the right-hand sides of eq. 9 (units of
                ``tau dz`` [m] and ``tau deta`` [rad]), world frame, held over the step;
                e.g. :meth:`ForceCoupling.update`.
        """
        return stepping.step(self._kernel, state, dt, coupling)

    # --- serialisation ------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """Plain dict of lists and floats; ``from_dict(to_dict())`` is exact."""
        return serialization.to_dict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> CartesianDMP:
        """Inverse of :meth:`to_dict`. Raises :class:`SkillError` on a malformed dict."""
        return serialization.from_dict(cls, d)

    def to_json(self) -> str:
        """:meth:`to_dict` as JSON (floats written with ``repr``: exact)."""
        return serialization.to_json(self)

    @classmethod
    def from_json(cls, s: str) -> CartesianDMP:
        """Inverse of :meth:`to_json`. Raises :class:`SkillError` on malformed JSON."""
        return serialization.from_json(cls, s)

    def transform_demonstration(
        self, position: ArrayLike, quat_wxyz: ArrayLike, goal: Pose
    ) -> tuple[FloatArray, FloatArray]:
        """Re-pose a path (T, 3), (T, 4) rigidly with ``T_goal_new @ inv(T_goal_train)``."""
        r, q_t, trans = rigid_map(
            self.position.goal, self.orientation.goal, goal.position, goal.quat_wxyz
        )
        p = np.asarray(position, dtype=np.float64) @ r.T + trans
        return p, quat_mul(q_t, np.asarray(quat_wxyz, dtype=np.float64))


def _check_method(method: str) -> None:
    if method not in _METHODS:
        raise ConfigurationError(f"method must be one of {_METHODS}, got {method!r}")
