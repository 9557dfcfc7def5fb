"""Campaign summary numbers and the report files (constructed executions)."""

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from timbertwin.experiments.summary import summarize
from timbertwin.spatial import Pose, quat_wxyz_from_axis_angle

pytest.importorskip("matplotlib")


@dataclass
class Rec:
    index: int
    arm: str
    request: dict[str, Any]
    verdict: dict[str, Any]
    ground_truth: dict[str, Any]
    metrics: dict[str, Any]
    timeseries: dict[str, np.ndarray] = field(default_factory=dict)


def _records(n=10):
    rng = np.random.default_rng(0)
    out = []
    for i in range(n):
        T = Pose([0.7 * np.cos(i), 0.7 * np.sin(i), 0.0], quat_wxyz_from_axis_angle([0, 0, 1], i))
        t = np.linspace(0, 2, 50)
        ts = {
            "t": t,
            "measured_position": T.position + np.outer(t, [0, 0, -0.01]),
            "measured_quat_wxyz": np.tile(T.quat_wxyz, (50, 1)),
            "wrench_ext": rng.normal(0, 1, (50, 6)),
        }
        for arm, placed, peak in (
            ("adaptive", i != 3, 10.0 + i),
            ("position", i % 2 == 0, 20.0 + 2 * i),
        ):
            accepted = placed
            out.append(
                Rec(
                    i,
                    arm,
                    {"T_world_joint": T.to_dict(), "tilted": i == 5},
                    {"accepted": accepted, "outcome": "success" if accepted else "force_exceeded"},
                    {"placed": placed, "seated": placed, "locked": placed},
                    {"peak_force_n": peak, "peak_torque_nm": peak / 10, "goal_tcp": T.to_dict()},
                    ts,
                )
            )
    return out


def test_summary_counts_and_paired_ratio():
    recs = _records()
    s = summarize(recs)
    a, p = s["arms"]["adaptive"], s["arms"]["position"]
    assert (a["placed"], a["n"]) == (9, 10)
    assert (p["placed"], p["n"]) == (5, 10)
    assert a["success_ci95"][0] < 0.9 < a["success_ci95"][1]
    assert a["failures_by_cause"] == {"force_exceeded": 1}
    assert s["false_accepts_total"] == 0
    expected = np.median([(10.0 + i) / (20.0 + 2 * i) for i in range(10)])
    assert s["peak_force_ratio_adaptive_over_position"]["median"] == pytest.approx(expected)


def test_a_false_accept_is_counted_and_shown_loudly(tmp_path):
    from timbertwin.experiments.report import write_figures, write_html

    recs = _records()
    recs[0].verdict = {"accepted": True, "outcome": "success"}
    recs[0].ground_truth = {"placed": False}
    s = summarize(recs)
    assert s["false_accepts_total"] == 1
    assert s["arms"]["adaptive"]["confusion"]["false_accept"] == 1
    demo = {
        "t": np.linspace(0, 2, 20),
        "position": np.zeros((20, 3)),
        "quat_wxyz": np.tile([1.0, 0, 0, 0], (20, 1)),
        "wrench": np.zeros((20, 6)),
    }
    figs = write_figures(recs, tmp_path, demonstration=demo)
    assert set(figs) == {"success_map", "trajectories", "wrench", "peaks"}
    for p in figs.values():
        assert p.stat().st_size > 10_000  # a real picture, not an empty canvas
    page = write_html(s, figs, tmp_path / "report.html", title="test")
    text = page.read_text()
    assert "FALSE ACCEPTS: 1" in text
    assert text.count("data:image/png;base64,") == 4


def test_reposed_demo_is_rigid():
    from timbertwin.experiments.report import reposed_demo

    p = np.array([[0.0, 0, 0.1], [0.0, 0, 0.0]])
    q = np.tile([1.0, 0, 0, 0], (2, 1))
    goal = Pose([1.0, 2.0, 3.0], quat_wxyz_from_axis_angle([1, 0, 0], np.pi / 2))
    pp, qq = reposed_demo(p, q, goal)
    np.testing.assert_allclose(pp[-1], goal.position, atol=1e-12)
    np.testing.assert_allclose(pp[0], [1.0, 2.0 - 0.1, 3.0], atol=1e-12)
    np.testing.assert_allclose(np.abs(qq[-1] @ goal.quat_wxyz), 1.0, atol=1e-12)


def test_the_success_map_names_the_frame_of_its_axes(tmp_path, monkeypatch):
    from matplotlib.figure import Figure

    from timbertwin.experiments.report import write_figures

    labels = {}
    original = Figure.savefig

    def record(fig, fname, *args, **kwargs):
        labels[Path(fname).stem] = [(ax.get_xlabel(), ax.get_ylabel()) for ax in fig.axes]
        return original(fig, fname, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", record)
    write_figures(_records(3), tmp_path)
    (x_left, y_left), (x_right, _) = labels["success_map"]
    assert x_left == x_right == "x in the robot base frame [m]"
    assert y_left == "y in the robot base frame [m]"
    assert labels["trajectories"][0][1].endswith("in the joint frame [mm]")
