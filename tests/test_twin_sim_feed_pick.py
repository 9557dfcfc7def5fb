"""The feed pick in physics (``feed_pick``): an interlocking step's stud taken from the
stock feed and carried to the skill's start on checked joint moves (issue 12)."""

from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip("mujoco")

from support.truss_cell import StudWatch, assembly_cell, built_before, plan_default_truss
from timbertwin.design.geometry import Box, BoxObstacles
from timbertwin.spatial import Pose, quat_wxyz_from_axis_angle
from timbertwin.twin.sim.joint_cell import INSERTED_STUD
from timbertwin.twin.sim.profiles import NONE

pytestmark = [pytest.mark.sim]

#: the feed's pick variation of this test: 1 mm along the stud, 0.3° of yaw
OFFSET = Pose((0.0, 0.001, 0.0), quat_wxyz_from_axis_angle((0.0, 0.0, 1.0), np.radians(0.3)))


@pytest.fixture(scope="module")
def planned():
    return plan_default_truss()


@pytest.mark.slow
def test_the_step_begins_with_the_stud_in_the_feed_and_the_pick_brings_it_to_the_start(planned):
    plan = planned.plan
    cell = assembly_cell(plan, feed_pick=True)
    assert cell.feed_pick

    class Profile:  # the step's draw: no disturbance but this grasp offset
        def draw(self, rng):
            return replace(NONE.draw(rng), grasp_offset=OFFSET)

    cell.profile = Profile()
    step = next(s for s in plan.steps if s.mode == "insert_skill")
    built_before(cell, step)
    ctx = cell.begin_step(step)
    robot = ctx.robot
    try:
        T0, t0, q0 = robot.get_tcp_pose(), robot.get_time(), robot.get_joint_positions()
        with StudWatch(robot, INSERTED_STUD) as w:
            resp = cell.registry.call("pick", ctx, cell.request("pick", step, 0))
        seen = w.seen
        assert resp.ok, resp.message
        assert robot.get_time() - t0 > 5.0  # to the feed and back, in physics
        feed = {r.name: r.T_world_feed for r in plan.cell.robots}[step.robot]
        T_feed = cell._bases[step.robot].inverse() @ feed
        # the stud lay in the feed when the step began
        assert np.linalg.norm(seen[0] - T_feed.position) < 0.05
        dp, da = robot.get_tcp_pose().distance(T0)
        assert dp < 0.005 and da < np.radians(2.5)  # at the skill's start
        # on the start's own configuration
        assert np.max(np.abs(robot.get_joint_positions() - q0)) < np.radians(2.0)
        assert robot.grasped_stud() == INSERTED_STUD and robot.arm_contact_log == []
        # the grasp is the feed's variation
        T_grasp = robot.get_tcp_pose().inverse() @ robot.stud_pose(INSERTED_STUD)
        gp, ga = T_grasp.distance(cell.joint.T_inserted_tcp.inverse() @ OFFSET)
        assert gp < 0.5e-3 and ga < np.radians(0.1)
        # the step's timeline counts the pick as simulated
        assert cell._picks_in_physics(step)
    finally:
        cell.end_step(step)


def test_without_feed_pick_the_stud_is_handed_over_at_the_start(planned):
    cell = assembly_cell(planned.plan)
    step = next(s for s in planned.plan.steps if s.mode == "insert_skill")
    assert not cell._picks_in_physics(step)
    assert not assembly_cell(planned.plan, feed_pick=True, structure=False).feed_pick


def test_the_carry_planner_avoids_what_stands_on_the_straight_joint_path():
    """A box where the joint move's straight path sweeps the arm: the planner refuses
    that branch (or finds another, or goes higher), and with nothing there it takes the
    nearest."""
    from timbertwin.robot.link_clearance import LINK_CLEARANCE_M, first_link_hit
    from timbertwin.robot.sim.cell import ToolSpec
    from timbertwin.robot.ur10e import forward_kinematics
    from timbertwin.robot.ur10e_links import ur10e_link_spheres
    from timbertwin.twin.sim.carry import CarryPlanner

    spheres = ur10e_link_spheres()
    down = quat_wxyz_from_axis_angle((1.0, 0.0, 0.0), np.pi)
    T_tcp_flange = ToolSpec().tcp_in_flange.inverse()
    far = Box(np.array([0.05, 0.05, 0.05]), Pose((5.0, 5.0, 0.0)), name="far")
    empty = CarryPlanner(BoxObstacles.from_boxes([far], "stud"), spheres, spheres, T_tcp_flange)
    q0 = np.array([0.0, -1.2, 1.6, -1.97, -1.57, 0.0])
    T_b = Pose((-0.6, 0.6, 0.4), down)
    q1 = empty.clear_branch(q0, T_b, loaded=False)
    assert q1 is not None
    # a box on the straight path's middle: that branch is no longer clear
    mid = 0.5 * (q0 + q1)
    T_mid = forward_kinematics(mid) @ T_tcp_flange.inverse()
    block = Box(np.array([0.08, 0.08, 0.08]), Pose(T_mid.position), name="block")
    blocked = CarryPlanner(BoxObstacles.from_boxes([block], "stud"), spheres, spheres, T_tcp_flange)
    path = q0[None] + np.linspace(0, 1, 200)[:, None] * (q1 - q0)[None]
    assert first_link_hit(spheres, path, blocked.obstacles, LINK_CLEARANCE_M) is not None
    q1b = blocked.clear_branch(q0, T_b, loaded=False)
    if q1b is not None:
        path = q0[None] + np.linspace(0, 1, 200)[:, None] * (q1b - q0)[None]
        assert first_link_hit(spheres, path, blocked.obstacles, LINK_CLEARANCE_M) is None
    # only the nearest branch asked, and it is blocked: none
    assert blocked.clear_branch(q0, T_b, loaded=False, branch=q1, only=True) is None


def _segment_distance(p0, p1, q0, q1):
    """The least distance between segments p0-p1 and q0-q1 (sampled finely)."""
    t = np.linspace(0.0, 1.0, 201)[:, None]
    P, Q = p0 + t * (p1 - p0), q0 + t * (q1 - q0)
    return float(np.min(np.linalg.norm(P[:, None] - Q[None], axis=-1)))


def test_the_held_stud_swung_into_the_forearm_is_seen():
    """Against an independent account: the held stud's axis and the forearm's, placed by
    forward kinematics, closer than their radii (and the clearance) where it says so."""
    from timbertwin.robot.sim.cell import ToolSpec
    from timbertwin.robot.ur10e_links import link_frames
    from timbertwin.twin.sim.carry import held_stud_meets_arm, held_stud_spheres

    T_flange_tcp = ToolSpec().tcp_in_flange
    R = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
    T_stud_tcp = Pose.from_rotation_matrix((0.0, 0.0, 0.03), R)  # the taught grasp
    T_flange_stud = T_flange_tcp @ T_stud_tcp.inverse()
    loaded = held_stud_spheres(T_flange_stud, 0.5, 0.06, 0.06)
    stretched = np.array([[0.0, -1.2, 1.6, -1.97, -1.57, 0.0]])
    assert not held_stud_meets_arm(loaded, stretched, 0.02)
    # the stud's axis ends in the flange frame; the arm's cylinders up to frame 3
    from timbertwin.robot.ur10e_links import UR10E_LINK_CYLINDERS

    c = T_flange_stud.position
    a = T_flange_stud.rotation_matrix[:, 1] * 0.25
    ends = np.array([[*(c - a), 1.0], [*(c + a), 1.0]])
    arm = [x for x in UR10E_LINK_CYLINDERS if x.frame <= 3]
    r_stud = np.hypot(0.03, 0.03)
    rng = np.random.default_rng(0)
    seen = far = 0
    for q in rng.uniform(-np.pi, np.pi, size=(400, 6)):
        F = link_frames(q[None])[0]
        s = (F[6] @ ends.T).T[:, :3]
        gaps = []
        for x in arm:
            e = (F[x.frame] @ np.array([[*x.p0_m, 1.0], [*x.p1_m, 1.0]]).T).T[:, :3]
            gaps.append(_segment_distance(s[0], s[1], e[0], e[1]) - r_stud - x.radius_m)
        gap = min(gaps)
        hit = held_stud_meets_arm(loaded, q[None], 0.02)
        if gap < 0.0:  # the cylinders overlap
            assert hit, (q, gap)
            seen += 1
        elif gap > 0.1:  # beyond the spheres' over-cover and the clearance
            assert not hit, (q, gap)
            far += 1
    assert seen > 0 and far > 0
