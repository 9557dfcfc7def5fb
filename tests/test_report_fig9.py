"""The report's Fig. 9 analog: executed TCP pose minus the re-posed demonstration, joint frame.

A small campaign is written to a SQLite store without MuJoCo: each execution is its
re-posed demonstration displaced by a known offset in its own joint frame, so the figure's
lines must read that offset back, in mm and degrees.
"""

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from timbertwin.spatial import (
    Pose,
    quat_angle,
    quat_mul,
    quat_wxyz_from_axis_angle,
    quat_wxyz_from_rotvec,
)

pytest.importorskip("matplotlib", reason="the report's figures need matplotlib (extra 'plot')")
pytest.importorskip("sqlalchemy", reason="the stored campaign needs the store (extra 'store')")

from timbertwin.store import open_store

TITLE = "deviation from the re-posed demonstration, joint frame (cf. Fig. 9)"
DEMO_DURATION_S = 2.0
#: the known displacement of every execution from its re-posed demonstration, joint frame
OFFSET_MM = {"adaptive": np.array([1.0, -2.0, 3.0]), "position": np.array([-0.5, 0.0, 0.25])}
ROTATION_DEG = {"adaptive": np.array([0.0, 0.0, 0.5]), "position": np.array([0.2, -0.1, 0.0])}
#: TCP goal in the joint frame: not the joint frame itself, so the two cannot be confused
T_JOINT_TCP = Pose([0.0, 0.0, 0.03], quat_wxyz_from_axis_angle([1.0, 0.0, 0.0], np.pi))


def _demo_pose(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A straight descent turning about z at a constant rate: exact under lerp and slerp."""
    s = np.clip(t, 0.0, DEMO_DURATION_S)[:, None]
    p = np.array([0.6, 0.1, 0.3]) + s * np.array([0.0, 0.02, -0.075])
    q = quat_mul(quat_wxyz_from_axis_angle([0.0, 0.0, 1.0], 0.2 * s[:, 0]), [0.0, 1.0, 0.0, 0.0])
    return p, q


def _joint_poses() -> list[tuple[Pose, bool]]:
    out = []
    for i, angle in enumerate(np.linspace(2.2, 4.0, 4)):
        tilted = i == 1
        q = quat_wxyz_from_axis_angle([0.0, 0.0, 1.0], angle + 0.3 * i)
        if tilted:
            q = quat_mul(q, quat_wxyz_from_axis_angle([1.0, 1.0, 0.0], 0.2))
        out.append((Pose([0.75 * np.cos(angle), 0.75 * np.sin(angle), 0.15], q), tilted))
    return out


def _execution(T_world_joint: Pose, arm: str) -> dict[str, Any]:
    """The demonstration re-posed to this joint, displaced by the arm's known offset."""
    t = np.arange(1, 126) * 0.02  # 2.5 s: beyond the demonstration's end, as a press is
    p_demo, q_demo = _demo_pose(t)
    goal = T_world_joint @ T_JOINT_TCP
    T = goal @ Pose(*(a[0] for a in _demo_pose(np.array([DEMO_DURATION_S])))).inverse()
    p_ref = T.transform_points(p_demo)
    q_ref = quat_mul(np.broadcast_to(T.quat_wxyz, q_demo.shape), q_demo)
    R = T_world_joint.rotation_matrix
    p = p_ref + R @ (1e-3 * OFFSET_MM[arm])
    q = quat_mul(quat_wxyz_from_rotvec(R @ np.deg2rad(ROTATION_DEG[arm])), q_ref)
    return {
        "t": t,
        "measured_position": p,
        "measured_quat_wxyz": q,
        "commanded_position": p_ref,
        "wrench_ext": np.zeros((len(t), 6)),
    }


@pytest.fixture
def stored_campaign(tmp_path: Path) -> tuple[Path, str]:
    """A four-pose, two-arm campaign and its demonstration in a SQLite file."""
    name = "fig9-campaign"
    db = tmp_path / "fig9.db"
    td = np.linspace(0.0, DEMO_DURATION_S, 201)
    p, q = _demo_pose(td)
    with open_store(db, durable=False) as store:
        demo_id = store.add_demonstration(
            "descent", {}, {"t": td, "position": p, "quat_wxyz": q, "wrench": np.zeros((201, 6))}
        )
        campaign_id = store.create_campaign(
            name, {"arms": ["adaptive", "position"], "demonstration_id": demo_id}, 1, 8
        )
        for index, (T_world_joint, tilted) in enumerate(_joint_poses()):
            for arm in ("adaptive", "position"):
                store.add_execution(
                    campaign_id,
                    index,
                    arm,
                    {"T_world_joint": T_world_joint.to_dict(), "tilted": tilted},
                    {"accepted": True, "outcome": "success"},
                    {"placed": True, "seated": True, "locked": True},
                    {
                        "goal_tcp": (T_world_joint @ T_JOINT_TCP).to_dict(),
                        "peak_force_n": 10.0,
                        "peak_torque_nm": 1.0,
                    },
                    _execution(T_world_joint, arm),
                )
    return db, name


def _report_figures(monkeypatch, db: Path, name: str, out: Path) -> dict[str, Any]:
    """Run the report on the store, keeping the figures that are saved, by file stem."""
    from matplotlib.figure import Figure

    from timbertwin.experiments.report import report_campaign

    saved: dict[str, Any] = {}
    original = Figure.savefig

    def keep(fig, fname, *args, **kwargs):
        saved[Path(fname).stem] = fig
        return original(fig, fname, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", keep)
    with open_store(db, durable=False) as store:
        _, paths = report_campaign(store, name, out)
    assert paths["trajectories"].stat().st_size > 10_000
    return saved


def test_fig9_has_six_labelled_panels_in_the_joint_frame(stored_campaign, tmp_path, monkeypatch):
    fig = _report_figures(monkeypatch, *stored_campaign, tmp_path / "out")["trajectories"]
    assert len(fig.axes) == 6
    ylabels = [ax.get_ylabel() for ax in fig.axes]
    assert ylabels == [
        "Δx in the joint frame [mm]",
        "Δy in the joint frame [mm]",
        "Δz in the joint frame [mm]",
        "rx in the joint frame [deg]",
        "ry in the joint frame [deg]",
        "rz in the joint frame [deg]",
    ]
    assert [ax.get_xlabel() for ax in fig.axes[3:]] == ["time [s]"] * 3
    assert all(ax.get_title() for ax in fig.axes)
    assert TITLE in fig._suptitle.get_text()
    legend = fig.axes[2].get_legend()
    assert legend is not None
    labels = [t.get_text() for t in legend.get_texts()]
    assert "execution 1, adaptive, tilted" in labels
    assert "execution 0, position, level" in labels
    assert "end of the demonstration (held after)" in labels


def test_fig9_lines_read_back_the_known_offset_in_mm_and_degrees(
    stored_campaign, tmp_path, monkeypatch
):
    fig = _report_figures(monkeypatch, *stored_campaign, tmp_path / "out")["trajectories"]
    dx_axis = fig.axes[0]
    lines = {ln.get_label(): ln for ln in dx_axis.get_lines() if ln.get_label()[0] != "_"}
    executions = [k for k in lines if k.startswith("execution")]
    assert len(executions) == 8  # four poses (pick_showcase shows up to five) x two arms
    by_label = {k: i for i, k in enumerate(executions)}
    for label in executions:
        arm = label.split(", ")[1]
        expected = np.concatenate([OFFSET_MM[arm], ROTATION_DEG[arm]])
        for k, ax in enumerate(fig.axes):
            data = [ln for ln in ax.get_lines() if len(ln.get_xdata()) > 2]
            y = np.asarray(data[by_label[label]].get_ydata())
            # the whole time series, past the demonstration's end (held) included
            np.testing.assert_allclose(y, expected[k], atol=1e-6, err_msg=f"{label}, panel {k}")
        t = np.asarray(lines[label].get_xdata())
        assert t[-1] > DEMO_DURATION_S


def test_without_a_demonstration_the_panels_are_labelled_and_say_why(tmp_path, monkeypatch):
    from matplotlib.figure import Figure

    from timbertwin.experiments.report import write_figures

    class Rec:
        def __init__(self, index: int, arm: str, T: Pose):
            self.index, self.arm = index, arm
            self.request = {"T_world_joint": T.to_dict(), "tilted": False}
            self.verdict = {"accepted": True, "outcome": "success"}
            self.ground_truth = {"placed": True}
            self.metrics = {"goal_tcp": T.to_dict(), "peak_force_n": 1.0, "peak_torque_nm": 0.1}
            self.timeseries = _execution(T, arm)

    saved: dict[str, Any] = {}
    original = Figure.savefig

    def keep(fig, fname, *args, **kwargs):
        saved[Path(fname).stem] = fig
        return original(fig, fname, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", keep)
    recs = [Rec(i, arm, T) for i, (T, _) in enumerate(_joint_poses()) for arm in OFFSET_MM]
    write_figures(recs, tmp_path)
    fig = saved["trajectories"]
    assert len(fig.axes) == 6
    assert all(ax.get_ylabel().endswith(("[mm]", "[deg]")) for ax in fig.axes)
    assert all("no demonstration given" in ax.texts[0].get_text() for ax in fig.axes)


def test_demo_at_times_interpolates_and_holds_the_last_pose_after_the_end():
    from timbertwin.experiments.report import demo_at_times

    td = np.array([0.0, 1.0, 2.0])
    p = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 2.0, 0.0]])
    q = quat_wxyz_from_axis_angle([0.0, 0.0, 1.0], np.array([0.0, 0.4, 1.0]))
    pp, qq = demo_at_times(np.array([0.5, 1.5, 2.0, 7.0]), td, p, -q)  # -q: the same path
    np.testing.assert_allclose(pp, [[0.5, 0, 0], [1.0, 1.0, 0], [1.0, 2.0, 0], [1.0, 2.0, 0]])
    expected = quat_wxyz_from_axis_angle([0.0, 0.0, 1.0], np.array([0.2, 0.7, 1.0, 1.0]))
    np.testing.assert_allclose(quat_angle(qq, expected), 0.0, atol=1e-12)


def test_deviation_in_joint_frame_rotates_world_differences_into_the_joint():
    from timbertwin.experiments.report import deviation_in_joint_frame

    joint = Pose([0.3, -0.2, 0.1], quat_wxyz_from_axis_angle([0.0, 0.0, 1.0], np.pi / 2))
    ref_p = np.zeros((1, 3))
    ref_q = np.array([[1.0, 0.0, 0.0, 0.0]])
    # 1 mm along world y is 1 mm along the joint's x (its x axis points along world y)
    exec_q = quat_wxyz_from_axis_angle([0.0, 1.0, 0.0], np.array([0.01]))
    dp, dr = deviation_in_joint_frame([[0.0, 1e-3, 0.0]], exec_q, ref_p, ref_q, joint)
    np.testing.assert_allclose(dp, [[1e-3, 0.0, 0.0]], atol=1e-15)
    np.testing.assert_allclose(dr, [[0.01, 0.0, 0.0]], atol=1e-12)
