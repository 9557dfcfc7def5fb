"""The back-out: the measured path reversed from where the stud is, yielding as the
execution did (twin.skill_services.back_out_path, BackOutService; PathAdmittance)."""

from __future__ import annotations

import numpy as np
import pytest

from support.fake_robot import FakeRobot, constant_contact
from timbertwin.design.joint import CrossLapJoint
from timbertwin.dmp import CartesianDMP
from timbertwin.errors import ConfigurationError
from timbertwin.spatial import FloatArray, Pose, quat_wxyz_from_axis_angle
from timbertwin.twin.admittance import AdaptationConfig, PathAdmittance
from timbertwin.twin.execution import execute_skill
from timbertwin.twin.services import ServiceContext
from timbertwin.twin.skill import Skill, joint_params
from timbertwin.twin.skill_services import (
    BackOutRequest,
    BackOutService,
    InsertSkillRequest,
    InsertSkillService,
    back_out_path,
)

DT = 0.002


def _turning_skill() -> CartesianDMP:
    """Down 40 mm, then a 20° turn about a horizontal axis 30 mm below the TCP."""
    t = np.linspace(0.0, 4.0, 1001)
    u = np.clip(t / 2.0, 0, 1)
    w = np.clip((t - 2.0) / 2.0, 0, 1)
    s, r = u**3 * (10 - 15 * u + 6 * u * u), w**3 * (10 - 15 * w + 6 * w * w)
    axis_point = np.array([0.0, 0.0, -0.07])
    pos, quat = [], []
    for sk, rk in zip(s, r, strict=True):
        p = np.array([0.0, 0.0, -0.04 * sk])
        q = quat_wxyz_from_axis_angle(np.array([1.0, 0.0, 0.0]), np.deg2rad(20.0) * rk)
        R = Pose((0, 0, 0), q).rotation_matrix
        pos.append(axis_point + R @ (p - axis_point))
        quat.append(q)
    return CartesianDMP.fit(t, np.array(pos), np.array(quat), n_basis=40)


def test_the_path_is_the_measured_one_reversed_and_carried_to_the_tcp() -> None:
    skill = _turning_skill()
    with FakeRobot(skill.start) as robot:
        res = execute_skill(robot, skill, None, settle_s=0.2)
    M = [Pose(p, q) for p, q in zip(res.measured_position, res.measured_quat_wxyz, strict=True)]
    at_end = back_out_path(res, M[-1])
    assert len(at_end) == res.n_samples
    for T, Mk in zip(at_end, reversed(M), strict=True):
        assert T.isclose(Mk, atol_m=1e-9, atol_rad=1e-9)
    # the stud 1 mm aside and 0.5° turned: the same motion, in the stud's own frame
    offset = Pose((0.001, -0.0005, 0.0), quat_wxyz_from_axis_angle((0, 0, 1), np.deg2rad(0.5)))
    moved = back_out_path(res, M[-1] @ offset, stride=7)
    assert moved[0].isclose(M[-1] @ offset, atol_m=1e-9, atol_rad=1e-9)
    assert moved[-1].isclose(M[-1] @ offset @ M[-1].inverse() @ M[0], atol_m=1e-9, atol_rad=1e-9)
    assert len(moved) == len(range(res.n_samples - 1, -1, -7)) + 1  # the start included


def test_path_admittance_settles_at_the_force_over_the_stiffness() -> None:
    cfg = AdaptationConfig()
    adm = PathAdmittance(cfg, DT)
    f = np.array([0.0, 6.0, -8.0])  # 10 N
    for _ in range(2000):  # 4 s
        e = adm.step(f)
    expected = (10.0 - cfg.dead_band_force_n) / cfg.stiffness_n_m * f / 10.0
    np.testing.assert_allclose(e, expected, rtol=1e-3)
    # inside the dead band nothing moves; beyond the yield bound it is held there
    quiet = PathAdmittance(cfg, DT)
    assert not np.any([quiet.step(np.array([1.5, 0.0, 0.0])) for _ in range(500)])
    big = PathAdmittance(cfg, DT)
    for _ in range(2000):
        e = big.step(np.array([0.0, 0.0, 100.0]))
    assert np.linalg.norm(e) == pytest.approx(cfg.max_yield_m)
    with pytest.raises(ConfigurationError, match="dt"):
        PathAdmittance(cfg, 0.0)


@pytest.mark.parametrize(
    ("adaptation", "compliant"),
    [(AdaptationConfig(), True), (None, True), (AdaptationConfig(), False)],
)
def test_back_out_yields_as_the_execution_did(
    adaptation: AdaptationConfig | None, compliant: bool
) -> None:
    """Under a steady force the compliant back-out's commands lean into it by F/K; an
    execution in position control, or ``compliant=False``, backs out in position control."""
    dmp = _turning_skill()
    skill = Skill(dmp, joint_params(CrossLapJoint()), Pose())
    insert = InsertSkillService()
    commanded: list[FloatArray] = []
    with FakeRobot(dmp.start) as robot:
        coupling = None if adaptation is None else adaptation.make_coupling(dmp)
        insert.last_result = execute_skill(robot, dmp, coupling, settle_s=0.2)
        insert.last_request = InsertSkillRequest(
            skill=skill, T_world_joint=Pose(), adaptation=adaptation
        )
        plain = back_out_path(insert.last_result, robot.get_tcp_pose())
        orig = robot.servo_cartesian

        def spy(T: Pose) -> None:
            commanded.append(T.position.copy())
            orig(T)

        robot.servo_cartesian = spy  # type: ignore[method-assign]
        robot.contact = constant_contact(np.array([0.0, 0.0, 10.0, 0.0, 0.0, 0.0]))
        request = BackOutRequest(result=None, compliant=compliant)
        resp = BackOutService(insert)(ServiceContext(robot), request)
    assert resp.ok, resp.message
    assert len(commanded) == len(plain)
    lean = commanded[-1] - plain[-1].position
    if adaptation is None or not compliant:
        np.testing.assert_allclose(lean, 0.0, atol=1e-12)
    else:
        e_inf = (10.0 - adaptation.dead_band_force_n) / adaptation.stiffness_n_m
        assert lean[2] == pytest.approx(e_inf, rel=0.05)
        assert np.linalg.norm(lean[:2]) < 0.05 * e_inf


def test_nothing_to_back_out_of() -> None:
    with FakeRobot(Pose()) as robot:
        resp = BackOutService(InsertSkillService())(
            ServiceContext(robot), BackOutRequest(result=None)
        )
    assert resp.ok and "nothing" in resp.message
