"""``timbertwin learn`` on a user's own demonstration: documented fields, flags, column
mappings, preprocessing, the reproduction bound and strict JSON (issue 8, items 4, 5).

Self-contained: no simulator, no shared helpers.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from timbertwin.cli import main
from timbertwin.demo import DemoMetadata, minimum_jerk_demo, resample, save_demonstration
from timbertwin.design.joint import CrossLapJoint
from timbertwin.spatial import Pose, quat_exp, quat_mul, quat_xyzw_from_wxyz, rotvec_from_quat_wxyz
from timbertwin.twin.learning import REPRODUCTION_BOUND, Preprocessing, learn_skill
from timbertwin.twin.skill import joint_params, load_skill

DOC = Path(__file__).resolve().parents[1] / "docs" / "demonstration_format.md"


def _strict_json(text: str) -> object:
    def refuse(token: str) -> object:
        raise ValueError(f"not strict JSON: {token}")

    return json.loads(text, parse_constant=refuse)


def _doc_example_csv() -> str:
    """The complete CSV example of docs/demonstration_format.md, as it stands there."""
    text = DOC.read_text(encoding="utf-8")
    section = text[text.index("## CSV (version 1)") :]
    block = re.search(r"```\n(# format: timbertwin-demonstration 1\n.*?)```", section, re.S)
    assert block is not None, "the CSV example is gone from docs/demonstration_format.md"
    return block.group(1)


def _goal_joint_pose(demo_goal: Pose, joint: CrossLapJoint | None = None) -> Pose:
    j = joint or CrossLapJoint()
    return demo_goal @ (j.T_joint_inserted_final @ j.T_inserted_tcp).inverse()


def _demo(noise_seed: int | None = None, rate_hz: float = 250.0):  # type: ignore[no-untyped-def]
    """A minimum-jerk demonstration (4 s between 0.5 s holds) with the default joint's
    metadata; with ``noise_seed``, resampled at ``rate_hz`` plus 0.3 mm / 0.3 mrad noise."""
    d = minimum_jerk_demo(
        4.0, 2501, rng=np.random.default_rng(7), still_start_s=0.5, still_end_s=0.5
    )
    T = _goal_joint_pose(d.goal_pose)
    d = d.with_metadata(
        DemoMetadata(
            source="synthetic",
            extra={"joint": joint_params(CrossLapJoint()), "T_world_joint": T.to_dict()},
        )
    )
    if noise_seed is None:
        return d
    d = resample(d, rate_hz)
    rng = np.random.default_rng(noise_seed)
    p = d.position + rng.normal(scale=3e-4, size=d.position.shape)
    r = rng.normal(scale=3e-4, size=(d.n_samples, 3))
    return replace(d, position=p, quat_wxyz=quat_mul(quat_exp(0.5 * r), d.quat_wxyz))


# --- item 4: the documented example, flags, mappings ---------------------------------


def test_the_documented_example_csv_learns(tmp_path, capsys):
    path = tmp_path / "joint_A.csv"
    path.write_text(_doc_example_csv(), encoding="utf-8")
    assert main(["learn", str(path), "--out", str(tmp_path / "s.json"), "--json"]) == 0
    out = _strict_json(capsys.readouterr().out)
    assert isinstance(out, dict) and out["problems"] == []
    skill = load_skill(tmp_path / "s.json")
    assert skill.joint == joint_params(CrossLapJoint())
    np.testing.assert_allclose(skill.T_world_joint_taught.position, [0.55, -0.25, 0.15])


def test_learn_json_is_strict_without_a_wrench(tmp_path, capsys):
    # the documented example has no wrench: its replay mean was printed as NaN
    path = tmp_path / "joint_A.csv"
    path.write_text(_doc_example_csv(), encoding="utf-8")
    assert main(["learn", str(path), "--out", str(tmp_path / "s.json"), "--json"]) == 0
    out = _strict_json(capsys.readouterr().out)
    assert isinstance(out, dict) and out["replay_mean_force_n"] is None


def _without(text: str, key: str) -> str:
    return "".join(line for line in text.splitlines(True) if not line.startswith(f"# {key}:"))


@pytest.mark.parametrize(
    ("drop", "flag", "field"),
    [
        ("extra.joint", "--joint", "extra.joint"),
        ("extra.T_world_joint", "--joint-pose", "extra.T_world_joint"),
    ],
)
def test_a_missing_joint_or_joint_pose_names_the_flag_and_field(
    tmp_path, capsys, drop, flag, field
):
    path = tmp_path / "d.csv"
    path.write_text(_without(_doc_example_csv(), drop), encoding="utf-8")
    assert main(["learn", str(path), "--out", str(tmp_path / "s.json")]) == 1
    err = capsys.readouterr().err
    assert flag in err and field in err
    assert not (tmp_path / "s.json").exists()


def test_flags_give_the_joint_and_its_pose(tmp_path):
    text = _without(_without(_doc_example_csv(), "extra.joint"), "extra.T_world_joint")
    path = tmp_path / "d.csv"
    path.write_text(text, encoding="utf-8")
    args = ["learn", str(path), "--out", str(tmp_path / "s.json"), "--joint", "default"]
    assert main([*args, "--joint-pose", "0.55,-0.25,0.15,1,0,0,0"]) == 0
    np.testing.assert_allclose(
        load_skill(tmp_path / "s.json").T_world_joint_taught.position, [0.55, -0.25, 0.15]
    )
    # the same pose as UR's x, y, z, rx, ry, rz
    assert main([*args, "--joint-pose", "0.55,-0.25,0.15,0,0,0"]) == 0


def test_a_joint_pose_that_does_not_fit_the_demonstration_is_refused(tmp_path, capsys):
    # extra.joint without extra.T_world_joint used to put the joint at the world origin
    path = tmp_path / "d.csv"
    path.write_text(_doc_example_csv(), encoding="utf-8")
    out = tmp_path / "s.json"
    assert main(["learn", str(path), "--out", str(out), "--joint-pose", "0,0,0,1,0,0,0"]) == 1
    err = capsys.readouterr().err
    assert "--joint-pose" in err and "mm" in err and not out.exists()


def _rtde_log(demo, path: Path, *, sep: str = ",") -> None:  # type: ignore[no-untyped-def]
    """``demo`` as an RTDE-like log: other names, rotation vectors, extra columns."""
    rv = rotvec_from_quat_wxyz(demo.quat_wxyz)
    cols = ["timestamp", *(f"actual_TCP_pose_{i}" for i in range(6)), "safety_mode"]
    cols += [f"actual_TCP_force_{i}" for i in range(6)]
    table = np.column_stack(
        [demo.t + 1234.5, demo.position, rv, np.ones(demo.n_samples), demo.wrench]
    )
    lines = [sep.join(cols)] + [sep.join(map(repr, row)) for row in table.tolist()]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


@pytest.mark.parametrize("sep", [",", " "])
def test_an_rtde_log_with_a_column_mapping_learns_the_same_skill_as_the_native_file(tmp_path, sep):
    demo = _demo()
    wrench = np.zeros((demo.n_samples, 6))
    wrench[:, 2] = -5.0
    demo = demo.with_wrench(wrench)
    native = tmp_path / "native.csv"
    save_demonstration(demo, native)
    log = tmp_path / "rtde.csv"
    _rtde_log(demo, log, sep=sep)
    T = Pose.from_dict(demo.metadata.extra["T_world_joint"])
    pose_flag = ",".join(repr(float(v)) for v in [*T.position, *T.quat_wxyz])
    assert main(["learn", str(native), "--out", str(tmp_path / "a.json")]) == 0
    mapping = "t=timestamp,pose=actual_TCP_pose_{i},wrench=actual_TCP_force_{i}"
    args = ["learn", str(log), "--out", str(tmp_path / "b.json"), "--columns", mapping]
    assert main([*args, "--joint", "default", "--joint-pose", pose_flag]) == 0
    a, b = load_skill(tmp_path / "a.json"), load_skill(tmp_path / "b.json")
    assert a.joint == b.joint and a.replay_mean_force_n == b.replay_mean_force_n
    da, db = a.dmp.to_dict(), b.dmp.to_dict()
    ra, rb = a.dmp.rollout(0.01), b.dmp.rollout(0.01)
    assert abs(a.dmp.tau - b.dmp.tau) < 1e-9
    np.testing.assert_allclose(rb.position, ra.position, atol=1e-9)
    np.testing.assert_allclose(np.abs(np.sum(rb.quat_wxyz * ra.quat_wxyz, axis=1)), 1.0, atol=1e-12)
    assert da.keys() == db.keys()


def test_an_xyzw_quaternion_group_is_read_in_its_order(tmp_path):
    demo = _demo()
    q = quat_xyzw_from_wxyz(demo.quat_wxyz)
    table = np.column_stack([demo.t, demo.position, q])
    head = "time,px,py,pz,q0,q1,q2,q3"
    path = tmp_path / "ros.csv"
    path.write_text(head + "\n" + "\n".join(",".join(map(repr, r)) for r in table.tolist()) + "\n")
    T = Pose.from_dict(demo.metadata.extra["T_world_joint"])
    pose_flag = ",".join(repr(float(v)) for v in [*T.position, *T.quat_wxyz])
    base = ["learn", str(path), "--joint", "default", "--joint-pose", pose_flag]
    mapping = "t=time,x=px,y=py,z=pz,quat=q{i}"
    ok = [*base, "--out", str(tmp_path / "a.json"), "--columns", mapping, "--quat-order", "xyzw"]
    assert main(ok) == 0
    # read as wxyz, the same columns are another (wrong) rotation: refused by the goal check
    assert main([*base, "--out", str(tmp_path / "b.json"), "--columns", mapping]) == 1


def test_a_column_mapping_naming_a_missing_column_says_which(tmp_path, capsys):
    path = tmp_path / "log.csv"
    _rtde_log(_demo().with_wrench(np.zeros((2501, 6))), path)
    args = [
        "learn",
        str(path),
        "--columns",
        "t=time,pose=actual_TCP_pose_{i}",
        "--joint",
        "default",
    ]
    assert main([*args, "--joint-pose", "0,0,0,1,0,0,0"]) == 1
    err = capsys.readouterr().err
    assert "'time'" in err and "timestamp" in err


# --- item 5: preprocessing, the reproduction bound -----------------------------------


@pytest.mark.parametrize("seed", [10, 11])  # the bound was tuned on seeds 0, 1, 2
def test_a_noisy_demonstration_is_refused_and_learns_with_the_lowpass(tmp_path, capsys, seed):
    path = tmp_path / "noisy.csv"
    save_demonstration(_demo(seed), path)
    out = tmp_path / "s.json"
    assert main(["learn", str(path), "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "--lowpass-hz" in err and "--force" in err and "exceeds the bound" in err
    assert not out.exists()
    assert main(["learn", str(path), "--out", str(out), "--lowpass-hz", "5", "--json"]) == 0
    s = _strict_json(capsys.readouterr().out)
    assert isinstance(s, dict)
    assert s["rms_position_error_mm"] <= REPRODUCTION_BOUND.rms_position_mm
    assert s["max_angle_error_deg"] <= REPRODUCTION_BOUND.max_angle_deg
    assert s["lowpass_hz"] == 5.0 and load_skill(out).metadata["preprocessing"]["lowpass_hz"] == 5.0


def test_force_writes_a_poor_skill_and_says_so(tmp_path, capsys):
    path = tmp_path / "noisy.csv"
    save_demonstration(_demo(12), path)
    out = tmp_path / "s.json"
    assert main(["learn", str(path), "--out", str(out), "--force"]) == 0
    text = capsys.readouterr().out
    assert out.exists() and "WARNING" in text and "exceeds the bound" in text


def test_the_clean_demonstration_learns_exactly_as_without_preprocessing():
    demo = _demo()
    jp = joint_params(CrossLapJoint())
    T = Pose.from_dict(demo.metadata.extra["T_world_joint"])
    from timbertwin.dmp import CartesianDMP

    plain = CartesianDMP.fit(demo.t, demo.position, demo.quat_wxyz, n_basis=50)
    learned = learn_skill(demo, joint=jp, T_world_joint=T, preprocessing=Preprocessing())
    assert learned.skill.dmp.to_dict() == plain.to_dict()
    assert learned.problems == ()
    assert learned.reproduction.rms_position_mm < 0.05


def test_the_reproduction_error_is_measured_against_the_recording(tmp_path):
    # A noisy recording learned with a heavy filter is compared with what was recorded,
    # not with the filtered copy: its own noise (0.52 mm RMS) is a floor.
    demo = _demo(13)
    jp = joint_params(CrossLapJoint())
    T = Pose.from_dict(demo.metadata.extra["T_world_joint"])
    learned = learn_skill(
        demo, joint=jp, T_world_joint=T, preprocessing=Preprocessing(lowpass_hz=5)
    )
    assert 0.4 < learned.reproduction.rms_position_mm < REPRODUCTION_BOUND.rms_position_mm
    assert math.isfinite(learned.goal_mismatch_mm)


def test_the_learn_service_takes_the_same_path_and_bound():
    from timbertwin.twin.services import ServiceContext
    from timbertwin.twin.skill_services import LearnRequest, LearnService

    demo = _demo(14)
    T = Pose.from_dict(demo.metadata.extra["T_world_joint"])
    request = LearnRequest(demonstration=demo, joint=joint_params(CrossLapJoint()), T_world_joint=T)
    refused = LearnService()(ServiceContext(robot=None), request)
    assert not refused.ok and refused.skill is None and "exceeds the bound" in refused.message
    filtered = replace(request, preprocessing=Preprocessing(lowpass_hz=5.0))
    learned = LearnService()(ServiceContext(robot=None), filtered)
    assert learned.ok and learned.skill is not None and learned.learned is not None
    assert learned.learned.reproduction.rms_position_mm <= REPRODUCTION_BOUND.rms_position_mm
