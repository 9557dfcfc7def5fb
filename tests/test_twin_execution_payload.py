"""Payload gravity compensation and the hand-over's wrench: analytic checks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from timbertwin.errors import ConfigurationError
from timbertwin.spatial import matrix_from_quat_wxyz, quat_wxyz_from_axis_angle, random_quat_wxyz
from timbertwin.twin.execution import Payload
from timbertwin.twin.phases import GRAVITY_M_S2


def _zeroed_reading(load: Payload, R: np.ndarray, R0: np.ndarray) -> np.ndarray:
    """What a sensor zeroed at R0 reports at R, as wrench_ext at the TCP (world frame).

    The gravity wrench on the load about the TCP, in the TCP frame, is
    ``G(R) = [R^T m g, c x R^T m g]``; the zeroed reading is ``R (G(R) - G(R0))``.
    """
    g = np.array([0.0, 0.0, -load.mass_kg * GRAVITY_M_S2])
    c = np.asarray(load.com_tcp_m)

    def G(Rx: np.ndarray) -> np.ndarray:
        f = Rx.T @ g
        return np.concatenate([f, np.cross(c, f)])

    d = G(R) - G(R0)
    return np.concatenate([R @ d[:3], R @ d[3:]])


def test_artefact_is_the_weight_change_seen_by_a_zeroed_sensor() -> None:
    rng = np.random.default_rng(3)
    load = Payload(2.9, (0.01, -0.02, -0.06))
    for _ in range(20):
        R0 = matrix_from_quat_wxyz(random_quat_wxyz(rng))
        R = matrix_from_quat_wxyz(random_quat_wxyz(rng))
        got = load.artefact(R, load.weight_in_tcp(R0))
        np.testing.assert_allclose(got, _zeroed_reading(load, R, R0), atol=1e-12)


def test_no_artefact_without_rotation_and_a_known_case() -> None:
    load = Payload(1.0, (0.0, 0.0, 0.1))
    R0 = np.eye(3)
    np.testing.assert_allclose(load.artefact(R0, load.weight_in_tcp(R0)), 0.0, atol=1e-12)
    # turned by 90° about x: the zero (fixed in the tool, the weight along tool -z)
    # now points along world +y, so the zeroed reading is m g - (0, m g, 0)
    R = matrix_from_quat_wxyz(quat_wxyz_from_axis_angle([1, 0, 0], math.pi / 2))
    a = load.artefact(R, load.weight_in_tcp(R0))
    mg = GRAVITY_M_S2
    np.testing.assert_allclose(a[:3], [0.0, -mg, -mg], atol=1e-12)
    # torque about the TCP: (R c) x F, R c = (0, -0.1, 0)
    np.testing.assert_allclose(a[3:], np.cross([0.0, -0.1, 0.0], a[:3]), atol=1e-12)


def test_combined_and_weight_wrench() -> None:
    a = Payload(2.0, (0.0, 0.0, -0.1))
    b = Payload(1.0, (0.0, 0.0, 0.2))
    ab = Payload.combined(a, b)
    assert ab.mass_kg == pytest.approx(3.0)
    np.testing.assert_allclose(ab.com_tcp_m, (0.0, 0.0, 0.0), atol=1e-12)
    R = matrix_from_quat_wxyz(quat_wxyz_from_axis_angle([0, 1, 0], 0.3))
    w = b.weight_wrench(R)
    f = np.array([0.0, 0.0, GRAVITY_M_S2])
    np.testing.assert_allclose(w[:3], f, atol=1e-12)
    np.testing.assert_allclose(w[3:], np.cross(R @ np.array([0.0, 0.0, 0.2]), f), atol=1e-12)


@pytest.mark.parametrize("kw", [{"mass_kg": 0.0}, {"mass_kg": float("nan")}])
def test_payload_validation(kw: dict[str, float]) -> None:
    with pytest.raises(ConfigurationError, match="mass_kg"):
        Payload(**kw)  # type: ignore[arg-type]
    with pytest.raises(ConfigurationError, match="com_tcp_m"):
        Payload(1.0, (0.0, float("inf"), 0.0))
