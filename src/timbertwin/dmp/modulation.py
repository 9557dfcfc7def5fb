"""Modulation of a learned skill to a new goal (eqs. 9-15; docs/method.md, "Start pose").

Two methods (docs/method.md):

* ``"rigid"``: the demonstration is re-posed with the goal frame,
  ``T = T_goal_new @ inv(T_goal_train)``, ``p0_new = T(p0)``, ``q0_new = q_T * q0``,
  ``R_p = R_q = R(q_T)``. The DMP equations and the integrator commute with this map,
  so the re-posed rollout equals the re-posed demonstration rollout.
* ``"paper"``: eqs. 9-15 as written: ``p_T = g_new - g`` (10), ``q_T = g_new conj(g)``
  (11), start ``p0_new`` given or ``p0 + p_T``, ``q0_new`` given or ``q_T q0``, and
  ``R_p``, ``R_q`` the rotations taking ``a`` to ``b`` (eqs. 12-15).
"""

from __future__ import annotations

import math

import numpy as np

from timbertwin.dmp.integrate import orientation_error
from timbertwin.spatial import FloatArray, matrix_from_quat_wxyz, quat_conj, quat_mul

#: Vectors shorter than this [m or rad] have no direction: the rotation is the identity.
DEGENERATE_NORM = 1e-9
#: ``|sin(angle)|`` below this counts as parallel (identity) or antiparallel (pi turn).
PARALLEL_SIN = 1e-12


def perpendicular_axis(a: FloatArray) -> FloatArray:
    """A unit vector perpendicular to ``a`` (3,): ``a x e_i`` normalised, ``e_i`` the
    coordinate axis least aligned with ``a``. Deterministic."""
    i = int(np.argmin(np.abs(a)))
    e = np.zeros(3)
    e[i] = 1.0
    v = np.cross(a, e)
    out: FloatArray = v / np.linalg.norm(v)
    return out


def rotation_between(a: FloatArray, b: FloatArray) -> FloatArray:
    """Rotation matrix (3, 3) by ``gamma_ang`` about ``gamma_ax`` taking ``a`` to ``b``.

    ``gamma_ang = arccos(a.b / (|a||b|))`` (eq. 12), ``gamma_ax = a x b / |a x b|``
    (eq. 13, normalised). Degenerate cases, handled explicitly:

    * ``|a|`` or ``|b|`` below :data:`DEGENERATE_NORM` (start equal to goal): identity;
    * parallel: identity;
    * antiparallel: a rotation by pi about :func:`perpendicular_axis` of ``a``.
    """
    na = float(np.linalg.norm(a))
    nb = float(np.linalg.norm(b))
    if na < DEGENERATE_NORM or nb < DEGENERATE_NORM:
        return np.eye(3)
    ua, ub = a / na, b / nb
    cross = np.cross(ua, ub)
    sin = float(np.linalg.norm(cross))
    cos = float(np.dot(ua, ub))
    if sin < PARALLEL_SIN:
        if cos > 0.0:
            return np.eye(3)
        axis = perpendicular_axis(ua)
        return 2.0 * np.outer(axis, axis) - np.eye(3)
    axis = cross / sin
    angle = math.atan2(sin, cos)  # = arccos(cos), accurate near 0 and pi (eq. 12)
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    r: FloatArray = np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)
    return r


def rigid_map(
    goal_train_position: FloatArray,
    goal_train_quat: FloatArray,
    goal_new_position: FloatArray,
    goal_new_quat: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``T = T_goal_new @ inv(T_goal_train)`` as ``(R, q_T, translation)``.

    Returns:
        ``R`` (3, 3) = R(q_T), ``q_T`` (4,) = ``g_new conj(g_train)`` (eq. 11) and the
        translation (3,) so that ``T(p) = R p + translation``.
    """
    q_t = quat_mul(goal_new_quat, quat_conj(goal_train_quat))
    r = matrix_from_quat_wxyz(q_t)
    return r, q_t, goal_new_position - r @ goal_train_position


def paper_rotations(
    start_train_position: FloatArray,
    start_train_quat: FloatArray,
    goal_train_position: FloatArray,
    goal_train_quat: FloatArray,
    start_new_position: FloatArray,
    start_new_quat: FloatArray,
    goal_new_position: FloatArray,
    goal_new_quat: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """``R_p`` and ``R_q`` of eqs. 12-15 (each (3, 3)).

    ``R_p`` takes ``a = g_train - p0_train`` to ``b = g_new - p0_new``; ``R_q`` takes
    ``a = 2 log(g_train conj(q0_train))`` (15) to ``b = 2 log(g_new conj(q0_new))`` (14).
    """
    r_p = rotation_between(
        goal_train_position - start_train_position, goal_new_position - start_new_position
    )
    r_q = rotation_between(
        orientation_error(goal_train_quat, start_train_quat),
        orientation_error(goal_new_quat, start_new_quat),
    )
    return r_p, r_q
