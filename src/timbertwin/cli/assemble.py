"""``timbertwin assemble``: execute a design's assembly plan in the simulated cell.

Runs the plan's steps in order through the twin's sequencer: pick, approach, the
demonstrated insertion skill with force adaptation (interlocking joints, simulated in
physics), place (layered joints, the notched stud lowered into its slots in physics;
``--kinematic-place``: checked kinematically), release, screw. A failed insertion is
retried (back out, re-grasp) and then handed to the (simulated) human in
collaboration mode; a stud not seated in its slots is lifted and placed again. Every
step is recorded in the database; running the same ``--name`` again resumes after the
last completed step. See ``timbertwin.twin.sim.assembly`` for exactly what is
simulated.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from timbertwin.cli._common import add_db_option, add_json_option, print_json, step_label
from timbertwin.errors import ConfigurationError, DesignError


def add_parser(sub: Any) -> argparse.ArgumentParser:
    p: argparse.ArgumentParser = sub.add_parser(
        "assemble",
        help="execute an assembly plan in the simulated cell",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("plan", type=Path, help="plan.json written by `timbertwin design`")
    p.add_argument("--skill", type=Path, required=True, help="skill.json from `timbertwin learn`")
    add_db_option(p)
    p.add_argument("--name", default=None, help="assembly name in the database (resume key)")
    p.add_argument(
        "--steps",
        type=int,
        default=None,
        metavar="N",
        help="run only the plan's first N steps: a count, steps are numbered from 1 as in the "
        "drawing, so --steps 3 runs steps 1-3 (default: all)",
    )
    p.add_argument("--profile", default="paper", help="disturbance profile: paper, stress, none")
    p.add_argument("--seed", type=int, default=0, help="seed of the disturbances")
    p.add_argument("--max-retries", type=int, default=1, help="automatic retries per step")
    p.add_argument("--no-collaboration", action="store_true", help="never ask the human")
    p.add_argument("--no-adaptation", action="store_true", help="pure position control")
    p.add_argument("--continue-on-failure", action="store_true", help="go on after a failed step")
    p.add_argument(
        "--targets",
        choices=("as_built", "nominal"),
        default="as_built",
        help="aim each interlocking step at the receiving stud as localized after it was "
        "built (as_built, default) or at the design (nominal: the ablation)",
    )
    p.add_argument(
        "--place-physics",
        dest="place_physics",
        action="store_true",
        default=True,
        help="lay the place steps' studs in physics: the notched stud lowered onto its "
        "seat, looked at, retried if not seated, screwed where it lies (the default)",
    )
    p.add_argument(
        "--kinematic-place",
        dest="place_physics",
        action="store_false",
        help="check the place steps kinematically instead, their studs as built the "
        "design with a drawn placement error (no simulator for them; faster)",
    )
    p.add_argument(
        "--plan-studs",
        action="store_true",
        help="insert the plan's own studs in the interlocking steps (their notched "
        "geometry, mass and grasp, the skill run at the taught grasp's point) instead of "
        "the taught pair, each screwed while held; experimental: use a plan of "
        "`timbertwin design --interlock-grasp crossing` (docs/twin.md)",
    )
    p.add_argument(
        "--feed-pick",
        action="store_true",
        help="pick each interlocking step's stud from its robot's stock feed in physics "
        "and carry it to the skill's start on checked joint moves, instead of handing it "
        "into the gripper there; experimental (docs/twin.md, BENCHMARKS.md)",
    )
    p.add_argument(
        "--render",
        action="store_true",
        help="also render the build, step by step, in two views (PNG frames and GIFs in "
        "assembly-NAME/build/; about 1 s per step)",
    )
    p.add_argument(
        "--as-built",
        type=Path,
        default=None,
        metavar="PATH",
        help="where to write the structure as built, in the plan's schema "
        "(default: as_built-NAME.json beside the plan)",
    )
    add_json_option(p)
    return p


def load_plan(path: Path) -> Any:
    """Read a plan written by ``timbertwin design``; errors name the file and the problem."""
    from timbertwin.design.exchange import plan_from_dict

    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigurationError(
            f"{path}: no such plan file (make one with `timbertwin design`)"
        ) from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        raise DesignError(
            f"{path}: not valid JSON (line {e.lineno}, column {e.colno}: {e.msg})"
        ) from None
    try:
        return plan_from_dict(data)
    except DesignError as e:
        raise DesignError(f"{path}: {e}") from None
    except (KeyError, TypeError, ValueError, AttributeError) as e:
        raise DesignError(f"{path}: not a timbertwin plan: {e}") from None


def run_assembly(
    plan_path: Path,
    skill_path: Path,
    *,
    db: str | None,
    name: str | None = None,
    steps: int | None = None,
    profile: str = "paper",
    seed: int = 0,
    max_retries: int = 1,
    collaboration: bool = True,
    adaptation: bool = True,
    stop_on_failure: bool = True,
    progress: Any = None,
    targets: str = "as_built",
    as_built: Path | None = None,
    render: bool = False,
    place_physics: bool = True,
    plan_studs: bool = False,
    feed_pick: bool = False,
) -> dict[str, Any]:
    """Run (or resume) the assembly of the plan file with the skill file; returns its summary.

    ``place_physics`` (default): the place steps in physics too; False: checked
    kinematically (an assembly of its own: the default name ends in
    ``-kinematic-place``; under a name given, resuming the other mode is refused).

    ``feed_pick`` (experimental): an interlocking step's stud is picked from the stock
    feed in physics, not handed into the gripper at the skill's start (an assembly of
    its own: the default name ends in ``-feed-pick``).

    ``render``: also render the build step by step
    (:func:`timbertwin.experiments.build_render.render_build`; ``summary["render"]``).

    The structure as built goes to ``as_built`` (default: ``as_built-<name>.json``
    beside the plan; :mod:`timbertwin.twin.as_built`).

    The assembly is stored under ``name`` (default: the plan's folder, the profile and
    the seed); :func:`timbertwin.twin.sim.assembly_run.run_plan_assembly` runs it (the
    same path as ``timbertwin serve``): resuming, refusals and failures are described
    there.
    """
    from timbertwin.twin.sim.assembly_run import run_plan_assembly
    from timbertwin.twin.skill import load_skill

    plan = load_plan(plan_path)
    skill = load_skill(skill_path)
    default_name = name is None
    name = name or f"{plan_path.parent.name or 'plan'}-{profile}-{seed}"
    if targets != "as_built":
        name = name if name.endswith(f"-{targets}") else f"{name}-{targets}"
    if not place_physics and default_name:  # a name given is used as it is
        name = f"{name}-kinematic-place"
    if plan_studs and default_name:
        name = f"{name}-plan-studs"
    if feed_pick and default_name:
        name = f"{name}-feed-pick"
    summary = run_plan_assembly(
        plan,
        skill,
        db=db,
        name=name,
        targets=targets,
        place_physics=place_physics,
        plan_studs=plan_studs,
        feed_pick=feed_pick,
        as_built_path=str(as_built or plan_path.parent / f"as_built-{name}.json"),
        plan_source=str(plan_path),
        skill_source=str(skill_path),
        steps=steps,
        profile=profile,
        seed=seed,
        max_retries=max_retries,
        collaboration=collaboration,
        adaptation=adaptation,
        stop_on_failure=stop_on_failure,
        progress=progress,
    )
    summary["report"] = str(write_report(summary, plan_path.parent))
    if render:
        from timbertwin.experiments.build_render import render_build

        built = json.loads(Path(summary["as_built"]).read_text(encoding="utf-8"))
        out = plan_path.parent / f"assembly-{summary['assembly']}" / "build"
        paths = render_build(built, out)
        keep = ("build", "final")
        summary["render"] = {k: str(v) for k, v in paths.items() if k.startswith(keep)}
    return summary


def write_report(summary: dict[str, Any], folder: Path) -> Path:
    """The assembly report (:mod:`timbertwin.experiments.assembly_report`) in
    ``folder/assembly-NAME/``, from the store and the as-built file; its HTML path."""
    from timbertwin.experiments.assembly_report import write_assembly_report
    from timbertwin.store import open_store

    as_built = json.loads(Path(summary["as_built"]).read_text(encoding="utf-8"))
    with open_store(summary["database"]) as store:
        # the last record of each step (a step failed, then resumed, has several)
        records = sorted(store.steps(int(summary["assembly_id"])), key=lambda r: r.id)
        last = {int(r.step_index): dict(r.data) for r in records}
    steps = list(last.values())
    out = folder / f"assembly-{summary['assembly']}"
    return write_assembly_report(summary, as_built, steps, out)["report"]


def _print_step(r: Any) -> None:
    attempts = ", ".join(
        f"{a.mode}:{'ok' if a.ok else a.verdict.get('outcome', 'failed')}" for a in r.attempts
    )
    extra = f" [{attempts}]" if attempts else ""
    msg = f" — {r.message}" if r.message else ""
    print(f"  {r.label}: {r.status.value}{extra}{msg}", flush=True)


def _apart(tr: dict[str, Any]) -> str:
    """How far apart the two robots stayed where their steps overlapped."""
    cl = tr.get("min_clearance_m")
    if cl is not None:
        return f"the robots at least {1e3 * cl:.0f} mm apart"
    if not tr.get("concurrent_pairs"):
        return "the robots at no time at once"
    # pairs with a step of an earlier run (resumed): what it swept is not kept
    return "their clearance not measured (steps of an earlier run)"


def _screws_line(sc: dict[str, Any]) -> str:
    """``24 driven by the robots; by hand: S17 J24`` (the summary's ``screws``)."""
    out = [f"{sc.get('driven', 0)} driven by the robots"]
    for key, what in (
        ("by_hand", "by hand (no robot's screwdriver reaches them)"),
        ("left_for_hand", "LEFT FOR THE HUMAN (no robot's screwdriver reaches them)"),
        ("not_driven", "NOT DRIVEN (the layers not under them, or the robot blocked)"),
    ):
        if sc.get(key):
            out.append(f"{what}: {', '.join(sc[key])}")
    return "; ".join(out)


def run(args: argparse.Namespace) -> int:
    summary = run_assembly(
        args.plan,
        args.skill,
        db=args.db,
        name=args.name,
        steps=args.steps,
        profile=args.profile,
        seed=args.seed,
        max_retries=args.max_retries,
        collaboration=not args.no_collaboration,
        adaptation=not args.no_adaptation,
        stop_on_failure=not args.continue_on_failure,
        progress=None if args.json else _print_step,
        targets=args.targets,
        as_built=args.as_built,
        render=args.render,
        place_physics=args.place_physics,
        plan_studs=args.plan_studs,
        feed_pick=args.feed_pick,
    )
    failure = summary.get("failure")
    if args.json:
        print_json(summary)
    else:
        print(
            f"assembly {summary['assembly']}: "
            f"{summary['steps_completed']}/{summary['steps_requested']} "
            f"steps completed ({summary['status']}), database {summary['database']}"
        )
        print(
            f"studs placed (the simulation's account): {summary['studs_placed']}/"
            f"{summary['studs_total']} ({summary['studs_placed_physics']} of "
            f"{summary['studs_physics']} studs in physics); as built: "
            f"{summary.get('as_built')}; report: {summary.get('report')}"
        )
        tr = summary.get("two_robots")
        print(
            "robot contacts (physics; in place steps with --kinematic-place, their link "
            "model): "
            f"{summary.get('robot_contacts', 0)}; "
            f"simulated {summary.get('sim_time_s', float('nan')):.0f} s in physics"
        )
        sc = summary.get("screws")
        if sc:
            print(f"screws: {_screws_line(sc)}")
        if tr and tr.get("steps"):
            print(
                f"two robots at once (the steps' measured times on a shared-zone "
                f"reservation; the physics ran them one after another): "
                f"{tr['two_robots_s']:.0f} s against {tr['sequential_s']:.0f} s one at a time "
                f"({100 * tr['saved_share']:.0f} % saved); "
                f"{len(tr.get('concurrent_pairs', []))} overlapping step pairs, " + _apart(tr)
            )
        if summary["false_accepts"]:
            print(f"!!! FALSE ACCEPTS: {summary['false_accepts']} !!!")
        if summary["lost_after_release"]:
            stud_of = {r["index"]: r.get("stud") for r in summary["ran_now"]}
            lost = ", ".join(step_label(i, stud_of.get(i)) for i in summary["lost_after_release"])
            print(
                "!!! studs accepted but not seated and locked after release (ground truth): "
                f"{lost} !!!"
            )
    if failure is not None:
        where = (
            "" if failure["step"] is None else f" at {step_label(failure['step'], failure['stud'])}"
        )
        print(
            f"timbertwin assemble: failed{where}: {failure['reason']}; recorded as failed in "
            f"{summary['database']}; run the same command again to resume",
            file=sys.stderr,
        )
        return 130 if failure["kind"] == "interrupted" else 1
    return 0 if summary["status"] == "finished" else 1
