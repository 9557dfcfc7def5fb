"""The assembly report: per step the attempts, force and torque plots, the schedule."""

import pytest

pytest.importorskip("matplotlib")

from timbertwin.experiments.assembly_report import write_assembly_report


def _schedule():
    steps = [
        {"index": 0, "stud": "S0", "robot": "a", "start_s": 0.0, "duration_s": 20.0},
        {"index": 1, "stud": "S1", "robot": "b", "start_s": 0.0, "duration_s": 30.0},
    ]
    return {"sequential_s": 50.0, "two_robots_s": 30.0, "saved_share": 0.4, "steps": steps}


def test_the_report_has_a_force_plot_per_insertion_and_the_schedule(tmp_path):
    trace = {"t": [0.0, 0.5, 1.0], "force_n": [1.0, 12.0, 3.0], "torque_nm": [0.1, 0.4, 0.2]}
    steps = [
        {"index": 0, "stud": "S0", "status": "done", "attempts": [], "record": {}},
        {
            "index": 1,
            "stud": "S1",
            "status": "done",
            "attempts": [
                {"service": "insert_skill", "mode": "first", "ok": False, "verdict": {}},
                {"service": "insert_skill", "mode": "retry", "ok": True, "verdict": {}},
            ],
            "record": {"wrench": [trace, trace], "robot_contact_count": 0},
        },
    ]
    summary = {
        "assembly": "x",
        "false_accepts": 0,
        "robot_contacts": 0,
        "robot_contact_steps": [],
        "sim_time_s": 12.0,
        "schedule": _schedule(),
    }
    out = write_assembly_report(summary, {"studs": [], "steps": []}, steps, tmp_path / "r")
    html = out["report"].read_text()
    assert (tmp_path / "r" / "wrench_step02.png").stat().st_size > 1000
    assert not (tmp_path / "r" / "wrench_step01.png").exists()  # a place step: no insertion
    assert (tmp_path / "r" / "schedule.png").stat().st_size > 1000
    assert "measured force and torque" in html and html.count('alt="force and torque"') == 1
    assert "Robot contacts" in html and "two robots at once" in html


def test_a_step_no_robot_reaches_says_so_in_its_row(tmp_path):
    steps = [
        {"index": 0, "stud": "S0", "status": "done", "attempts": [], "record": {}},
        {
            "index": 1,
            "stud": "S1",
            "status": "failed",
            "attempts": [],
            "record": {},
            "message": "cannot start: no robot of the plan reaches it: ...",
        },
    ]
    plan = {"studs": [], "steps": [{"index": 0, "robot": "ur10e_a"}, {"index": 1, "robot": None}]}
    summary = {
        "assembly": "x",
        "false_accepts": 0,
        "robot_contacts": 0,
        "robot_contact_steps": [],
        "sim_time_s": 1.0,
    }
    html = write_assembly_report(summary, plan, steps, tmp_path / "r")["report"].read_text()
    assert "<td>ur10e_a</td>" in html and "<td>none reaches it</td>" in html
    assert "<td>None</td>" not in html


def test_the_deviation_figure_follows_the_order_the_steps_were_built_in(tmp_path):
    from timbertwin.experiments.assembly_report import build_rank

    # two robots at once: step 5 ran second; a step off the timeline comes after
    assert build_rank([0, 1, 5, 7], [0, 5, 1]) == {0: 0, 5: 1, 1: 2, 7: 3}
    assert build_rank([0, 1], None) == {}  # the step numbers then


def test_each_steps_screws_are_in_its_row(tmp_path):
    def check(screw, **kw):
        c = {"screw": screw, "other": "S1", "ok": True, "by_hand": False}
        c.update(left_for_hand=False, inside_mm=30.0, gap_mm=0.2, reach="")
        c.update(kw)
        return c

    screws = [
        check("J01"),
        check("J02"),
        check("J24", by_hand=True, reach="out of the arm's reach"),
        check("J05", ok=False, inside_mm={"$float": "-inf"}, reach="not checked"),
    ]
    steps = [
        {"index": 0, "stud": "S0", "status": "done", "attempts": [], "record": {"screws": screws}},
        {"index": 1, "stud": "S1", "status": "done", "attempts": [], "record": {}},
    ]
    plan = {"studs": [], "steps": [{"index": 0, "robot": "ur10e_a"}, {"index": 1, "robot": "a"}]}
    summary = {"assembly": "x", "false_accepts": 0}
    page = write_assembly_report(summary, plan, steps, tmp_path / "r")["report"].read_text()
    assert "<th>screws</th>" in page
    assert "2 driven; J24 by hand" in page
    assert "J05 <b>not driven</b> (S1 is not there)" in page
