"""Reciprocal stud structure: crossings, section rules, and every refusal."""

from __future__ import annotations

import math

import numpy as np
import pytest

from timbertwin.design.michell import hencky_net, spiral_net
from timbertwin.design.reciprocal import reciprocal_structure
from timbertwin.errors import DesignError

R = math.radians


def test_every_node_of_both_families_becomes_crossings_and_studs_fit_the_gripper() -> None:
    net = spiral_net(0.8, R(60), 2)
    rs = reciprocal_structure(net)
    assert len(rs.studs) == net.n_members
    for s in rs.studs:
        assert 0.25 <= s.length_m <= 1.5
    # every free node joins each stud of one family with each of the other
    for node in net.free_nodes:
        members = [m for m, (a, b) in enumerate(net.members) if node in (a, b)]
        na = sum(net.families[m] == "alpha" for m in members)
        nb = len(members) - na
        assert sum(c.node == node for c in rs.crossings) == na * nb
    for c in rs.crossings:
        a, b = (rs.studs[i] for i in c.studs)
        assert a.family != b.family
        # the crossing point lies on both axes, inside both studs
        for s, t in zip((a, b), c.along_m, strict=True):
            assert np.allclose(s.start_m + t * s.direction, c.point_m, atol=1e-12)
            assert 0 < t < s.length_m
        assert c.angle_rad == pytest.approx(
            math.acos(abs(float(a.direction @ b.direction))), abs=1e-12
        )


def test_hencky_crossings_of_in_and_out_chords_are_exactly_right_angles() -> None:
    """The discrete Hencky net's chords keep φ = 45° + (i - j) δ: the α chord leaving a
    node is perpendicular to the β chord arriving there (these can interlock)."""
    rs = reciprocal_structure(hencky_net(2.2, R(50), 4))
    right = [c for c in rs.crossings if abs(c.angle_rad - math.pi / 2) < 1e-9]
    assert len(right) >= len(rs.crossings) // 3
    others = [c for c in rs.crossings if c not in right]
    assert all(abs(c.angle_rad - math.pi / 2) <= rs.net.delta_rad + 1e-9 for c in others)


def test_studs_that_share_no_joint_keep_clear_and_forces_come_from_the_net() -> None:
    rs = reciprocal_structure(spiral_net(0.8, R(75), 3), tip_force_n=(0.0, -2000.0))
    pairs = {c.studs for c in rs.crossings}
    from timbertwin.design.reciprocal import _rect_overlap

    for i, a in enumerate(rs.studs):
        for j in range(i + 1, len(rs.studs)):
            if (i, j) not in pairs:
                assert not _rect_overlap(a.corners_m(0.0024), rs.studs[j].corners_m(0.0024))
    from timbertwin.design.structure import member_forces

    t = member_forces(rs.net, (0.0, -2000.0))
    assert [s.force_n for s in rs.studs] == pytest.approx(t.tolist())


@pytest.mark.parametrize(
    ("make", "kwargs", "match"),
    [
        (lambda: spiral_net(0.4, R(60), 3), {}, r"stud S00 .* is 0\.\d+ m long; the gripper"),
        (lambda: hencky_net(1.0, R(75), 3), {}, r"stud S\d\d .* is 1\.\d+ m long; the gripper"),
        (
            lambda: spiral_net(0.8, R(75), 3),
            {"min_crossing_angle_rad": R(80)},
            r"joint J\d\d between studs S\d\d and S\d\d crosses at 7\d\.\d°, shallower",
        ),
        (
            lambda: spiral_net(0.8, R(75), 3),
            {"overhang_m": 0.08},
            r"joint J\d\d between studs .* lies 0\.\d+ m from an end of S\d\d; the notch needs",
        ),
        (
            lambda: hencky_net(1.0, R(60), 4),  # cells near the fans are too small
            {"min_joint_spacing_m": 0.0},
            r"studs S\d\d and S\d\d overlap without a joint .* self-intersects",
        ),
        (
            lambda: spiral_net(0.8, R(75), 3),
            {"offset_m": 0.045, "overhang_m": 0.16},
            r"joints J\d\d and J\d\d on stud S\d\d are 0\.\d+ m apart",
        ),
    ],
)
def test_refusals_name_the_stud_or_joint(make, kwargs, match: str) -> None:  # type: ignore[no-untyped-def]
    """With ``resolve=False`` the parameters are taken as given: the first conflict."""
    with pytest.raises(DesignError, match=match):
        reciprocal_structure(make(), resolve=False, **kwargs)
