"""An independent reference: the ground-structure linear programme for least volume.

Plastic layout optimisation (Dorn, Gomory & Greenberg 1964; Gilbert & Tyas 2003):
on a grid of candidate nodes with every pair joined by a candidate bar, find
tensions ``t = t⁺ - t⁻`` that minimise ``Σ L_m (t⁺_m + t⁻_m) / σ`` subject to nodal
equilibrium ``B (t⁺ - t⁻) = -f`` and ``t⁺, t⁻ ≥ 0``. Solved with scipy's HiGHS. Its
volume is an upper bound on Michell's continuum optimum for the same support and
load, and it converges to it as the grid is refined.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from timbertwin.design.michell import IntArray, MichellNet
from timbertwin.errors import DesignError
from timbertwin.spatial import FloatArray


@dataclass(frozen=True, eq=False)
class GroundStructureResult:
    """Optimal ground structure: ``volume_m3``, bar ``members`` (K, 2), ``forces_n`` (K,)."""

    volume_m3: float
    nodes_m: FloatArray
    members: IntArray
    forces_n: FloatArray
    n_candidates: int


def ground_structure_lp(
    nodes_m: ArrayLike,
    supports: ArrayLike,
    loads_n: ArrayLike,
    *,
    stress_pa: float = 1.0,
    allowed: Callable[[FloatArray, FloatArray], bool] | None = None,
    keep_tol: float = 1e-9,
) -> GroundStructureResult:
    """Least-volume truss on fully connected candidate nodes (HiGHS).

    Args:
        nodes_m: candidate nodes ``(N, 2)`` [m].
        supports: indices of pinned nodes.
        loads_n: nodal loads ``(N, 2)`` [N].
        stress_pa: allowable stress in tension and compression [Pa].
        allowed: optional ``(p, q) -> bool`` filter for the candidate bar p-q
            (e.g. bars through a rigid support disc are not allowed).
        keep_tol: bars whose ``|t|`` is below ``keep_tol * max|t|`` are dropped from
            the returned layout (not from the volume).
    """
    from scipy.optimize import linprog
    from scipy.sparse import coo_matrix

    nodes = np.asarray(nodes_m, dtype=np.float64)
    loads = np.asarray(loads_n, dtype=np.float64)
    sup = set(np.asarray(supports, dtype=np.int64).tolist())
    n = nodes.shape[0]
    if nodes.ndim != 2 or nodes.shape[1] != 2 or loads.shape != nodes.shape or not sup:
        raise DesignError("ground structure needs nodes (N, 2), loads (N, 2) and >= 1 support")
    ii, jj = np.triu_indices(n, k=1)
    if allowed is not None:
        keep = np.array([allowed(nodes[a], nodes[b]) for a, b in zip(ii, jj, strict=True)])
        ii, jj = ii[keep], jj[keep]
    vec = nodes[jj] - nodes[ii]
    length = np.linalg.norm(vec, axis=1)
    unit = vec / length[:, None]
    free = [k for k in range(n) if k not in sup]
    row = {k: r for r, k in enumerate(free)}
    rows: list[int] = []
    cols: list[int] = []
    vals: list[float] = []
    for m, (a, b) in enumerate(zip(ii, jj, strict=True)):
        for node, sign in ((int(a), 1.0), (int(b), -1.0)):
            if node in row:
                r = 2 * row[node]
                rows += [r, r + 1]
                cols += [m, m]
                vals += [sign * unit[m, 0], sign * unit[m, 1]]
    k = ii.size
    B = coo_matrix((vals, (rows, cols)), shape=(2 * len(free), k)).tocsr()
    from scipy.sparse import hstack

    A_eq = hstack([B, -B]).tocsr()
    b_eq = -loads[free].reshape(-1)
    c = np.concatenate([length, length]) / stress_pa
    res = linprog(c, A_eq=A_eq, b_eq=b_eq, bounds=(0, None), method="highs")
    if res.status != 0:
        raise DesignError(f"ground structure LP failed: {res.message}")
    t = res.x[:k] - res.x[k:]
    big = np.abs(t) > keep_tol * max(float(np.max(np.abs(t))), 1e-300)
    return GroundStructureResult(
        volume_m3=float(res.fun),
        nodes_m=nodes,
        members=np.stack([ii[big], jj[big]], axis=1).astype(np.int64),
        forces_n=t[big],
        n_candidates=int(k),
    )


def _segment_point_distance(p: FloatArray, q: FloatArray, c: FloatArray) -> float:
    d = q - p
    s = float(np.clip((c - p) @ d / (d @ d), 0.0, 1.0))
    return float(np.linalg.norm(p + s * d - c))


def ground_structure_for_net(
    net: MichellNet,
    tip_force_n: ArrayLike = (0.0, -1000.0),
    *,
    nx: int = 12,
    ny: int = 9,
    stress_pa: float = 1.0,
) -> GroundStructureResult:
    """The ground-structure LP on the same support and load as ``net``.

    The candidate grid ``nx × ny`` covers the net's bounding box (plus the load node):
    for a ``"hencky"`` net the pins ``A``, ``B`` are the supports and the wall column
    is part of the grid; for a ``"spiral"`` net grid points inside the support disc
    are removed, ``ny`` support nodes are spread over the disc's half circle facing
    the load, and bars through the disc are not allowed.
    """
    if nx < 2 or ny < 2:
        raise DesignError(f"ground-structure grid must be at least 2 x 2, got {nx} x {ny}")
    f = np.asarray(tip_force_n, dtype=np.float64)
    lo = net.nodes_m.min(axis=0)
    hi = net.nodes_m.max(axis=0)
    xs = np.linspace(lo[0], hi[0], nx)
    ys = np.linspace(lo[1], hi[1], ny)
    grid = np.array([(x, y) for x in xs for y in ys])
    load = net.nodes_m[net.load_node]
    allowed: Callable[[FloatArray, FloatArray], bool] | None = None
    if net.kind == "hencky":
        pins = net.nodes_m[net.supports]
        grid = grid[np.min(np.linalg.norm(grid[:, None] - pins[None], axis=2), axis=1) > 1e-9]
        nodes = np.concatenate([pins, grid])
        supports = np.arange(pins.shape[0])
    else:
        c = net.support_centre_m
        r0 = net.support_radius_m
        grid = grid[np.linalg.norm(grid - c, axis=1) > r0 * (1 + 1e-6)]
        th = np.linspace(-math.pi / 2, math.pi / 2, max(ny, 3))
        rim = c + r0 * np.stack([np.cos(th), np.sin(th)], axis=1)
        nodes = np.concatenate([rim, grid])
        supports = np.arange(rim.shape[0])

        def allowed(p: FloatArray, q: FloatArray) -> bool:
            return _segment_point_distance(p, q, c) >= r0 * (1 - 1e-6)

    d_load = np.linalg.norm(nodes - load, axis=1)
    if d_load.min() > 1e-9:
        nodes = np.concatenate([nodes, load[None]])
        i_load = nodes.shape[0] - 1
    else:
        i_load = int(np.argmin(d_load))
    loads = np.zeros_like(nodes)
    loads[i_load] = f
    return ground_structure_lp(nodes, supports, loads, stress_pa=stress_pa, allowed=allowed)
