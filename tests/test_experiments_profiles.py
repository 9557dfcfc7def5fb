"""Disturbance profiles and campaign statistics."""

import numpy as np
import pytest

from timbertwin.errors import ConfigurationError
from timbertwin.experiments.stats import wilson_interval
from timbertwin.spatial import quat_angle
from timbertwin.twin.sim.profiles import NONE, PAPER, STRESS, get_profile


def test_paper_profile_is_the_documented_one():
    assert PAPER.placement_xy_m == 1.5e-3
    assert PAPER.placement_yaw_rad == pytest.approx(np.deg2rad(0.5))
    assert (PAPER.grasp_along_m, PAPER.grasp_across_m) == (1e-3, 0.5e-3)
    assert (PAPER.clearance_nominal_m, PAPER.clearance_variation_m) == (0.5e-3, 0.2e-3)
    assert PAPER.friction_centre - PAPER.friction_half_width == pytest.approx(0.3)
    assert PAPER.friction_centre + PAPER.friction_half_width == pytest.approx(0.6)
    assert (PAPER.noise_force_n, PAPER.noise_torque_nm) == (1.5, 0.05)


def test_stress_doubles_every_range_about_the_same_centres():
    assert STRESS.placement_xy_m == 2 * PAPER.placement_xy_m
    assert STRESS.clearance_variation_m == 2 * PAPER.clearance_variation_m
    assert STRESS.clearance_nominal_m == PAPER.clearance_nominal_m
    assert STRESS.friction_centre == PAPER.friction_centre
    assert STRESS.friction_half_width == 2 * PAPER.friction_half_width
    assert STRESS.noise_force_n == 2 * PAPER.noise_force_n


def test_draws_stay_in_range_and_are_reproducible():
    rng = np.random.default_rng(7)
    draws = [PAPER.draw(rng) for _ in range(500)]
    p = np.array([d.placement_error.position for d in draws])
    assert np.all(np.abs(p[:, :2]) <= 1.5e-3) and np.all(p[:, 2] == 0)
    assert np.abs(p[:, :2]).max() > 1.4e-3  # the range is used
    yaw = np.array([quat_angle(d.placement_error.quat_wxyz, [1, 0, 0, 0]) for d in draws])
    assert yaw.max() <= np.deg2rad(0.5) + 1e-12
    c = np.array([d.clearance_m for d in draws])
    assert c.min() >= 0.3e-3 - 1e-15 and c.max() <= 0.7e-3 + 1e-15
    f = np.array([d.friction for d in draws])
    assert f.min() >= 0.3 - 1e-12 and f.max() <= 0.6 + 1e-12
    again = PAPER.draw(np.random.default_rng(7))
    assert again.to_dict() == draws[0].to_dict()


def test_none_profile_draws_nothing():
    d = NONE.draw(np.random.default_rng(0))
    assert d.placement_error.isclose(d.grasp_offset)
    assert d.noise_force_n == 0 and np.all(d.bias_drift_per_s == 0)


def test_unknown_profile_is_refused_with_the_choices():
    with pytest.raises(ConfigurationError, match=r"unknown disturbance profile 'typo'.*paper"):
        get_profile("typo")


def test_wilson_interval_known_values():
    # textbook values (e.g. Newcombe 1998, Table I): 0/10 -> [0, 0.2775], 10/10 -> [0.7225, 1]
    lo, hi = wilson_interval(0, 10)
    assert lo == 0.0 and hi == pytest.approx(0.2775, abs=1e-4)
    lo, hi = wilson_interval(10, 10)
    assert lo == pytest.approx(0.7225, abs=1e-4) and hi == 1.0
    lo, hi = wilson_interval(93, 100)
    assert lo < 0.93 < hi and lo == pytest.approx(0.8625, abs=1e-3)


def test_wilson_interval_refuses_bad_counts():
    with pytest.raises(ConfigurationError):
        wilson_interval(11, 10)
    with pytest.raises(ConfigurationError):
        wilson_interval(1, 0)
