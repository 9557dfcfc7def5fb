"""Place steps in physics: the plan's notched stud laid onto its seat, screwed, and the
twin's aim at the structure as built (issue 12)."""

import math

import numpy as np
import pytest

from support.truss_cell import assembly_cell, plan_default_truss
from timbertwin.spatial import Pose


@pytest.fixture(scope="module")
def planned():
    return plan_default_truss()


def _built_before(cell, step):
    """Every stud before ``step`` in the plan, built at its design pose (drawn)."""
    from timbertwin.twin.sim.assembly import BuiltStud

    for s in cell.plan.steps[: step.index]:
        T = s.T_world_stud_target
        cell.built[s.stud] = BuiltStud(s.stud, s.index, "drawn", T, T)


def _run_step(cell, step):
    """The step's services in order until one fails: ``(name, response)`` of each."""
    ctx = cell.begin_step(step)
    out = []
    try:
        for name in step.services:
            resp = cell.registry.call(name, ctx, cell.request(name, step, 0))
            out.append((name, resp))
            if not resp.ok:
                break
    finally:
        cell.end_step(step)
    return out


@pytest.mark.sim
def test_a_stud_is_laid_on_its_support_screwed_and_built_where_it_lies(planned):
    pytest.importorskip("mujoco")
    plan = planned.plan
    cell = assembly_cell(plan, place_physics=True)
    step = plan.steps[0]  # S00 onto support A: its centre of mass off the block
    assert step.mode == "place" and step.stud == "S00"
    calls = _run_step(cell, step)
    assert [n for n, r in calls if r.ok] == list(step.services), calls
    b = cell.built["S00"]
    assert b.source == "physics" and b.truth == {"seated": True, "locked": True, "placed": True}
    # screwed before the gripper opened: it did not tip off its support; where it lies
    # is the aim's error, the look at the held stud (0.3 mm / 0.1° of noise, 1 sigma)
    dp, da = b.T_world_true.distance(step.T_world_stud_target)
    assert dp < 1.5e-3 and da < math.radians(0.3)
    assert cell.robot_contacts.get(0, []) == []
    assert cell.released[0]["height_mm"] == pytest.approx(0.0, abs=1.0)


@pytest.mark.sim
@pytest.mark.parametrize("targets", ["as_built", "nominal"])
def test_a_layered_stud_over_a_misplaced_partner_needs_the_aim_at_the_structure_as_built(
    planned, targets
):
    pytest.importorskip("mujoco")
    from timbertwin.twin.sim.assembly import BuiltStud

    plan = planned.plan
    cell = assembly_cell(plan, targets=targets, place_physics=True)
    step = next(s for s in plan.steps if s.stud == "S06")  # over S00 and S01
    assert step.mode == "place" and set(step.receiving) == {"S00", "S01"}
    _built_before(cell, step)
    # S00 and S01 lie 4 mm off along world x (twice the slot's play), as measured
    for name in ("S00", "S01"):
        T = Pose((0.004, 0.0, 0.0)) @ cell.built[name].T_world_true
        cell.built[name] = BuiltStud(name, 0, "drawn", T, T)
    calls = _run_step(cell, step)
    place = dict(calls)["place"]
    if targets == "nominal":  # aimed at the design: it lands on top of a partner
        assert not place.ok and "rests +" in place.message and "S06" not in cell.built
    else:
        assert place.ok, place.message
        b = cell.built["S06"]
        assert b.truth["placed"]
        # it followed its partners: about 3 of their 4 mm (slot offsets within 1 mm)
        dx = b.T_world_true.position[0] - step.T_world_stud_target.position[0]
        assert 0.0025 < dx < 0.0045


@pytest.mark.sim
def test_a_stud_not_seated_is_lifted_and_placed_again_looked_at_anew(planned):
    pytest.importorskip("mujoco")

    plan = planned.plan
    cell = assembly_cell(plan, targets="as_built", place_physics=True)
    step = next(s for s in plan.steps if s.stud == "S06")
    _built_before(cell, step)
    ctx = cell.begin_step(step)
    try:
        st = cell._placer.state
        # the first aim 4 mm off along world x (twice the slots' play): it lands on top
        Tb = st.T_world_base
        st.T_stud_aim = Tb.inverse() @ Pose((0.004, 0.0, 0.0)) @ Tb @ st.T_stud_aim
        first = cell.registry.call("place", ctx, cell.request("place", step, 0))
        assert not first.ok and "rests +" in first.message
        lifted = cell.registry.call("back_out", ctx, cell.request("back_out", step, 0))
        assert lifted.ok, lifted.message
        dp, _ = ctx.robot.get_tcp_pose().distance(st.T_tcp_start)
        assert dp < 1e-3
        assert cell.registry.call("regrasp", ctx, cell.request("regrasp", step, 0)).ok
        # the retry looks at the structure again and aims where it is
        again = cell.registry.call("place", ctx, cell.request("place", step, 0))
        assert again.ok, again.message
        assert st.tries == 2
        for name in step.services[step.services.index("place") + 1 :]:
            assert cell.registry.call(name, ctx, cell.request(name, step, 0)).ok
    finally:
        cell.end_step(step)
    b = cell.built["S06"]
    assert b.truth["placed"]
    assert b.T_world_true.distance(step.T_world_stud_target)[0] < 1.5e-3


@pytest.mark.sim
def test_collaboration_mode_guides_a_stud_the_twin_misaimed_into_its_slots_by_hand(planned):
    pytest.importorskip("mujoco")
    from timbertwin.twin.sim.assembly import BuiltStud, SimulatedHuman
    from timbertwin.twin.sim.human_push import HAND_FORCE_N

    plan = planned.plan
    # nominal targets: the twin aims at the design, its partners lie 4 mm off
    cell = assembly_cell(plan, targets="nominal", place_physics=True)
    step = next(s for s in plan.steps if s.stud == "S06")
    _built_before(cell, step)
    for name in ("S00", "S01"):
        T = Pose((0.004, 0.0, 0.0)) @ cell.built[name].T_world_true
        cell.built[name] = BuiltStud(name, 0, "drawn", T, T)
    ctx = cell.begin_step(step)
    try:
        first = cell.registry.call("place", ctx, cell.request("place", step, 0))
        assert not first.ok and "rests +" in first.message
        assert cell.registry.call("back_out", ctx, cell.request("back_out", step, 0)).ok
        # the human sees the slots where they truly are and guides the stud in by hand
        assert SimulatedHuman(cell).assist(ctx, step, first.message) is True
        guide = cell.human_guides[-1]
        assert guide["seated"] and 1 <= guide["tries"] <= 3
        assert guide["peak_force_n"] <= HAND_FORCE_N + 5.0  # the hand's bound (one period)
        # the twin does not move it again: it looks, and judges it seated
        again = cell.registry.call("place", ctx, cell.request("place", step, 0))
        assert again.ok and again.message == "guided by hand", again.message
        for name in step.services[step.services.index("place") + 1 :]:
            assert cell.registry.call(name, ctx, cell.request(name, step, 0)).ok
    finally:
        record = cell.end_step(step)
    assert record["human_guides"] == cell.human_guides
    b = cell.built["S06"]
    assert b.truth["placed"]
    dx = b.T_world_true.position[0] - step.T_world_stud_target.position[0]
    assert 0.002 < dx < 0.006  # where its partners' slots are, not the design


def test_the_operator_is_told_what_to_do_by_the_steps_kind(planned):
    from timbertwin.twin.sim.assembly import hand_instructions

    steps = planned.plan.steps
    place = next(s for s in steps if "insert_skill" not in s.services)
    insert = next(s for s in steps if "insert_skill" in s.services)
    assert "guide it by hand over the slots" in hand_instructions(place)
    assert "Realign the receiving stud" in hand_instructions(insert)


def _held(yaw_deg: float = 3.0):
    from timbertwin.spatial import quat_wxyz_from_axis_angle

    T_design = Pose((1.0, 0.5, 0.1), quat_wxyz_from_axis_angle((0, 0, 1), math.radians(yaw_deg)))
    joints = [T_design @ Pose((x, 0.0, 0.0)) for x in (-0.45, 0.1, 0.5)]
    T_true = Pose((0.002, -0.001, 0.0)) @ T_design  # held 2 mm off its design
    return T_design, joints, T_true


def test_the_held_stud_is_seen_at_its_crossings_within_a_looks_position_noise():
    import numpy as np

    from timbertwin.twin.localization import LocalizationConfig
    from timbertwin.twin.sim.place_step import held_stud_look

    T_design, joints, T_true = _held()
    none = LocalizationConfig(noise_position_m=0.0, noise_angle_rad=0.0)
    exact = held_stud_look(T_true, joints, T_design, (none, np.random.default_rng(0)))
    assert exact.isclose(T_true, atol_m=1e-12, atol_rad=1e-12)
    rng = np.random.default_rng(1)
    cfg = LocalizationConfig()
    far = [j.position for j in joints]  # where the stud's crossings are
    err_fit, err_one = [], []
    for _ in range(300):
        M = held_stud_look(T_true, joints, T_design, (cfg, rng))
        M1 = held_stud_look(T_true, joints[:1], T_design, (cfg, rng))  # one look
        for M_, out in ((M, err_fit), (M1, err_one)):
            moved = (M_ @ T_true.inverse()).transform_points(np.array(far))
            out.append(float(np.max(np.linalg.norm((moved - np.array(far))[:, :2], axis=1))))
    # one look carries 0.1° over 0.5 m (0.9 mm); the fit about the crossings' own noise
    assert np.median(err_fit) < 0.6 * np.median(err_one)
    assert np.median(err_fit) < 0.5e-3


def test_an_interlocking_stud_is_aimed_within_its_joints_play_to_meet_a_built_partner(planned):
    """S13 goes into S12 (interlocking) and onto S16 (layered), both built before it: with
    S16 built 2 mm off across S13, the twin turns S13 in its joint's play towards it."""
    import numpy as np

    from timbertwin.twin.localization import LocalizationConfig
    from timbertwin.twin.retarget import (
        AIM_MARGIN_M,
        INTERLOCK_MARGIN_M,
        crossings,
        planar_params,
        slot_offsets,
    )
    from timbertwin.twin.sim.assembly import BuiltStud

    plan = planned.plan
    cell = assembly_cell(plan, targets="as_built", place_physics=True)
    cell.localization = LocalizationConfig(noise_position_m=0.0, noise_angle_rad=0.0)
    step = next(s for s in plan.steps if s.stud == "S13")
    k = step.joints.index(step.primary_joint)
    assert step.mode == "insert_skill" and step.receiving[k] == "S12"
    studs = {s.name: s for s in plan.studs}
    _built_before(cell, step)
    (j22,) = [c for c in crossings(plan) if {c.a, c.b} == {"S13", "S16"}]
    (j16,) = [c for c in crossings(plan) if {c.a, c.b} == {"S13", "S12"}]
    n13 = np.asarray(j22.n_a if j22.a == "S13" else j22.n_b)
    T16 = Pose((2e-3 * n13[0], 2e-3 * n13[1], 0.0)) @ studs["S16"].T_world_stud
    cell.built["S16"] = BuiltStud("S16", 13, "drawn", T16, T16)
    C = cell._structure_joint_aim(step, k, "S12", studs["S12"].T_world_stud)
    assert C is not None
    c = {n: np.asarray(studs[n].T_world_stud.position[:2]) for n in ("S12", "S13", "S16")}
    q13 = planar_params(studs["S13"].T_world_stud, C @ studs["S13"].T_world_stud)
    q16 = planar_params(studs["S16"].T_world_stud, T16)
    z = np.zeros(3)

    def off(cr, q):
        qa, qb = (q, q16 if cr is j22 else z) if cr.a == "S13" else (q16 if cr is j22 else z, q)
        return max(slot_offsets(cr, qa, c[cr.a], qb, c[cr.b]))

    assert off(j22, z) == pytest.approx(2e-3, abs=1e-6)  # aimed at the design: 2 mm
    # turned towards S16, to within the margin there, within half the joint's play of S12
    assert off(j22, q13) <= AIM_MARGIN_M + 2e-5
    assert off(j16, q13) <= INTERLOCK_MARGIN_M + 2e-5
    assert abs(q13[2]) > 1e-4


@pytest.mark.sim
def test_two_robots_work_at_once_on_the_timeline_never_near_each_other(planned):
    """The first place steps of both robots: the dispatcher interleaves them, each
    step meets only the studs in place at its start, and what the two robots swept
    while their steps overlapped stays apart."""
    pytest.importorskip("mujoco")
    from timbertwin.twin.sequencer import RetryPolicy, Sequencer

    plan = planned.plan
    cell = assembly_cell(plan, targets="as_built", place_physics=True)
    seen: dict[int, set[str]] = {}
    begin = cell.begin_step

    def spy(step):
        ctx = begin(step)
        seen[int(step.index)] = set(cell.standing)
        return ctx

    cell.begin_step = spy
    steps = [s for s in plan.steps[:6] if s.mode == "place"]
    assert {s.robot for s in steps} == {"ur10e_a", "ur10e_b"}
    policy = RetryPolicy(collaboration=False, recoverable=frozenset({"insert_skill", "place"}))
    results = Sequencer(cell, policy=policy).run(steps)
    assert all(r.status.value == "done" for r in results), [r.message for r in results]
    ran = [r.index for r in results]
    assert sorted(ran) == [s.index for s in steps]
    tr = cell.two_robots()
    by_index = {s["index"]: s for s in tr["steps"]}
    starts = [by_index[i]["start_s"] for i in ran]
    assert starts == sorted(starts)  # run in the order they start
    assert ran != sorted(ran)  # a step of robot a ran before robot b's earlier steps
    # each step's time is its physics' and the unsimulated rest's, not the model's alone
    assert all(s["duration_s"] > cell.step_sim_s[s["index"]] > 0 for s in tr["steps"])
    for i in ran:
        t0 = by_index[i]["start_s"]
        in_place = {s["stud"] for s in tr["steps"] if s["start_s"] + s["duration_s"] <= t0 + 1e-9}
        assert seen[i] == in_place, (i, seen[i], in_place)
    assert tr["concurrent_pairs"], "no two steps of the robots overlapped"
    for p in tr["concurrent_pairs"]:
        assert p["clearance_m"] is not None and p["clearance_m"] > 0.05, p
    assert tr["two_robots_s"] < tr["sequential_s"]
    assert tr["saved_share"] == pytest.approx(1 - tr["two_robots_s"] / tr["sequential_s"])


@pytest.mark.sim
def test_the_default_plan_grasps_an_interlocking_stud_where_the_skill_holds_it(planned):
    # the planner's reach check is then the insertion's that runs
    for step in (s for s in planned.plan.steps if s.mode == "insert_skill"):
        T_j_i = step.T_world_joints[0].inverse() @ step.T_world_stud_target
        from timbertwin.design.joint import CrossLapJoint

        joint = CrossLapJoint()
        T_Ig_Ip = joint.T_joint_inserted_final.inverse() @ T_j_i
        plan_tcp = T_Ig_Ip @ step.T_stud_tcp
        dp, _ = plan_tcp.distance(joint.T_inserted_tcp)
        assert dp < 1e-6, (step.stud, dp)
        # the same tool axis (the gripper may hold it turned half about that axis)
        z_plan, z_taught = (
            plan_tcp.rotation_matrix[:, 2],
            joint.T_inserted_tcp.rotation_matrix[:, 2],
        )
        assert float(z_plan @ z_taught) > 1.0 - 1e-9, step.stud


def test_the_plans_own_stud_is_inserted_at_the_plans_grasp_with_its_mass():
    """``plan_studs``: the interlocking step's studs are the plan's notched ones, the
    gripper holds the inserted stud where the plan grasps it, the skill runs at the
    taught grasp's point over the crossing. On a plan that grasps it at its centre, so
    that the two differ."""
    pytest.importorskip("mujoco")
    from timbertwin.robot.control_point import ControlPoint
    from timbertwin.twin.sim.joint_cell import INSERTED_STUD
    from timbertwin.twin.sim.place_cell import stud_mass_kg

    plan = plan_default_truss("centre").plan
    cell = assembly_cell(plan, targets="as_built", place_physics=True, plan_studs=True)
    step = next(s for s in plan.steps if s.mode == "insert_skill")
    _built_before(cell, step)
    ctx = cell.begin_step(step)
    try:
        robot = ctx.robot
        assert isinstance(robot, ControlPoint)
        raw = robot.robot
        geoms = cell._placer.geometries()
        held = raw.cell.stud(INSERTED_STUD)
        assert held.mass_kg == pytest.approx(stud_mass_kg(geoms[step.stud].collision_pieces))
        assert held.mass_kg > 1.0  # the plan's 0.9-1.2 m stud, not the taught 0.5 m one
        # the gripper where the plan grasps the stud (profile none: no grasp offset)
        T_j_i = step.T_world_joints[0].inverse() @ step.T_world_stud_target
        T_Ig_Ip = cell.joint.T_joint_inserted_final.inverse() @ T_j_i
        want = T_Ig_Ip @ step.T_stud_tcp
        got = raw.stud_pose(INSERTED_STUD).inverse() @ raw.get_tcp_pose()
        dp, da = got.distance(want)
        assert dp < 2e-3 and da < np.radians(0.5), (dp, da)
        # the skill's point sits over the crossing, as taught
        got_point = raw.stud_pose(INSERTED_STUD).inverse() @ robot.get_tcp_pose()
        dp, _ = got_point.distance(cell.joint.T_inserted_tcp)
        assert dp < 2e-3
        assert np.linalg.norm(want.position - cell.joint.T_inserted_tcp.position) > 0.15
        # screwed while held: let go, it stays where it was held (no pull of the screw)
        from timbertwin.twin.sim.joint_cell import release_and_read_ground_truth

        before = raw.stud_pose(INSERTED_STUD)
        truth = release_and_read_ground_truth(raw, cell._state.built, screwed=True)
        assert truth["screwed"] and truth["pull_move_mm"] == {}
        assert "withdraw_error" not in truth
        dp, da = raw.stud_pose(INSERTED_STUD).distance(before)
        assert dp < 1e-4 and da < np.radians(0.01)
    finally:
        cell.end_step(step)


@pytest.mark.sim
def test_the_hand_does_not_force_a_stud_onto_one_it_is_not_joined_to(planned):
    pytest.importorskip("mujoco")
    from timbertwin.twin.sim.assembly import BuiltStud, SimulatedHuman

    plan = planned.plan
    cell = assembly_cell(plan, targets="nominal", place_physics=True)
    step = next(s for s in plan.steps if s.stud == "S06")
    _built_before(cell, step)
    # a stud S06 is not joined to lies across its seat, 25 mm up: in the way of any aim
    other = next(s for s in plan.studs if s.name not in (*step.receiving, "S06"))
    T = Pose((0.0, 0.0, 0.025)) @ step.T_world_stud_target
    cell.built[other.name] = BuiltStud(other.name, 99, "drawn", T, T)
    ctx = cell.begin_step(step)
    try:
        first = cell.registry.call("place", ctx, cell.request("place", step, 0))
        assert not first.ok
        cell.registry.call("back_out", ctx, cell.request("back_out", step, 0))
        assert SimulatedHuman(cell).assist(ctx, step, first.message) is False
        guide = cell.human_guides[-1]
        assert not guide["seated"]
        assert guide["tries"] == 1  # it met the other stud: not tried again
        assert guide["probes"] == 0  # nor felt around it
        assert "arm contact" in guide["stopped_by"][0]
    finally:
        cell.end_step(step)


def test_the_plans_own_studs_without_place_physics_are_refused(planned):
    from timbertwin.errors import ConfigurationError

    with pytest.raises(ConfigurationError, match="plan_studs needs the place steps in physics"):
        assembly_cell(planned.plan, place_physics=False, plan_studs=True)
