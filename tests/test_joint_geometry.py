"""Geometry of the interlocking cross-lap joint: pieces, solids, clearance, path."""

from __future__ import annotations

import numpy as np
import pytest

from timbertwin.design import polygon as jp
from timbertwin.design.geometry import Box, ConvexHull
from timbertwin.design.joint import CrossLapJoint, InsertionPath, JointPhase
from timbertwin.errors import DesignError
from timbertwin.spatial import Pose

JOINTS = [
    CrossLapJoint(),
    CrossLapJoint(lead_in="fillet"),
    CrossLapJoint(width_m=0.08, height_m=0.06, lock_angle_rad=0.5, clearance_m=0.001),
    CrossLapJoint(approach_angle_rad=0.15, inserted_offset_m=0.1, receiving_offset_m=-0.05),
]


def _is_convex_hull_of_itself(piece: ConvexHull) -> bool:
    from scipy.spatial import ConvexHull as QHull

    v = piece.vertices()
    hull = QHull(v)
    return len(set(hull.vertices)) == len(np.unique(np.round(v, 12), axis=0))


@pytest.mark.parametrize("j", JOINTS)
def test_pieces_are_convex_and_few(j: CrossLapJoint) -> None:
    pieces = j.receiving_pieces() + j.inserted_pieces()
    assert len(pieces) < 60
    for p in pieces:
        assert isinstance(p, Box | ConvexHull)
        if isinstance(p, ConvexHull):
            assert _is_convex_hull_of_itself(p), p.name
    for poly in j.inserted_profile():
        assert jp.area(poly) > 0.0  # counter-clockwise, non-degenerate


@pytest.mark.parametrize("j", JOINTS)
def test_solids_watertight_and_equal_to_the_sum_of_pieces(j: CrossLapJoint) -> None:
    pytest.importorskip("manifold3d")
    pytest.importorskip("trimesh")
    from scipy.spatial import ConvexHull as QHull

    for which, pieces in (("receiving", j.receiving_pieces()), ("inserted", j.inserted_pieces())):
        mesh = j.to_trimesh(which)  # type: ignore[arg-type]
        assert mesh.is_watertight and mesh.is_winding_consistent
        assert len(mesh.split()) == 1
        # Pieces do not overlap: the union's volume is the sum of their volumes.
        total = sum(QHull(p.vertices()).volume for p in pieces)
        assert mesh.volume == pytest.approx(total, rel=1e-4)


def test_solid_volume_matches_the_design() -> None:
    pytest.importorskip("manifold3d", reason="solids need the design extra (manifold3d)")
    pytest.importorskip("trimesh", reason="mesh export needs the design extra (trimesh)")
    j = CrossLapJoint()
    stud = j.width_m * j.height_m * j.inserted_length_m
    removed = stud - j.to_trimesh("inserted").volume
    hole = np.pi * j.hole_radius_m**2 * j.width_m
    assert 0.5 * hole < removed < 2.5 * hole  # hole + channel - teeth, about this size


def test_frames_and_grasp() -> None:
    j = CrossLapJoint()
    assert j.T_joint_receiving.isclose(Pose())
    assert j.T_joint_inserted_final.isclose(Pose())
    T = j.T_inserted_tcp
    R = T.rotation_matrix
    np.testing.assert_allclose(T.position, [0, 0, j.height_m / 2], atol=1e-15)
    np.testing.assert_allclose(R[:, 2], [0, 0, -1], atol=1e-12)  # into the stud
    np.testing.assert_allclose(R[:, 0], [0, 1, 0], atol=1e-12)  # along the stud
    lo, hi = (
        np.min([p.vertices().min(0) for p in j.inserted_pieces()], 0),
        np.max([p.vertices().max(0) for p in j.inserted_pieces()], 0),
    )
    np.testing.assert_allclose(lo, [-0.03, -0.25, -0.03], atol=1e-12)
    np.testing.assert_allclose(hi, [0.03, 0.25, 0.03], atol=1e-12)


def test_path_phases_and_endpoints() -> None:
    j = CrossLapJoint()
    path = j.insertion_path(n=200)
    assert isinstance(path, InsertionPath) and len(path) == 200
    assert list(np.unique(path.phase)) == [0, 1, 2, 3]
    assert np.all(np.diff(path.phase) >= 0)
    assert path.poses[-1].isclose(j.T_joint_inserted_final, atol_m=1e-12, atol_rad=1e-12)
    start = path.poses[0]
    assert start.distance(j.key_poses()[JointPhase.APPROACH])[0] < 1e-12
    assert start.position[2] > j.height_m  # starts above the joint
    assert start.distance(j.T_joint_inserted_final)[1] == pytest.approx(j.lock_angle_rad)
    # Interlocking is a pure rotation about J's x axis through the neck axis.
    a, b = path.phase_range(JointPhase.INTERLOCKING)
    for u in np.linspace(a, b, 7):
        T = path.pose_at(float(u))
        np.testing.assert_allclose(T.position, 0.0, atol=1e-12)
    rev = path.reversed()
    assert rev.poses[0].isclose(path.poses[-1]) and rev.poses[-1].isclose(path.poses[0])
    assert rev.phase[0] == JointPhase.FINAL and rev.phase[-1] == JointPhase.APPROACH
    assert path.pose_at(0.5).distance(path.pose_at(0.5 + 1e-9))[0] < 1e-6


def test_clearance_and_sweep_are_measured_in_mujoco() -> None:
    mujoco = pytest.importorskip("mujoco")
    from timbertwin.robot.sim.joint_scene import JointScene

    j = CrossLapJoint()
    scene = JointScene(j)
    m, d = scene.model, scene.data
    r_geoms, i_geoms = sorted(scene._r_geoms), sorted(scene._i_geoms)
    ft = np.zeros(6)

    def min_distance(T: Pose) -> float:
        scene.reset(T)
        return min(mujoco.mj_geomDistance(m, d, a, b, 0.05, ft) for a in r_geoms for b in i_geoms)

    # Final pose: the mating surfaces sit at the clearance (arcs approximated by
    # polygons add at most a few hundredths of a millimetre).
    gap = min_distance(j.T_joint_inserted_final)
    assert j.clearance_m - 1e-6 <= gap <= j.clearance_m + 5e-5
    # The ideal path never comes closer than the clearance.
    path = j.insertion_path(n=60)
    gaps = [min_distance(T) for T in path.poses]
    assert min(gaps) >= j.clearance_m - 1e-6
    assert gaps[0] > 0.05 - 1e-9 or gaps[0] > 0.02  # clear at the start


def test_lock_blocks_every_translation_in_the_plane() -> None:
    m3d = pytest.importorskip("manifold3d")
    j = CrossLapJoint()
    cut = m3d.CrossSection.batch_boolean(
        [m3d.CrossSection([p.tolist()]) for p in j.inserted_profile()], m3d.OpType.Add
    )
    neck = m3d.CrossSection([j.neck_polygon().tolist()])
    for a in np.linspace(0.0, 2.0 * np.pi, 24, endpoint=False):
        t = 0.002 * np.array([np.cos(a), np.sin(a)])  # 2 mm: 4x the clearance
        assert (cut ^ neck.translate(tuple(t))).area() > 1e-8, f"free at {np.rad2deg(a)} deg"
    assert j.lock_margin_m > 0.003


@pytest.mark.parametrize(
    ("kwargs", "word"),
    [
        ({"width_m": 0.0}, "width_m"),
        ({"clearance_m": -0.001}, "clearance_m"),
        ({"lead_in": "round"}, "lead_in"),
        ({"lead_in_m": 0.05}, "lead_in_m"),
        ({"lock_angle_rad": 0.01}, "lock_angle_rad"),
        ({"neck_radius_m": 0.029}, "neck_radius_m"),
        ({"neck_width_m": 0.035}, "neck_width_m"),
        ({"lock_angle_rad": 0.1, "neck_width_m": 0.03}, "lock_angle_rad"),
        ({"inserted_length_m": 0.08}, "inserted_length_m"),
        ({"n_arc_segments": 13}, "n_arc_segments"),
        ({"approach_angle_rad": 1.0}, "approach_angle_rad"),
    ],
)
def test_bad_parameters_are_refused(kwargs: dict[str, object], word: str) -> None:
    with pytest.raises(DesignError, match=word):
        CrossLapJoint(**kwargs)  # type: ignore[arg-type]


def test_path_arguments_checked() -> None:
    j = CrossLapJoint()
    with pytest.raises(DesignError, match="n must"):
        j.insertion_path(n=3)
    with pytest.raises(DesignError, match="phase_fractions"):
        j.insertion_path(phase_fractions=(0.5, 0.5, 0.5, 0.5))
    with pytest.raises(DesignError, match="u must"):
        j.insertion_path().pose_at(1.5)


def test_notch_features_table() -> None:
    rows = CrossLapJoint().notch_features()
    names = {(r["stud"], r["feature"]) for r in rows}
    assert ("receiving", "neck") in names and ("inserted", "channel") in names
    hole = next(r for r in rows if r["feature"] == "hole")
    assert hole["radius_m"] == pytest.approx(0.0185)
