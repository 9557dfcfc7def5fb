"""Properties of every valid design over the documented parameter space (hypothesis),
the layout's own conflict resolution, and the cell as an input file."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from timbertwin.design.cell import cell_from_json, paper_cell
from timbertwin.design.layout import rect_overlap
from timbertwin.design.michell import MichellNet, hencky_net, spiral_net
from timbertwin.design.planner import PlannedDesign, plan_design
from timbertwin.design.ranges import RANGES
from timbertwin.design.reciprocal import reciprocal_structure
from timbertwin.design.structure import equilibrium_residual_n
from timbertwin.errors import DesignError

TIP = (0.0, -1000.0)


@st.composite
def designs(draw: st.DrawFn) -> tuple[MichellNet, float, float]:
    """A net, an offset and an overhang [m] from the documented ranges."""
    layout = draw(st.sampled_from(sorted(RANGES)))
    n = draw(st.sampled_from(sorted(RANGES[layout])))
    rg = RANGES[layout][n]
    size = draw(st.floats(rg["size"].lo, rg["size"].hi))
    fan = math.radians(draw(st.floats(rg["fan_angle_deg"].lo, rg["fan_angle_deg"].hi)))
    offset = draw(st.floats(rg["offset_mm"].lo, rg["offset_mm"].hi)) / 1000.0
    overhang = draw(st.floats(rg["overhang_mm"].lo, rg["overhang_mm"].hi)) / 1000.0
    net = hencky_net(size, fan, n) if layout == "hencky" else spiral_net(size, fan, n)
    return net, offset, overhang


def _planned(net: MichellNet, offset: float, overhang: float) -> PlannedDesign:
    try:
        rs = reciprocal_structure(net, tip_force_n=TIP, offset_m=offset, overhang_m=overhang)
        return plan_design(rs)
    except DesignError:
        assume(False)  # refused designs say why (tested elsewhere); properties are of valid ones
        raise


@pytest.mark.slow
@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(designs())
def test_a_valid_design_has_a_joint_at_every_crossing_and_no_overlap(
    d: tuple[MichellNet, float, float],
) -> None:
    pd = _planned(*d)
    rs = pd.structure
    assert len(pd.placements) == len(rs.crossings)
    for c, jp in zip(rs.crossings, pd.placements, strict=True):
        assert {jp.receiving, jp.inserted} == set(c.studs)
        for s, t in zip(c.studs, c.along_m, strict=True):  # the notch fits inside the stud
            need = 0.5 * rs.width_m / math.sin(c.angle_rad) + 0.025
            assert need - 1e-9 <= t <= rs.studs[s].length_m - need + 1e-9
    pairs = {c.studs for c in rs.crossings}
    for i, a in enumerate(rs.studs):
        assert 0.25 - 1e-9 <= a.length_m <= 1.5 + 1e-9
        for j in range(i + 1, len(rs.studs)):
            if (i, j) not in pairs:
                assert not rect_overlap(a.corners_m(0.0024), rs.studs[j].corners_m(0.0024))


@pytest.mark.slow
@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(designs())
def test_a_valid_plan_respects_its_precedence_and_every_node_is_in_equilibrium(
    d: tuple[MichellNet, float, float],
) -> None:
    pd = _planned(*d)
    plan = pd.plan
    pos = {name: k for k, name in enumerate(plan.order)}
    assert sorted(pos) == sorted(s.name for s in pd.structure.studs)
    for a, b in plan.precedence:
        assert pos[a] < pos[b]
    for j in plan.joints:  # every stud goes into studs already in place
        assert pos[j.receiving] < pos[j.inserted]
    forces = np.array([s.force_n for s in pd.structure.studs])
    assert equilibrium_residual_n(pd.structure.net, forces, TIP) < 1e-6 * 1000.0


@pytest.mark.parametrize(
    "net",
    [
        hencky_net(1.8, math.radians(30), 2),  # issue 11: refused before (S00/S01 overlap)
        hencky_net(1.6, math.radians(25), 1),
        spiral_net(0.7, math.radians(50), 2),
    ],
)
def test_the_layout_settles_conflicts_the_strict_layout_refuses(net: MichellNet) -> None:
    with pytest.raises(DesignError):
        reciprocal_structure(net, offset_m=0.065, resolve=False)
    rs = reciprocal_structure(net, offset_m=0.065)
    assert rs.adjustments  # it says what it changed
    pairs = {c.studs for c in rs.crossings}
    for i, a in enumerate(rs.studs):
        for j in range(i + 1, len(rs.studs)):
            if (i, j) not in pairs:
                assert not rect_overlap(a.corners_m(0.0024), rs.studs[j].corners_m(0.0024))


def test_a_layout_without_conflicts_is_left_as_requested() -> None:
    net = hencky_net(1.8, math.radians(35), 2)
    a = reciprocal_structure(net, offset_m=0.065, resolve=False)
    b = reciprocal_structure(net, offset_m=0.065)
    assert b.adjustments == ()
    for sa, sb in zip(a.studs, b.studs, strict=True):
        assert np.array_equal(sa.start_m, sb.start_m) and np.array_equal(sa.end_m, sb.end_m)


def test_a_cell_file_round_trips_and_bad_files_name_the_key() -> None:
    cell = paper_cell()
    d = cell.to_dict() | {"tool_offset_m": 0.25}
    back = cell_from_json(json.dumps(d))
    assert back.to_dict() == cell.to_dict() and back.extras["tool_offset_m"] == 0.25
    for bad, match in [
        ("[]", "one JSON object"),
        ("{", "not JSON"),
        ('{"robots": []}', "non-empty list"),
        ('{"robots": [{"name": "a"}]}', r"robots\[0\] lacks \['T_world_base', 'T_world_feed'\]"),
        (json.dumps(cell.to_dict() | {"tables_m": [[1, 0, 0, 1]]}), r"tables_m\[0\]"),
        (json.dumps(cell.to_dict() | {"tool_offset_m": 3}), "tool_offset_m must be in"),
        (json.dumps(cell.to_dict() | {"robot": 1}), r"unknown keys \['robot'\]"),
    ]:
        with pytest.raises(DesignError, match=match):
            cell_from_json(bad)
