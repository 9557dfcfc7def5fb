"""The simulated operator and kinesthetic teaching (eqs. 1-2) on a fake robot."""

from __future__ import annotations

import numpy as np
import pytest

from support.fake_robot import FakeRobot
from timbertwin.demo import Demonstration
from timbertwin.design.joint import CrossLapJoint
from timbertwin.errors import ConfigurationError, DemonstrationError
from timbertwin.robot.base import Robot
from timbertwin.spatial import Pose, quat_angle, quat_wxyz_from_axis_angle
from timbertwin.twin.replay import replay_wrench
from timbertwin.twin.sim.teach import (
    OperatorVariability,
    SimulatedOperator,
    operator_for_joint,
    record_free_drive,
    teach_demonstration,
)
from timbertwin.twin.skill import tcp_goal_for_joint, tcp_path_for_joint

DT = 0.002
JOINT = CrossLapJoint()
T_WORLD_JOINT = Pose([-0.75, 0.2, 0.15], quat_wxyz_from_axis_angle([0, 0, 1], 0.3))


def _run_offline(op: SimulatedOperator, felt: np.ndarray | None = None) -> np.ndarray:
    """Step the operator without a robot; returns the intended positions (T, 3)."""
    out = []
    w = np.zeros(6) if felt is None else felt
    while not op.done and op.t < 100.0:
        out.append(op.step(DT, w).position)
    return np.array(out)


def test_machine_operator_follows_the_ideal_path() -> None:
    var = OperatorVariability.none(duration_s=6.0)
    op = operator_for_joint(JOINT, T_WORLD_JOINT, rng=np.random.default_rng(0), variability=var)
    p = _run_offline(op)
    path, _, _ = tcp_path_for_joint(JOINT, T_WORLD_JOINT, 400)
    np.testing.assert_allclose(p[0], path[0], atol=1e-12)
    np.testing.assert_allclose(p[-1], path[-1], atol=1e-9)
    # every intended point lies on the polyline of the ideal path
    d = np.min(np.linalg.norm(p[::5, None, :] - path[None, :, :], axis=2), axis=1)
    assert np.max(d) < 2e-3
    assert op.n_pauses == 0
    moving = len(p) * DT - var.hold_start_s - var.hold_end_s
    assert 0.6 * var.duration_s < moving < 1.6 * var.duration_s


def test_variability_is_seeded() -> None:
    def intended(seed: int) -> np.ndarray:
        op = operator_for_joint(JOINT, T_WORLD_JOINT, rng=np.random.default_rng(seed))
        return _run_offline(op)

    a, b, c = intended(7), intended(7), intended(8)
    np.testing.assert_array_equal(a, b)
    assert a.shape != c.shape or not np.allclose(a, c)


def test_pauses_tremor_and_deviation() -> None:
    var = OperatorVariability(n_pauses=(2, 2), pause_s=(0.5, 0.5), tremor_m=3e-4)
    path, quat, _ = tcp_path_for_joint(JOINT, T_WORLD_JOINT, 400)
    op = SimulatedOperator(path, quat, rng=np.random.default_rng(1), variability=var)
    progress = []
    while not op.done:
        op.step(DT, np.zeros(6))
        progress.append(op.progress_m)
    rate = np.diff(progress)
    still = np.concatenate([[False], rate == 0.0, [False]])
    starts = np.flatnonzero(~still[:-1] & still[1:])
    ends = np.flatnonzero(still[:-1] & ~still[1:])
    long_stops = [(e - s) * DT for s, e in zip(starts, ends, strict=True) if (e - s) * DT > 0.3]
    # two pauses of 0.5 s, plus the holds at the start and the end
    assert sum(0.45 < d < 0.55 for d in long_stops) == 2
    # tremor: the intended pose keeps moving during a pause
    op2 = SimulatedOperator(path, quat, rng=np.random.default_rng(1), variability=var)
    wiggle = [op2.step(DT, np.zeros(6)).position for _ in range(600)][200:]
    assert 1e-4 < np.ptp(np.asarray(wiggle), axis=0).max() < 5e-3


def test_contact_pushes_back_the_operator_slows_and_corrects() -> None:
    var = OperatorVariability(deviation_m=2e-3, n_pauses=(0, 0), tremor_m=0.0)
    path, quat, _ = tcp_path_for_joint(JOINT, T_WORLD_JOINT, 400)
    free = SimulatedOperator(path, quat, rng=np.random.default_rng(2), variability=var)
    push = SimulatedOperator(path, quat, rng=np.random.default_rng(2), variability=var)
    felt = np.array([0.0, 0.0, 4.0 * var.push_force_n, 0.0, 0.0, 0.0])
    for _ in range(2000):
        a = free.step(DT, np.zeros(6))
        b = push.step(DT, felt)
    assert push.progress_m < 0.5 * free.progress_m
    on_path_free = free._path_pose(free.progress_m)[0]
    on_path_push = push._path_pose(push.progress_m)[0]
    assert np.linalg.norm(b.position - on_path_push) < 0.1 * np.linalg.norm(
        a.position - on_path_free
    )


def test_hand_is_a_bounded_spring_damper() -> None:
    var = OperatorVariability.none()
    path, quat, _ = tcp_path_for_joint(JOINT, T_WORLD_JOINT, 50)
    op = SimulatedOperator(path, quat, rng=np.random.default_rng(0), variability=var)
    T = Pose(path[0] + [0.001, 0.0, 0.0], quat[0])
    w = op.hand_wrench(T, np.zeros(3), np.zeros(3), dt=0.0)
    np.testing.assert_allclose(w[:3], [-var.hand_stiffness_n_m * 1e-3, 0, 0], atol=1e-9)
    np.testing.assert_allclose(w[3:], 0.0, atol=1e-9)
    far = op.hand_wrench(Pose(path[0] + [1.0, 0, 0], quat[0]), np.zeros(3), np.zeros(3))
    assert np.linalg.norm(far[:3]) == pytest.approx(var.max_force_n)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"duration_s": 0.0}, "duration_s"),
        ({"speed_variation": 1.0}, "speed_variation"),
        ({"n_pauses": (2, 1)}, "n_pauses"),
        ({"pause_s": (1.0, 0.5)}, "pause_s"),
        ({"tremor_m": -1e-3}, "tremor_m"),
    ],
)
def test_variability_validation(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(ConfigurationError, match=match):
        OperatorVariability(**kwargs)  # type: ignore[arg-type]


def test_free_drive_recording_and_replay_on_a_fake_robot() -> None:
    """Eq. 1 in free drive at 500 Hz, then eq. 2: the whole teaching on a contact-free arm."""
    path, quat, _ = tcp_path_for_joint(JOINT, T_WORLD_JOINT, 400)
    start = Pose(path[0], quat[0])
    var = OperatorVariability(duration_s=4.0)
    with FakeRobot(start, rng=np.random.default_rng(0), noise_force_n=1.0) as robot:
        demo = teach_demonstration(
            robot, JOINT, T_WORLD_JOINT, rng=np.random.default_rng(5), variability=var
        )
        # retraced to the start, then replayed to the end
        assert robot.get_tcp_pose().isclose(demo.pose_at(demo.n_samples - 1), atol_m=1e-9)
    assert isinstance(demo, Demonstration)
    assert demo.joints is not None and demo.wrench is not None
    np.testing.assert_allclose(np.diff(demo.t), DT, rtol=1e-9)
    goal = tcp_goal_for_joint(JOINT, T_WORLD_JOINT)
    assert np.linalg.norm(demo.position[-1] - goal.position) < 1e-3
    assert float(quat_angle(demo.quat_wxyz[-1], goal.quat_wxyz)) < np.radians(0.5)
    # the hand followed the path: recorded TCP within a few mm of the ideal path
    d = np.min(np.linalg.norm(demo.position[:, None] - path[None, ::2], axis=2), axis=1)
    assert np.max(d) < 5e-3
    # joints of the fake arm are the UR pose vector of the TCP
    np.testing.assert_allclose(demo.joints[10], demo.pose_at(10).as_ur(), atol=1e-12)
    assert demo.metadata.source == "simulated-operator"
    assert demo.wrench.shape == (demo.n_samples, 6)
    assert np.max(np.abs(demo.wrench[:, :3])) < 10.0  # free space: noise and inertia only


def test_teaching_needs_a_drivable_robot() -> None:
    class Stiff(FakeRobot):  # a backend without the capability: the interface's default
        apply_operator_wrench = Robot.apply_operator_wrench

    op = operator_for_joint(JOINT, T_WORLD_JOINT, rng=np.random.default_rng(0))
    with (
        Stiff(Pose()) as robot,
        pytest.raises(ConfigurationError, match="apply_operator_wrench"),
    ):
        record_free_drive(robot, op)


def test_stuck_operator_is_reported() -> None:
    path, quat, _ = tcp_path_for_joint(JOINT, T_WORLD_JOINT, 100)
    op = SimulatedOperator(path, quat, rng=np.random.default_rng(0))
    with (
        FakeRobot(Pose(path[0], quat[0])) as robot,
        pytest.raises(DemonstrationError, match="did not finish"),
    ):
        record_free_drive(robot, op, max_duration_s=0.5)


def test_replay_needs_the_control_rate() -> None:
    t = np.linspace(0.0, 1.0, 11)
    demo = Demonstration(t, np.zeros((11, 3)), np.tile([1.0, 0, 0, 0], (11, 1)))
    with FakeRobot(Pose()) as robot, pytest.raises(DemonstrationError, match="resampled"):
        replay_wrench(robot, demo)
