"""The control-rate fast paths (Python floats) against their array reference formulations.

The simulated tick, the servo's FK check, the F/T sensor model and the force coupling are
written on Python floats for speed; these tests hold them to the array formulas they
replace, operation for operation (exact equality where the arithmetic is the same).
The tests marked ``sim`` need MuJoCo (``robot.sim.physics`` imports it); the others run
without it.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from timbertwin.dmp import ForceCoupling
from timbertwin.dmp.coupling import _dead_band, _limit
from timbertwin.robot import ik
from timbertwin.robot.sim.sensor import FTSensor, LowPass, SensorSpec, wrench_ext_from_sensor
from timbertwin.robot.sim.servo import ServoIK
from timbertwin.robot.ur10e import UR10E_GEOMETRY


def test_flange_fast_is_the_last_dh_frame() -> None:
    rng = np.random.default_rng(0)
    qs = list(rng.uniform(-7.0, 7.0, (300, 6)))
    qs += [np.array(c) for c in ([0.0] * 6, [math.pi / 2] * 6, [-math.pi / 2, 0, math.pi, 0, 0, 1])]
    for q in qs:
        f = ik.flange_fast(UR10E_GEOMETRY, q.tolist())
        assert f == ik._frames_fast(UR10E_GEOMETRY, q.tolist())[-1]  # same products, same order
        np.testing.assert_allclose(
            ik.matrix_from_frame12(f), ik.fk_matrix(UR10E_GEOMETRY, q), atol=1e-12
        )


def test_servo_fk_check_equals_the_matrix_check() -> None:
    rng = np.random.default_rng(1)
    servo = ServoIK()
    for k in range(200):
        q = rng.uniform(-3.0, 3.0, 6)
        T = ik.fk_fast(UR10E_GEOMETRY, q)
        T[:3] += rng.normal(scale=10.0 ** rng.uniform(-9, -4), size=(3, 4))
        if k % 50 == 0:
            T[3, 3] = 1.0 + 1e-5  # the last row counts too
        ref = float(np.abs(ik.fk_fast(UR10E_GEOMETRY, q) - T).max()) < 1e-6
        assert servo._fk_matches(q.tolist(), T.tolist()) is ref
    T = ik.fk_fast(UR10E_GEOMETRY, np.zeros(6))
    T[1, 2] = math.nan
    assert not servo._fk_matches([0.0] * 6, T.tolist())


def _lowpass_reference(b: np.ndarray, a: np.ndarray, xs: np.ndarray, x0: np.ndarray) -> np.ndarray:
    """Direct form II transposed on arrays (the formulation before the float fast path)."""
    z2 = (b[2] - a[2]) * x0
    z1 = (b[1] - a[1]) * x0 + z2
    out = []
    for x in xs:
        y = b[0] * x + z1
        z1 = b[1] * x - a[1] * y + z2
        z2 = b[2] * x - a[2] * y
        out.append(y)
    return np.array(out)


def test_lowpass_and_sensor_equal_the_array_formulas() -> None:
    rng = np.random.default_rng(2)
    xs = rng.normal(scale=20.0, size=(400, 6))
    x0 = rng.normal(size=6)
    lp = LowPass(20.0, 0.002)
    lp.reset(x0)
    got = np.array([lp.update(x) for x in xs])
    assert np.array_equal(got, _lowpass_reference(lp._b, lp._a, xs, x0))
    assert np.array_equal(lp.y, got[-1])
    # the sensor: bias, linear drift, seeded noise, filter, zero
    spec = SensorSpec(
        bias_force_n=(1.0, -2.0, 0.5),
        bias_torque_nm=(0.1, 0.0, -0.05),
        bias_drift_force_n_s=(0.3, 0.0, -0.1),
        bias_drift_torque_nm_s=(0.0, 0.01, 0.0),
    )
    ft = FTSensor(spec, 0.002, np.random.default_rng(3))
    ft.start(x0)
    noise = np.random.default_rng(3)
    bias = np.r_[spec.bias_force_n, spec.bias_torque_nm]
    drift = np.r_[spec.bias_drift_force_n_s, spec.bias_drift_torque_nm_s]
    sigma = np.array([spec.noise_force_n] * 3 + [spec.noise_torque_nm] * 3)
    t, ms = 0.0, []
    for x in xs:
        t += 0.002
        ms.append(x + bias + drift * t + sigma * noise.standard_normal(6))
        ft.update(x)
    ref = _lowpass_reference(ft.filter._b, ft.filter._a, np.array(ms), x0 + bias)
    assert np.array_equal(ft.filter.y, ref[-1])
    ft.set_zero()
    assert np.array_equal(ft.zero, ref[-1]) and not np.any(ft.reading())


@pytest.mark.sim
def test_external_wrench_equals_the_array_sum() -> None:
    from timbertwin.robot.sim.physics import cross3, external_wrench_at, external_wrench_list

    rng = np.random.default_rng(4)
    d = SimpleNamespace(cfrc_ext=rng.normal(size=(5, 6)), subtree_com=rng.normal(size=(5, 3)))
    m = SimpleNamespace(body_rootid=np.array([0, 1, 1, 3, 3]))
    point = rng.normal(size=3)
    bodies = [2, 4]
    F, M = np.zeros(3), np.zeros(3)
    for b in bodies:
        c = d.cfrc_ext[b]
        F += c[3:]
        M += c[:3] + cross3(d.subtree_com[m.body_rootid[b]] - point, c[3:])
    ref = np.concatenate([F, M])
    assert np.array_equal(external_wrench_at(m, d, bodies, point), ref)
    assert external_wrench_list(d, bodies, [1, 3], point.tolist()) == ref.tolist()


def _coupling_reference(fc: ForceCoupling, ws: np.ndarray, dt: float) -> list[np.ndarray]:
    """Eqs. 16-17 with the module's helpers, list by list (the formulation before)."""
    a = 1.0 - math.exp(-2.0 * math.pi * fc.cutoff_hz * dt) if fc.cutoff_hz else 1.0
    filt: list[float] | None = None
    i_f, i_m = [0.0] * 3, [0.0] * 3
    out = []
    for w in ws.tolist():
        filt = w if filt is None else [f + a * (v - f) for f, v in zip(filt, w, strict=True)]
        e_f = _dead_band(filt[:3], fc.dead_band_force_n)
        e_m = _dead_band(filt[3:], fc.dead_band_torque_nm)
        i_f = _limit([i_f[j] + e_f[j] * dt for j in range(3)], fc.integral_limit_force)
        i_m = _limit([i_m[j] + e_m[j] * dt for j in range(3)], fc.integral_limit_torque)
        c_f = [fc.kp_force * e_f[j] + fc.ki_force * i_f[j] for j in range(3)]
        c_m = [fc.kp_torque * e_m[j] + fc.ki_torque * i_m[j] for j in range(3)]
        out.append(np.array(_limit(c_f, fc.max_force_term) + _limit(c_m, fc.max_torque_term)))
    return out


@pytest.mark.parametrize("band", [0.0, 3.0])
def test_force_coupling_update_equals_the_reference(band: float) -> None:
    rng = np.random.default_rng(5)
    ws = rng.normal(scale=5.0, size=(300, 6))
    fc = ForceCoupling(
        kp_force=0.01,
        ki_force=0.2,
        kp_torque=0.03,
        ki_torque=0.1,
        cutoff_hz=30.0,
        dead_band_force_n=band,
        dead_band_torque_nm=band / 10,
        integral_limit_force=0.05,
        integral_limit_torque=0.01,
        max_force_term=0.08,
        max_torque_term=0.02,
    )
    ref = _coupling_reference(fc, ws, 0.002)
    for w, r in zip(ws, ref, strict=True):
        assert np.array_equal(fc.update(w, 0.002), r)


@pytest.mark.sim
def test_sim_wrench_ext_equals_the_sensor_formula() -> None:
    from timbertwin.robot import SimRobot

    with SimRobot(rng=np.random.default_rng(6)) as robot:
        robot.step_idle(0.05)
        d, i = robot._data, robot._ids
        ref = wrench_ext_from_sensor(
            robot._ft.reading(),
            d.site_xmat[i.ft_site].reshape(3, 3),
            d.site_xpos[i.ft_site],
            d.site_xpos[i.tcp_site],
        )
        assert np.array_equal(robot.get_wrench_ext(), ref)
        T = robot.get_tcp_matrix()
        ref_T = robot._T_world_base @ ik.fk_fast(UR10E_GEOMETRY, d.qpos[:6]) @ robot._T_flange_tcp
        assert np.array_equal(T, ref_T)


@pytest.mark.sim
def test_servo_cartesian_pq_equals_servo_cartesian_of_the_pose() -> None:
    """The same commanded joints and the same state, tick for tick, bit for bit."""
    from timbertwin.errors import ConfigurationError
    from timbertwin.robot import SimRobot
    from timbertwin.spatial import Pose

    with SimRobot(rng=np.random.default_rng(3)) as a, SimRobot(rng=np.random.default_rng(3)) as b:
        T0 = a.get_tcp_pose()
        for k in range(40):
            p = T0.position + np.array([0.0, 2e-4 * k, -1e-4 * k])
            q = T0.quat_wxyz * (1.0 + 3e-16 * k)  # norms a few ulp off one, and beyond
            a.servo_cartesian(Pose(p, q))
            b.servo_cartesian_pq(p, q)
            assert np.array_equal(a.get_joint_positions(), b.get_joint_positions())
            assert np.array_equal(a.get_wrench_ext(), b.get_wrench_ext())
        with pytest.raises(ConfigurationError, match="Pose"):
            b.servo_cartesian_pq(np.array([np.nan, 0.0, 0.0]), T0.quat_wxyz)


def test_the_forcing_memo_gives_the_numbers_of_separate_dmps() -> None:
    """Two states stepped in lockstep on one DMP (the executed and the nominal one)."""
    from dataclasses import replace

    from timbertwin.demo.synthetic import minimum_jerk_demo
    from timbertwin.dmp import CartesianDMP

    demo = minimum_jerk_demo(duration_s=1.0, n_samples=300)
    dmp = CartesianDMP.fit(demo.t, demo.position, demo.quat_wxyz, n_basis=20)
    other = replace(dmp)  # its own cache, cleared before every step: no reuse
    assert other.step_kernel.forcing_cache is not dmp.step_kernel.forcing_cache
    s1, n1 = dmp.initial_state(), dmp.initial_state()
    s2, n2 = other.initial_state(), other.initial_state()
    c = np.array([0.3, -0.2, 0.1, 0.01, 0.0, -0.02])
    for _ in range(700):  # past tau too (the shifted exponent)
        dmp.step(s1, 0.002, coupling=c)
        dmp.step(n1, 0.002, coupling=None)
        for state, coupling in ((s2, c), (n2, None)):
            other.step_kernel.forcing_cache.cache_clear()
            other.step(state, 0.002, coupling=coupling)
    assert np.array_equal(s1.vector, s2.vector) and np.array_equal(n1.vector, n2.vector)
    assert dmp.step_kernel.forcing_cache.cache_info() == (700, 700)  # the nominal reused it
    assert other.step_kernel.forcing_cache.cache_info() == (0, 1)  # cleared: never reused


def _rotations_with_every_branch(rng: np.random.Generator) -> list[np.ndarray]:
    """Random rotations plus ones near 180° about each axis (each branch of Shepperd's
    method: trace > 0, or the largest of m00, m11, m22) and the identity."""
    from timbertwin.spatial import (
        matrix_from_quat_wxyz,
        quat_wxyz_from_axis_angle,
        random_quat_wxyz,
    )

    qs = list(random_quat_wxyz(rng, (500,)))
    for axis in np.eye(3):
        for angle in (math.pi, math.pi - 1e-3, -math.pi + 1e-7, 2.5):
            tilt = rng.normal(0.0, 0.05, 3)
            qs.append(quat_wxyz_from_axis_angle(axis + tilt, angle))
    qs.append(np.array([1.0, 0.0, 0.0, 0.0]))
    return [matrix_from_quat_wxyz(q) for q in qs]


def test_ik_quat_wxyz_from_rotation_equals_the_spatial_conversion() -> None:
    from timbertwin.spatial import quat_wxyz_from_matrix

    rng = np.random.default_rng(11)
    for R in _rotations_with_every_branch(rng):
        fast = ik.quat_wxyz_from_rotation(R)
        ref = quat_wxyz_from_matrix(R)
        assert fast[0] >= 0.0 and abs(float(fast @ fast) - 1.0) < 1e-15
        if abs(ref[0]) < 1e-12:  # w = 0: q and -q both have w >= 0
            ref = ref * np.sign(float(ref @ fast))
        np.testing.assert_allclose(fast, ref, rtol=0.0, atol=1e-15)


def test_ik_homogeneous_from_pq_equals_pose_as_matrix() -> None:
    from timbertwin.spatial import Pose, random_quat_wxyz

    rng = np.random.default_rng(12)
    for p, q in zip(rng.uniform(-2.0, 2.0, (500, 3)), random_quat_wxyz(rng, (500,)), strict=True):
        ref = Pose(p, q).as_matrix()
        np.testing.assert_allclose(ik.homogeneous_from_pq(p, q), ref, rtol=0.0, atol=1e-15)
        # lists (the servo's Python floats) give the same matrix as arrays
        assert np.array_equal(
            ik.homogeneous_from_pq(p.tolist(), q.tolist()), ik.homogeneous_from_pq(p, q)
        )
