"""Re-targeting the studs not yet built to the structure as built (issue 12)."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from timbertwin.spatial import Pose, quat_wxyz_from_axis_angle
from timbertwin.twin.retarget import (
    AIM_MARGIN_M,
    INTERLOCK_MARGIN_M,
    crossings,
    layered_crossings,
    planar_params,
    retarget_structure,
    slot_offsets,
)

W = 0.06  # stud width [m]


def _stud(name: str, x: float, y: float, yaw_deg: float) -> SimpleNamespace:
    q = quat_wxyz_from_axis_angle((0.0, 0.0, 1.0), math.radians(yaw_deg))
    return SimpleNamespace(name=name, T_world_stud=Pose((x, y, 0.1), q), width_m=W)


def _joint(name: str, kind: str, inserted: str, receiving: str, x: float, y: float):
    return SimpleNamespace(
        name=name,
        kind=kind,
        inserted=inserted,
        receiving=receiving,
        T_world_joint=Pose((x, y, 0.1)),
    )


def _plan(studs, joints) -> SimpleNamespace:
    return SimpleNamespace(studs=studs, joints=joints)


def _shift(T: Pose, dx: float = 0.0, dy: float = 0.0, yaw: float = 0.0) -> Pose:
    c = np.asarray(T.position, float)
    R = Pose((0.0, 0.0, 0.0), quat_wxyz_from_axis_angle((0.0, 0.0, 1.0), yaw))
    return Pose((c[0] + dx, c[1] + dy, c[2])) @ R @ Pose(-c) @ T


# A along world x through (0, 0); B along world y, crossing A at (0, 0) and C at (0, 0.5)
A, C = _stud("A", 0.0, 0.0, 0.0), _stud("C", 0.0, 0.5, 0.0)
B = _stud("B", 0.0, 0.25, 90.0)
CROSS = _plan(
    [A, B, C], [_joint("AB", "layered", "B", "A", 0, 0), _joint("CB", "layered", "B", "C", 0, 0.5)]
)


def test_a_structure_built_as_drawn_leaves_the_rest_at_its_design():
    r = retarget_structure(CROSS, {"A": A.T_world_stud, "C": C.T_world_stud})
    assert r.excess_m == 0.0
    assert r.corrections["B"].isclose(Pose(), atol_m=1e-12, atol_rad=1e-12)
    assert r.worst["B"] == pytest.approx(0.0, abs=1e-12)


def test_the_crossings_of_a_layered_pair_are_its_slot_conditions():
    ab, _ = layered_crossings(CROSS)
    assert (ab.a, ab.b, ab.p) == ("B", "A", (0.0, 0.0))
    # B's normal is across world y's axis: (-1, 0); A's is world y
    assert np.allclose(ab.n_a, (-1.0, 0.0)) and np.allclose(ab.n_b, (0.0, 1.0))
    z = np.zeros(3)
    c0 = np.zeros(2)
    # A 3 mm across itself: the offset across A is 3 mm, across B none
    off = slot_offsets(ab, z, c0, np.array([0.0, 0.003, 0.0]), c0)
    assert off == pytest.approx((0.0, 0.003))
    # a turn of one against the other takes half the other's width times the turn
    off = slot_offsets(ab, z, c0, np.array([0.0, 0.0, 0.01]), c0)
    assert off == pytest.approx((0.5 * W * 0.01, 0.5 * W * 0.01))


def test_a_partner_built_beyond_the_margin_moves_the_stud_no_more_than_needed():
    # A and C both 3 mm along +y (across themselves): B must follow by 2 of the 3 mm
    m = {"A": _shift(A.T_world_stud, dy=0.003), "C": _shift(C.T_world_stud, dy=0.003)}
    r = retarget_structure(CROSS, m)
    assert r.excess_m == 0.0
    tx, ty, yaw = r.params["B"]
    assert ty == pytest.approx(0.003 - AIM_MARGIN_M, abs=2e-6)
    assert abs(tx) < 1e-6 and abs(yaw) < 1e-6
    assert r.worst["B"] == pytest.approx(AIM_MARGIN_M, abs=2e-6)


def test_partners_that_disagree_get_the_least_largest_excess():
    # A 3 mm up, C 3 mm down: B, along y, cannot be in both slots; the best is to stay
    m = {"A": _shift(A.T_world_stud, dy=0.003), "C": _shift(C.T_world_stud, dy=-0.003)}
    r = retarget_structure(CROSS, m)
    assert r.excess_m == pytest.approx(0.003 - AIM_MARGIN_M, abs=1e-5)
    assert abs(r.params["B"][1]) < 1e-5


def test_a_turned_partner_is_followed_by_a_turn_about_the_design_centre():
    # B built turned by 0.4° about its centre: A and C (not built) follow at their
    # crossings, 0.25 m from B's centre, each by what the margin does not take
    plan = _plan([A, B, C], CROSS.joints)
    yaw = math.radians(0.4)
    r = retarget_structure(plan, {"B": _shift(B.T_world_stud, yaw=yaw)})
    assert r.excess_m == 0.0
    # the crossing at (0, 0) moved by 0.25 m * 0.4° = 1.75 mm along +x; at (0, 0.5) -x;
    # A and C run along x, so the offset is across B (x): each stays within the margin
    for name, cr in (("A", CROSS.joints[0]), ("C", CROSS.joints[1])):
        q = r.params[name]
        c = np.asarray(
            plan.studs[[s.name for s in plan.studs].index(name)].T_world_stud.position[:2]
        )
        (crossing,) = [x for x in layered_crossings(plan) if x.joint == cr.name]
        qb = planar_params(B.T_world_stud, _shift(B.T_world_stud, yaw=yaw))
        off = slot_offsets(crossing, qb, np.asarray(B.T_world_stud.position[:2]), q, c)
        assert max(off) <= AIM_MARGIN_M + 2e-5  # the linear model's error
    assert r.params["A"][0] > 0.0 > r.params["C"][0]


def test_an_interlocking_stud_stays_within_its_joints_play_of_its_receiving_stud():
    # D is inserted into B (interlocking) and crosses built E (layered) elsewhere
    D = _stud("D", 0.2, 0.25, 0.0)
    E = _stud("E", 0.35, 0.25, 90.0)
    bd = _joint("BD", "interlocking", "D", "B", 0.0, 0.25)
    plan = _plan([B, D, E], [bd, _joint("ED", "layered", "D", "E", 0.35, 0.25)])
    m = {"E": _shift(E.T_world_stud, dx=0.0025)}  # along D: D must follow, and B with it
    r = retarget_structure(plan, m)
    assert r.excess_m == 0.0
    assert r.params["D"][0] == pytest.approx(0.0025 - AIM_MARGIN_M, abs=2e-6)
    # D lies between B's shoulders (along B's normal, world x) within half the play
    assert r.params["D"][0] - r.params["B"][0] == pytest.approx(INTERLOCK_MARGIN_M, abs=2e-6)


def test_an_interlocking_stud_turns_in_its_joints_play_to_meet_a_later_crossing():
    # B built as drawn; D, inserted into B at its end, must meet E 0.35 m further on,
    # built 2.5 mm along itself (across D): only a turn of D in the joint can do it
    D = _stud("D", 0.2, 0.25, 0.0)
    E = _stud("E", 0.35, 0.25, 90.0)
    bd = _joint("BD", "interlocking", "D", "B", 0.0, 0.25)
    ed = _joint("ED", "layered", "D", "E", 0.35, 0.25)
    plan = _plan([B, D, E], [bd, ed])
    m = {"B": B.T_world_stud, "E": _shift(E.T_world_stud, dy=0.0025)}
    r = retarget_structure(plan, m)
    assert r.excess_m == 0.0
    q = r.params["D"]
    assert q[2] > 0.0  # turned towards E
    # the joint within half its play, the crossing with E within the margin
    (jbd,) = [c for c in crossings(plan) if c.joint == "BD"]
    (jed,) = [c for c in crossings(plan) if c.joint == "ED"]
    cD, cB, cE = (np.asarray(x.T_world_stud.position[:2]) for x in (D, B, E))
    qB = np.zeros(3)
    qE = planar_params(E.T_world_stud, m["E"])
    assert max(slot_offsets(jbd, q, cD, qB, cB)) <= INTERLOCK_MARGIN_M + 2e-5
    assert max(slot_offsets(jed, q, cD, qE, cE)) <= AIM_MARGIN_M + 2e-5
    # without the joint's play (a margin of nothing) it could not
    r0 = retarget_structure(plan, m, interlock_margin_m=1e-9)
    assert r0.excess_m > 0.0


def test_a_look_at_the_crossing_overrides_the_partner_as_localized():
    # A localized at its design, but seen 3 mm across itself at its crossing with B
    plan = _plan([A, B], CROSS.joints[:1])
    seen = {"AB": ("A", _shift(A.T_world_stud, dy=0.003))}
    r = retarget_structure(plan, {"A": A.T_world_stud}, seen_at=seen)
    assert r.params["B"][1] == pytest.approx(0.003 - AIM_MARGIN_M, abs=2e-6)
    r0 = retarget_structure(plan, {"A": A.T_world_stud})
    assert r0.params["B"][1] == pytest.approx(0.0, abs=1e-12)


def test_bad_margins_are_refused():
    with pytest.raises(ValueError, match="positive"):
        retarget_structure(CROSS, {}, margin_m=0.0)


def test_the_default_truss_built_as_drawn_needs_no_correction():
    from support.truss_cell import plan_default_truss

    plan = plan_default_truss().plan
    half = {s.stud: s.T_world_stud_target for s in plan.steps[: len(plan.steps) // 2]}
    r = retarget_structure(plan, half)
    assert r.excess_m == 0.0 and set(r.corrections) == {s.name for s in plan.studs} - set(half)
    for C_ in r.corrections.values():
        assert C_.isclose(Pose(), atol_m=1e-9, atol_rad=1e-9)


def test_the_stud_placed_now_is_centred_in_its_slots_as_far_as_the_rest_allows():
    # A built 0.5 mm across itself, within the margin: B alone stays at its design, but
    # placed now it is centred on A (the placement's noise then has the whole play)
    plan = _plan([A, B], CROSS.joints[:1])
    m = {"A": _shift(A.T_world_stud, dy=0.0005)}
    assert retarget_structure(plan, m).params["B"][1] == pytest.approx(0.0, abs=1e-12)
    r = retarget_structure(plan, m, now="B")
    assert r.params["B"][1] == pytest.approx(0.0005, abs=2e-6)
    assert r.worst["B"] == pytest.approx(0.0, abs=2e-6)
    # with C built 0.8 mm the other way, B can only be centred between the two
    m["C"] = _shift(C.T_world_stud, dy=-0.0008)
    r = retarget_structure(CROSS, m, now="B")
    assert r.params["B"][1] == pytest.approx(-0.00015, abs=2e-6)
    assert r.worst["B"] == pytest.approx(0.00065, abs=2e-6)
