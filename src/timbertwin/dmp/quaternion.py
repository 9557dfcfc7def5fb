"""Unit-quaternion DMP (eqs. 3-8, orientation part; Ude et al. 2014)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from timbertwin.dmp import _checks
from timbertwin.dmp.canonical import CanonicalSystem, RadialBasis
from timbertwin.dmp.integrate import orientation_error, rollout_quaternion
from timbertwin.dmp.learning import demo_features, fit_weights, orientation_targets
from timbertwin.dmp.trajectory import QuaternionTrajectory
from timbertwin.errors import ConfigurationError
from timbertwin.spatial import FloatArray, check_quat_wxyz


def align_quat_sign(q: FloatArray, goal: FloatArray, reference_w: float) -> FloatArray:
    """Return ``q`` or ``-q`` so that ``w`` of ``goal * conj(q)`` has the sign of ``reference_w``.

    The orientation error ``2 log(g conj(q))`` is taken without sign canonicalisation
    (Ude 2014), which lets a skill turn by more than 180°; the sign of a new start
    then chooses the way round. Aligning it with the demonstration's
    ``g_train conj(q0_train)`` makes ``q`` and ``-q`` give the same motion.
    """
    w = float(np.dot(goal, q))  # = w of goal * conj(q)
    if w * reference_w < 0.0:
        return -q
    return q


@dataclass(frozen=True, eq=False)
class QuaternionDMP:
    """A learned orientation movement (eqs. 3-4, orientation; Ude et al. 2014).

    ``tau deta = alpha (beta 2 log(g conj(q)) - eta) + f(s)``, ``tau dq = 1/2 eta * q``,
    with ``eta = tau omega`` and ``omega`` the world-frame angular velocity.

    Attributes:
        weights: (K, 3); start, goal: ``quat_wxyz`` (4,); tau [s]; alpha, beta;
        canonical (eq. 5); basis (eq. 8).
    """

    weights: FloatArray
    start: FloatArray
    goal: FloatArray
    tau: float
    alpha: float = 25.0
    beta: float = 6.25
    canonical: CanonicalSystem = field(default_factory=CanonicalSystem)
    basis: RadialBasis | None = None

    def __post_init__(self) -> None:
        w = np.array(self.weights, dtype=np.float64)
        if w.ndim != 2 or w.shape[1] != 3:
            raise ConfigurationError(f"weights must have shape (K, 3), got {w.shape}")
        object.__setattr__(self, "weights", w)
        object.__setattr__(self, "start", _checks.unit_quat(self.start, "start"))
        object.__setattr__(self, "goal", _checks.unit_quat(self.goal, "goal"))
        object.__setattr__(self, "tau", _checks.positive(self.tau, "tau"))
        object.__setattr__(self, "alpha", _checks.positive(self.alpha, "alpha"))
        object.__setattr__(self, "beta", _checks.positive(self.beta, "beta"))
        if self.basis is None:
            object.__setattr__(
                self, "basis", RadialBasis.spaced_in_time(w.shape[0], self.canonical)
            )
        if self.rbf.n_basis != w.shape[0]:
            raise ConfigurationError(
                f"weights have {w.shape[0]} rows but the basis has {self.rbf.n_basis} functions"
            )
        for a in (self.weights, self.start, self.goal):
            a.setflags(write=False)

    @property
    def rbf(self) -> RadialBasis:
        """The basis (never None after construction)."""
        assert self.basis is not None
        return self.basis

    @classmethod
    def fit(
        cls,
        t: ArrayLike,
        quat_wxyz: ArrayLike,
        n_basis: int = 50,
        *,
        alpha: float = 25.0,
        beta: float = 6.25,
        alpha_s: float = 4.0,
        regularization: float = 1e-10,
        overlap: float = 0.8,
    ) -> QuaternionDMP:
        """Learn from a demonstrated orientation path that starts and ends at rest.

        Args:
            t: sample times [s], (T,). quat_wxyz: (T, 4), any signs (made continuous).
            Others: as :meth:`PositionDMP.fit`.

        Raises:
            DemonstrationError: malformed ``t`` or quaternions (not unit, wrong shape).
            ConfigurationError: a parameter out of range.
        """
        tt = _checks.demo_time(t)
        q = _checks.demo_quaternions(quat_wxyz, tt.shape[0])
        canonical = CanonicalSystem(alpha_s)
        basis = RadialBasis.spaced_in_time(_checks.n_basis(n_basis), canonical, overlap)
        tau = float(tt[-1] - tt[0])
        alpha = _checks.positive(alpha, "alpha")
        beta = _checks.positive(beta, "beta")
        reg = _checks.non_negative(regularization, "regularization")
        f = orientation_targets(tt, q, tau, alpha, beta)
        w = fit_weights(demo_features(tt, canonical, basis), f, reg)
        return cls(w, q[0], q[-1], tau, alpha, beta, canonical, basis)

    def forcing(self, s: ArrayLike) -> FloatArray:
        """Forcing term ``f(s)`` (eqs. 6-7) at phases ``s`` (...,) -> (..., 3)."""
        return self.rbf.features(s) @ self.weights

    def rollout(
        self,
        dt: float = 0.002,
        tau: float | None = None,
        *,
        start: ArrayLike | None = None,
        goal: ArrayLike | None = None,
        t_end: float | None = None,
    ) -> QuaternionTrajectory:
        """Integrate on the sphere from rest at ``start`` to ``goal`` (``quat_wxyz``).

        A ``start`` given here is sign-aligned with :func:`align_quat_sign`, so ``q``
        and ``-q`` give the same motion. Args as :meth:`PositionDMP.rollout`.
        """
        dt = _checks.positive(dt, "dt")
        tau = self.tau if tau is None else _checks.positive(tau, "tau")
        t_end = tau if t_end is None else _checks.positive(t_end, "t_end")
        g = self.goal if goal is None else check_quat_wxyz(goal, name="goal")
        ref_w = float(np.dot(self.goal, self.start))
        if goal is not None:
            g = align_quat_sign(g, self.goal, 1.0)
        q0 = self.start if start is None else check_quat_wxyz(start, name="start")
        q0 = align_quat_sign(q0, g, ref_w)
        t = np.arange(_checks.n_steps(t_end, dt), dtype=np.float64) * dt
        phi = self.forcing(self.canonical.phase(t, tau))
        q, eta = rollout_quaternion(
            q0, np.zeros(3), g, phi, dt=dt, tau=tau, alpha=self.alpha, beta=self.beta
        )
        err = orientation_error(g, q)
        deta = (self.alpha * (self.beta * err - eta) + phi) / (tau * tau)
        return QuaternionTrajectory(t, q, eta / tau, deta)
