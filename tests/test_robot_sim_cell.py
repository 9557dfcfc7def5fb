"""The cell specification, the sensor filter and profiles (no MuJoCo needed)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from timbertwin.errors import ConfigurationError, UnreachableError
from timbertwin.robot.sim import SensorSpec, SimSceneSpec, box_stud, top_grasp_in_stud
from timbertwin.robot.sim.sensor import LowPass, butterworth2, wrench_ext_from_sensor
from timbertwin.robot.sim.servo import trapezoid_profile
from timbertwin.spatial import Pose


def test_default_cell_is_valid() -> None:
    cell = SimSceneSpec()
    assert {s.name for s in cell.studs} == {"receiving", "inserted"}
    assert cell.stud("receiving").fixed and not cell.stud("inserted").fixed
    g = top_grasp_in_stud(cell.stud("inserted"))
    np.testing.assert_allclose(g.position, [0.0, 0.0, 0.03])
    np.testing.assert_allclose(g.rotation_matrix[:, 2], [0.0, 0.0, -1.0], atol=1e-12)


def test_stud_inside_table_is_refused_by_name() -> None:
    bad = box_stud("sunk", Pose([-0.6, 0.0, 0.02]))  # 60 mm high, centre 20 mm up
    with pytest.raises(ConfigurationError, match=r"stud 'sunk' reaches 10\.00 mm into the table"):
        SimSceneSpec().with_studs([bad])
    # beside the table it is fine (it would fall, but it is not inside the table)
    SimSceneSpec().with_studs([box_stud("off", Pose([3.0, 0.0, -0.5]))])


def test_cell_errors() -> None:
    s = box_stud("a", Pose([-0.6, 0.0, 0.03]))
    with pytest.raises(ConfigurationError, match=r"unique; repeated: \['a'\]"):
        SimSceneSpec().with_studs([s, s])
    with pytest.raises(ConfigurationError, match="stud name must start with a letter"):
        box_stud("1x", Pose())
    with pytest.raises(UnreachableError, match="joint 3 limits"):
        SimSceneSpec(initial_joints=np.array([0, 0, 4.0, 0, 0, 0]))
    with pytest.raises(ConfigurationError, match="cutoff_hz"):
        SensorSpec(cutoff_hz=300.0)


def test_butterworth_dc_gain_and_cutoff() -> None:
    dt, fc = 0.002, 20.0
    b, a = butterworth2(fc, dt)

    def gain(f_hz: float) -> float:
        z = np.exp(-1j * 2 * math.pi * f_hz * dt)
        return float(abs((b[0] + b[1] * z + b[2] * z * z) / (a[0] + a[1] * z + a[2] * z * z)))

    assert gain(0.0) == pytest.approx(1.0, abs=1e-12)
    assert gain(fc) == pytest.approx(1 / math.sqrt(2), abs=1e-9)
    # the filter class reproduces a step response settling to the input
    lp = LowPass(fc, dt)
    lp.reset(np.zeros(6))
    for _ in range(500):
        y = lp.update(np.ones(6))
    np.testing.assert_allclose(y, 1.0, atol=1e-9)
    lp.reset(np.full(6, 3.0))
    np.testing.assert_allclose(lp.update(np.full(6, 3.0)), 3.0, atol=1e-12)


def test_wrench_ext_from_sensor_analytic() -> None:
    # sensor frame turned by a half turn about x (z down); the parent pushes the tool up
    R = np.diag([1.0, -1.0, -1.0])
    reading = np.array([0.0, 0.0, -10.0, 0.0, 0.0, 0.0])  # +10 N along world z on the tool
    w = wrench_ext_from_sensor(reading, R, np.array([0, 0, 1.0]), np.array([0.1, 0, 0.8]))
    np.testing.assert_allclose(w[:3], [0, 0, -10.0])
    # moment of that force about the TCP: r = sensor - tcp = (-0.1, 0, 0.2)
    np.testing.assert_allclose(w[3:], np.cross([-0.1, 0, 0.2], [0, 0, -10.0]))


def test_trapezoid_profile_limits() -> None:
    dt = 0.002
    s = trapezoid_profile(0.3, 0.25, 1.2, dt)
    assert s[-1] == 1.0
    assert np.all(np.diff(s) >= -1e-15)
    v = np.diff(np.concatenate([[0.0], s])) * 0.3 / dt
    assert v.max() <= 0.25 * 1.01
    assert np.abs(np.diff(v) / dt).max() <= 1.2 * 1.05
    np.testing.assert_array_equal(trapezoid_profile(0.0, 1.0, 1.0, dt), [1.0])
