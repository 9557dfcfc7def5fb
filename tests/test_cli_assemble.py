"""`timbertwin assemble`: what it runs, what it resumes, what it refuses, how it fails.

The first three steps of the default design are ``place`` steps (checked
kinematically, no simulator), so most of these run without MuJoCo.
"""

import json
from pathlib import Path

import pytest

from timbertwin.cli import main
from timbertwin.cli._common import step_label
from timbertwin.demo.synthetic import minimum_jerk_demo
from timbertwin.dmp import CartesianDMP
from timbertwin.spatial import Pose
from timbertwin.twin.skill import Skill, joint_params, save_skill

pytest.importorskip("sqlalchemy")


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    from timbertwin.design.joint import CrossLapJoint

    d = tmp_path_factory.mktemp("assemble")
    out = d / "design"
    assert main(["design", "--out", str(out), "--no-meshes", "--no-drawing", "--json"]) == 0
    demo = minimum_jerk_demo(n_samples=200)
    dmp = CartesianDMP.fit(demo.t, demo.position, demo.quat_wxyz, n_basis=10)
    params = joint_params(CrossLapJoint())
    save_skill(Skill(dmp, params, Pose([-0.7, 0, 0.15]), 4.0, 0.3), d / "skill.json")
    save_skill(Skill(dmp, params, Pose([-0.7, 0, 0.15]), 5.0, 0.3), d / "other_skill.json")
    return d


def _assemble(files: Path, db: Path, *extra: str, plan: Path | None = None) -> int:
    """``timbertwin assemble``; the place steps kinematic (no simulator for them) unless
    ``--place-physics`` is given: these tests are about the command, not the physics."""
    plan = plan or files / "design" / "plan.json"
    mode = () if "--place-physics" in extra else ("--kinematic-place",)
    skill = str(files / "skill.json")
    return main(["assemble", str(plan), "--skill", skill, "--db", str(db), *mode, *extra])


def _json_out(capsys) -> dict:
    out = capsys.readouterr().out
    return json.loads(out)


def _step(files: Path, index: int):
    from timbertwin.cli.assemble import load_plan

    return load_plan(files / "design" / "plan.json").steps[index]


# --- item 6: --no-adaptation ------------------------------------------------------------


def test_no_adaptation_runs_the_insertion_without_force_coupling(files, tmp_path, monkeypatch):
    pytest.importorskip("mujoco")
    from timbertwin.twin.admittance import AdaptationConfig
    from timbertwin.twin.services import ServiceResponse
    from timbertwin.twin.skill_services import InsertSkillService

    seen = []

    def fake_insert(self, ctx, request):
        seen.append(request.adaptation)
        return ServiceResponse(ok=False, message="fake insertion")

    monkeypatch.setattr(InsertSkillService, "__call__", fake_insert)
    first_insert = next(
        s.index for s in (_step(files, i) for i in range(18)) if s.mode == "insert_skill"
    )
    steps = str(first_insert + 1)
    common = ("--steps", steps, "--no-collaboration", "--max-retries", "0", "--json")
    assert _assemble(files, tmp_path / "a.db", *common, "--no-adaptation") == 1
    assert seen == [None]  # pure position control: no coupling at all
    assert _assemble(files, tmp_path / "b.db", *common) == 1
    assert seen[1] == AdaptationConfig()


# --- item 7: the resume key -------------------------------------------------------------


def test_resuming_the_same_run_skips_its_completed_steps_and_runs_more(files, tmp_path, capsys):
    db = tmp_path / "r.db"
    assert _assemble(files, db, "--steps", "2", "--json") == 0
    assert [r["index"] for r in _json_out(capsys)["ran_now"]] == [0, 1]
    assert _assemble(files, db, "--steps", "3", "--json") == 0  # --steps may grow
    summary = _json_out(capsys)
    assert [r["index"] for r in summary["ran_now"]] == [2]
    assert summary["steps_completed"] == 3 and summary["status"] == "finished"


def test_a_resumed_run_keeps_the_earlier_steps_on_the_two_robots_timeline(files, tmp_path, capsys):
    db = tmp_path / "t.db"
    assert _assemble(files, db, "--steps", "2", "--json") == 0
    first = {s["index"]: s for s in _json_out(capsys)["two_robots"]["steps"]}
    assert set(first) == {0, 1}
    assert _assemble(files, db, "--steps", "3", "--json") == 0
    tr = _json_out(capsys)["two_robots"]
    again = {s["index"]: s for s in tr["steps"]}
    assert set(again) == {0, 1, 2}  # the build's timeline, not only the run's
    for i in (0, 1):  # at the times they took in the first run
        assert again[i]["start_s"] == pytest.approx(first[i]["start_s"], abs=1e-3)
        assert again[i]["duration_s"] == pytest.approx(first[i]["duration_s"], abs=1e-3)
    # the new step waits for its robot's earlier steps
    robot_2 = again[2]["robot"]
    before = [
        s["start_s"] + s["duration_s"] for i, s in again.items() if i < 2 and s["robot"] == robot_2
    ]
    assert again[2]["start_s"] >= max(before, default=0.0) - 1e-6


def test_the_structure_as_built_is_written_in_the_plans_schema_and_survives_a_resume(
    files, tmp_path, capsys
):
    db = tmp_path / "b.db"
    out = tmp_path / "as_built-x.json"
    assert _assemble(files, db, "--steps", "2", "--json", "--as-built", str(out)) == 0
    first = _json_out(capsys)
    assert first["as_built"] == str(out) and first["studs_total"] == 18
    assert first["studs_placed"] == 2 and first["studs_physics"] == 0  # two place steps
    # no physics cell ran: no robot contact, no simulated time; the schedule is the plan's
    assert first["robot_contacts"] == 0 and first["robot_contact_steps"] == []
    assert first["sim_time_s"] == 0.0
    sched = first["schedule"]
    assert len(sched["steps"]) == 18 and 0 < sched["two_robots_s"] <= sched["sequential_s"]
    built = json.loads(out.read_text())
    plan = json.loads((files / "design" / "plan.json").read_text())
    assert built["schema"] == plan["schema"] and built["as_built"]["studs_built"] == 2
    by_name = {s["name"]: s for s in built["studs"]}
    for st in plan["studs"]:  # the design frames stay; the as-built ones stand beside them
        assert by_name[st["name"]]["T_world_stud"] == st["T_world_stud"]
    s0 = by_name[plan["steps"][0]["stud"]]["as_built"]
    assert s0["measured"] and s0["source"] == "drawn" and s0["status"] == "done"
    assert 0 < s0["true_deviation_mm"] < 5 and set(s0["T_world_stud"]) >= {"origin", "x_axis"}
    # resumed: the studs built before are read back from the store, not built again
    assert _assemble(files, db, "--steps", "3", "--json", "--as-built", str(out)) == 0
    again = json.loads(out.read_text())
    s0b = {s["name"]: s for s in again["studs"]}[plan["steps"][0]["stud"]]["as_built"]
    assert s0b["T_world_stud_true"] == s0["T_world_stud_true"]
    assert again["as_built"]["studs_built"] == 3 and _json_out(capsys)["studs_placed"] == 3


def test_a_new_plan_in_the_same_folder_is_not_resumed_as_the_old_one(files, tmp_path, capsys):
    db = tmp_path / "p.db"
    folder = tmp_path / "design"  # the default name comes from this folder
    folder.mkdir()
    plan = json.loads((files / "design" / "plan.json").read_text())
    (folder / "plan.json").write_text(json.dumps(plan))
    assert _assemble(files, db, "--steps", "3", "--json", plan=folder / "plan.json") == 0
    capsys.readouterr()
    plan["studs"][0]["force_n"] += 100.0  # a new design written to the same folder
    (folder / "plan.json").write_text(json.dumps(plan, indent=1))
    assert _assemble(files, db, "--steps", "3", plan=folder / "plan.json") == 1
    captured = capsys.readouterr()
    assert "steps completed" not in captured.out
    err = captured.err
    name = "design-paper-0-kinematic-place"
    assert f"assembly '{name}' already exists with a different configuration" in err
    assert "plan (the content of the plan file): stored sha256" in err
    assert "skill" not in err.split("(", 2)[2].split(";")[0]  # only the plan differs
    assert "give another --name to start a new assembly" in err


def test_the_same_plan_reformatted_is_the_same_run(files, tmp_path, capsys):
    db = tmp_path / "f.db"
    folder = tmp_path / "design"
    folder.mkdir()
    plan = json.loads((files / "design" / "plan.json").read_text())
    (folder / "plan.json").write_text(json.dumps(plan))
    assert _assemble(files, db, "--steps", "2", plan=folder / "plan.json") == 0
    capsys.readouterr()
    (folder / "plan.json").write_text(json.dumps(plan, indent=4))
    assert _assemble(files, db, "--steps", "3", "--json", plan=folder / "plan.json") == 0
    assert [r["index"] for r in _json_out(capsys)["ran_now"]] == [2]


def test_another_skill_under_the_same_name_is_refused(files, tmp_path, capsys):
    db = tmp_path / "s.db"
    assert _assemble(files, db, "--steps", "2", "--name", "n") == 0
    capsys.readouterr()
    code = main(
        [
            "assemble",
            str(files / "design" / "plan.json"),
            "--skill",
            str(files / "other_skill.json"),
            "--db",
            str(db),
            "--name",
            "n",
            "--steps",
            "2",
        ]
    )
    assert code == 1
    err = capsys.readouterr().err
    assert "assembly 'n' already exists" in err
    assert "skill (the content of the skill file): stored sha256" in err
    assert "plan (" not in err


@pytest.mark.parametrize(
    ("flags", "named"),
    [
        (("--seed", "1"), "--seed: stored 0, now 1"),
        (("--no-adaptation",), "adaptation (--no-adaptation): stored true, now false"),
        (("--profile", "none"), '--profile: stored "paper", now "none"'),
        (("--max-retries", "3"), "--max-retries: stored 1, now 3"),
        (("--feed-pick",), "--feed-pick: stored"),
    ],
)
def test_other_options_under_the_same_name_are_refused(files, tmp_path, capsys, flags, named):
    db = tmp_path / "o.db"
    assert _assemble(files, db, "--steps", "1", "--name", "n") == 0
    capsys.readouterr()
    assert _assemble(files, db, "--steps", "1", "--name", "n", *flags) == 1
    err = capsys.readouterr().err
    assert named in err
    assert err.count("stored") == 1  # exactly the one difference


def test_an_assembly_stored_before_the_resume_key_is_refused(files, tmp_path, capsys):
    from timbertwin.store import open_store

    db = tmp_path / "old.db"
    with open_store(db) as store:  # as the previous version stored it: no hashes
        design = store.add_design("n", {}, {})
        config = {"plan": "x", "skill": "y", "steps": 3, "profile": "paper", "seed": 0}
        config |= {"max_retries": 1, "collaboration": True, "adaptation": True}
        store.create_assembly(design, "n", config)
    assert _assemble(files, db, "--steps", "1", "--name", "n") == 1
    err = capsys.readouterr().err
    assert "plan (the content of the plan file): stored not recorded, now sha256" in err


# --- item 8: steps, unreachable, crashes ------------------------------------------------


def test_more_steps_than_the_plan_has_are_refused(files, tmp_path, capsys):
    assert _assemble(files, tmp_path / "x.db", "--steps", "999") == 1
    err = capsys.readouterr().err
    assert "--steps 999: the plan" in err
    assert "has 18 steps; give a count from 1 to 18" in err
    assert _assemble(files, tmp_path / "x.db", "--steps", "0") == 1
    assert "give a count from 1 to 18" in capsys.readouterr().err


def _unreachable_plan(files: Path, tmp_path: Path, index: int) -> Path:
    plan = json.loads((files / "design" / "plan.json").read_text())
    plan["steps"][index]["robot"] = None
    plan["steps"][index]["unreachable"] = "ur10e_a cannot reach the target pose"
    path = tmp_path / "unreachable.json"
    path.write_text(json.dumps(plan))
    return path


def test_an_unreachable_first_step_says_what_would_help(files, tmp_path, capsys):
    path = _unreachable_plan(files, tmp_path, 0)
    assert _assemble(files, tmp_path / "u.db", "--steps", "3", plan=path) == 1
    err = capsys.readouterr().err
    stud = _step(files, 0).stud
    assert f"{step_label(0, stud)} is unreachable: ur10e_a cannot reach the target pose" in err
    assert "in the world frame" in err and "ur10e_a at (" in err
    assert "move the truss within their reach" in err
    assert "--steps" not in err  # running fewer steps cannot help with the first one


def test_an_unreachable_later_step_also_offers_the_steps_before_it(files, tmp_path, capsys):
    path = _unreachable_plan(files, tmp_path, 2)
    assert _assemble(files, tmp_path / "u.db", plan=path) == 1
    err = capsys.readouterr().err
    assert f"{step_label(2, _step(files, 2).stud)} is unreachable" in err
    assert "or run only the 2 steps before it with --steps 2" in err


def test_continue_on_failure_builds_past_an_unreachable_step_failed_at_once(
    files, tmp_path, capsys
):
    path = _unreachable_plan(files, tmp_path, 1)
    assert _assemble(files, tmp_path / "u.db", "--steps", "3", plan=path) == 1
    assert "--continue-on-failure builds the others" in capsys.readouterr().err
    code = _assemble(
        files, tmp_path / "c.db", "--steps", "3", "--continue-on-failure", "--json", plan=path
    )
    a = _json_out(capsys)
    assert code == 1 and a["steps_requested"] == 3 and a["steps_completed"] == 2
    by_index = {s["index"]: s for s in a["ran_now"]}
    assert by_index[0]["status"] == by_index[2]["status"] == "done"
    failed = by_index[1]
    assert failed["status"] == "failed" and len(failed["attempts"]) == 1  # no retry, no human
    assert (
        "no robot of the plan reaches it: ur10e_a cannot reach the target pose"
        in (failed["message"])
    )
    # the others are on the robots' timeline; the failed one has no place on it
    timeline = a["two_robots"]["steps"]
    assert sorted(s["index"] for s in timeline) == [0, 2]


@pytest.mark.parametrize(
    ("exc", "code", "reason"),
    [
        (RuntimeError("the cell lost power"), 1, "RuntimeError: the cell lost power"),
        (KeyboardInterrupt(), 130, "interrupted (Ctrl-C)"),
    ],
)
def test_a_crash_is_recorded_as_failed_and_a_later_run_resumes(
    files, tmp_path, capsys, monkeypatch, exc, code, reason
):
    from timbertwin.store import open_store
    from timbertwin.twin.sim.assembly import KinematicCheckService

    real = KinematicCheckService.__call__
    calls = []

    def crash_on_second(self, ctx, request):
        calls.append(1)
        if len(calls) == 2:
            raise exc
        return real(self, ctx, request)

    monkeypatch.setattr(KinematicCheckService, "__call__", crash_on_second)
    db = tmp_path / "c.db"
    assert _assemble(files, db, "--steps", "3", "--json", "--name", "c") == code
    captured = capsys.readouterr()
    summary = json.loads(captured.out)  # the summary is printed, as valid JSON
    assert summary["status"] == "failed"
    assert summary["failure"]["step"] == 1 and summary["failure"]["reason"] == reason
    assert [r["index"] for r in summary["ran_now"]] == [0]
    assert f"failed at {step_label(1, _step(files, 1).stud)}: {reason}" in captured.err
    with open_store(db) as store:
        record = store.find_assembly("c")
        assert record is not None and record.status == "failed"
        assert record.summary is not None and record.summary["failure"]["reason"] == reason
        events = store.events(assembly_id=record.id)
        assert any(e.message == "failed" and e.data["reason"] == reason for e in events)
    monkeypatch.setattr(KinematicCheckService, "__call__", real)
    assert _assemble(files, db, "--steps", "3", "--json", "--name", "c") == 0
    again = _json_out(capsys)
    assert again["status"] == "finished" and "failure" not in again
    assert [r["index"] for r in again["ran_now"]] == [1, 2]
    with open_store(db) as store:
        record = store.find_assembly("c")
        assert record is not None and record.status == "finished"
        assert record.finished_at is not None


def test_place_steps_run_in_physics_by_default_and_kinematic_place_is_a_run_of_its_own(
    files, tmp_path, capsys
):
    pytest.importorskip("mujoco")
    db = tmp_path / "p.db"
    assert _assemble(files, db, "--steps", "1", "--json") == 0  # --kinematic-place
    kinematic = _json_out(capsys)
    assert kinematic["studs_physics"] == 0 and kinematic["studs_placed"] == 1
    assert kinematic["assembly"].endswith("-kinematic-place")
    assert _assemble(files, db, "--steps", "1", "--place-physics", "--json") == 0
    s = _json_out(capsys)
    assert not s["assembly"].endswith("-kinematic-place")  # not a resume of that run
    assert s["steps_completed"] == 1 and s["status"] == "finished"
    assert s["studs_physics"] == 1 and s["studs_placed_physics"] == 1
    assert s["robot_contacts"] == 0 and s["false_accepts"] == 0
    built = json.loads(Path(s["as_built"]).read_text())
    (stud,) = [b for b in built["studs"] if b.get("as_built", {}).get("measured")]
    assert stud["as_built"]["source"] == "physics" and stud["as_built"]["truth"]["placed"]
