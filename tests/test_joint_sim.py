"""The cross-lap joint in MuJoCo: seats along its ideal path, blocks a straight insertion,
holds under 50 N pulls once locked, and comes out along the reversed path."""

from __future__ import annotations

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from timbertwin.design.joint import CrossLapJoint, JointPhase  # noqa: E402
from timbertwin.robot.sim.joint_scene import JointScene  # noqa: E402
from timbertwin.spatial import Pose  # noqa: E402

pytestmark = pytest.mark.sim

DURATION_S = 3.0


@pytest.fixture(scope="module")
def joint() -> CrossLapJoint:
    return CrossLapJoint()


@pytest.fixture(scope="module")
def scene(joint: CrossLapJoint) -> JointScene:
    return JointScene(joint)


def test_a_ideal_path_seats_and_locks_with_low_force(
    joint: CrossLapJoint, scene: JointScene
) -> None:
    path = joint.insertion_path()
    scene.reset(path.poses[0])
    trace = scene.follow(path, DURATION_S, settle_s=0.3)
    err_m, err_rad = trace.final_pose().distance(joint.T_joint_inserted_final)
    assert err_m < 1e-4 and err_rad < 1e-3
    assert trace.peak_contact_force_n < 20.0  # measured: 0 N (never touches)
    # Released (gravity only), it settles on the neck within the clearance and stays.
    rest = scene.run(lambda t: None, 0.5)
    err_m, err_rad = rest.final_pose().distance(joint.T_joint_inserted_final)
    assert err_m < joint.clearance_m + 2e-4 and err_rad < np.deg2rad(1.0)
    np.testing.assert_allclose(rest.contact_force[-1], [0, 0, scene.mass_kg * 9.81], atol=0.05)


def test_a_lead_in_captures_lateral_errors(joint: CrossLapJoint, scene: JointScene) -> None:
    path = joint.insertion_path()
    for offset in ((0.003, 0.0, 0.0), (0.0, -0.003, 0.0), (0.0, 0.0, 0.001)):
        T = Pose(offset)  # the receiving stud is where it should not be
        scene.reset(T @ path.poses[0])
        trace = scene.run(lambda t, T=T: T @ path.pose_at(min(1.0, t / DURATION_S)), 3.3)
        scene.run(lambda t: None, 0.3)
        err_m, err_rad = scene.pose().distance(joint.T_joint_inserted_final)
        assert err_m < 1e-3 and err_rad < np.deg2rad(1.5), offset
        assert trace.peak_contact_force_n < 100.0, offset


def test_b_straight_insertion_is_blocked(joint: CrossLapJoint, scene: JointScene) -> None:
    final = joint.T_joint_inserted_final
    above = Pose(final.position + np.array([0.0, 0.0, 0.1]), final.quat_wxyz)
    scene.reset(above)
    trace = scene.run(
        lambda t: Pose(
            final.position + np.array([0, 0, 0.1 * max(0.0, 1 - t / 2.0)]), final.quat_wxyz
        ),
        2.5,
    )
    assert np.linalg.norm(trace.position[-1] - final.position) > 0.02  # measured: 47 mm
    assert trace.peak_contact_force_n > 100.0  # the spring is stretched, the joint holds


DIRECTIONS = [
    (1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1),
    (1, 1, 1), (0, 1, 1), (0, -1, 1), (-1, -1, 1), (1, -1, -1),
]  # fmt: skip


@pytest.mark.parametrize("direction", DIRECTIONS)
def test_c_locked_stud_moves_less_than_1mm_under_50N(
    joint: CrossLapJoint, scene: JointScene, direction: tuple[int, int, int]
) -> None:
    final = joint.T_joint_inserted_final
    u = np.asarray(direction, float) / np.linalg.norm(direction)
    scene.reset(final)
    scene.run(lambda t: None, 0.2)  # released: settles on the neck
    trace = scene.run(lambda t: None, 0.5, force_at=lambda t: 50.0 * u * min(1.0, t / 0.1))
    # Displacement of the stud's origin from its design (assembled) pose.
    disp = np.linalg.norm(trace.position - final.position, axis=1).max()
    assert disp < 1e-3, f"{direction}: {disp * 1e3:.2f} mm"  # measured: 0.52-0.91 mm
    angle = Pose(trace.position[-1], trace.quat_wxyz[-1]).distance(final)[1]
    assert angle < np.deg2rad(2.0)


def test_d_reversed_path_takes_it_out(joint: CrossLapJoint, scene: JointScene) -> None:
    path = joint.insertion_path()
    scene.reset(joint.T_joint_inserted_final)
    trace = scene.follow(path.reversed(), DURATION_S, settle_s=0.2)
    start = joint.key_poses()[JointPhase.APPROACH]
    err_m, err_rad = trace.final_pose().distance(start)
    assert err_m < 1e-4 and err_rad < 1e-3
    assert trace.peak_contact_force_n < 20.0
