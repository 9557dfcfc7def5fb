"""The press before the hand-over (``execute_skill(press=...)``, :class:`Press`)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from support.fake_robot import FakeRobot
from timbertwin.dmp import CartesianDMP
from timbertwin.errors import ConfigurationError
from timbertwin.spatial import FloatArray, Pose, quat_error
from timbertwin.twin.execution import AdaptationConfig, Payload, Press, execute_skill


def _hold_skill() -> CartesianDMP:
    t = np.linspace(0.0, 1.0, 201)
    pos = np.zeros((t.size, 3))
    pos[:, 2] = 1e-4 * t
    quat = np.tile([0.0, 1.0, 0.0, 0.0], (t.size, 1))  # tool pointing down
    return CartesianDMP.fit(t, pos, quat, n_basis=20)


def _floor(z0: float, k: float, extra: FloatArray | None = None):  # type: ignore[no-untyped-def]
    """A support below the tool: pushes up with k (z0 - z) when the TCP is below z0."""
    add = np.zeros(6) if extra is None else extra

    def contact(T: Pose, v: FloatArray) -> FloatArray:
        w = add.copy()
        w[2] += k * max(0.0, z0 - float(T.position[2])) - 200.0 * float(v[2]) * (T.position[2] < z0)
        return w

    return contact


PRESS = Press((0.0, 0.0, 1.0), (1.0, 0.0, 0.0), force_n=30.0, duration_s=0.6, release_force_n=10.0)


def _run(contact, press: Press | None, handover_s: float = 0.4):  # type: ignore[no-untyped-def]
    skill = _hold_skill()
    with FakeRobot(skill.start, contact=contact, cutoff_hz=240.0) as robot:
        res = execute_skill(
            robot,
            skill,
            AdaptationConfig().make_coupling(skill),
            settle_s=0.2,
            press=press,
            handover=Payload(0.9),
            handover_s=handover_s,
        )
    return skill, res


def test_press_pushes_with_its_force_then_releases_lightly() -> None:
    skill, res = _run(_floor(-0.5e-3, 2e4), PRESS)
    t_press = skill.tau + 0.2
    assert res.press_start_s == pytest.approx(t_press)
    assert res.t[-1] == pytest.approx(t_press + 0.6 + 0.4, abs=0.003)
    fz = res.wrench_ext[:, 2]
    held = (res.t > t_press + 0.45) & (res.t <= t_press + 0.6)
    # the tool yields until the support's reaction equals the desired press force
    assert np.median(fz[held]) == pytest.approx(30.0, abs=1.5)
    assert fz[-1] == pytest.approx(10.0, abs=1.5)
    # the skill's own wrench excludes the press: nothing touched before it
    assert np.max(np.abs(res.skill_wrench_ext)) < 0.1
    assert res.skill_wrench_ext.shape[0] == int(np.sum(res.t <= t_press))


def test_press_has_no_translational_stiffness() -> None:
    """A sideways push (3 N, above the dead band) moves the pressed tool freely."""
    side = np.array([3.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    _, stiff = _run(_floor(-0.5e-3, 2e4, side), None, handover_s=0.0)
    _, free = _run(_floor(-0.5e-3, 2e4, side), PRESS)
    k = AdaptationConfig().stiffness_n_m
    # without the press the tool stays within (F - band) / K of its goal ...
    assert stiff.commanded_position[-1, 0] < 1.2 * (3.0 - 2.0) / k
    # ... with it the tool keeps yielding
    assert free.commanded_position[-1, 0] > 3.0 * (3.0 - 2.0) / k


def test_press_holds_the_orientation_about_the_neck_axis() -> None:
    """A torque about the neck axis (x) is not yielded to while pressing; about z it is."""
    torque = np.array([0.0, 0.0, 0.0, 0.6, 0.0, 0.6])
    skill, res = _run(_floor(-0.5e-3, 2e4, torque), PRESS)
    _, ref = _run(_floor(-0.5e-3, 2e4, torque), None)
    rot = quat_error(res.commanded_quat_wxyz[-1], skill.goal.quat_wxyz)
    rot_ref = quat_error(ref.commanded_quat_wxyz[-1], skill.goal.quat_wxyz)
    expect = (0.6 - AdaptationConfig().dead_band_torque_nm) / AdaptationConfig().stiffness_nm_rad
    assert rot_ref[0] == pytest.approx(expect, rel=0.1)
    # the deviation held before the press decays with the rotational admittance (D_r / K_r
    # = 0.67 s) instead of being kept
    assert abs(rot[0]) < 0.35 * expect
    assert rot[2] == pytest.approx(expect, rel=0.1)


def test_the_dither_swings_the_tool_sideways_and_dies_out() -> None:
    """Across the neck axis and the normal (y here), decaying to nothing at the press's end."""
    from dataclasses import replace

    floor = _floor(-0.5e-3, 2e4)
    skill, res = _run(floor, replace(PRESS, dither_force_n=45.0, dither_hz=2.0))
    _, calm = _run(floor, replace(PRESS, dither_force_n=0.0))
    t_press = skill.tau + 0.2
    y = res.commanded_position[:, 1]
    during = (res.t > t_press) & (res.t <= t_press + 0.6)
    assert np.ptp(y[during]) > 1e-3  # it moves the tool, millimetres
    assert np.ptp(calm.commanded_position[during, 1]) < 1e-5
    # z is not dithered: the press along it stays within 0.1 mm of the press without it
    # (against millimetres sideways)
    np.testing.assert_allclose(
        res.commanded_position[:, 2], calm.commanded_position[:, 2], atol=1e-4
    )
    # the desired sideways force decays to zero: the last 10 % of the press moves far less
    late = (res.t > t_press + 0.54) & (res.t <= t_press + 0.6)
    assert np.ptp(np.diff(y[late])) < 0.2 * np.ptp(np.diff(y[during]))


def test_no_press_in_position_control() -> None:
    skill = _hold_skill()
    with FakeRobot(skill.start) as robot:
        res = execute_skill(robot, skill, None, settle_s=0.2, press=PRESS, handover_s=0.4)
    assert math.isinf(res.press_start_s)
    assert res.t[-1] == pytest.approx(skill.tau + 0.2, abs=0.003)


def test_for_joint_frame_normalises_and_uses_z_and_x() -> None:
    c, s = math.cos(0.3), math.sin(0.3)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    p = Press.for_joint_frame(R, force_n=20.0)
    np.testing.assert_allclose(p.normal_world, [0.0, 0.0, 1.0])
    np.testing.assert_allclose(p.axis_world, [c, s, 0.0])
    q = Press((0.0, 0.0, 2.0), (3.0, 0.0, 0.0))
    assert q.normal_world == (0.0, 0.0, 1.0) and q.axis_world == (1.0, 0.0, 0.0)


@pytest.mark.parametrize(
    "kw",
    [
        {"normal_world": (0.0, 0.0, 0.0)},
        {"axis_world": (1.0, float("nan"), 0.0)},
        {"force_n": 0.0},
        {"duration_s": -1.0},
        {"ramp_share": 1.5},
        {"release_force_n": -1.0},
        {"dither_force_n": -1.0},
        {"dither_hz": 0.0},
    ],
)
def test_press_validation(kw: dict[str, object]) -> None:
    args: dict[str, object] = {"normal_world": (0.0, 0.0, 1.0), "axis_world": (1.0, 0.0, 0.0)}
    args.update(kw)
    with pytest.raises(ConfigurationError, match="Press"):
        Press(**args)  # type: ignore[arg-type]
