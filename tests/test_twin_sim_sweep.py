"""What a robot swept in a step's physics, and the clearance of two sweeps (issue 12)."""

import math

import numpy as np
import pytest

from timbertwin.design.geometry import Box
from timbertwin.spatial import Pose
from timbertwin.twin.sim.sweep import Sweep, clearance, stud_points, sweep_of


def test_the_clearance_of_two_spheres_is_the_gap_between_their_surfaces():
    a = Sweep(np.array([[0.0, 0.0, 0.0]]), np.array([0.1]))
    b = Sweep(np.array([[1.0, 0.0, 0.0]]), np.array([0.2]))
    assert clearance(a, b) == pytest.approx(0.7)
    assert clearance(b, a) == pytest.approx(0.7)
    c = Sweep(np.array([[0.25, 0.0, 0.0]]), np.array([0.2]))
    assert clearance(a, c) < 0  # overlapping
    assert clearance(a, Sweep(np.zeros((0, 3)), np.zeros(0))) == math.inf


def test_a_studs_points_cover_its_long_edges():
    box = Box((0.5, 0.03, 0.03))
    P = stud_points([box], spacing_m=0.05)
    assert len(P) > 8
    # every point of the box's top long edge is within half a spacing of a sample
    edge = np.column_stack([np.linspace(-0.5, 0.5, 101), np.full(101, 0.03), np.full(101, 0.03)])
    d = np.min(np.linalg.norm(edge[:, None, :] - P[None, :, :], axis=2), axis=1)
    assert np.max(d) <= 0.025 + 1e-9


def test_a_sweep_is_never_smaller_than_what_it_reduces():
    from timbertwin.robot.ur10e import READY_JOINTS_RAD
    from timbertwin.robot.ur10e_links import ur10e_link_spheres

    spheres = ur10e_link_spheres()
    q = np.asarray(READY_JOINTS_RAD, float)
    T_base = Pose((1.0, 2.0, 0.5))
    stud = Box((0.4, 0.03, 0.03))
    log = [(0.0, tuple(q), "held", Pose((0.5, 0.0, 0.3)))]
    sw = sweep_of(log, T_base, {"held": [stud]}, spheres=spheres)
    # every link sphere, in the world, lies inside a sphere of the sweep
    C = T_base.transform_points(spheres.centres_base(q[None])[0])
    for c, r in zip(C, spheres.radius_m, strict=True):
        inside = np.linalg.norm(sw.points_m - c, axis=1) + r <= sw.radii_m + 1e-9
        assert inside.any()
    # and the held stud's points (the base frame's stud pose, moved to the world) are in it
    P = (T_base @ Pose((0.5, 0.0, 0.3))).transform_points(stud_points([stud]))
    for p in P[::7]:
        assert (np.linalg.norm(sw.points_m - p, axis=1) <= sw.radii_m + 1e-9).any()
