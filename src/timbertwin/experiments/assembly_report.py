"""The assembly report: per step what ran and how it was judged, and the structure as built.

Written beside the as-built file by ``timbertwin assemble`` (and the demo): a figure of
each stud's deviation from the design in assembly order, the measured one (what the
twin knows) and the true one (the simulation's account), and a self-contained HTML page
with, per step, the robot, the services' attempts and their verdicts, the peak force and
torque of each insertion, the localization's check and the physics' ground truth.

What is not here yet: the force and torque time series of each insertion (the assembly
stores each attempt's verdict and peaks, not its series; a campaign's report draws them,
``timbertwin report``). matplotlib is imported lazily with the Agg backend.
"""

from __future__ import annotations

import html
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from timbertwin.design.plan import step_label
from timbertwin.twin.as_built import deviations


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def build_rank(steps: Sequence[int], order: Sequence[int] | None) -> dict[int, int]:
    """Step index -> its place (from 0) in the order the steps were built: ``order``
    first, then the other ``steps`` in step order; empty without ``order``."""
    place = {int(i): k for k, i in enumerate(order or ())}
    if place:
        rest = sorted({int(i) for i in steps} - set(place))
        place.update({i: len(place) + k for k, i in enumerate(rest)})
    return place


def deviation_figure(
    as_built: Mapping[str, Any],
    path: Path,
    title: str = "",
    order: Sequence[int] | None = None,
) -> Path:
    """Each built stud's deviation from its design frame, in assembly order (PNG): the
    order the steps were built in (``order``: step indices; with two robots at once it
    is not the plan's), else the step numbers."""
    plt = _plt()
    rows = deviations(as_built)
    place = build_rank([int(r["step"]) for r in rows], order)

    def at(r: Mapping[str, Any]) -> int:
        return place.get(int(r["step"]), int(r["step"])) + 1

    fig, (ax_p, ax_a) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    styles = {"physics": ("o", "tab:blue"), "drawn": ("s", "tab:gray")}
    for source, (marker, color) in styles.items():
        sel = [r for r in rows if r["source"] == source]
        if not sel:
            continue
        x = [at(r) for r in sel]
        label = "in physics" if source == "physics" else "place, kinematic (drawn error)"
        ax_p.plot(x, [r["true_deviation_mm"] for r in sel], marker, color=color, label=label)
        ax_p.plot(x, [r["deviation_mm"] for r in sel], marker, mfc="none", color=color, ms=10)
        ax_a.plot(x, [r["true_deviation_deg"] for r in sel], marker, color=color)
        ax_a.plot(x, [r["deviation_deg"] for r in sel], marker, mfc="none", color=color, ms=10)
        for r in sel:
            ax_p.annotate(r["stud"], (at(r), r["true_deviation_mm"]), fontsize=7,
                          xytext=(3, 3), textcoords="offset points")  # fmt: skip
    ax_p.set_ylabel("position deviation [mm]\n(stud centre, world frame)")
    ax_a.set_ylabel("angle deviation [°]")
    ax_a.set_xlabel(
        "built n-th (the order the steps ran in)" if place else "assembly step (numbered from 1)"
    )
    ax_p.plot([], [], "o", mfc="none", color="k", ms=10, label="as measured (localization)")
    ax_p.plot([], [], "o", color="k", label="true (simulation)")
    ax_p.legend(fontsize=8, loc="best", framealpha=0.7)
    from matplotlib.ticker import MaxNLocator

    for ax in (ax_p, ax_a):
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.grid(alpha=0.3)
        ax.set_ylim(bottom=0)
    ax_p.set_title(title or "the structure as built: deviation from the design per stud")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def wrench_figure(step: Mapping[str, Any], path: Path) -> Path | None:
    """The measured force and torque magnitudes of a step's insertion attempts (PNG), or
    None if the step has none (a place step)."""
    traces = (step.get("record") or {}).get("wrench") or []
    if not traces:
        return None
    plt = _plt()
    fig, (ax_f, ax_m) = plt.subplots(1, 2, figsize=(6.4, 1.9))
    modes = [
        a.get("mode", "") for a in step.get("attempts", []) if a.get("service") == "insert_skill"
    ]
    for k, tr in enumerate(traces):
        label = modes[k] if k < len(modes) else f"attempt {k + 1}"
        ax_f.plot(tr["t"], tr["force_n"], lw=1, label=label)
        ax_m.plot(tr["t"], tr["torque_nm"], lw=1)
    ax_f.set_ylabel("|F| [N]", fontsize=8)
    ax_m.set_ylabel("|M| [N·m]", fontsize=8)
    for ax in (ax_f, ax_m):
        ax.set_xlabel("t [s]", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    ax_f.legend(fontsize=6)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def schedule_figure(
    schedule: Mapping[str, Any],
    path: Path,
    *,
    xlabel: str = "time [s] (motion model, design.schedule)",
) -> Path:
    """The two-robot schedule (:mod:`timbertwin.design.schedule`) as a Gantt chart
    (PNG): one row per robot, each step a bar labelled with its number; below it the
    same steps one after another, for comparison. A build's timeline
    (``summary["two_robots"]``) is drawn the same way, its steps' measured times."""
    plt = _plt()
    steps = list(schedule.get("steps", []))
    robots = sorted({s["robot"] for s in steps})
    fig, ax = plt.subplots(figsize=(10, 1.2 + 0.6 * (len(robots) + 1)))
    colors = plt.get_cmap("tab10")
    for s in steps:
        y = robots.index(s["robot"])
        c = colors(y % 10)
        ax.barh(y, s["duration_s"], left=s["start_s"], color=c, edgecolor="k", height=0.6)
        ax.text(s["start_s"] + 0.5 * s["duration_s"], y, str(s["index"] + 1), ha="center",
                va="center", fontsize=7)  # fmt: skip
    t = 0.0
    y_seq = len(robots)
    for s in steps:
        c = colors(robots.index(s["robot"]) % 10)
        ax.barh(y_seq, s["duration_s"], left=t, color=c, alpha=0.45, edgecolor="k", height=0.6)
        t += s["duration_s"]
    ax.set_yticks(range(len(robots) + 1), [*robots, "one at a time"])
    ax.invert_yaxis()
    ax.set_xlabel(xlabel)
    saved = 100.0 * float(schedule.get("saved_share", 0.0))
    ax.set_title(
        f"two robots with a shared-zone reservation: {schedule.get('two_robots_s', 0):.0f} s "
        f"against {schedule.get('sequential_s', 0):.0f} s one at a time ({saved:.0f} % saved)"
    )
    ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _attempts(step: Mapping[str, Any]) -> str:
    parts = []
    for a in step.get("attempts", []):
        outcome = a.get("verdict", {}).get("outcome") or ("ok" if a.get("ok") else "failed")
        m = a.get("verdict", {}).get("metrics", {})
        peak = ""
        if "peak_force_n" in m:
            peak = f" ({m['peak_force_n']:.0f} N, {m.get('peak_torque_nm', float('nan')):.1f} N·m)"
        fa = " <b>FALSE ACCEPT</b>" if a.get("classification") == "false_accept" else ""
        parts.append(f"{html.escape(a['mode'])}: {html.escape(str(outcome))}{peak}{fa}")
    return "<br>".join(parts)


def _robot_cell(plan_step: dict[str, Any]) -> str:
    """The step's robot, or that no robot of the plan reaches it."""
    if "robot" not in plan_step:
        return ""
    r = plan_step["robot"]
    return "none reaches it" if r is None else str(r)


def _screw_not_driven(c: Mapping[str, Any]) -> str:
    """Why a screw was not driven, from its check (:mod:`timbertwin.twin.sim.screwing`)."""
    other = html.escape(str(c.get("other", "")))
    inside, gap = c.get("inside_mm"), c.get("gap_mm")
    if not isinstance(inside, (int, float)) or inside == float("-inf"):
        why = f"{other} is not there"
    elif isinstance(gap, (int, float)):
        why = f"{float(inside):.0f} mm inside {other}'s outline, gap {float(gap):+.1f} mm"
    else:
        why = f"into {other}"
    reach = c.get("reach")
    if reach and reach != "not checked":
        why += f"; the screwdriver: {html.escape(str(reach))}"
    return why


def _screws_cell(d: Mapping[str, Any]) -> str:
    """The step's screws as the cell checked them (``record["screws"]``): how many the
    robot drove, and each one by hand, left for the human or not driven, with why."""
    rec = d.get("record")
    checks = rec.get("screws") if isinstance(rec, Mapping) else None
    if not checks:
        return ""
    driven = sum(1 for c in checks if c.get("ok") and not c.get("by_hand"))
    parts = [f"{driven} driven"] if driven else []
    for c in checks:
        name = html.escape(str(c.get("screw", "")))
        if c.get("by_hand"):
            parts.append(f"{name} by hand (no robot's screwdriver reaches it)")
        elif c.get("left_for_hand"):
            parts.append(f"{name} <b>left for the human</b> (no robot's screwdriver reaches it)")
        elif not c.get("ok"):
            parts.append(f"{name} <b>not driven</b> ({_screw_not_driven(c)})")
    return "; ".join(parts)


def write_assembly_report(
    summary: Mapping[str, Any],
    as_built: Mapping[str, Any],
    steps: Sequence[Mapping[str, Any]],
    out: Path,
) -> dict[str, Path]:
    """The deviation figure and ``assembly.html`` in ``out``.

    Args:
        summary: the assembly's summary (``run_plan_assembly``).
        as_built: the structure as built (:func:`~timbertwin.twin.as_built.as_built_plan`).
        steps: the stored steps' data (``StepResult.to_dict()``), any order.
    """
    import base64

    out.mkdir(parents=True, exist_ok=True)
    timeline = (summary.get("two_robots") or {}).get("steps") or []
    order = [int(t["index"]) for t in timeline] or None
    fig = deviation_figure(as_built, out / "as_built_deviation.png", order=order)
    plan_steps = {int(s["index"]): s for s in as_built.get("steps", [])}
    studs = {s["name"]: s for s in as_built.get("studs", [])}
    rows = []
    for d in sorted(steps, key=lambda d: int(d["index"])):
        i = int(d["index"])
        ps = plan_steps.get(i, {})
        a = studs.get(d.get("stud", ""), {}).get("as_built", {})
        truth = a.get("truth") or {}
        loc = a.get("localization") or {}
        dev = (
            f"{a['true_deviation_mm']:.2f} mm / {a['true_deviation_deg']:.2f}° "
            f"(measured {a['deviation_mm']:.2f} mm)"
            if a.get("measured")
            else ""
        )
        wf = wrench_figure(d, out / f"wrench_step{i + 1:02d}.png")
        plot = (
            f'<img src="data:image/png;base64,{base64.b64encode(wf.read_bytes()).decode()}" '
            'alt="force and torque" width="420">'
            if wf is not None
            else ""
        )
        rows.append(
            "<tr>"
            f"<td>{html.escape(step_label(i, d.get('stud')))}</td>"
            f"<td>{html.escape(_robot_cell(ps))}</td>"
            f"<td>{html.escape(str(ps.get('mode', '')))}</td>"
            f"<td>{html.escape(d['status'])}</td>"
            f"<td>{_attempts(d)}</td>"
            f"<td>{html.escape(d.get('message', ''))}</td>"
            f"<td>{'' if not loc else ('ok' if loc.get('ok') else 'rejected')}</td>"
            f"<td>{'' if not truth else ('placed' if truth.get('placed') else 'NOT placed')}</td>"
            f"<td>{_screws_cell(d)}</td>"
            f"<td>{dev}</td>"
            f"<td>{plot}</td>"
            "</tr>"
        )
    img = base64.b64encode(fig.read_bytes()).decode("ascii")
    gantt = ""
    sched = summary.get("schedule")
    tr = summary.get("two_robots")
    if isinstance(tr, Mapping) and tr.get("steps"):
        g = schedule_figure(
            tr,
            out / "two_robots.png",
            xlabel="time [s] (each step's physics, and the motion model for what it does not run)",
        )
        g64 = base64.b64encode(g.read_bytes()).decode("ascii")
        cl = tr.get("min_clearance_m")
        n_pairs = len(tr.get("concurrent_pairs", []))
        if n_pairs == 0:
            apart = "No two steps of the two robots overlapped."
        elif cl is None:
            apart = (
                f"{n_pairs} pairs of steps of the two robots overlapped (what they swept is not "
                "known: steps without physics, or of an earlier run of a resumed build)."
            )
        else:
            apart = (
                f"{n_pairs} pairs of steps of the two robots overlapped; what the robots and "
                f"their studs swept in them stayed at least {1e3 * float(cl):.0f} mm apart."
            )
        gantt = (
            "<p>The build on two robots at once: each step started once its studs' "
            "predecessors were in place, its robot free and no step of the other robot "
            "in its zone (a shared-zone reservation), in the order that can start first; "
            "each step's time is the one measured in its physics (the physics ran the "
            f"steps one after another). {apart}</p>"
            f'<img src="data:image/png;base64,{g64}" alt="two robots" style="max-width:100%">'
        )
    elif isinstance(sched, Mapping) and sched.get("steps"):
        g = schedule_figure(sched, out / "schedule.png")
        g64 = base64.b64encode(g.read_bytes()).decode("ascii")
        gantt = (
            "<p>The plan on two robots at once (a schedule, not a simulation: the cell runs "
            "the steps one after another).</p>"
            f'<img src="data:image/png;base64,{g64}" alt="schedule" style="max-width:100%">'
        )
    contacts = summary.get("robot_contacts")
    if contacts is not None:
        where = summary.get("robot_contact_steps") or []
        gantt += (
            "<p>Robot contacts (the arm, the tool or the held stud touching what it must "
            "not, read in the physics at 25 Hz; in place steps checked kinematically, the "
            "link model's; each a protective stop): "
            f"<b>{int(contacts)}</b>{' at steps ' + html.escape(str(where)) if where else ''}"
            f"; simulated time {float(summary.get('sim_time_s', float('nan'))):.0f} s.</p>"
        )
    keys = ("steps_completed", "steps_requested", "status", "studs_placed", "studs_total")
    head = ", ".join(f"{k} {summary.get(k)}" for k in keys)
    fa = int(summary.get("false_accepts", 0))
    page = f"""<!doctype html><html><head><meta charset="utf-8">
<title>assembly {html.escape(str(summary.get("assembly", "")))}</title>
<style>body{{font-family:sans-serif;margin:2em}} table{{border-collapse:collapse}}
td,th{{border:1px solid #ccc;padding:3px 6px;font-size:13px;vertical-align:top}}</style>
</head><body>
<h1>assembly {html.escape(str(summary.get("assembly", "")))}</h1>
<p>{html.escape(head)}; false accepts <b>{fa}</b>. Steps are numbered from 1; positions
are in the world frame. "placed" is the simulation's ground truth (seated and locked
after the release); the localization is the twin's check after the release.</p>
<img src="data:image/png;base64,{img}" alt="as-built deviation" style="max-width:100%">
{gantt}
<table><tr><th>step</th><th>robot</th><th>mode</th><th>status</th>
<th>attempts (verdict, peak force, torque)</th><th>message</th><th>localization</th>
<th>ground truth</th><th>screws</th><th>deviation from design (true)</th>
<th>measured force and torque (insertions)</th></tr>
{"".join(rows)}
</table></body></html>"""
    (out / "assembly.html").write_text(page, encoding="utf-8")
    return {"figure": fig, "report": out / "assembly.html"}
