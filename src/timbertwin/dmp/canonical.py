"""The canonical system (eq. 5) and the radial basis functions of the forcing term (eqs. 6-8)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from timbertwin.dmp import _checks
from timbertwin.errors import ConfigurationError
from timbertwin.spatial import FloatArray


@dataclass(frozen=True)
class CanonicalSystem:
    """Phase ``s`` of a DMP: ``tau ds/dt = -alpha_s s``, ``s(0) = 1`` (eq. 5).

    The phase is integrated exactly, ``s(t) = exp(-alpha_s t / tau)``, so it carries no
    discretisation error and a step-wise run and a full rollout see the same phase.

    Attributes:
        alpha_s: decay rate (> 0); at ``t = tau`` the phase is ``exp(-alpha_s)``.
    """

    alpha_s: float = 4.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "alpha_s", _checks.positive(self.alpha_s, "alpha_s"))

    def phase(self, t: ArrayLike, tau: float) -> FloatArray:
        """Phase ``s(t)`` for times ``t`` [s] (any shape) and time constant ``tau`` [s]."""
        return np.exp(-self.alpha_s * np.asarray(t, dtype=np.float64) / tau)

    def phase_scalar(self, t: float, tau: float) -> float:
        """Phase at one time ``t`` [s] (a Python float, for control loops)."""
        return math.exp(-self.alpha_s * t / tau)

    def time(self, s: ArrayLike, tau: float) -> FloatArray:
        """Inverse of :meth:`phase`: the time [s] at which the phase equals ``s`` (0 < s <= 1)."""
        return -tau * np.log(np.asarray(s, dtype=np.float64)) / self.alpha_s


@dataclass(frozen=True, eq=False)
class RadialBasis:
    """Gaussian basis in the phase, ``psi_k(s) = exp(-h_k (s - c_k)^2)`` (eq. 8).

    The forcing term is ``f(s) = sum_k psi_k(s) w_k / sum_k psi_k(s) * s`` (eqs. 6-7);
    :meth:`features` returns the factor multiplying ``w``.

    Attributes:
        centers: ``c_k``, shape (K,), in the phase (0, 1].
        widths: ``h_k`` (> 0), shape (K,).
    """

    centers: FloatArray
    widths: FloatArray

    def __post_init__(self) -> None:
        c = np.array(self.centers, dtype=np.float64)
        h = np.array(self.widths, dtype=np.float64)
        if c.ndim != 1 or c.shape != h.shape or c.shape[0] < 2:
            raise ConfigurationError(
                "basis centers and widths must be 1-D of the same length >= 2, "
                f"got shapes {c.shape} and {h.shape}"
            )
        if not (np.all(np.isfinite(c)) and np.all(np.isfinite(h)) and np.all(h > 0)):
            raise ConfigurationError("basis centers must be finite and widths > 0")
        c.setflags(write=False)
        h.setflags(write=False)
        object.__setattr__(self, "centers", c)
        object.__setattr__(self, "widths", h)

    @classmethod
    def spaced_in_time(
        cls, n_basis: int, canonical: CanonicalSystem, overlap: float = 0.8
    ) -> RadialBasis:
        """``n_basis`` Gaussians whose centres are equally spaced in time over [0, tau].

        ``c_k = exp(-alpha_s k / (K - 1))``; neighbouring Gaussians cross at height
        ``overlap``: ``h_k = -4 ln(overlap) / (c_{k+1} - c_k)^2`` (the last one copies
        its neighbour's width).

        Args:
            n_basis: K >= 2.
            canonical: the phase whose decay places the centres.
            overlap: height in (0, 1) at which neighbours cross.
        """
        k = _checks.n_basis(n_basis)
        if not 0.0 < overlap < 1.0:
            raise ConfigurationError(f"overlap must be in (0, 1), got {overlap!r}")
        c = np.exp(-canonical.alpha_s * np.linspace(0.0, 1.0, k))
        dc = np.abs(np.diff(c))
        h = -4.0 * math.log(overlap) / dc**2
        return cls(c, np.append(h, h[-1]))

    @property
    def n_basis(self) -> int:
        """Number of basis functions K."""
        return int(self.centers.shape[0])

    def features(self, s: ArrayLike) -> FloatArray:
        """``psi_k(s) s / sum_j psi_j(s)`` for phases ``s`` (...,) -> (..., K) (eqs. 6-8)."""
        ss = np.asarray(s, dtype=np.float64)[..., None]
        d = ss - self.centers
        # Subtracting the largest exponent leaves the normalised value unchanged and
        # keeps it finite far from every centre.
        expo = -self.widths * d * d
        expo -= expo.max(axis=-1, keepdims=True)
        psi = np.exp(expo)
        return np.asarray(psi * (ss / psi.sum(axis=-1, keepdims=True)), dtype=np.float64)
