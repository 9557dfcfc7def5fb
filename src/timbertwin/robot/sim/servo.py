"""Cartesian servo at 500 Hz: closed-form IK, FK check, singularity blend, jump limit.

Per tick (``servoL`` semantics), from the last commanded joints ``q_seed``:

1. the closed-form solution on ``q_seed``'s own branch (:func:`timbertwin.robot.ik.ik_near`);
   if it is outside the limits or fails its check, all solutions
   (:func:`timbertwin.robot.ik.ik_all`), each angle shifted by 2 pi to be nearest
   ``q_seed``: the nearest branch inside the joint limits wins;
2. its forward kinematics must reproduce the target (1e-6), else it is discarded;
3. near the wrist singularity (``|sin q5|`` below ``singular_hi``) the result is blended
   with one damped least-squares step from ``q_seed`` (weight 1 at ``singular_lo``), so
   q4 / q6 stay smooth where the closed form would spin them;
4. a solution more than ``branch_jump_rad`` away (a branch flip) is never used: the
   DLS step is used instead;
5. each joint's change is clamped to its speed limit times the period.
"""

from __future__ import annotations

import math
import operator
from dataclasses import dataclass

import numpy as np

from timbertwin.errors import UnreachableError
from timbertwin.robot import ik
from timbertwin.robot.ur10e import JOINT_LIMITS_RAD, MAX_JOINT_SPEED_RAD_S, UR10E_GEOMETRY
from timbertwin.spatial import FloatArray, format_position

_TWO_PI = 2.0 * math.pi


@dataclass
class ServoStats:
    """Counters of how the servo solved its ticks (for reports and tests)."""

    ticks: int = 0
    dls_blended: int = 0
    branch_rejected: int = 0
    speed_clamped: int = 0


class ServoIK:
    """The per-tick IK of :meth:`SimRobot.servo_cartesian` (see the module docstring)."""

    def __init__(
        self,
        period_s: float = 0.002,
        singular_lo: float = 0.02,
        singular_hi: float = 0.10,
        damping: float = 0.02,
        branch_jump_rad: float = 0.2,
    ) -> None:
        self.geom = UR10E_GEOMETRY
        self._lower = np.array(JOINT_LIMITS_RAD[:, 0])
        self._upper = np.array(JOINT_LIMITS_RAD[:, 1])
        self._lower_list = self._lower.tolist()
        self._upper_list = self._upper.tolist()
        self.max_step = MAX_JOINT_SPEED_RAD_S * period_s
        self._max_step_list = self.max_step.tolist()
        self._clamp_rows = (self._max_step_list, self._lower_list, self._upper_list)
        self.singular_lo = singular_lo
        self.singular_hi = singular_hi
        self.damping = damping
        self.branch_jump_rad = branch_jump_rad
        self.stats = ServoStats()

    def nearest(self, T_base_flange: FloatArray, q_seed: FloatArray) -> FloatArray | None:
        """The closed-form solution nearest ``q_seed`` inside the limits, FK-checked.

        Each branch is compared by its shortest angular distance to ``q_seed``; the
        winner is shifted by 2 pi where needed to respect the joint limits.
        """
        v = self._nearest(T_base_flange.tolist(), q_seed.tolist())
        return None if v is None else np.array(v)

    def _fk_matches(self, v: list[float], rows: list[list[float]]) -> bool:
        """``max |FK(v) - T| < 1e-6`` over all 16 entries, on floats (False for NaN)."""
        f = ik.flange_fast(self.geom, v)
        (r00, r01, r02, r03), (r10, r11, r12, r13), (r20, r21, r22, r23), r3 = rows
        tol = 1e-6
        return (
            abs(f[0] - r00) < tol
            and abs(f[3] - r01) < tol
            and abs(f[6] - r02) < tol
            and abs(f[9] - r03) < tol
            and abs(f[1] - r10) < tol
            and abs(f[4] - r11) < tol
            and abs(f[7] - r12) < tol
            and abs(f[10] - r13) < tol
            and abs(f[2] - r20) < tol
            and abs(f[5] - r21) < tol
            and abs(f[8] - r22) < tol
            and abs(f[11] - r23) < tol
            and abs(r3[0]) < tol
            and abs(r3[1]) < tol
            and abs(r3[2]) < tol
            and abs(1.0 - r3[3]) < tol
        )

    def _nearest(self, rows: list[list[float]], seed: list[float]) -> list[float] | None:
        """:meth:`nearest` on floats: ``rows`` the 4x4 target as a nested list."""
        lo, hi = self._lower_list, self._upper_list
        near = ik.ik_near(self.geom, rows, seed)
        if near is not None:  # fast path: the seed's own branch
            v = near
            v0, v1, v2, v3, v4, v5 = v
            if (
                lo[0] <= v0 <= hi[0]
                and lo[1] <= v1 <= hi[1]
                and lo[2] <= v2 <= hi[2]
                and lo[3] <= v3 <= hi[3]
                and lo[4] <= v4 <= hi[4]
                and lo[5] <= v5 <= hi[5]
                and self._fk_matches(v, rows)
            ):
                return v
        sols = ik.ik_all(self.geom, rows, q6_if_singular=seed[5], singular_eps=1e-7)
        best: list[float] | None = None
        best_d = math.inf
        pi, two_pi = math.pi, _TWO_PI
        for s in sols:
            dlist = [(s[j] - seed[j] + pi) % two_pi - pi for j in range(6)]
            dd = sum(x * x for x in dlist)
            if dd < best_d:
                best_d, best = dd, dlist
        if best is None:
            return None
        v = [seed[j] + best[j] for j in range(6)]
        for j in range(6):
            if v[j] > hi[j]:
                v[j] -= two_pi
            elif v[j] < lo[j]:
                v[j] += two_pi
            if not lo[j] <= v[j] <= hi[j]:
                return None
        return v if self._fk_matches(v, rows) else None

    def solve(self, T_base_flange: FloatArray, q_seed: FloatArray) -> FloatArray:
        """Joints (6,) [rad] to command this tick for the flange target (4x4, base frame).

        Raises:
            UnreachableError: the target has no closed-form solution at all (outside
                the workspace); nothing is commanded.
        """
        self.stats.ticks += 1
        rows = T_base_flange.tolist()
        seed = q_seed.tolist()
        sol = self._nearest(rows, seed)
        out: list[float]
        if sol is None:
            if not ik.ik_all(self.geom, rows):
                p = T_base_flange[:3, 3]
                raise UnreachableError(
                    "servo target flange position "
                    f"{format_position(p, 'robot base', digits=4)} is outside the UR10e workspace"
                )
            out = ik.dls_step_fast(self.geom, q_seed, T_base_flange, self.damping).tolist()
            self.stats.branch_rejected += 1
        elif max(map(abs, map(operator.sub, sol, seed))) > self.branch_jump_rad:
            out = ik.dls_step_fast(self.geom, q_seed, T_base_flange, self.damping).tolist()
            self.stats.branch_rejected += 1
        else:
            out = sol
            s5 = abs(math.sin(sol[4]))
            if s5 < self.singular_hi:
                w = min(
                    max((s5 - self.singular_lo) / (self.singular_hi - self.singular_lo), 0.0),
                    1.0,
                )
                q_dls = ik.dls_step_fast(self.geom, q_seed, T_base_flange, self.damping).tolist()
                out = [w * a + (1.0 - w) * b for a, b in zip(sol, q_dls, strict=True)]
                self.stats.dls_blended += 1
        # speed limit: clamp each joint's change to max speed x period, then the limits
        res: list[float] = []
        clamped = False
        for o, q0, lim, lo, hi in zip(out, seed, *self._clamp_rows, strict=True):
            dq = o - q0
            if dq > lim:
                o, clamped = q0 + lim, True
            elif dq < -lim:
                o, clamped = q0 - lim, True
            res.append(lo if o < lo else (hi if o > hi else o))  # min(max(o, lo), hi)
        if clamped:
            self.stats.speed_clamped += 1
        return np.array(res)


def trapezoid_profile(distance: float, v_max: float, a_max: float, dt_s: float) -> FloatArray:
    """Path parameter ``s`` in [0, 1] sampled every ``dt_s`` for a trapezoidal speed profile.

    Travels ``distance`` (> 0, any unit) with speed <= ``v_max`` and acceleration
    <= ``a_max`` (same unit per s, per s^2); the last sample is exactly 1.
    """
    if distance <= 0.0:
        return np.ones(1)
    t_acc = v_max / a_max
    if a_max * t_acc * t_acc >= distance:  # triangular: never reaches v_max
        t_acc = math.sqrt(distance / a_max)
        v_peak = a_max * t_acc
        t_flat = 0.0
    else:
        v_peak = v_max
        t_flat = (distance - a_max * t_acc * t_acc) / v_max
    T = 2 * t_acc + t_flat
    n = max(1, math.ceil(T / dt_s))
    t = np.arange(1, n + 1) * (T / n)
    s = np.where(
        t < t_acc,
        0.5 * a_max * t**2,
        np.where(
            t < t_acc + t_flat,
            0.5 * a_max * t_acc**2 + v_peak * (t - t_acc),
            distance - 0.5 * a_max * np.maximum(T - t, 0.0) ** 2,
        ),
    )
    out = np.clip(s / distance, 0.0, 1.0)
    out[-1] = 1.0
    return np.asarray(out, dtype=np.float64)
