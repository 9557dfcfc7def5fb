"""Position DMP for any number of dimensions (eqs. 3-8)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from timbertwin.dmp import _checks
from timbertwin.dmp.canonical import CanonicalSystem, RadialBasis
from timbertwin.dmp.integrate import rollout_position
from timbertwin.dmp.learning import demo_features, fit_weights, position_targets
from timbertwin.dmp.trajectory import PositionTrajectory
from timbertwin.errors import ConfigurationError
from timbertwin.spatial import FloatArray


@dataclass(frozen=True, eq=False)
class PositionDMP:
    """A learned point-to-point movement in n dimensions (eqs. 3-8).

    ``tau dz = alpha (beta (g - y) - z) + f(s)``, ``tau dy = z``, with the forcing term
    ``f(s)`` of eqs. 6-8 and the phase of eq. 5. Build it with :meth:`fit`.

    Attributes:
        weights: forcing-term weights ``w``, (K, n).
        start: ``y0``, (n,); goal: ``g``, (n,).
        tau: time constant = duration of the demonstration [s].
        alpha, beta: gains of eq. 3 (critically damped when ``alpha = 4 beta``).
        canonical: the phase (eq. 5); basis: the Gaussians (eq. 8).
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
        if w.ndim != 2:
            raise ConfigurationError(f"weights must have shape (K, n), got {w.shape}")
        n = w.shape[1]
        object.__setattr__(self, "weights", w)
        object.__setattr__(self, "start", _checks.vector(self.start, n, "start"))
        object.__setattr__(self, "goal", _checks.vector(self.goal, n, "goal"))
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

    @property
    def n_dims(self) -> int:
        """Number of dimensions n."""
        return int(self.weights.shape[1])

    @classmethod
    def fit(
        cls,
        t: ArrayLike,
        y: ArrayLike,
        n_basis: int = 50,
        *,
        alpha: float = 25.0,
        beta: float = 6.25,
        alpha_s: float = 4.0,
        regularization: float = 1e-10,
        overlap: float = 0.8,
    ) -> PositionDMP:
        """Learn from a demonstration that starts and ends at rest.

        Args:
            t: sample times [s], (T,), strictly increasing (T >= 3).
            y: positions (T, n) or (T,) for n = 1.
            n_basis: K, Gaussians per dimension (>= 2).
            alpha, beta: gains of eq. 3; alpha_s: phase decay of eq. 5.
            regularization: ridge factor, relative to the features' scale (>= 0).
            overlap: height at which neighbouring Gaussians cross, in (0, 1).

        Raises:
            DemonstrationError: malformed ``t`` or ``y``.
            ConfigurationError: a parameter out of range.
        """
        tt = _checks.demo_time(t)
        yy = _checks.demo_values(y, tt.shape[0], "y", None)
        canonical = CanonicalSystem(alpha_s)
        basis = RadialBasis.spaced_in_time(_checks.n_basis(n_basis), canonical, overlap)
        tau = float(tt[-1] - tt[0])
        alpha = _checks.positive(alpha, "alpha")
        beta = _checks.positive(beta, "beta")
        reg = _checks.non_negative(regularization, "regularization")
        f = position_targets(tt, yy, tau, alpha, beta)
        w = fit_weights(demo_features(tt, canonical, basis), f, reg)
        return cls(w, yy[0], yy[-1], tau, alpha, beta, canonical, basis)

    def forcing(self, s: ArrayLike) -> FloatArray:
        """Forcing term ``f(s)`` (eqs. 6-7) at phases ``s`` (...,) -> (..., n)."""
        return self.rbf.features(s) @ self.weights

    def rollout(
        self,
        dt: float = 0.002,
        tau: float | None = None,
        *,
        start: ArrayLike | None = None,
        goal: ArrayLike | None = None,
        t_end: float | None = None,
    ) -> PositionTrajectory:
        """Integrate from rest at ``start`` to ``goal`` (defaults: the demonstration's).

        Args:
            dt: step [s] (> 0).
            tau: time constant [s]; ``None``: the demonstration's. Doubling it runs the
                same path at half the speed.
            start, goal: (n,) overrides.
            t_end: last sample time [s]; ``None``: ``tau``.

        Returns:
            Samples at ``t = 0, dt, ..., t_end``.
        """
        dt = _checks.positive(dt, "dt")
        tau = self.tau if tau is None else _checks.positive(tau, "tau")
        t_end = tau if t_end is None else _checks.positive(t_end, "t_end")
        n = self.n_dims
        y0 = self.start if start is None else _checks.vector(start, n, "start")
        g = self.goal if goal is None else _checks.vector(goal, n, "goal")
        t = np.arange(_checks.n_steps(t_end, dt), dtype=np.float64) * dt
        phi = self.forcing(self.canonical.phase(t, tau))
        y, z = rollout_position(
            y0, np.zeros(n), g, phi, dt=dt, tau=tau, alpha=self.alpha, beta=self.beta
        )
        ydd = (self.alpha * (self.beta * (g - y) - z) + phi) / (tau * tau)
        return PositionTrajectory(t, y, z / tau, ydd)
