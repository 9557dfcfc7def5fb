"""Campaign report: the paper's figures redone for a run, and a self-contained HTML page.

* ``success_map.png`` — where the joints were, and which executions placed the stud,
  in the robot base frame (a campaign's cell has one robot, its base at the world
  origin: there the world frame is the base frame);
* ``trajectories.png`` — executed TCP position and orientation at five poses minus the
  rigidly re-posed demonstration, in each joint's frame, in mm and degrees (the
  paper's Fig. 9);
* ``wrench.png`` — force and torque magnitude with and without adaptation, and the
  demonstration replay (the paper's Fig. 10);
* ``peaks.png`` — peak force and torque per arm;
* ``report.html`` — the summary tables and the figures inlined (one file).

matplotlib is imported lazily (extra ``plot``) and always with the Agg backend.
"""

from __future__ import annotations

import base64
import html
import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from timbertwin.errors import ConfigurationError
from timbertwin.experiments.summary import ExecutionLike
from timbertwin.spatial import (
    FloatArray,
    Pose,
    axis_label,
    frame_phrase,
    quat_error,
    quat_make_continuous,
    quat_mul,
    quat_rotate,
    quat_slerp,
)

#: the frame of a campaign's poses: its cell's one robot stands at the world origin
#: (``robot.sim.cell.SimSceneSpec.base_pose`` is the identity), so world = robot base
BASE_FRAME = "robot base"

ARM_STYLE = {"adaptive": ("-", "tab:green"), "position": ("--", "tab:red")}


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _ts(e: Any) -> dict[str, np.ndarray]:
    ts = getattr(e, "timeseries", None)
    if callable(ts):
        ts = ts()
    return dict(ts or {})


def pick_showcase(executions: Sequence[ExecutionLike], k: int = 5) -> list[int]:
    """Indices of ``k`` executions far apart in pose, tilted ones first (as in Fig. 9)."""
    idx = sorted(
        {e.index for e in executions if e.arm == "adaptive"} or {e.index for e in executions}
    )
    if not idx:
        return []
    req = {e.index: e.request for e in executions}
    tilted = [i for i in idx if req[i].get("tilted")]
    chosen: list[int] = tilted[:2]
    pos = {i: np.asarray(req[i]["T_world_joint"]["position"]) for i in idx}
    while len(chosen) < min(k, len(idx)):
        rest = [i for i in idx if i not in chosen]
        if not chosen:
            chosen.append(rest[0])
            continue
        far = max(rest, key=lambda i: min(np.linalg.norm(pos[i] - pos[j]) for j in chosen))
        chosen.append(far)
    return chosen


def reposed_demo(
    demo_position: FloatArray, demo_quat: FloatArray, goal_tcp: Pose
) -> tuple[FloatArray, FloatArray]:
    """The demonstration re-posed rigidly with its goal: ``T = T_goal_new inv(T_goal_train)``."""
    T = goal_tcp @ Pose(demo_position[-1], demo_quat[-1]).inverse()
    p = T.position + quat_rotate(T.quat_wxyz, demo_position)
    q = quat_make_continuous(quat_mul(np.broadcast_to(T.quat_wxyz, demo_quat.shape), demo_quat))
    return p, q


#: a campaign's showcase executions by (pose index, arm)
_ByKey = dict[tuple[int, str], Any]


def _save(plt: Any, fig: Any, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _success_map_figure(plt: Any, executions: Sequence[ExecutionLike]) -> Any:
    """Joint poses over the table per arm: green placed, red not, black rim a false accept."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 5), sharex=True, sharey=True)
    for ax, arm in zip(axes, ("adaptive", "position"), strict=True):
        ex = [e for e in executions if e.arm == arm]
        ax.plot(0, 0, "ks", ms=10)
        ax.annotate("robot base", (0, 0), textcoords="offset points", xytext=(6, 6), fontsize=8)
        for e in ex:
            T = Pose.from_dict(e.request["T_world_joint"])
            ok = bool(e.ground_truth.get("placed"))
            fa = bool(e.verdict.get("accepted")) and not ok
            x, y = T.position[:2]
            d = T.rotation_matrix[:2, 0] * 0.04
            ax.plot([x - d[0], x + d[0]], [y - d[1], y + d[1]], color="0.6", lw=1)
            marker = "^" if e.request.get("tilted") else "o"
            color = "tab:green" if ok else "tab:red"
            ax.plot(x, y, marker, color=color, ms=6, mec="k" if fa else color, mew=2 if fa else 0.5)
        n_ok = sum(bool(e.ground_truth.get("placed")) for e in ex)
        ax.set_title(f"{arm}: {n_ok}/{len(ex)} placed (ground truth)")
        ax.set_aspect("equal")
        ax.set_xlabel(axis_label("x", BASE_FRAME))
        ax.grid(alpha=0.3)
    axes[0].set_ylabel(axis_label("y", BASE_FRAME))
    fig.suptitle(
        "Joint poses over the table in the robot base frame (the campaign cell's world "
        "frame): green placed, red not; ▲ tilted in six axes"
    )
    return fig


def demo_at_times(
    t: FloatArray, demo_t: FloatArray, demo_position: FloatArray, demo_quat_wxyz: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """The demonstration, sampled on its clock ``demo_t`` [s], re-sampled at the times ``t``.

    Position linearly, orientation by slerp between the neighbouring samples; before the
    first sample the first pose, after the last one (``t`` beyond the demonstration's
    duration: the press and hand-over of an execution) the last pose, held.

    Returns:
        ``(position (N, 3) [m], quat_wxyz (N, 4))`` at the ``N`` times ``t``.
    """
    t = np.asarray(t, dtype=np.float64).reshape(-1)
    td = np.asarray(demo_t, dtype=np.float64).reshape(-1)
    p = np.asarray(demo_position, dtype=np.float64)
    q = quat_make_continuous(demo_quat_wxyz)
    if len(td) == 0 or p.shape != (len(td), 3) or q.shape != (len(td), 4):
        raise ConfigurationError(
            f"a demonstration needs t (T,), position (T, 3) and quat_wxyz (T, 4) with T >= 1, "
            f"got {td.shape}, {p.shape}, {q.shape}"
        )
    if len(td) == 1:
        return np.tile(p[0], (len(t), 1)), np.tile(q[0], (len(t), 1))
    p_at = np.column_stack([np.interp(t, td, p[:, k]) for k in range(3)])
    tc = np.clip(t, td[0], td[-1])
    j = np.clip(np.searchsorted(td, tc, side="right") - 1, 0, len(td) - 2)
    u = (tc - td[j]) / (td[j + 1] - td[j])
    return p_at, quat_slerp(q[j], q[j + 1], u)


def deviation_in_joint_frame(
    position: FloatArray,
    quat_wxyz: FloatArray,
    ref_position: FloatArray,
    ref_quat_wxyz: FloatArray,
    T_world_joint: Pose,
) -> tuple[FloatArray, FloatArray]:
    """Deviation of a TCP path from a reference path (both in the world), in the joint frame.

    As ``twin.evaluation.pose_error_in_joint``, sample by sample:
    ``dp = R_joint^T (p - p_ref)`` [m] and ``dr = R_joint^T quat_error(q, q_ref)`` [rad],
    the rotation vector from the reference orientation to the executed one.

    Returns:
        ``(dp (N, 3) [m], dr (N, 3) [rad])``.
    """
    R = T_world_joint.rotation_matrix
    dp = (np.asarray(position, dtype=np.float64) - ref_position) @ R
    dr = quat_error(quat_wxyz, ref_quat_wxyz) @ R
    return np.asarray(dp, dtype=np.float64), np.asarray(dr, dtype=np.float64)


#: the six panels of the Fig. 9 analog, row by row: (component, unit, panel title)
_DEVIATION_PANELS = (
    ("Δx", "mm", "position along the joint's x"),
    ("Δy", "mm", "position along the joint's y"),
    ("Δz", "mm", "position along the joint's z (layer normal)"),
    ("rx", "deg", "rotation about the joint's x"),
    ("ry", "deg", "rotation about the joint's y"),
    ("rz", "deg", "rotation about the joint's z"),
)


def _execution_deviation(
    rec: Any, demonstration: dict[str, np.ndarray]
) -> tuple[FloatArray, FloatArray, FloatArray] | None:
    """``(t [s], dp [mm], dr [deg])`` of one execution against its re-posed demo, or None."""
    ts = _ts(rec)
    if not {"t", "measured_position", "measured_quat_wxyz"} <= ts.keys():
        return None
    if "goal_tcp" not in rec.metrics or "T_world_joint" not in rec.request:
        return None
    goal = Pose.from_dict(rec.metrics["goal_tcp"])
    p_demo, q_demo = reposed_demo(demonstration["position"], demonstration["quat_wxyz"], goal)
    td = demonstration["t"] - demonstration["t"][0]
    t = np.asarray(ts["t"], dtype=np.float64)
    p_ref, q_ref = demo_at_times(t, td, p_demo, q_demo)
    dp, dr = deviation_in_joint_frame(
        ts["measured_position"],
        ts["measured_quat_wxyz"],
        p_ref,
        q_ref,
        Pose.from_dict(rec.request["T_world_joint"]),
    )
    return t, 1e3 * dp, np.rad2deg(dr)


def _draw_deviations(
    plt: Any, panels: Any, show: list[int], by_key: _ByKey, demonstration: dict[str, np.ndarray]
) -> int:
    """One line per shown execution and arm in each of the six panels; how many were drawn."""
    colors = plt.cm.tab10(np.linspace(0, 1, 10))
    drawn = 0
    for c, i in enumerate(show):
        for arm, (ls, _) in ARM_STYLE.items():
            rec = by_key.get((i, arm))
            if rec is None or (dev := _execution_deviation(rec, demonstration)) is None:
                continue
            t, dp_mm, dr_deg = dev
            tilt = "tilted" if rec.request.get("tilted") else "level"
            label = f"execution {i}, {arm}, {tilt}"
            for k, ax in enumerate(panels):
                y = dp_mm[:, k] if k < 3 else dr_deg[:, k - 3]
                ax.plot(t, y, color=colors[c % 10], ls=ls, lw=1.1, label=label if k == 0 else None)
            drawn += 1
    if drawn:
        t_end = float(demonstration["t"][-1] - demonstration["t"][0])
        for k, ax in enumerate(panels):
            end = "end of the demonstration (held after)" if k == 0 else None
            ax.axvline(t_end, color="k", ls=":", lw=1, label=end)
    return drawn


def _label_deviation_panels(panels: Any) -> None:
    for k, (ax, (name, unit, what)) in enumerate(zip(panels, _DEVIATION_PANELS, strict=True)):
        ax.axhline(0.0, color="0.5", lw=0.6)
        ax.set_title(what, fontsize=9)
        ax.set_ylabel(f"{name} in {frame_phrase('joint')} [{unit}]")
        ax.grid(alpha=0.3)
        if k >= 3:
            ax.set_xlabel("time [s]")


def _say_in_panels(panels: Any, text: str) -> None:
    for ax in panels:
        ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes, fontsize=9)


def _trajectories_figure(
    plt: Any, show: list[int], by_key: _ByKey, demonstration: dict[str, np.ndarray] | None
) -> Any:
    """Executed TCP pose minus the re-posed demonstration, in each joint's frame (Fig. 9).

    One panel per component (Δx, Δy, Δz [mm]; rx, ry, rz [deg]), one line per shown
    execution and arm (colour: the pose, line style: the arm), the demonstration sampled
    at the execution's times and held at its last pose after its end (dotted line).
    """
    fig, axes = plt.subplots(2, 3, figsize=(14, 7.5), sharex=True)
    panels = axes.ravel()
    drawn = (
        0 if demonstration is None else _draw_deviations(plt, panels, show, by_key, demonstration)
    )
    _label_deviation_panels(panels)
    title = (
        "Executed TCP pose: deviation from the re-posed demonstration, joint frame "
        "(cf. Fig. 9)\nposition R_joint^T (p_exec - p_demo), orientation as a rotation "
        "vector; solid adaptive, dashed position control"
    )
    if drawn:
        handles, labels = panels[0].get_legend_handles_labels()
        axes[0, 2].legend(handles, labels, fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    elif demonstration is None:
        _say_in_panels(panels, "no demonstration given")
        title += "\n(no demonstration: a campaign names it by demonstration_id in its config)"
    else:
        _say_in_panels(panels, "no shown execution has\na stored TCP path and goal")
    fig.suptitle(title)
    return fig


def _shade_press(axes: Any, show: list[int], by_key: _ByKey) -> None:
    """Shade the press and hand-over: there the wrench is commanded, not met."""
    starts = [
        float(v)
        for i in show
        if (rec := by_key.get((i, "adaptive"))) is not None
        and (v := rec.metrics.get("press_start_s")) is not None
    ]
    if not starts:
        return
    end = max(
        float(_ts(by_key[(i, "adaptive")])["t"][-1]) for i in show if (i, "adaptive") in by_key
    )
    for ax in axes:
        ax.axvspan(
            min(starts),
            end,
            color="0.9",
            zorder=0,
            label="press and hand-over (commanded)" if ax is axes[0] else None,
        )


def _wrench_figure(
    plt: Any, show: list[int], by_key: _ByKey, demonstration: dict[str, np.ndarray] | None
) -> Any:
    """Force and torque magnitude per arm and the demonstration replay (Fig. 10)."""
    fig, axes = plt.subplots(2, 1, figsize=(10, 7), sharex=True)
    colors = plt.cm.tab10(np.linspace(0, 1, 10))
    _shade_press(axes, show, by_key)
    for c, i in enumerate(show):
        col = colors[c % 10]
        for arm, (ls, _) in ARM_STYLE.items():
            rec = by_key.get((i, arm))
            if rec is None:
                continue
            ts = _ts(rec)
            if "wrench_ext" not in ts:
                continue
            w = ts["wrench_ext"]
            axes[0].plot(
                ts["t"],
                np.linalg.norm(w[:, :3], axis=1),
                ls=ls,
                color=col,
                lw=1,
                label=f"{i} {arm}",
            )
            axes[1].plot(ts["t"], np.linalg.norm(w[:, 3:], axis=1), ls=ls, color=col, lw=1)
    if demonstration is not None and "wrench" in demonstration:
        td = demonstration["t"] - demonstration["t"][0]
        w = demonstration["wrench"]
        axes[0].plot(
            td,
            np.linalg.norm(w[:, :3], axis=1),
            color="k",
            ls=":",
            lw=1.5,
            label="demonstration replay",
        )
        axes[1].plot(td, np.linalg.norm(w[:, 3:], axis=1), color="k", ls=":", lw=1.5)
    axes[0].set_ylabel("|F| [N]")
    axes[1].set_ylabel("|M| [N·m]")
    axes[1].set_xlabel("time [s]")
    axes[0].legend(fontsize=7, ncol=4)
    axes[0].set_title(
        "Measured wrench: adaptive (solid) vs position control (dashed) (cf. Fig. 10)"
    )
    return fig


def _peaks_figure(plt: Any, executions: Sequence[ExecutionLike]) -> Any:
    """Box plots of the peak force and torque per execution, per arm."""
    fig, axes = plt.subplots(1, 2, figsize=(9, 4))
    arms = [a for a in ("adaptive", "position") if any(e.arm == a for e in executions)]
    for ax, key, label in (
        (axes[0], "peak_force_n", "peak |F| [N]"),
        (axes[1], "peak_torque_nm", "peak |M| [N·m]"),
    ):
        data = [[float(e.metrics.get(key, np.nan)) for e in executions if e.arm == a] for a in arms]
        data = [[v for v in d if np.isfinite(v)] for d in data]
        if any(data):
            ax.boxplot(data, tick_labels=arms)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    fig.suptitle("Peak wrench per execution")
    return fig


def write_figures(
    executions: Sequence[ExecutionLike],
    out_dir: Path,
    *,
    demonstration: dict[str, np.ndarray] | None = None,
) -> dict[str, Path]:
    """Write the PNG figures (one function per figure); returns name -> path.

    ``demonstration``: arrays ``t``, ``position``, ``quat_wxyz`` and ``wrench``.
    """
    plt = _plt()
    out_dir.mkdir(parents=True, exist_ok=True)
    show = pick_showcase(executions)
    by_key: _ByKey = {(e.index, e.arm): e for e in executions}
    figures: dict[str, Callable[[], Any]] = {
        "success_map": lambda: _success_map_figure(plt, executions),
        "trajectories": lambda: _trajectories_figure(plt, show, by_key, demonstration),
        "wrench": lambda: _wrench_figure(plt, show, by_key, demonstration),
        "peaks": lambda: _peaks_figure(plt, executions),
    }
    return {name: _save(plt, make(), out_dir / f"{name}.png") for name, make in figures.items()}


def _img(path: Path) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    alt = html.escape(path.stem)
    return f'<img src="data:image/png;base64,{data}" alt="{alt}" style="max-width:100%">'


#: What each verdict of a campaign is (docs/twin.md, "Evaluation").
VERDICT_NOTES = {
    "twin": "the twin's own (stored verdict)",
    "probe_vision": "pose + extraction probe + localization after the release",
    "probe": "pose + extraction probe",
    "paper": "section 6.2 as written: pose + 3 × replay average force",
    "floor": "pose + replay threshold with a 35 N floor (before issue 10)",
}


def _verdicts_table(summary: dict[str, Any]) -> str:
    """Every verdict of every arm against the ground truth, with the false accepts' bound."""
    rows = []
    for arm, s in summary.get("arms", {}).items():
        for name, v in s.get("verdicts", {}).items():
            c = v["confusion"]
            fr = v["false_reject_share_of_placed"]
            rows.append(
                f"<tr><td>{html.escape(arm)}</td><td>{html.escape(name)}</td>"
                f"<td>{html.escape(VERDICT_NOTES.get(name, ''))}</td>"
                f"<td>{v['accepted']}/{v['n']}</td><td>{c['false_reject']}"
                f"{'' if fr != fr else f' ({100 * fr:.1f} % of placed)'}</td>"
                f"<td>{c['false_accept']} (≤ {100 * v['false_accepts_upper95']:.2f} %, "
                "one-sided 95 %)</td></tr>"
            )
    if not rows:
        return ""
    paired = "".join(
        f"<li>{html.escape(k)}: placed by both {p['both']}, only the first {p['only_a']}, "
        f"only the second {p['only_b']}, neither {p['neither']}; exact McNemar "
        f"p = {p['p_mcnemar_exact']:.3g}</li>"
        for k, p in summary.get("paired", {}).items()
    )
    return (
        "<h2>verdicts against the ground truth</h2><table><tr><th>arm</th><th>verdict</th>"
        "<th>what it checks</th><th>accepted</th><th>false rejects</th>"
        "<th>false accepts (Clopper–Pearson bound)</th></tr>"
        + "".join(rows)
        + "</table>"
        + (f"<h2>paired comparisons (same poses)</h2><ul>{paired}</ul>" if paired else "")
    )


def write_html(
    summary: dict[str, Any], figures: dict[str, Path], path: Path, *, title: str
) -> Path:
    """One self-contained HTML page: summary tables and the inlined figures."""
    rows = []
    for arm, s in summary.get("arms", {}).items():
        lo, hi = s["success_ci95"]
        causes = ", ".join(f"{k}: {v}" for k, v in s["failures_by_cause"].items()) or "none"
        rows.append(
            "<tr>"
            f"<td>{html.escape(arm)}</td><td>{s['placed']}/{s['n']}</td>"
            f"<td>{100 * s['success_rate']:.1f} % [{100 * lo:.1f}, {100 * hi:.1f}]</td>"
            f"<td>{s['accepted']}</td><td>{s['confusion']['false_accept']}</td>"
            f"<td>{s['confusion']['false_reject']}</td>"
            f"<td>{s['peak_force_n_median']:.1f} / {s['peak_force_n_max']:.1f}</td>"
            f"<td>{s['peak_torque_nm_median']:.2f} / {s['peak_torque_nm_max']:.2f}</td>"
            f"<td>{html.escape(causes)}</td></tr>"
        )
    fa = int(summary.get("false_accepts_total", 0))
    banner = (
        f'<p style="background:#c00;color:#fff;padding:8px;font-weight:bold">'
        f"FALSE ACCEPTS: {fa} stud(s) judged placed by the twin that the physics says are not.</p>"
        if fa
        else '<p style="background:#2a2;color:#fff;padding:8px">No false accept.</p>'
    )
    ratio = summary.get("peak_force_ratio_adaptive_over_position")
    ratio_txt = (
        f"<p>Peak force, adaptive / position control, paired by pose: median "
        f"{ratio['median']:.2f}, mean {ratio['mean']:.2f} over {ratio['n_pairs']} pairs.</p>"
        if ratio
        else ""
    )
    figs = "".join(
        f"<h2>{html.escape(k.replace('_', ' '))}</h2>{_img(p)}" for k, p in figures.items()
    )
    verdict_txt = _verdicts_table(summary)
    page = f"""<!doctype html><html><head><meta charset="utf-8"><title>{html.escape(title)}</title>
<style>body{{font-family:sans-serif;max-width:1100px;margin:auto}}td,th{{border:1px solid #ccc;
padding:4px 8px}}table{{border-collapse:collapse}}</style></head><body>
<h1>{html.escape(title)}</h1>{banner}
<table><tr><th>arm</th><th>placed (ground truth)</th><th>success, 95 % Wilson CI</th>
<th>accepted by the twin</th><th>false accepts</th><th>false rejects</th>
<th>peak |F| median / max [N]</th><th>peak |M| median / max [N·m]</th>
<th>failures by cause</th></tr>
{"".join(rows)}</table>{ratio_txt}{verdict_txt}{figs}
<h2>summary (JSON)</h2><pre>{html.escape(json.dumps(summary, indent=2))}</pre></body></html>"""
    path.write_text(page, encoding="utf-8")
    return path


def report_campaign(
    store: Any, name: str, out_dir: Path, *, demonstration_id: int | None = None
) -> tuple[dict[str, Any], dict[str, Path]]:
    """Summary, figures and HTML page of the stored campaign ``name``.

    The demonstration drawn beside the executions is ``demonstration_id`` (default: the
    one whose id the campaign's configuration names, if any).

    Returns:
        ``(summary, paths)`` with paths of the figures, ``report.html`` and ``summary.json``.
    """
    from timbertwin.errors import StoreError
    from timbertwin.experiments.summary import summarize

    campaign = store.find_campaign(name)
    if campaign is None:
        names = ", ".join(c.name for c in store.campaigns()) or "none"
        raise StoreError(f"no campaign named {name!r} in {store.url} (campaigns: {names})")
    executions = store.executions(campaign.id)
    if not executions:
        raise StoreError(f"campaign {name!r} has no stored executions yet")
    summary = summarize(executions)
    summary["campaign"] = {"name": name, "id": campaign.id, "config": campaign.config}
    demo = None
    demo_id = (
        demonstration_id
        if demonstration_id is not None
        else campaign.config.get("demonstration_id")
    )
    if demo_id is not None:
        rec = store.get_demonstration(int(demo_id))
        demo = dict(rec.timeseries)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = write_figures(executions, out_dir, demonstration=demo)
    paths["report"] = write_html(
        summary, dict(paths), out_dir / "report.html", title=f"Campaign {name}"
    )
    paths["summary"] = out_dir / "summary.json"
    paths["summary"].write_text(json.dumps(summary, indent=2, default=float), encoding="utf-8")
    return summary, paths
