"""Re-targeting the studs not yet built to the structure as built, all at once.

A layered cross-lap closes only if each of its two studs lies in the other's slot: the
slot in stud *b* is as wide as *a* plus the play on each side, so *a*'s centre line may
lie at most the play from the slot's centre, measured across *a*, less what a turn
``δ`` of *a* against *b* takes over the slot's length (*b*'s width): ``|d·n_a| +
(w_b/2)|δ| ≤ play``, and the same with the roles swapped. ``d`` is the in-plane
offset at the crossing between where the two studs put it.

Aiming each stud only at the partners already built (a rigid fit of its own crossings)
lets the errors pass on: a stud whose crossings are fixed by its partners may find that
the partners, built one after another, no longer agree within the play (a stud with
three partners has six such conditions and three planar degrees of freedom). So the twin
re-targets the whole rest of the structure after each stud it localizes: one planar
correction per stud not yet built (a translation in x, y and a turn about its design
centre), the least in total (the turn weighted by a lever), such that every layered
crossing not yet closed keeps each offset within ``margin_m`` (half the play; the other
half is left to the placement's and the localization's noise). An interlocking
joint is a crossing of the same form with the joint's own play: the inserted stud lies
between the receiving stud's shoulders, ``c`` (0.5 mm) from each, and its hole about
the neck, ``c`` from it, so it may turn against the receiving stud by up to ``2c`` over
the receiving stud's width (0.95°: 3-8 mm at a crossing 0.2-0.5 m away). The twin aims
within half that play (``interlock_margin_m``) and uses it: the turn that brings the
interlocking stud's later layered crossings where the structure needs them.
Crossings between two built studs are what they are. Where no correction keeps every
crossing within the margin, the one with the least largest excess over it. The stud
about to be placed (``now``) is not only kept within the margin at its crossings with
studs already built, which close now under the placement's noise, but centred in those
slots as well as the rest allows.

The conditions are linear in the corrections for small turns (a crossing 0.5 m from the
centre moves by 0.02 mm less than the linear model at 1°), so the solve is a linear
program (the least largest excess; then, for ``now``, the least largest offset) and then
a quadratic one (the least correction), both with SciPy. Units: metres, radians; world
frame, z up (the layer's plane is x, y).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from timbertwin.spatial import Pose, quat_wxyz_from_axis_angle

__all__ = [
    "AIM_MARGIN_M",
    "INTERLOCK_MARGIN_M",
    "LEVER_M",
    "Crossing",
    "Retarget",
    "crossings",
    "layered_crossings",
    "planar_correction",
    "planar_params",
    "retarget_structure",
    "slot_offsets",
]

#: How close the twin aims each slot offset of a layered crossing [m]: half the slot's
#: play (2 mm a side, ``PlanOptions.layered_clearance_m``), the other half left to the
#: placement's and the localization's noise. Chosen a priori, not tuned.
AIM_MARGIN_M = 0.001

#: How close the twin aims each offset of an interlocking joint [m]: half the joint's
#: clearance (``CrossLapJoint.clearance_m``, 0.5 mm), the other half left to the
#: insertion's own error. Chosen a priori, not tuned.
INTERLOCK_MARGIN_M = 0.25e-3

#: The lever that weighs a turn against a translation in the least correction [m]: a
#: stud's crossings lie 0.2-0.5 m from its centre. Chosen a priori, not tuned.
LEVER_M = 0.3


@dataclass(frozen=True)
class Crossing:
    """A joint between studs ``a`` (inserted) and ``b`` (receiving) at the design point
    ``p`` (x, y); ``n_a``, ``n_b`` the in-plane normals of their axes, ``w_a``, ``w_b``
    their widths; ``kind`` the plan's (``layered`` or ``interlocking``)."""

    joint: str
    a: str
    b: str
    p: tuple[float, float]
    n_a: tuple[float, float]
    n_b: tuple[float, float]
    w_a: float
    w_b: float
    kind: str = "layered"


def _normal(T: Pose) -> np.ndarray:
    x = np.asarray(T.rotation_matrix[:2, 0], float)
    x = x / max(float(np.linalg.norm(x)), 1e-12)
    return np.array([-x[1], x[0]])


def layered_crossings(plan: Any) -> list[Crossing]:
    """The plan's layered joints as :class:`Crossing`."""
    return [c for c in crossings(plan) if c.kind == "layered"]


def crossings(plan: Any) -> list[Crossing]:
    """The plan's joints, layered and interlocking, as :class:`Crossing`."""
    studs = {s.name: s for s in plan.studs}
    out = []
    for j in plan.joints:
        if j.kind not in ("layered", "interlocking"):
            continue
        if j.receiving not in studs or j.inserted not in studs:
            continue
        a, b = studs[j.inserted], studs[j.receiving]
        p = np.asarray(j.T_world_joint.position[:2], float)
        na, nb = _normal(a.T_world_stud), _normal(b.T_world_stud)
        out.append(
            Crossing(
                j.name,
                a.name,
                b.name,
                (float(p[0]), float(p[1])),
                (float(na[0]), float(na[1])),
                (float(nb[0]), float(nb[1])),
                float(a.width_m),
                float(b.width_m),
                str(j.kind),
            )
        )
    return out


def planar_params(T_design: Pose, T_measured: Pose) -> np.ndarray:
    """``(tx, ty, yaw)`` of a stud as localized against its design: the translation of
    its centre in x, y and the turn of its axis about world z."""
    d = np.asarray(T_measured.position, float) - np.asarray(T_design.position, float)
    x_d, x_m = T_design.rotation_matrix[:, 0], T_measured.rotation_matrix[:, 0]
    yaw = math.atan2(x_d[0] * x_m[1] - x_d[1] * x_m[0], x_d[0] * x_m[0] + x_d[1] * x_m[1])
    return np.array([float(d[0]), float(d[1]), yaw])


def planar_correction(T_design: Pose, T_measured: Pose) -> Pose:
    """The in-plane part of a localized stud's deviation, as a world-frame correction.

    A stud lies on its supports (or the layer below) at its design height; what the
    vision localization adds is where it lies in the layer: its position along x, y and
    its yaw. The correction ``C`` (``C @ T_design`` keeps the design's height, roll and
    pitch, and takes the measured x, y and yaw) moves a design frame on the stud, e.g.
    a joint's, to the stud as built. Its measured height, roll and pitch are not used:
    their noise (0.1° over a 0.5 m lever is 0.9 mm) would be larger than the seat's
    depth tolerance.
    """
    q = planar_params(T_design, T_measured)
    return _correction_pose(q, np.asarray(T_design.position[:2], float))


def _correction_pose(q: np.ndarray, c: np.ndarray) -> Pose:
    """The world-frame planar motion: turn ``q[2]`` about the point ``c``, then move
    by ``q[:2]``."""
    R = Pose((0.0, 0.0, 0.0), quat_wxyz_from_axis_angle((0.0, 0.0, 1.0), float(q[2])))
    cc = np.array([float(c[0]), float(c[1]), 0.0])
    return Pose((float(q[0]) + cc[0], float(q[1]) + cc[1], 0.0)) @ R @ Pose(-cc)


def _moved(q: np.ndarray, c: np.ndarray, p: np.ndarray) -> np.ndarray:
    cy, sy = math.cos(float(q[2])), math.sin(float(q[2]))
    v = p - c
    out: np.ndarray = c + q[:2] + np.array([cy * v[0] - sy * v[1], sy * v[0] + cy * v[1]])
    return out


def slot_offsets(
    cr: Crossing, q_a: np.ndarray, c_a: np.ndarray, q_b: np.ndarray, c_b: np.ndarray
) -> tuple[float, float]:
    """The two slot conditions' left-hand sides at a crossing [m] (``|d·n_a| +
    (w_b/2)|δ|``, ``|d·n_b| + (w_a/2)|δ|``), the studs corrected by ``q_a`` about
    ``c_a`` and ``q_b`` about ``c_b``."""
    p = np.asarray(cr.p, float)
    d = _moved(q_a, c_a, p) - _moved(q_b, c_b, p)
    delta = abs(float(q_a[2] - q_b[2]))
    return (
        abs(float(d @ np.asarray(cr.n_a))) + 0.5 * cr.w_b * delta,
        abs(float(d @ np.asarray(cr.n_b))) + 0.5 * cr.w_a * delta,
    )


@dataclass
class Retarget:
    """The re-targeted structure.

    Attributes:
        corrections: per stud not yet built, the world-frame correction ``C`` to aim it
            at (``C @ T_world_stud`` for the stud, the same for its grasp and path).
        params: the same as ``(tx, ty, yaw)`` about the stud's design centre.
        excess_m: the largest slot offset beyond the margin (0 when every crossing not
            yet closed can keep within it).
        worst: per stud not yet built, its largest slot offset [m] at layered crossings
            with studs already built, as aimed.
    """

    corrections: dict[str, Pose] = field(default_factory=dict)
    params: dict[str, np.ndarray] = field(default_factory=dict)
    excess_m: float = 0.0
    worst: dict[str, float] = field(default_factory=dict)


def retarget_structure(
    plan: Any,
    measured: Mapping[str, Pose],
    *,
    margin_m: float = AIM_MARGIN_M,
    interlock_margin_m: float = INTERLOCK_MARGIN_M,
    lever_m: float = LEVER_M,
    seen_at: Mapping[str, tuple[str, Pose]] | None = None,
    now: str | None = None,
) -> Retarget:
    """Where to aim every stud not yet built (see the module docstring).

    Args:
        plan: an :class:`~timbertwin.design.plan.AssemblyPlan`.
        measured: the studs built so far, by name: each one's pose as localized (world).
        margin_m: the largest slot offset aimed at, layered crossings.
        interlock_margin_m: the same for interlocking joints.
        lever_m: the turn's weight against a translation in the least correction.
        seen_at: by joint name, a built stud and its pose as seen by a look at that
            crossing (the position there within the localization's position noise, not
            its angle noise over the lever from the stud's centre); used for that
            crossing instead of ``measured``.
        now: the stud about to be placed: its crossings with studs already built, which
            close now under the placement's noise, are centred in their slots as well as
            the rest of the structure allows within its margin (the least largest
            offset), instead of only kept within the margin.
    """
    from scipy.optimize import linprog, minimize

    from timbertwin.errors import ConfigurationError

    if margin_m <= 0.0 or interlock_margin_m <= 0.0 or lever_m <= 0.0:
        raise ConfigurationError(
            "margin_m, interlock_margin_m and lever_m must be positive, got "
            f"{margin_m}, {interlock_margin_m}, {lever_m}"
        )
    studs = {s.name: s for s in plan.studs}
    centre = {n: np.asarray(s.T_world_stud.position[:2], float) for n, s in studs.items()}
    fixed: dict[str, np.ndarray] = {
        n: planar_params(studs[n].T_world_stud, T) for n, T in measured.items() if n in studs
    }
    # the free variables: one (tx, ty, yaw) about its design centre per stud not built
    free = sorted(n for n in studs if n not in fixed)
    col = {n: 3 * i for i, n in enumerate(free)}
    nv = 3 * len(free)
    seen = {
        j: (n, planar_params(studs[n].T_world_stud, T))
        for j, (n, T) in (seen_at or {}).items()
        if n in fixed
    }

    def fixed_q(n: str, joint: str = "") -> np.ndarray:
        if joint in seen and seen[joint][0] == n:
            return seen[joint][1]
        return fixed[n]

    rows: list[np.ndarray] = []
    rhs: list[float] = []
    mrow: list[float] = []  # each row's margin
    now_rows: list[bool] = []  # the row is a crossing of ``now`` with a built stud
    open_crossings = []
    for cr in crossings(plan):
        if cr.a in fixed and cr.b in fixed:
            continue  # closed: what it is
        open_crossings.append(cr)
        m = margin_m if cr.kind == "layered" else interlock_margin_m
        p = np.asarray(cr.p, float)
        # d = C_a(p) - C_b(p) = d0 + G x ; delta = delta0 + h x
        d0 = np.zeros(2)
        G = np.zeros((2, nv))
        delta0 = 0.0
        h = np.zeros(nv)
        for stud, sign in ((cr.a, 1.0), (cr.b, -1.0)):
            if stud in fixed:
                q = fixed_q(stud, cr.joint)
                d0 += sign * _moved(q, centre[stud], p)
                delta0 += sign * float(q[2])
            else:
                k = col[stud]
                v = p - centre[stud]
                d0 += sign * p
                G[0, k] += sign
                G[1, k + 1] += sign
                G[:, k + 2] += sign * np.array([-v[1], v[0]])
                h[k + 2] += sign
        closes_now = (
            cr.kind == "layered"
            and now in (cr.a, cr.b)
            and (cr.b if cr.a == now else cr.a) in fixed
        )
        for n, w in ((np.asarray(cr.n_a), cr.w_b), (np.asarray(cr.n_b), cr.w_a)):
            for s1 in (1.0, -1.0):
                for s2 in (1.0, -1.0):
                    # s1 (n·d) + s2 (w/2) delta <= margin
                    rows.append(s1 * (n @ G) + s2 * 0.5 * w * h)
                    rhs.append(m - s1 * float(n @ d0) - s2 * 0.5 * w * delta0)
                    mrow.append(m)
                    now_rows.append(closes_now)
    out = Retarget()
    x = np.zeros(nv)
    if rows and nv:
        A = np.array(rows)
        b = np.array(rhs)
        mr = np.array(mrow)
        on = np.array(now_rows, bool)
        if np.any(b < -1e-12) or np.any(on):
            slack = 0.0
            # the least largest excess: min s, A x - s <= b, s >= 0
            lp = linprog(
                np.r_[np.zeros(nv), 1.0],
                A_ub=np.column_stack([A, -np.ones(len(b))]),
                b_ub=b,
                bounds=[(None, None)] * nv + [(0.0, None)],
                method="highs",
            )
            if lp.status == 0:
                slack = float(lp.x[-1])
                x = np.asarray(lp.x[:nv], float)
            bb = b + slack + 1e-7
            if np.any(on):
                # the crossings that close now centred as well as the rest allows: min
                # t, their offsets <= t, every other row within its allowance
                lp2 = linprog(
                    np.r_[np.zeros(nv), 1.0],
                    A_ub=np.column_stack([A, np.where(on, -1.0, 0.0)]),
                    b_ub=np.where(on, b - mr, bb),
                    bounds=[(None, None)] * nv + [(0.0, None)],
                    method="highs",
                )
                if lp2.status == 0:
                    bb = np.where(on, np.minimum(bb, b - mr + float(lp2.x[-1]) + 1e-7), bb)
                    x = np.asarray(lp2.x[:nv], float)
            # the least correction with that allowed
            wts = np.tile([1.0, 1.0, lever_m**2], len(free))
            qp = minimize(
                lambda z: float(np.sum(wts * z * z)),
                x,
                jac=lambda z: 2.0 * wts * z,
                constraints=[{"type": "ineq", "fun": lambda z: bb - A @ z, "jac": lambda z: -A}],
                method="SLSQP",
                options={"maxiter": 200, "ftol": 1e-14},
            )
            if qp.success and float(np.max(A @ qp.x - bb)) <= 1e-7:
                x = np.asarray(qp.x, float)
        # (the solve's own allowance, 1e-7 m, is not an excess)
        out.excess_m = max(0.0, float(np.max(A @ x - b)) - 1e-6)
    for n in free:
        q = x[col[n] : col[n] + 3]
        out.corrections[n] = _correction_pose(q, centre[n])
        out.params[n] = np.array(q, float)
    for cr in open_crossings:
        if cr.kind != "layered":
            continue
        for me, other in ((cr.a, cr.b), (cr.b, cr.a)):
            if me in fixed or other not in fixed:
                continue
            qa = out.params[cr.a] if cr.a in out.params else fixed_q(cr.a, cr.joint)
            qb = out.params[cr.b] if cr.b in out.params else fixed_q(cr.b, cr.joint)
            w = max(slot_offsets(cr, qa, centre[cr.a], qb, centre[cr.b]))
            out.worst[me] = max(out.worst.get(me, 0.0), w)
    return out
