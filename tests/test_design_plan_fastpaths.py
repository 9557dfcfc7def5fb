"""The planner's fast paths against the formulations they replace, exactly.

The reach check (UR10e IK on every sampled pose of every candidate robot), the pose
algebra under it and the broad phase of the swept collision tests are written for
speed; their answers reach ``plan.json`` and ``cell.json``, so these tests hold them to
the reference formulations bit for bit (or, for yes/no tests, answer for answer).
"""

from __future__ import annotations

import math

import numpy as np

from timbertwin.design.collision import PreparedSolid, gjk_intersect, swept_collision
from timbertwin.robot import ik, ur10e
from timbertwin.spatial import Pose
from timbertwin.spatial.quaternion import matrix_from_quat_wxyz, quat_normalize, quat_rotate

_TWO_PI = 2.0 * math.pi


def _wrap_near_reference(solution, q_near, lower, upper):  # type: ignore[no-untyped-def]
    """``ik.wrap_near`` as first written (loop over the three shifts, array limits)."""
    out = []
    for j, t in enumerate(solution):
        qn = float(q_near[j])
        k = round((qn - t) / _TWO_PI)
        best = None
        for kk in (k - 1, k, k + 1):
            v = t + kk * _TWO_PI
            if lower[j] - 1e-12 <= v <= upper[j] + 1e-12 and (
                best is None or abs(v - qn) < abs(best - qn)
            ):
                best = v
        if best is None:
            return None
        out.append(min(max(best, float(lower[j])), float(upper[j])))
    return out


def _ik_all_reference(T_base_flange: Pose, q_near: np.ndarray | None) -> np.ndarray:
    """``ur10e.inverse_kinematics_all`` checked by the matrix FK, sorted by ``np.sum``."""
    qn = ur10e.HOME_JOINTS_RAD if q_near is None else np.asarray(q_near, dtype=float)
    T = T_base_flange.as_matrix()
    sols = ik.ik_all(ur10e.UR10E_GEOMETRY, T, q6_if_singular=float(qn[5]), singular_eps=1e-7)
    lo, hi = ur10e.JOINT_LIMITS_RAD[:, 0], ur10e.JOINT_LIMITS_RAD[:, 1]
    out = []
    for s in sols:
        w = _wrap_near_reference(s, qn, lo, hi)
        if w is None:
            continue
        dp, da = ik.pose_error(ik.fk_matrix(ur10e.UR10E_GEOMETRY, np.array(w)), T)
        if dp < 1e-7 and da < 1e-6:
            out.append(w)
    out.sort(key=lambda w: float(np.sum((np.array(w) - qn) ** 2)))
    return np.array(out, dtype=np.float64).reshape(-1, 6)


def test_wrap_near_on_lists_equals_the_reference() -> None:
    rng = np.random.default_rng(0)
    for _ in range(3000):
        sol = rng.uniform(-8.0, 8.0, 6).tolist()
        qn = rng.uniform(-8.0, 8.0, 6)
        lo = rng.uniform(-7.0, 0.0, 6)
        hi = lo + rng.uniform(0.0, 8.0, 6)
        sol[0] = float(lo[0] + _TWO_PI * rng.integers(-2, 3))  # on a limit, shifted
        ref = _wrap_near_reference(sol, qn, lo, hi)
        for got in (ik.wrap_near(sol, qn, lo, hi), ik.wrap_near(sol, qn.tolist(), lo, hi)):
            assert (got is None) == (ref is None)
            if ref is not None:
                assert np.array(got).tobytes() == np.array(ref).tobytes()


def test_inverse_kinematics_all_equals_the_matrix_fk_reference() -> None:
    rng = np.random.default_rng(1)
    n_solutions = 0
    for k in range(1500):
        q = rng.uniform(-_TWO_PI, _TWO_PI, 6)
        q[2] = rng.uniform(-math.pi, math.pi)
        if k % 10 == 0:
            q[4] = (0.0, math.pi, 1e-8)[k % 3]  # the wrist singularity
        T = Pose.from_matrix(ik.fk_matrix(ur10e.UR10E_GEOMETRY, q))
        if k % 4 == 0:  # anywhere, often out of reach
            T = Pose(rng.uniform(-1.5, 1.5, 3), T.quat_wxyz)
        if k % 7 == 0:  # a pose off by about the FK check's tolerance
            T = Pose(T.position + rng.normal(scale=1e-7, size=3), T.quat_wxyz)
        qn = rng.uniform(-3.0, 3.0, 6) if k % 2 else None
        ref = _ik_all_reference(T, qn)
        got = ur10e.inverse_kinematics_all(T, qn)
        assert got.shape == ref.shape and got.tobytes() == ref.tobytes()
        n_solutions += len(ref)
    assert n_solutions > 4000  # mostly reachable poses: the FK check was exercised


def test_fk_check_defers_to_the_matrix_check_at_its_tolerance() -> None:
    rng = np.random.default_rng(2)
    q = rng.uniform(-3.0, 3.0, 6)
    T0 = ik.fk_matrix(ur10e.UR10E_GEOMETRY, q)
    for dp in (1e-7 - 1e-9, 1e-7 - 1e-11, 1e-7, 1e-7 + 1e-11, 1e-7 + 1e-9):
        T = T0.copy()
        T[0, 3] += dp
        ref_dp, ref_da = ik.pose_error(ik.fk_matrix(ur10e.UR10E_GEOMETRY, q), T)
        assert ur10e._fk_matches(q.tolist(), T.tolist(), T) is (ref_dp < 1e-7 and ref_da < 1e-6)


def test_scalar_quaternion_paths_equal_the_batch_paths() -> None:
    rng = np.random.default_rng(3)
    for k in range(5000):
        q = rng.normal(size=4) * 10.0 ** rng.uniform(-3, 3)
        if k % 5 == 0:
            q[k % 4] = 0.0
        v = rng.normal(size=3) * 10.0 ** rng.uniform(-3, 3)
        u = quat_normalize(q)
        assert quat_rotate(u, v).tobytes() == quat_rotate(u[None], v[None])[0].tobytes()
        assert matrix_from_quat_wxyz(q).tobytes() == matrix_from_quat_wxyz(q[None])[0].tobytes()


def _swept_reference(moving, M, static, T_world_static, skip=None):  # type: ignore[no-untyped-def]
    """``swept_collision`` without the bounding-sphere test (every piece boxed)."""
    Rs, ts = T_world_static.rotation_matrix, T_world_static.position
    R = Rs.T @ M[:, :3, :3]
    t = (M[:, :3, 3] - ts) @ Rs
    st_v = static.vertices
    st_lo = np.array([v.min(axis=0) for v in st_v])
    st_hi = np.array([v.max(axis=0) for v in st_v])
    all_lo, all_hi = st_lo.min(axis=0), st_hi.max(axis=0)
    hits = []
    moved = {}
    for i, v in enumerate(moving.vertices):
        w = np.einsum("kij,nj->kni", R, v) + t[:, None, :]
        lo, hi = w.min(axis=1), w.max(axis=1)
        if not np.any(np.all((lo <= all_hi) & (hi >= all_lo), axis=1)):
            continue
        moved[i] = w
        ov = np.all((lo[:, None, :] <= st_hi[None]) & (hi[:, None, :] >= st_lo[None]), axis=2)
        hits += [(int(k), i, int(j)) for k, j in zip(*np.nonzero(ov), strict=True)]
    for k, i, j in sorted(hits):
        if skip is not None and skip(moving.tags[i], static.tags[j]):
            continue
        if gjk_intersect(moved[i][k], st_v[j]):
            return k, moving.tags[i], static.tags[j]
    return None


def _solid(rng: np.random.Generator, n: int, spread: float) -> PreparedSolid:
    pieces = []
    for _ in range(n):
        c = rng.uniform(-spread, spread, 3)
        pieces.append(c + rng.uniform(-0.05, 0.05, (int(rng.integers(4, 9)), 3)))
    return PreparedSolid(tuple(pieces), tuple(f"p{i}" for i in range(n)), 0.0)


def test_swept_collision_broad_phase_keeps_every_answer() -> None:
    rng = np.random.default_rng(4)
    found = 0
    for _ in range(150):
        moving, static = _solid(rng, 6, 0.4), _solid(rng, 5, 0.3)
        start = Pose(rng.uniform(-0.4, 0.4, 3), quat_normalize(rng.normal(size=4)))
        step = Pose(rng.uniform(-0.05, 0.05, 3), quat_normalize([1.0, *rng.normal(0, 0.05, 3)]))
        poses = [start]
        for _ in range(9):
            poses.append(poses[-1] @ step)
        M = np.array([p.as_matrix() for p in poses])
        T_static = Pose(rng.uniform(-0.1, 0.1, 3), quat_normalize(rng.normal(size=4)))
        ref = _swept_reference(moving, M, static, T_static)
        hit = swept_collision(moving, M, static, T_static)
        got = None if hit is None else (hit.sample, hit.tag_moving, hit.tag_static)
        assert got == ref
        found += ref is not None
    assert 10 < found < 140  # both answers were exercised
