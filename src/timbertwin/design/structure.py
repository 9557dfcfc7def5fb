"""Axial forces of a pin-jointed plane net and the timber stress check.

The nets of :mod:`timbertwin.design.michell` are statically determinate: the
equilibrium matrix ``B`` (2 free-node equations per node × one unknown per member)
is square and regular, and the member forces ``t`` (tension positive) [N] solve
``B t = -f`` with ``f`` the external nodal forces. Timber resistance follows
EN 338:2016 strength classes and EN 1995-1-1 (Eurocode 5): design strength
``f_d = k_mod f_k / γ_M`` (eq. 2.14), compression with the buckling factor ``k_c``
(eqs. 6.25-6.29).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from timbertwin.design.michell import IntArray, MichellNet
from timbertwin.errors import DesignError
from timbertwin.spatial import FloatArray


def equilibrium_matrix(net: MichellNet) -> FloatArray:
    """``B`` of shape ``(2 F, M)``: column m holds the unit forces of member m.

    Rows ``2k, 2k+1`` are the x, y equations of free node ``net.free_nodes[k]``; a
    tension ``t_m`` pulls each end node towards the other, so ``B t + f = 0``.
    """
    free = net.free_nodes
    row_of = {int(node): k for k, node in enumerate(free)}
    vec = net.member_vectors()
    unit = vec / np.linalg.norm(vec, axis=1, keepdims=True)
    B = np.zeros((2 * free.size, net.n_members))
    for m, (a, b) in enumerate(net.members):
        if int(a) in row_of:
            B[2 * row_of[int(a)] : 2 * row_of[int(a)] + 2, m] += unit[m]
        if int(b) in row_of:
            B[2 * row_of[int(b)] : 2 * row_of[int(b)] + 2, m] -= unit[m]
    return B


def nodal_load(net: MichellNet, tip_force_n: ArrayLike) -> FloatArray:
    """External nodal forces ``(N, 2)`` [N]: ``tip_force_n`` (2,) at the load node."""
    f = np.asarray(tip_force_n, dtype=np.float64)
    if f.shape != (2,) or not np.all(np.isfinite(f)):
        raise DesignError(f"tip force must be 2 finite values [N] in the truss plane, got {f}")
    loads = np.zeros((net.n_nodes, 2))
    loads[net.load_node] = f
    return loads


def member_forces(net: MichellNet, tip_force_n: ArrayLike = (0.0, -1000.0)) -> FloatArray:
    """Axial member forces ``(M,)`` [N], tension positive, for a tip load.

    Args:
        net: a statically determinate net.
        tip_force_n: the load ``(2,)`` [N] at ``net.load_node`` in the truss plane
            (default 1 kN downwards, the paper's vertical point load at full span).

    Raises:
        DesignError: the net is not statically determinate or is a mechanism.
    """
    B = equilibrium_matrix(net)
    f = nodal_load(net, tip_force_n)[net.free_nodes].reshape(-1)
    if B.shape[0] != B.shape[1]:
        raise DesignError(
            f"the {net.kind} net is not statically determinate: {B.shape[1]} members for "
            f"{B.shape[0]} free degrees of freedom"
        )
    cond = np.linalg.cond(B)
    if not np.isfinite(cond) or cond > 1e10:
        raise DesignError(f"the {net.kind} net is a mechanism (condition number {cond:.3g})")
    return np.asarray(np.linalg.solve(B, -f))


def equilibrium_residual_n(net: MichellNet, forces_n: ArrayLike, tip_force_n: ArrayLike) -> float:
    """Largest out-of-balance nodal force [N] over the free nodes."""
    B = equilibrium_matrix(net)
    f = nodal_load(net, tip_force_n)[net.free_nodes].reshape(-1)
    r = B @ np.asarray(forces_n, dtype=np.float64) + f
    return float(np.max(np.hypot(r[0::2], r[1::2])))


def layout_volume_m3(lengths_m: ArrayLike, forces_n: ArrayLike, stress_pa: float) -> float:
    """Michell's material volume ``Σ |t_m| L_m / σ`` [m³] at one allowable stress ``σ``."""
    if not stress_pa > 0:
        raise DesignError(f"allowable stress must be > 0 Pa, got {stress_pa}")
    return float(np.sum(np.abs(forces_n) * np.asarray(lengths_m)) / stress_pa)


@dataclass(frozen=True)
class StrengthClass:
    """Characteristic timber values (EN 338:2016 / EN 14080) in Pa and kg/m³."""

    name: str
    f_t0k_pa: float
    f_c0k_pa: float
    e_005_pa: float
    rho_mean_kg_m3: float
    gamma_m: float = 1.3
    beta_c: float = 0.2

    def __post_init__(self) -> None:
        for k in ("f_t0k_pa", "f_c0k_pa", "e_005_pa", "rho_mean_kg_m3", "gamma_m", "beta_c"):
            if not getattr(self, k) > 0:
                raise DesignError(f"StrengthClass.{k} must be > 0, got {getattr(self, k)}")


#: EN 338:2016 (solid softwood) and EN 14080 (glulam) characteristic values.
STRENGTH_CLASSES: dict[str, StrengthClass] = {
    "C16": StrengthClass("C16", 8.5e6, 17e6, 5.4e9, 370.0),
    "C24": StrengthClass("C24", 14.5e6, 21e6, 7.4e9, 420.0),
    "C30": StrengthClass("C30", 19e6, 24e6, 8.0e9, 460.0),
    "GL24h": StrengthClass("GL24h", 19.2e6, 24e6, 9.6e9, 420.0, gamma_m=1.25, beta_c=0.1),
}


def strength_class(name: str) -> StrengthClass:
    """Look up a strength class by name (``"C24"``, ...)."""
    try:
        return STRENGTH_CLASSES[name]
    except KeyError:
        raise DesignError(
            f"unknown strength class {name!r}; known: {', '.join(STRENGTH_CLASSES)}"
        ) from None


def buckling_factor(length_m: float, depth_m: float, sc: StrengthClass) -> float:
    """EN 1995-1-1 eqs. 6.21-6.29: ``k_c`` of a pinned column, radius ``depth/√12``."""
    slenderness = length_m / (depth_m / math.sqrt(12.0))
    lam_rel = slenderness / math.pi * math.sqrt(sc.f_c0k_pa / sc.e_005_pa)
    if lam_rel <= 0.3:
        return 1.0
    k = 0.5 * (1.0 + sc.beta_c * (lam_rel - 0.3) + lam_rel**2)
    return 1.0 / (k + math.sqrt(k * k - lam_rel * lam_rel))


@dataclass(frozen=True, eq=False)
class StressCheck:
    """Per-member stresses and utilisation; ``failing`` lists members with ratio > 1.

    Attributes:
        forces_n: axial forces ``(M,)`` [N], tension positive.
        stress_pa: axial stress on the net section ``(M,)`` [Pa].
        ratio: utilisation ``(M,)``: ``σ_t / f_t,d`` or ``|σ_c| / (k_c f_c,d)``.
        k_c: buckling factor ``(M,)`` (1 for tension members).
        failing: indices of members with ``ratio > 1``.
        strength: the strength class used.
    """

    forces_n: FloatArray
    stress_pa: FloatArray
    ratio: FloatArray
    k_c: FloatArray
    failing: IntArray
    strength: StrengthClass

    @property
    def max_ratio(self) -> float:
        """The largest utilisation."""
        return float(np.max(self.ratio)) if self.ratio.size else 0.0


def stress_check(
    forces_n: ArrayLike,
    lengths_m: ArrayLike,
    *,
    width_m: float = 0.06,
    height_m: float = 0.06,
    net_section_factor: float = 0.5,
    strength: StrengthClass | str = "C24",
    k_mod: float = 0.8,
) -> StressCheck:
    """Timber stress check of every member (EN 1995-1-1 6.1.2, 6.1.4, 6.3.2).

    Args:
        forces_n: axial forces ``(M,)`` [N], tension positive.
        lengths_m: buckling lengths ``(M,)`` [m] (the member chords).
        width_m, height_m: stud section [m].
        net_section_factor: remaining share of the section at a half-lap notch (0.5).
        strength: strength class or its name (default C24).
        k_mod: modification factor (0.8: service class 1-2, medium-term load).
    """
    sc = strength_class(strength) if isinstance(strength, str) else strength
    t = np.asarray(forces_n, dtype=np.float64)
    lengths = np.asarray(lengths_m, dtype=np.float64)
    if t.shape != lengths.shape or t.ndim != 1:
        raise DesignError(f"forces {t.shape} and lengths {lengths.shape} must be equal (M,)")
    if not (0 < net_section_factor <= 1 and width_m > 0 and height_m > 0 and 0 < k_mod <= 1.1):
        raise DesignError(
            "section sizes must be > 0, net section factor in (0, 1], k_mod in (0, 1.1]"
        )
    area = width_m * height_m * net_section_factor
    stress = t / area
    f_td = k_mod * sc.f_t0k_pa / sc.gamma_m
    f_cd = k_mod * sc.f_c0k_pa / sc.gamma_m
    k_c = np.array(
        [
            1.0 if f >= 0 else buckling_factor(float(L), min(width_m, height_m), sc)
            for f, L in zip(t, lengths, strict=True)
        ]
    )
    ratio = np.where(stress >= 0, stress / f_td, -stress / (k_c * f_cd))
    return StressCheck(t, stress, ratio, k_c, np.flatnonzero(ratio > 1.0).astype(np.int64), sc)
