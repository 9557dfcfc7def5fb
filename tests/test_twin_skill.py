"""The skill file: exact round trip, versioning, clear errors, joint fit."""

import json

import numpy as np
import pytest

from timbertwin.demo.synthetic import minimum_jerk_demo
from timbertwin.dmp import CartesianDMP
from timbertwin.errors import SkillError
from timbertwin.spatial import Pose
from timbertwin.twin.skill import Skill, load_skill, save_skill

JOINT = {"width_m": 0.06, "height_m": 0.06, "lock_angle_rad": 0.3, "approach_angle_rad": 0.5}


@pytest.fixture(scope="module")
def skill():
    demo = minimum_jerk_demo(n_samples=200)
    dmp = CartesianDMP.fit(demo.t, demo.position, demo.quat_wxyz, n_basis=20)
    return Skill(dmp, dict(JOINT), Pose([0.7, -0.2, 0.0]), 3.5, float("nan"), metadata={"k": 1})


def test_round_trip_is_exact(skill, tmp_path):
    p = save_skill(skill, tmp_path / "sub" / "s.json")
    back = load_skill(p)
    assert back.to_dict() == skill.to_dict()
    a = skill.dmp.rollout(dt=0.002)
    b = back.dmp.rollout(dt=0.002)
    np.testing.assert_array_equal(a.position, b.position)
    assert np.isnan(back.replay_mean_torque_nm)
    assert not list(tmp_path.glob("sub/.s.json.*"))  # no temp file left


def test_fits_compares_the_joint_geometry(skill):
    assert skill.fits({**JOINT, "clearance_m": 0.0007}) == (True, "")
    ok, why = skill.fits({**JOINT, "width_m": 0.08})
    assert not ok and "width_m: the skill was taught with 0.06, the joint has 0.08" in why


def test_errors_name_the_file_and_the_problem(tmp_path, skill):
    with pytest.raises(SkillError, match=r"no such skill file .*timbertwin learn"):
        load_skill(tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{ not json")
    with pytest.raises(SkillError, match=r"bad.json: not valid JSON \(line 1, column 3"):
        load_skill(bad)
    other = tmp_path / "other.json"
    other.write_text(json.dumps({"format": "something"}))
    with pytest.raises(SkillError, match="not a timbertwin skill"):
        load_skill(other)
    d = skill.to_dict()
    d["version"] = 99
    (tmp_path / "v.json").write_text(json.dumps(d))
    with pytest.raises(SkillError, match="version 99 is not supported"):
        load_skill(tmp_path / "v.json")
    del d["joint"]
    d["version"] = 1
    (tmp_path / "k.json").write_text(json.dumps(d))
    with pytest.raises(SkillError, match="lacks the key 'joint'"):
        load_skill(tmp_path / "k.json")
