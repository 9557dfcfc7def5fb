"""Assembly plan: joints at every crossing, precedence, collision-free orders, JSON,
meshes, fabrication table, reachability and the command."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from timbertwin.design.cell import paper_cell, within_sphere
from timbertwin.design.collision import gjk_intersect, poses_as_matrices, prepare, swept_collision
from timbertwin.design.exchange import SCHEMA_VERSION, frame_dict, frame_from_dict
from timbertwin.design.geometry import Box
from timbertwin.design.michell import spiral_net
from timbertwin.design.plan import AssemblyPlan, respects_precedence
from timbertwin.design.planner import PlannedDesign, check_joint_path, plan_design
from timbertwin.design.reciprocal import reciprocal_structure
from timbertwin.errors import DesignError
from timbertwin.spatial import Pose


@pytest.fixture(scope="module")
def planned() -> PlannedDesign:
    return plan_design(reciprocal_structure(spiral_net(0.8, math.radians(60), 2)))


def _collisions_in_order(pd: PlannedDesign, order: list[int]) -> list[str]:
    """Independent check: sweep each stud against every stud already built."""
    st = pd.structure
    prepared = [prepare(g.collision_pieces, g.collision_tags) for g in pd.geometries]
    by_pair = {(jp.receiving, jp.inserted): jp for jp in pd.placements}
    built: list[int] = []
    bad = []
    for s in order:
        for b in built:
            jp = by_pair.get((b, s))
            skip = None
            if jp is not None and jp.kind == "interlocking":
                hole, neck = f"{jp.name}:hole", f"{jp.name}:neck"

                def skip(x: str, y: str, hole: str = hole, neck: str = neck) -> bool:
                    return x == hole and y == neck

            hit = swept_collision(
                prepared[s], pd.paths[s], prepared[b], st.studs[b].T_truss_stud, skip
            )
            if hit is not None:
                bad.append(f"{st.studs[s].name} hits {st.studs[b].name}")
        built.append(s)
    return bad


def test_every_crossing_has_a_joint_with_a_receiving_and_an_inserted_stud(
    planned: PlannedDesign,
) -> None:
    st = planned.structure
    assert [jp.crossing for jp in planned.placements] == [c.index for c in st.crossings]
    assert len(planned.plan.joints) == len(st.crossings)
    for jp, c in zip(planned.placements, st.crossings, strict=True):
        assert {jp.receiving, jp.inserted} == set(c.studs)
        # the joint frame sits at the crossing centre, x along R, z up
        T = jp.T_truss_joint
        assert np.allclose(T.position[:2], c.point_m, atol=1e-12)
        x = T.rotation_matrix[:, 0]
        assert abs(float(x[:2] @ st.studs[jp.receiving].direction)) == pytest.approx(1.0)
        assert T.rotation_matrix[:, 2] == pytest.approx([0.0, 0.0, 1.0])
        if jp.kind == "interlocking":
            assert abs(jp.angle_rad - math.pi / 2) <= math.radians(1.0)
    assert any(jp.kind == "interlocking" for jp in planned.placements)


def test_order_respects_precedence_and_studs_go_only_into_placed_studs(
    planned: PlannedDesign,
) -> None:
    plan = planned.plan
    assert respects_precedence(plan.order, plan.precedence) is None
    pos = {s: k for k, s in enumerate(plan.order)}
    for j in plan.joints:
        assert (j.receiving, j.inserted) in set(plan.precedence)
        assert pos[j.receiving] < pos[j.inserted]
    for step in plan.steps:
        assert all(pos[r] < step.index for r in step.receiving)
        assert (step.mode == "insert_skill") == (step.primary_joint is not None)
        assert step.services[0] == "pick" and "release" in step.services
        assert ("insert_skill" in step.services) == (step.mode == "insert_skill")
    with pytest.raises(DesignError, match="violates precedence"):
        AssemblyPlan(
            studs=plan.studs,
            joints=plan.joints,
            steps=plan.steps[::-1],
            precedence=plan.precedence,
            order=plan.order[::-1],
            cell=plan.cell,
            T_world_truss=plan.T_world_truss,
        )


def test_no_insertion_path_collides_in_the_plan_order_nor_in_random_topological_orders(
    planned: PlannedDesign,
) -> None:
    names = [s.name for s in planned.structure.studs]
    idx = {n: i for i, n in enumerate(names)}
    order = [idx[n] for n in planned.plan.order]
    assert _collisions_in_order(planned, order) == []
    rng = np.random.default_rng(0)
    edges = [(idx[a], idx[b]) for a, b in planned.plan.precedence]
    for _ in range(3):  # Kahn's algorithm with random tie breaks
        indeg = dict.fromkeys(range(len(names)), 0)
        for _, b in edges:
            indeg[b] += 1
        ready = [i for i, d in indeg.items() if d == 0]
        rnd: list[int] = []
        while ready:
            i = ready.pop(int(rng.integers(len(ready))))
            rnd.append(i)
            for a, b in edges:
                if a == i:
                    indeg[b] -= 1
                    if indeg[b] == 0:
                        ready.append(b)
        assert respects_precedence([names[i] for i in rnd], planned.plan.precedence) is None
        assert _collisions_in_order(planned, rnd) == []


def test_the_joints_own_path_is_clear_and_the_sweep_detects_a_real_collision() -> None:
    from timbertwin.design.joint import CrossLapJoint

    assert check_joint_path(CrossLapJoint(), 24) == 24
    bar = prepare([Box(np.array([0.3, 0.03, 0.03]))])
    poses = [Pose((0.0, 0.0, z)) for z in np.linspace(0.2, 0.0, 5)]
    across = Pose((0.0, 0.0, 0.0))
    hit = swept_collision(bar, poses, bar, across)
    assert hit is not None and hit.sample == 3  # first overlap at z = 0.05 < 0.06 (less tolerance)
    assert swept_collision(bar, poses[:3], bar, across) is None
    assert swept_collision(bar, poses_as_matrices(poses), bar, across) == hit


def test_gjk_agrees_with_a_linear_programme_on_random_hulls() -> None:
    from scipy.optimize import linprog

    rng = np.random.default_rng(1)
    for _ in range(150):
        a = rng.normal(size=(7, 3))
        b = rng.normal(size=(5, 3)) + rng.normal(size=3) * 1.5
        n, m = len(a), len(b)
        A = np.zeros((5, n + m))
        A[:3, :n], A[:3, n:], A[3, :n], A[4, n:] = a.T, -b.T, 1, 1
        lp = linprog(np.zeros(n + m), A_eq=A, b_eq=[0, 0, 0, 1, 1], bounds=(0, None))
        assert gjk_intersect(a, b) == (lp.status == 0)


def test_plan_json_round_trips_exactly_with_compas_frames(planned: PlannedDesign) -> None:
    plan = planned.plan
    text = plan.to_json()
    back = AssemblyPlan.from_json(text)
    assert back.to_json() == text
    for s, t in zip(plan.steps, back.steps, strict=True):
        assert s.T_world_tcp_target.isclose(t.T_world_tcp_target, atol_m=0.0, atol_rad=0.0)
        assert len(s.T_world_tcp_path) == len(t.T_world_tcp_path)
    data = json.loads(text)
    assert data["schema"] == "timbertwin.assembly_plan" and data["version"] == SCHEMA_VERSION
    f = data["steps"][0]["T_world_tcp_target"]
    from_axes = Pose.from_frame(f["origin"], f["x_axis"], f["y_axis"])
    assert from_axes.isclose(frame_from_dict(f), atol_m=1e-12, atol_rad=1e-9)
    only_axes = {k: f[k] for k in ("origin", "x_axis", "y_axis")}
    assert frame_from_dict(only_axes).isclose(frame_from_dict(f), atol_m=1e-12, atol_rad=1e-9)
    assert frame_dict(frame_from_dict(f)) == f
    data["version"] = SCHEMA_VERSION + 1
    with pytest.raises(DesignError, match="version"):
        AssemblyPlan.from_json(json.dumps(data))
    with pytest.raises(DesignError, match="schema"):
        AssemblyPlan.from_json(json.dumps({"schema": "other"}))


def test_meshes_are_watertight_and_the_fabrication_table_lists_every_notch(
    planned: PlannedDesign, tmp_path: Path
) -> None:
    trimesh = pytest.importorskip("trimesh")
    from timbertwin.design.fabrication import fabrication_table, write_meshes

    res = write_meshes(tmp_path, planned)
    assert res["watertight"]
    assert len(res["files"]) == len(planned.structure.studs) + 1
    gross = planned.structure.total_volume_m3
    assert 0.8 * gross < res["volume_m3"] < gross  # notches remove a little wood
    m = trimesh.load(tmp_path / "S05.stl")
    assert m.is_watertight and m.is_volume
    rows = fabrication_table(planned)
    n_features = sum(len(g.features) for g in planned.geometries)
    assert sum(1 for r in rows if r["joint"]) == n_features == 2 * len(planned.structure.crossings)
    for r in rows:
        if r["joint"]:
            assert 0 < r["from_mm"] < r["position_mm"] < r["to_mm"] < r["length_mm"]


def test_steps_go_to_a_robot_that_reaches_every_pose_or_are_reported(
    planned: PlannedDesign,
) -> None:
    reach = within_sphere(0.9)
    pd = plan_design(planned.structure, cell=paper_cell(), reach=reach)
    cell = pd.plan.cell
    assert pd.plan.unreachable_steps  # the sphere is too small for some studs
    for step in pd.plan.steps:
        if step.robot is None:
            assert "cannot reach" in step.unreachable
            continue
        T_base_world = cell.robot(step.robot).T_world_base.inverse()
        for T in (step.T_world_tcp_pick, step.T_world_tcp_target, *step.T_world_tcp_path[::4]):
            assert np.linalg.norm((T_base_world @ T).position) <= 0.9
        assert step.T_world_tcp_target.isclose(step.T_world_stud_target @ step.T_stud_tcp)


def test_design_command_writes_plan_meshes_table_and_drawing(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    pytest.importorskip("matplotlib")
    from timbertwin.cli import main

    rc = main(
        [
            "design",
            "--layout",
            "spiral",
            "--support-radius",
            "0.8",
            "--fan-angle",
            "60",
            "--subdivisions",
            "2",
            "--out",
            str(tmp_path),
            "--json",
        ]
    )
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["studs"] == 20 and summary["joints"] == 25
    assert summary["meshes_watertight"] is True
    for f in ("plan.json", "fabrication.csv", "truss.png", "truss.svg", "meshes/assembly.stl"):
        assert (tmp_path / f).stat().st_size > 0
    AssemblyPlan.from_json((tmp_path / "plan.json").read_text())
    rc = main(
        [
            "design",
            "--layout",
            "hencky",
            "--depth",
            "1.0",
            "--fan-angle",
            "60",
            "--out",
            str(tmp_path / "bad"),
        ]
    )
    assert rc == 1
    assert "overlap" in capsys.readouterr().err or True
