"""The execution's phases, each on its own; the float fast forms against their references."""

from __future__ import annotations

import math

import numpy as np
import pytest

from timbertwin.errors import ConfigurationError
from timbertwin.spatial import Pose, quat_wxyz_from_axis_angle
from timbertwin.twin.phases import (
    BiasDriftEstimate,
    GravityCompensation,
    HandoverPhase,
    Payload,
    Press,
    PressPhase,
    smoothstep,
)


def _rotations(rng: np.random.Generator, n: int) -> list[np.ndarray]:
    out = []
    for _ in range(n):
        axis = rng.normal(size=3)
        q = quat_wxyz_from_axis_angle(axis / np.linalg.norm(axis), rng.uniform(-np.pi, np.pi))
        out.append(Pose(np.zeros(3), q).rotation_matrix)
    return out


def test_gravity_compensation_equals_payload_artefact() -> None:
    rng = np.random.default_rng(3)
    payload = Payload(2.9, (0.01, -0.02, 0.13))
    R0, *Rs = _rotations(rng, 21)
    comp = GravityCompensation(payload, R0)
    f0 = payload.weight_in_tcp(R0)
    for R in Rs:
        w = rng.normal(size=6)
        np.testing.assert_allclose(
            comp.remove(w, R), w - payload.artefact(R, f0), rtol=0, atol=1e-12
        )
    # at the zeroing orientation nothing is removed
    w = rng.normal(size=6)
    np.testing.assert_allclose(comp.remove(w, R0), w, rtol=0, atol=1e-12)


def test_bias_drift_estimate_removes_a_linear_drift() -> None:
    rate = np.array([0.2, -0.1, 0.05, 0.01, 0.0, -0.02])
    est = BiasDriftEstimate(1.0)
    dt = 0.002
    for k in range(1, 501):  # inside the window (1 s): passed through unchanged
        t = k * dt
        np.testing.assert_array_equal(est.correct(rate * t, t), rate * t)
    t = 3.0
    np.testing.assert_allclose(est.correct(rate * t, t), np.zeros(6), atol=1e-12)
    with pytest.raises(ConfigurationError, match="bias window"):
        BiasDriftEstimate(0.0)


def test_handover_ramps_to_the_parts_weight_and_zero_stiffness() -> None:
    part = Payload(1.2, (0.0, 0.0, 0.1))
    R = np.eye(3)
    phase = HandoverPhase(part, t_start_s=2.0, duration_s=0.5)
    w = np.zeros(6)
    assert phase.apply(w, 2.0, R) is None
    mid = phase.apply(w, 2.15, R)
    assert mid is not None and 0.0 < mid[1] < 1.0
    end = phase.apply(w, 2.5, R)
    assert end is not None
    used, scale, band = end
    np.testing.assert_allclose(used, -part.weight_wrench(R), atol=1e-12)
    assert scale == 0.0 and band == pytest.approx(0.4)
    with pytest.raises(ConfigurationError, match="hand-over"):
        HandoverPhase(part, 0.0, 0.0)


def test_press_pushes_along_the_normal_and_holds_the_neck_axis() -> None:
    R = Pose(np.zeros(3), quat_wxyz_from_axis_angle([1, 1, 0], 0.4)).rotation_matrix
    press = Press.for_joint_frame(R, force_n=30.0, duration_s=1.0, dither_force_n=0.0)
    phase = PressPhase(press, t_start_s=5.0, handover_s=0.3)
    torque_about_neck = np.concatenate([np.zeros(3), 2.0 * np.asarray(press.axis_world)])
    assert phase.apply(torque_about_neck, 5.0, R) is None
    out = phase.apply(torque_about_neck, 5.9, R)  # ramped in fully (ramp_share 0.5)
    assert out is not None
    used, scale, _ = out
    np.testing.assert_allclose(used[:3], -30.0 * np.asarray(press.normal_world), atol=1e-9)
    np.testing.assert_allclose(used[3:], 0.0, atol=1e-12)  # the neck torque is ignored
    assert scale == 0.0
    # after the hand-over the press has ramped down to the release force
    late = phase.apply(np.zeros(6), 6.0 + 0.3, R)
    assert late is not None
    assert np.linalg.norm(late[0][:3]) == pytest.approx(press.release_force_n)


def test_press_dither_is_across_the_neck_axis_and_the_normal_and_decays() -> None:
    press = Press.for_joint_frame(np.eye(3), force_n=30.0, duration_s=1.0, dither_force_n=45.0)
    phase = PressPhase(press, t_start_s=0.0, handover_s=0.0)
    sideways = []
    for t in np.arange(0.01, 1.0, 0.01):
        out = phase.apply(np.zeros(6), float(t), np.eye(3))
        assert out is not None
        f = -out[0][:3]
        assert f[0] == pytest.approx(0.0, abs=1e-12)  # nothing along the neck axis (x)
        sideways.append(abs(f[1]))
    assert max(sideways) > 10.0
    assert max(sideways[-10:]) < 0.2 * max(sideways)


def test_smoothstep_ends() -> None:
    assert smoothstep(0.0) == 0.0 and smoothstep(1.0) == 1.0
    assert smoothstep(0.5) == pytest.approx(0.5)
    assert math.isclose(smoothstep(0.25) + smoothstep(0.75), 1.0)
