"""The planner checks the robot's own links: the UR10e as spheres on its DH frames,
kept a clearance from each step's tables, support blocks and built studs (issue 11)."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from timbertwin.cli import build_parser
from timbertwin.cli.design import build, ur10e_motion
from timbertwin.design.cell import ArmMotion, motion_among, paper_cell
from timbertwin.design.cell_proposal import MemoMotion
from timbertwin.design.geometry import Box, BoxObstacles
from timbertwin.design.obstacles import TABLE_TOP_THICKNESS_M, step_obstacles, table_boxes
from timbertwin.design.planner import PlannedDesign
from timbertwin.design.steps import first_failure
from timbertwin.robot import ik, ur10e
from timbertwin.robot.link_clearance import LINK_CLEARANCE_M, first_link_hit, samples_clear
from timbertwin.robot.sim import SimSceneSpec, mjcf
from timbertwin.robot.ur10e_links import (
    UR10E_LINK_CYLINDERS,
    LinkCylinder,
    LinkSpheres,
    cylinder_spheres,
    link_frames,
    tool_cylinders,
    ur10e_link_spheres,
)
from timbertwin.spatial import Pose

SPHERES = ur10e_link_spheres()
TOOL_M = 0.20


def _tcp(q: np.ndarray) -> Pose:
    return ur10e.forward_kinematics(q) @ Pose((0.0, 0.0, TOOL_M))


def _sphere_centres(q: np.ndarray, link: str) -> np.ndarray:
    C = SPHERES.centres_base(q[None])[0]
    return C[[k for k, n in enumerate(SPHERES.link) if n == link]]


def _box_at(p: np.ndarray, name: str, half: float = 0.03) -> BoxObstacles:
    return BoxObstacles.from_boxes([Box(np.full(3, half), Pose(p), name=name)], "stud")


# --- the model -------------------------------------------------------------------------


def test_the_batched_dh_frames_equal_the_reference_frames() -> None:
    q = np.random.default_rng(0).uniform(-2 * math.pi, 2 * math.pi, (40, 6))
    F = link_frames(q)
    for k in range(len(q)):
        ref = ik.fk_frames(ur10e.UR10E_GEOMETRY, q[k])
        for i in range(7):
            np.testing.assert_allclose(F[k, i], ref[i], rtol=0, atol=1e-12)


@pytest.mark.parametrize("cyl", UR10E_LINK_CYLINDERS + tool_cylinders(), ids=lambda c: c.name)
def test_the_spheres_of_a_cylinder_contain_its_whole_surface(cyl: LinkCylinder) -> None:
    C, r = cylinder_spheres(cyl.p0_m, cyl.p1_m, cyl.radius_m)
    a, b = np.array(cyl.p0_m, float), np.array(cyl.p1_m, float)
    u = (b - a) / np.linalg.norm(b - a)
    v = np.cross(u, [1.0, 0.0, 0.0] if abs(u[0]) < 0.9 else [0.0, 1.0, 0.0])
    v /= np.linalg.norm(v)
    w = np.cross(u, v)
    t = np.linspace(0.0, 1.0, 201)[:, None, None]
    ang = np.linspace(0.0, 2 * math.pi, 72, endpoint=False)[None, :, None]
    rim = cyl.radius_m * (np.cos(ang) * v + np.sin(ang) * w)
    pts = (a + t * (b - a) + rim).reshape(-1, 3)  # the side, both rims included
    d = np.linalg.norm(pts[:, None, :] - C[None], axis=2) - r[None]
    assert float(d.min(axis=1).max()) <= 1e-12


def _fromto_size(geom: str) -> tuple[list[float], float]:
    fromto = [float(x) for x in re.search(r'fromto="([^"]+)"', geom).group(1).split()]  # type: ignore[union-attr]
    size = float(re.search(r'size="([^"]+)"', geom).group(1))  # type: ignore[union-attr]
    return fromto, size


def test_the_link_cylinders_are_the_simulated_arms() -> None:
    sim = [(0, g) for g in ['<geom type="cylinder" fromto="0 0 0 0 0 0.09" size="0.095"']]
    sim.append((0, mjcf._LINK1_BODY_GEOM))
    sim += [(i + 1, g) for i, gs in enumerate(mjcf._LINK_GEOMS) for g in gs]
    assert 'fromto="0 0 0 0 0 0.09" size="0.095"' in mjcf.arm_xml(SimSceneSpec())
    assert len(sim) == len(UR10E_LINK_CYLINDERS)
    for (frame, geom), cyl in zip(sim, UR10E_LINK_CYLINDERS, strict=True):
        fromto, size = _fromto_size(geom)
        assert cyl.frame == frame
        assert [*cyl.p0_m, *cyl.p1_m] == pytest.approx(fromto, abs=1e-12)
        assert cyl.radius_m == pytest.approx(size, abs=1e-12)


def test_the_tool_cylinders_enclose_the_simulated_tool_boxes_closely() -> None:
    xml = mjcf.tool_xml(SimSceneSpec())
    cyls = tool_cylinders(SimSceneSpec().tool.gripper_spacing_m)
    for geom, name in (("tool_adapter", "tool adapter"), ("tool_beam", "tool beam")):
        m = re.search(rf'name="{geom}" type="box" size="([^"]+)" pos="([^"]+)"', xml)
        assert m is not None
        half = np.array([float(x) for x in m.group(1).split()])
        pos = np.array([float(x) for x in m.group(2).split()])
        g = np.linspace(-1.0, 1.0, 21)
        pts = pos + half * np.stack(np.meshgrid(g, g, g), -1).reshape(-1, 3)  # the whole box
        inside = np.zeros(len(pts), dtype=bool)
        mine = [c for c in cyls if c.name == name]
        for cyl in mine:
            a, b = np.array(cyl.p0_m), np.array(cyl.p1_m)
            length = float(np.linalg.norm(b - a))
            u = (b - a) / length
            t = (pts - a) @ u
            radial = np.linalg.norm(pts - a - t[:, None] * u, axis=1)
            inside |= (t >= -1e-12) & (t <= length + 1e-12) & (radial <= cyl.radius_m + 1e-12)
        assert inside.all(), name
        # cells at most 30 mm wide: no cylinder reaches more than 7.1 mm past the box's faces
        for cyl in mine:
            ends = np.array([cyl.p0_m, cyl.p1_m])
            lo = ends.min(axis=0) - cyl.radius_m
            hi = ends.max(axis=0) + cyl.radius_m
            axis = int(np.argmax(np.abs(ends[1] - ends[0])))
            across = [j for j in range(3) if j != axis]
            past = np.maximum(pos - half - lo, hi - pos - half)[across]
            assert float(past.max()) < 0.0071, name


def _reference_first_hit(
    q: np.ndarray, obs: BoxObstacles, clearance: float
) -> tuple[int, float] | None:
    """Sample by sample, sphere by sphere, box by box: the first sample too close and the
    least gap there (a sphere whose centre is inside counts as -(radius + depth))."""
    C = SPHERES.centres_base(q)
    for k in range(len(q)):
        gaps = []
        for s in range(len(SPHERES.radius_m)):
            for b in range(len(obs)):
                if obs.kinds[b] in SPHERES.ignores[s]:
                    continue
                p = obs.rotation[b].T @ (C[k, s] - obs.centre_m[b])
                h = obs.half_m[b]
                nearest = np.clip(p, -h, h)
                if np.all(np.abs(p) <= h):
                    gap = -(SPHERES.radius_m[s] + float(np.min(h - np.abs(p))))
                else:
                    gap = float(np.linalg.norm(p - nearest)) - SPHERES.radius_m[s]
                if gap < clearance:
                    gaps.append(gap)
        if gaps:
            return k, min(gaps)
    return None


def test_the_vectorised_check_equals_the_sphere_by_sphere_reference() -> None:
    rng = np.random.default_rng(3)
    seen_hit = seen_clear = 0
    for trial in range(40):
        q = ur10e.READY_JOINTS_RAD + rng.normal(0.0, 0.6, (6, 6))
        boxes = []
        for j in range(4):
            qr = rng.normal(size=4)
            R = Pose(quat_wxyz=qr / np.linalg.norm(qr)).rotation_matrix
            p = rng.uniform([-1.5, -1.5, -0.3], [1.5, 1.5, 1.5])
            boxes.append(Box(rng.uniform(0.02, 0.2, 3), Pose.from_rotation_matrix(p, R), f"b{j}"))
        kinds = ["table", "stud", "support"]
        obs = BoxObstacles.from_boxes(boxes[:2], kinds[trial % 3]).concat(
            BoxObstacles.from_boxes(boxes[2:], "stud")
        )
        ref = _reference_first_hit(q, obs, LINK_CLEARANCE_M)
        hit = first_link_hit(SPHERES, q, obs, LINK_CLEARANCE_M)
        clear = samples_clear(SPHERES, q, obs, LINK_CLEARANCE_M)
        if ref is None:
            seen_clear += 1
            assert hit is None and clear.all()
        else:
            seen_hit += 1
            assert hit is not None
            assert hit.sample == ref[0] and not clear[ref[0]] and clear[: ref[0]].all()
            assert hit.gap_m == pytest.approx(ref[1], abs=1e-12)
    assert seen_hit >= 5 and seen_clear >= 2  # both outcomes exercised


# --- the check ---------------------------------------------------------------------------


def test_a_pose_whose_forearm_passes_through_a_box_is_rejected_and_a_clear_one_accepted() -> None:
    q = ur10e.READY_JOINTS_RAD
    mid = _sphere_centres(q, "forearm").mean(axis=0)
    box = _box_at(mid, "stud S07")
    hit = first_link_hit(SPHERES, q, box, LINK_CLEARANCE_M)
    assert hit is not None and hit.link == "forearm" and hit.obstacle == "stud S07"
    assert hit.gap_m < 0.0
    assert "forearm meets stud S07" in hit.why() and "mm into it" in hit.why()
    # the same box 0.4 m above the forearm: clear
    away = _box_at(mid + np.array([0.0, 0.0, 0.4]), "stud S07")
    assert first_link_hit(SPHERES, q, away, LINK_CLEARANCE_M) is None


def test_the_clearance_counts_a_sphere_close_to_but_outside_a_box() -> None:
    q = ur10e.READY_JOINTS_RAD
    C = _sphere_centres(q, "forearm")
    u = (C[-1] - C[0]) / np.linalg.norm(C[-1] - C[0])
    n = np.cross(u, [0.0, 0.0, 1.0])
    n /= np.linalg.norm(n)  # across the forearm, horizontal
    j = len(C) // 2
    r = SPHERES.radius_m[SPHERES.link.index("forearm")]
    # a 2 mm cube whose centre is 12 mm beyond the middle sphere's surface, sideways
    cube = _box_at(C[j] + (r + 0.012) * n, "stud S05", half=0.001)
    hit = first_link_hit(SPHERES, q, cube, LINK_CLEARANCE_M)
    assert hit is not None and hit.link == "forearm"
    assert 0.012 - 0.001 * math.sqrt(3) - 1e-9 <= hit.gap_m <= 0.011 + 1e-9
    assert "mm from it" in hit.why()
    assert first_link_hit(SPHERES, q, cube, 0.005) is None


def test_a_branch_whose_arm_hits_a_box_is_skipped_for_another() -> None:
    T = _tcp(ur10e.READY_JOINTS_RAD)
    follow = ur10e_motion(TOOL_M)
    starts = ur10e.inverse_kinematics_all(T @ Pose((0.0, 0.0, -TOOL_M)), ur10e.HOME_JOINTS_RAD)
    assert len(starts) >= 2
    # a box on the upper arm of the first start (nearest home), clear of some other start
    first = SPHERES.centres_base(starts[:1])[0]
    elbow_side = first[[k for k, n in enumerate(SPHERES.link) if n == "upper arm"]].mean(axis=0)
    box = _box_at(elbow_side, "stud S03", half=0.02)
    assert first_link_hit(SPHERES, starts[0], box, LINK_CLEARANCE_M) is not None
    others = samples_clear(SPHERES, starts[1:], box, LINK_CLEARANCE_M)
    assert others.any()
    assert follow.follow_among([T, T], box) == (-1, "")  # followed on another branch
    # the box everywhere: no branch is clear, and why names the link and the obstacle
    big = BoxObstacles.from_boxes([Box((3.0, 3.0, 3.0), Pose(), name="stud S09")], "stud")
    k, why = follow.follow_among([T, T], big)
    assert k == 0 and " meets stud S09 (" in why


def test_the_base_on_its_own_table_is_not_a_collision() -> None:
    cell = paper_cell()
    robot = cell.robots[0]
    tables = table_boxes(cell).transformed(robot.T_world_base.inverse())
    q = ur10e.READY_JOINTS_RAD  # the tool well above the table
    assert first_link_hit(SPHERES, q, tables, LINK_CLEARANCE_M) is None
    # without the exemption the base's spheres reach into its table: the rule is what passes
    bare = LinkSpheres.from_cylinders(
        [LinkCylinder(c.name, c.frame, c.p0_m, c.p1_m, c.radius_m) for c in UR10E_LINK_CYLINDERS]
    )
    hit = first_link_hit(bare, q, tables, LINK_CLEARANCE_M)
    assert hit is not None and hit.link == "base" and hit.obstacle.startswith("table")
    # but the base is not exempt from a stud lying next to it at table height
    stud = _box_at(np.array([0.0, 0.12, 0.05]), "stud S01")
    hit = first_link_hit(SPHERES, q, stud, LINK_CLEARANCE_M)
    assert hit is not None and hit.obstacle == "stud S01"


def test_a_tcp_below_the_table_top_is_a_collision_of_the_tool() -> None:
    cell = paper_cell()
    robot = cell.robots[0]
    tables = table_boxes(cell).transformed(robot.T_world_base.inverse())
    down = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])
    follow = ur10e_motion(TOOL_M)
    # straight down from 0.30 m above the table top into it, in 2 cm steps
    z = np.arange(0.30, -0.5 * TABLE_TOP_THICKNESS_M - 1e-9, -0.02)
    down_path = [Pose.from_rotation_matrix((0.0, 0.8, float(h)), down) for h in z]
    assert follow.follow_among(down_path[:5], tables) == (-1, "")
    k, why = follow.follow_among(down_path, tables)
    assert 5 <= k < len(down_path) and "meets table" in why
    assert follow(down_path) == (-1, "")  # the joints alone allow it


# --- the planner's side --------------------------------------------------------------------


@pytest.fixture(scope="module")
def default_design() -> PlannedDesign:
    return build(build_parser().parse_args(["design"]))


def test_the_obstacles_of_a_step_are_the_tables_supports_and_exactly_the_studs_before_it(
    default_design: PlannedDesign,
) -> None:
    plan, st = default_design.plan, default_design.structure
    index = {s.name: i for i, s in enumerate(st.studs)}
    order = [index[n] for n in plan.order]
    obs = step_obstacles(plan.cell, st, plan.T_world_truss, plan.studs, order)
    n_tables, n_blocks = len(plan.cell.tables_m), len(st.hub_radius_m)
    assert n_blocks > 0
    for k in range(len(order)):
        o = obs.of_step(k)
        assert o.kinds == ("table",) * n_tables + ("support",) * n_blocks + ("stud",) * k
        assert [n.removeprefix("stud ") for n in o.names if n.startswith("stud ")] == list(
            plan.order[:k]
        )
        assert plan.order[k] not in [n.removeprefix("stud ") for n in o.names]
    # a built stud's box is where the stud is, its full size
    o = obs.of_step(len(order))
    for j, name in enumerate(plan.order):
        rec = plan.studs[index[name]]
        b = n_tables + n_blocks + j
        np.testing.assert_allclose(o.centre_m[b], rec.T_world_stud.position, atol=1e-12)
        np.testing.assert_allclose(
            2 * o.half_m[b], [rec.length_m, rec.width_m, rec.height_m], atol=1e-12
        )


def test_the_default_design_is_still_reachable_with_its_links_checked(
    default_design: PlannedDesign,
) -> None:
    # the command's plan used the link check; every step has a robot
    assert list(default_design.plan.unreachable_steps) == []


def test_first_failure_names_the_pose_the_link_and_the_obstacle_in_the_world() -> None:
    # a robot whose base is turned and moved: the obstacle is given in the world frame
    T_world_base = Pose((2.0, -0.5, 0.3), (math.cos(0.4), 0.0, 0.0, math.sin(0.4)))
    q = ur10e.READY_JOINTS_RAD
    T_world_tcp = T_world_base @ _tcp(q)
    # a box on the tool beam (55 mm above the TCP, the same for every IK branch)
    beam = (T_world_tcp @ Pose((0.0, 0.0, -0.055))).position
    stud = BoxObstacles.from_boxes([Box((0.03, 0.03, 0.01), Pose(beam), "stud S07")], "stud")
    motion = [("path sample 0", T_world_tcp), ("path sample 12", T_world_tcp)]
    follow = ur10e_motion(TOOL_M)
    T_base_world = T_world_base.inverse()
    assert first_failure(follow, motion, T_base_world) is None  # no obstacles given
    bad = first_failure(follow, motion, T_base_world, stud)
    assert bad is not None
    label, _, why = bad
    assert label == "path sample 0" and "tool beam meets stud S07" in why


def test_a_check_without_a_link_model_ignores_the_obstacles() -> None:
    plain = ur10e_motion(TOOL_M)
    poses = [_tcp(ur10e.READY_JOINTS_RAD)]
    big = BoxObstacles.from_boxes([Box((3.0, 3.0, 3.0), Pose(), name="stud S09")], "stud")

    def no_links(p: list[Pose]) -> tuple[int, str]:
        return plain(p)

    assert motion_among(no_links, big) is no_links
    assert motion_among(plain, big)(poses)[0] == 0


def test_the_kept_answers_are_kept_per_obstacles() -> None:
    calls: list[int] = []
    inner = ur10e_motion(TOOL_M)

    def counting(poses: object, obstacles: BoxObstacles) -> tuple[int, str]:
        calls.append(len(obstacles))
        return inner.follow_among(poses, obstacles)  # type: ignore[arg-type]

    memo = MemoMotion(ArmMotion(counting))
    poses = [_tcp(ur10e.READY_JOINTS_RAD)]
    big = BoxObstacles.from_boxes([Box((3.0, 3.0, 3.0), Pose(), name="stud S09")], "stud")
    assert memo.among(BoxObstacles.empty())(poses) == (-1, "")
    assert memo.among(big)(poses)[0] == 0  # not the kept answer of the other obstacles
    assert memo.among(big)(poses)[0] == 0
    assert calls == [0, 1] and memo.calls == 2
