"""Skill execution (eqs. 9, 16-17) on a fake robot: behaviour and the admittance's maths."""

from __future__ import annotations

import math

import numpy as np
import pytest

from support.fake_robot import FakeRobot, PegInHole, constant_contact
from timbertwin.dmp import CartesianDMP, ForceCoupling
from timbertwin.errors import ConfigurationError, SkillError
from timbertwin.spatial import FloatArray, Pose, quat_error
from timbertwin.twin.execution import (
    AdaptationConfig,
    AdmittanceCoupling,
    ExecutionResult,
    execute_skill,
)

DT = 0.002


def _line_skill(p0: FloatArray, p1: FloatArray, duration_s: float = 2.0) -> CartesianDMP:
    t = np.linspace(0.0, duration_s, 501)
    u = t / duration_s
    s = u**3 * (10 - 15 * u + 6 * u * u)
    pos = p0 + s[:, None] * (p1 - p0)
    quat = np.tile([0.0, 1.0, 0.0, 0.0], (t.size, 1))  # tool pointing down
    return CartesianDMP.fit(t, pos, quat, n_basis=30)


@pytest.fixture
def insertion() -> CartesianDMP:
    return _line_skill(np.array([0.0, 0.0, 0.05]), np.array([0.0, 0.0, -0.03]), 6.0)


def test_open_loop_commands_the_rollout(insertion: CartesianDMP) -> None:
    with FakeRobot(insertion.start) as robot:
        res = execute_skill(robot, insertion, None, settle_s=0.0)
    roll = insertion.rollout(dt=DT)
    n = res.n_samples
    np.testing.assert_allclose(res.commanded_position, roll.position[1 : n + 1], atol=1e-9)
    assert not res.stopped and res.stop_reason == ""
    np.testing.assert_allclose(res.t, DT * np.arange(1, n + 1))
    assert res.final_pose.isclose(insertion.goal, atol_m=1e-4, atol_rad=1e-4)


def test_coupling_is_silent_in_free_space(insertion: CartesianDMP) -> None:
    """Inside the dead band the adaptive run is the open-loop run."""
    with FakeRobot(insertion.start) as robot:
        ref = execute_skill(robot, insertion, None)
    with FakeRobot(insertion.start) as robot:
        res = execute_skill(robot, insertion, AdaptationConfig().make_coupling(insertion))
    np.testing.assert_allclose(res.commanded_position, ref.commanded_position, atol=1e-12)
    during = res.t < insertion.tau  # past tau the term also holds the settle (attractor only)
    np.testing.assert_allclose(res.coupling[during], 0.0, atol=1e-12)


def _hold_skill() -> CartesianDMP:
    """A skill that barely moves: its deviation under a wrench is the admittance's."""
    return _line_skill(np.zeros(3), np.array([0.0, 0.0, 1e-4]), 2.0)


def _admittance_step(e_inf: float, m: float, d: float, k: float, t: FloatArray) -> FloatArray:
    """Step response of m e'' + d e' + k e = k e_inf from rest (overdamped)."""
    disc = d * d - 4 * m * k
    assert disc > 0
    r1 = (-d + math.sqrt(disc)) / (2 * m)
    r2 = (-d - math.sqrt(disc)) / (2 * m)
    return np.asarray(e_inf * (1 - (r2 * np.exp(r1 * t) - r1 * np.exp(r2 * t)) / (r2 - r1)))


def test_force_is_yielded_to_as_the_admittance() -> None:
    """A constant wrench_ext: the tool yields along it, M e'' + D e' + K e = F - band."""
    cfg = AdaptationConfig(cutoff_hz=200.0)
    skill = _hold_skill()
    f = np.array([6.0, -8.0, 0.0])  # 10 N
    w = np.concatenate([f, np.zeros(3)])
    with FakeRobot(skill.start, contact=constant_contact(w), cutoff_hz=240.0) as robot:
        free = execute_skill(robot, skill, None, settle_s=1.0)
    with FakeRobot(skill.start, contact=constant_contact(w), cutoff_hz=240.0) as robot:
        res = execute_skill(robot, skill, cfg.make_coupling(skill), settle_s=1.0)
    dev = res.commanded_position - free.commanded_position
    along = dev @ (f / 10.0)
    across = np.linalg.norm(dev - along[:, None] * (f / 10.0), axis=1)
    e_inf = (10.0 - cfg.dead_band_force_n) / cfg.stiffness_n_m
    assert np.max(across) < 1e-3 * e_inf
    assert along[-1] == pytest.approx(e_inf, rel=0.01)
    # the transient follows the second-order admittance (filters add a few ms of lag)
    t = res.t
    ref = _admittance_step(e_inf, cfg.mass_kg, cfg.damping_n_s_m, cfg.stiffness_n_m, t)
    late = t > 0.1
    np.testing.assert_allclose(along[late], ref[late], atol=0.03 * e_inf)


def test_torque_is_yielded_to() -> None:
    cfg = AdaptationConfig()
    skill = _hold_skill()
    w = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.5])
    with FakeRobot(skill.start, contact=constant_contact(w)) as robot:
        res = execute_skill(robot, skill, cfg.make_coupling(skill), settle_s=2.0)
    rot = quat_error(res.commanded_quat_wxyz[-1], skill.goal.quat_wxyz)
    expect = (0.5 - cfg.dead_band_torque_nm) / cfg.stiffness_nm_rad
    np.testing.assert_allclose(rot, [0.0, 0.0, expect], rtol=0.02, atol=1e-4 * expect)


def test_peg_finds_a_misplaced_hole(insertion: CartesianDMP) -> None:
    """1.5 mm misplacement, 0.5 mm clearance: compliance moves the peg over the hole."""
    hole = PegInHole(hole_xy=(1.5e-3, 0.0), mu=0.45)
    rng = np.random.default_rng(3)
    with FakeRobot(insertion.start, contact=hole, rng=rng, noise_force_n=1.5) as robot:
        stiff = execute_skill(robot, insertion, None)
    with FakeRobot(insertion.start, contact=hole, rng=rng, noise_force_n=1.5) as robot:
        soft = execute_skill(robot, insertion, AdaptationConfig().make_coupling(insertion))
    assert abs(stiff.final_pose.position[0] - 1.5e-3) > 1.0e-3
    assert abs(soft.final_pose.position[0] - 1.5e-3) < hole.clearance_m + 0.3e-3
    assert soft.final_pose.position[2] < hole.z_floor + 0.5e-3
    assert soft.peak_force_n < stiff.peak_force_n


def test_protective_stop_ends_the_run(insertion: CartesianDMP) -> None:
    wall = PegInHole(hole_xy=(0.02, 0.0), k_n_m=5e5)  # the peg lands on the flat
    with FakeRobot(insertion.start, contact=wall, force_limit_n=100.0) as robot:
        res = execute_skill(robot, insertion, None)
    assert res.stopped
    assert "force" in res.stop_reason
    assert res.n_samples < round((insertion.tau + 0.5) / DT)
    assert res.t.shape == (res.n_samples,) and res.wrench_ext.shape == (res.n_samples, 6)


def test_refuses_a_robot_far_from_the_start(insertion: CartesianDMP) -> None:
    with (
        FakeRobot(insertion.start @ Pose([0.0, 0.05, 0.0])) as robot,
        pytest.raises(SkillError, match="from the skill's start"),
    ):
        execute_skill(robot, insertion, None)


def test_insert_skill_reports_a_skill_that_cannot_start_as_a_failed_execution(
    insertion: CartesianDMP,
) -> None:
    from timbertwin.design.joint import CrossLapJoint
    from timbertwin.twin.evaluation import Outcome
    from timbertwin.twin.services import ServiceContext
    from timbertwin.twin.skill import Skill, joint_params
    from timbertwin.twin.skill_services import InsertSkillRequest, InsertSkillService

    skill = Skill(insertion, joint_params(CrossLapJoint()), Pose())
    service = InsertSkillService()
    with FakeRobot(Pose([3.0, 3.0, 3.0])) as robot:
        t0 = robot.get_time()
        resp = service(ServiceContext(robot), InsertSkillRequest(skill=skill, T_world_joint=Pose()))
        assert robot.get_time() == t0  # nothing was commanded
    assert not resp.ok and resp.verdict is not None
    assert resp.verdict.outcome is Outcome.NOT_STARTED
    assert resp.message.startswith("cannot start:") and resp.result is None
    assert service.last_result is None  # back_out has nothing to reverse


def test_on_tick_and_max_duration(insertion: CartesianDMP) -> None:
    seen: list[float] = []

    def on_tick(k: int, t: float, robot: object) -> bool:
        seen.append(t)
        return k == 99

    with FakeRobot(insertion.start) as robot:
        res = execute_skill(robot, insertion, None, on_tick=on_tick)
    assert res.n_samples == 100 and not res.stopped and len(seen) == 100
    with FakeRobot(insertion.start) as robot:
        res = execute_skill(robot, insertion, None, max_duration_s=0.1)
    assert res.n_samples == 50
    with FakeRobot(insertion.start) as robot, pytest.raises(ConfigurationError, match="settle_s"):
        execute_skill(robot, insertion, None, settle_s=-1.0)


def test_result_columns_and_immutability(insertion: CartesianDMP) -> None:
    with FakeRobot(insertion.start) as robot:
        res = execute_skill(robot, insertion, ForceCoupling(kp_force=0.1), max_duration_s=0.2)
    cols = res.to_timeseries()
    assert len(cols) == 1 + 3 + 4 + 3 + 4 + 6 + 6
    assert {"t_s", "cmd_x_m", "meas_qw", "fz_n", "coupling_mz"} <= set(cols)
    assert all(v.shape == (res.n_samples,) for v in cols.values())
    with pytest.raises(ValueError):
        res.wrench_ext[0, 0] = 1.0
    with pytest.raises(ConfigurationError, match="shape"):
        ExecutionResult(
            t=np.zeros(2),
            commanded_position=np.zeros((2, 3)),
            commanded_quat_wxyz=np.zeros((2, 4)),
            measured_position=np.zeros((2, 3)),
            measured_quat_wxyz=np.zeros((2, 4)),
            wrench_ext=np.zeros((3, 6)),
            coupling=np.zeros((2, 6)),
            final_pose=Pose(),
            final_commanded=Pose(),
        )


def test_gains_follow_the_admittance(insertion: CartesianDMP) -> None:
    cfg = AdaptationConfig(mass_kg=5.0, damping_n_s_m=500.0, stiffness_n_m=2000.0)
    c = cfg.make_coupling(insertion)
    assert isinstance(c, AdmittanceCoupling) and isinstance(c, ForceCoupling)
    tau, a, b = insertion.tau, insertion.position.alpha, insertion.position.beta
    kp = tau * tau / 5.0
    assert c.kp_force == pytest.approx(kp)
    assert c.ki_force == 0.0
    assert c.shaping_stiffness[0] == pytest.approx(2000.0 * kp - a * b)
    assert c.shaping_damping[0] == pytest.approx(500.0 * kp / tau - a)
    # the run's tau, not the skill's, converts the gains
    c2 = cfg.make_coupling(insertion, tau_s=2 * tau)
    assert c2.kp_force == pytest.approx(4 * kp)
    c3 = AdaptationConfig(integral_time_s=0.5).make_coupling(insertion)
    assert c3.ki_force == pytest.approx(c3.kp_force / 0.5)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("mass_kg", 0.0),
        ("damping_n_s_m", -1.0),
        ("dead_band_force_n", -0.1),
        ("cutoff_hz", math.nan),
    ],
)
def test_config_validation(field: str, value: float) -> None:
    with pytest.raises(ConfigurationError, match=f"AdaptationConfig.{field}"):
        AdaptationConfig(**{field: value})
