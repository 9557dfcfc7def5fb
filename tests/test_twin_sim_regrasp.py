"""The re-grasp of a retry in physics: to the stock feed and back through the cell as
built (issue 12)."""

from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("mujoco")

from support.truss_cell import StudWatch, assembly_cell, built_before, plan_default_truss
from timbertwin.spatial import Pose, quat_wxyz_from_axis_angle
from timbertwin.twin.sim.joint_cell import INSERTED_STUD
from timbertwin.twin.sim.profiles import NONE

pytestmark = [pytest.mark.sim, pytest.mark.slow]

#: the feed's pick variation this test's jig leaves: 1 mm along the stud, 0.3° of yaw
OFFSET = Pose((0.0, 0.001, 0.0), quat_wxyz_from_axis_angle((0.0, 0.0, 1.0), np.radians(0.3)))


def test_the_regrasp_goes_to_the_feed_and_back_with_the_feeds_variation():
    plan = plan_default_truss().plan
    cell = assembly_cell(plan)
    draws = iter([NONE.draw(np.random.default_rng(0)), None])

    class Profile:  # the first draw is the step's (none), the second the jig's
        def draw(self, rng):
            d = next(draws)
            return d if d is not None else replace(NONE.draw(rng), grasp_offset=OFFSET)

    cell.profile = Profile()
    step = next(s for s in plan.steps if s.mode == "insert_skill")
    built_before(cell, step)
    ctx = cell.begin_step(step)
    robot = ctx.robot
    assert f"feed_{step.robot}" in robot.stud_names()
    try:
        T0, t0 = robot.get_tcp_pose(), robot.get_time()
        with StudWatch(robot, INSERTED_STUD) as w:
            resp = cell._regrasp(ctx, SimpleNamespace())
        seen = w.seen
        assert resp.ok, resp.message
        assert robot.get_time() - t0 > 5.0  # it moved there and back in physics
        # it went to the feed: the stud came within 5 cm of the feed's pose
        feed = {r.name: r.T_world_feed for r in plan.cell.robots}[step.robot]
        T_feed = cell._bases[step.robot].inverse() @ feed
        assert min(np.linalg.norm(np.array(seen) - T_feed.position, axis=1)) < 0.05
        dp, da = robot.get_tcp_pose().distance(T0)
        assert dp < 0.005 and da < np.radians(2.5)  # back at the skill's start
        assert robot.grasped_stud() == INSERTED_STUD and robot.arm_contact_log == []
        # the stud sits in the gripper with the jig's variation
        T_grasp = robot.get_tcp_pose().inverse() @ robot.stud_pose(INSERTED_STUD)
        want = cell.joint.T_inserted_tcp.inverse() @ OFFSET
        gp, ga = T_grasp.distance(want)
        assert gp < 0.5e-3 and ga < np.radians(0.1)
    finally:
        cell.end_step(step)


def test_a_transfer_past_the_base_axis_goes_round_it(monkeypatch):
    import timbertwin.twin.sim.regrasp as rg

    lines = []
    monkeypatch.setattr(rg, "_line", lambda robot, T, speed=0.1: lines.append(T))
    down = quat_wxyz_from_axis_angle((1.0, 0.0, 0.0), np.pi)
    far_a, far_b = Pose((0.9, 0.3, 0.3), down), Pose((0.5, 0.8, 0.2), down)
    rg._transfer(None, far_a, far_b)
    assert lines == [far_b]  # clear of the axis: one straight line
    lines.clear()
    across = Pose((-0.6, -0.05, 0.2), down)  # the line from far_a passes 0.1 m from the axis
    rg._transfer(None, far_a, across)
    assert len(lines) == 2 and lines[-1] is across
    w = lines[0].position
    assert np.linalg.norm(w[:2]) >= rg.AXIS_CLEARANCE_M - 1e-9 and w[2] == pytest.approx(0.3)
    for p, q in ((far_a.position, w), (w, across.position)):  # both legs clear of the axis
        d = q[:2] - p[:2]
        u = np.clip(-(p[:2] @ d) / (d @ d), 0.0, 1.0)
        assert np.linalg.norm(p[:2] + u * d) > 0.2
