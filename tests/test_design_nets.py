"""Michell nets against their analytic properties; forces; volume vs the ground-structure LP."""

from __future__ import annotations

import math

import numpy as np
import pytest

from timbertwin.design.ground_structure import ground_structure_for_net, ground_structure_lp
from timbertwin.design.michell import MichellNet, fan_angle_for_span, hencky_net, spiral_net
from timbertwin.design.structure import (
    equilibrium_residual_n,
    layout_volume_m3,
    member_forces,
    stress_check,
)
from timbertwin.errors import DesignError

GAMMA = math.radians(60)


def _angle(u: np.ndarray, v: np.ndarray) -> float:
    return math.acos(float(np.clip(u @ v / np.linalg.norm(u) / np.linalg.norm(v), -1, 1)))


def _chord(net: MichellNet, a: str, b: str) -> np.ndarray:
    return np.asarray(net.nodes_m[net.index_of(b)] - net.nodes_m[net.index_of(a)])


@pytest.mark.parametrize("n", [2, 3, 5])
def test_spiral_nodes_lie_at_their_radii_and_angles(n: int) -> None:
    r0 = 0.4
    net = spiral_net(r0, GAMMA, n)
    d = GAMMA / (2 * n)
    assert net.delta_rad == pytest.approx(d)
    for k, label in enumerate(net.labels):
        i, j = map(int, label.split(","))
        x, y = net.nodes_m[k]
        assert math.hypot(x, y) == pytest.approx(r0 * math.exp((i + j) * d), rel=1e-12)
        assert math.atan2(y, x) == pytest.approx((i - j) * d, abs=1e-12)
    assert net.nodes_m[net.load_node] == pytest.approx([r0 * math.exp(GAMMA), 0.0])
    on_circle = np.linalg.norm(net.nodes_m[net.supports], axis=1)
    assert on_circle == pytest.approx(np.full(2 * n + 1, r0))


def test_spiral_families_are_at_45_degrees_to_the_radius_and_cross_at_90() -> None:
    """The chords approach the spirals: errors shrink like δ² as the net is refined."""
    errors = []
    for n in (2, 4, 8):
        net = spiral_net(0.4, GAMMA, n)
        worst = 0.0
        for k, label in enumerate(net.labels):
            i, j = map(int, label.split(","))
            names = [f"{i - 1},{j}", f"{i + 1},{j}", f"{i},{j - 1}", f"{i},{j + 1}"]
            if not all(s in net.labels for s in names):
                continue
            a = _chord(net, names[0], names[1])  # α tangent by central difference
            b = _chord(net, names[2], names[3])  # β tangent
            radius = net.nodes_m[k]
            worst = max(worst, abs(_angle(a, b) - math.pi / 2))
            worst = max(worst, abs(_angle(a, radius) - math.pi / 4))
            worst = max(worst, abs(_angle(b, radius) - math.pi / 4))
        errors.append(worst)
    assert errors[0] < math.radians(3.0)
    assert errors[1] < errors[0] / 3 and errors[2] < errors[1] / 3


@pytest.mark.parametrize("n", [1, 3, 6])
def test_hencky_base_arcs_are_circles_meeting_at_90_degrees(n: int) -> None:
    net = hencky_net(1.0, GAMMA, n)
    A, B = net.nodes_m[net.index_of("A")], net.nodes_m[net.index_of("B")]
    C = net.nodes_m[net.index_of("0,0")]
    assert np.allclose(C, [0.5, 0.0], atol=1e-12)
    for i in range(n + 1):
        assert np.linalg.norm(net.nodes_m[net.index_of(f"{i},0")] - A) == pytest.approx(
            math.sqrt(0.5), rel=1e-12
        )
        assert np.linalg.norm(net.nodes_m[net.index_of(f"0,{i}")] - B) == pytest.approx(
            math.sqrt(0.5), rel=1e-12
        )
    # the arcs' tangents at C are perpendicular to the radii AC and BC, which are orthogonal
    assert _angle(C - A, C - B) == pytest.approx(math.pi / 2, abs=1e-12)
    # the net is symmetric about the span axis
    for i in range(n + 1):
        for j in range(n + 1):
            p = net.nodes_m[net.index_of(f"{i},{j}")]
            q = net.nodes_m[net.index_of(f"{j},{i}")]
            assert p == pytest.approx([q[0], -q[1]], abs=1e-12)


def test_hencky_net_lines_cross_at_90_degrees_and_rays_are_normal_to_the_arcs() -> None:
    n = 5
    net = hencky_net(1.0, GAMMA, n)
    A = net.nodes_m[net.index_of("A")]
    for i in range(1, n):
        for j in range(1, n):
            a = _chord(net, f"{i - 1},{j}", f"{i},{j}") / net.member_lengths().mean()
            a2 = _chord(net, f"{i},{j}", f"{i + 1},{j}")
            b = _chord(net, f"{i},{j - 1}", f"{i},{j}")
            b2 = _chord(net, f"{i},{j}", f"{i},{j + 1}")
            bis_a = a / np.linalg.norm(a) + a2 / np.linalg.norm(a2)
            bis_b = b / np.linalg.norm(b) + b2 / np.linalg.norm(b2)
            assert _angle(bis_a, bis_b) == pytest.approx(math.pi / 2, abs=1e-9)
        ray = net.nodes_m[net.index_of(f"{i},0")] - A
        arc = _chord(net, f"{i - 1},0", f"{i + 1},0")
        assert _angle(ray, arc) == pytest.approx(math.pi / 2, abs=1e-9)


@pytest.mark.parametrize(
    "make", [lambda n: spiral_net(0.4, GAMMA, n), lambda n: hencky_net(1, GAMMA, n)]
)
@pytest.mark.parametrize("n", [1, 2, 4, 7])
def test_nets_are_statically_determinate_and_in_equilibrium(make, n: int) -> None:  # type: ignore[no-untyped-def]
    net = make(n)
    assert net.n_members == 2 * net.free_nodes.size
    load = np.array([150.0, -1000.0])
    t = member_forces(net, load)
    assert equilibrium_residual_n(net, t, load) < 1e-8
    # the reactions balance the load: the members at the supports carry it
    reaction = np.zeros(2)
    unit = net.member_vectors() / net.member_lengths()[:, None]
    for m, (a, b) in enumerate(net.members):
        if a in net.supports:
            reaction -= t[m] * unit[m]
        if b in net.supports:
            reaction += t[m] * unit[m]
    assert reaction == pytest.approx(-load, abs=1e-8)


def test_volume_converges_with_subdivision_and_stays_below_the_ground_structure() -> None:
    for kind in ("spiral", "hencky"):
        vols = []
        for n in (2, 4, 8, 16):
            if kind == "spiral":
                net = spiral_net(0.4, GAMMA, n)
            else:  # fixed span: the discrete span moves a little with n
                net = hencky_net(1.0, fan_angle_for_span("hencky", 2.7, 1.0, n), n)
                assert net.span_m == pytest.approx(2.7, rel=1e-9)
            vols.append(layout_volume_m3(net.member_lengths(), member_forces(net), 1.0))
        steps = np.abs(np.diff(vols))
        assert np.all(np.diff(vols) < 0)  # refined nets use less material
        assert steps[1] < steps[0] / 2.5 and steps[2] < steps[1] / 2.5
        lp = ground_structure_for_net(net, nx=12, ny=9)
        assert vols[-1] < lp.volume_m3
        assert vols[-1] > 0.95 * lp.volume_m3  # the same problem: close to the LP


def test_ground_structure_lp_reproduces_a_two_bar_truss() -> None:
    """Two bars at ±45° to a load P: |t| = P/√2, V = 2 (P/√2) √2 L / σ = 2 P L / σ."""
    nodes = np.array([[0.0, 1.0], [0.0, -1.0], [1.0, 0.0]])
    loads = np.zeros((3, 2))
    loads[2] = [0.0, -10.0]
    res = ground_structure_lp(nodes, [0, 1], loads, stress_pa=2.0)
    assert res.volume_m3 == pytest.approx(2 * 10 * 1.0 / 2.0, rel=1e-9)


def test_stress_check_lists_failing_members() -> None:
    net = hencky_net(1.0, GAMMA, 3)
    t = member_forces(net, (0.0, -1000.0))
    ok = stress_check(t, net.member_lengths())
    assert ok.failing.size == 0 and 0 < ok.max_ratio < 1
    bad = stress_check(t * 50, net.member_lengths(), strength="C16")
    assert bad.failing.size > 0 and np.all(bad.ratio[bad.failing] > 1)
    # tension ratio is σ / f_t,d with f_t,d = 0.8 * 14.5 MPa / 1.3 on half the section
    m = int(np.argmax(t))
    assert ok.ratio[m] == pytest.approx(t[m] / 0.0018 / (0.8 * 14.5e6 / 1.3))
    with pytest.raises(DesignError, match="unknown strength class 'C99'"):
        stress_check(t, net.member_lengths(), strength="C99")


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: spiral_net(0.4, GAMMA, 0), "n_subdivisions"),
        (lambda: spiral_net(-1.0, GAMMA, 2), "support radius"),
        (lambda: hencky_net(1.0, math.radians(120), 2), "fan angle"),
        (lambda: fan_angle_for_span("hencky", 50.0, 1.0, 3), "out of reach"),
    ],
)
def test_bad_net_parameters_are_refused(call, match: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(DesignError, match=match):
        call()
