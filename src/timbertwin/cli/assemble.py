"""``timbertwin assemble``: execute a design's assembly plan in the simulated cell.

Runs the plan's steps in order through the twin's sequencer: pick, approach, the
demonstrated insertion skill with force adaptation (interlocking joints, simulated in
physics), place (layered joints, checked kinematically), release, screw. A failed
insertion is retried (back out, re-grasp) and then handed to the (simulated) human
in collaboration mode. Every step is recorded in the database; running the same
``--name`` again resumes after the last completed step. See
``timbertwin.twin.sim.assembly`` for exactly what is simulated.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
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


#: what identifies an assembly run besides its name: resuming needs all of them equal
RESUME_KEYS: tuple[str, ...] = (
    "plan_sha256",
    "skill_sha256",
    "profile",
    "seed",
    "max_retries",
    "collaboration",
    "adaptation",
)
_RESUME_LABELS = {
    "plan_sha256": "plan (the content of the plan file)",
    "skill_sha256": "skill (the content of the skill file)",
    "profile": "--profile",
    "seed": "--seed",
    "max_retries": "--max-retries",
    "collaboration": "collaboration (--no-collaboration)",
    "adaptation": "adaptation (--no-adaptation)",
}


def _unreachable_error(plan: Any, todo: list[Any]) -> ConfigurationError:
    """Name the first unreachable step, why, and what would make it reachable."""
    unreachable = [s for s in todo if s.robot is None]
    s = unreachable[0]
    x, y, z = (float(v) for v in s.T_world_stud_target.position)
    robots = ", ".join(
        f"{r.name} at ({r.T_world_base.position[0]:.2f}, {r.T_world_base.position[1]:.2f}) m"
        for r in plan.cell.robots
    )
    hint = (
        f"its target is at ({x:.2f}, {y:.2f}, {z:.2f}) m in the world frame, the robots "
        f"are {robots}: move the truss within their reach (design a smaller truss, e.g. "
        "a shorter --span or --depth, or place it closer to the robots) and write the plan "
        "again with `timbertwin design`"
    )
    first = todo.index(s)
    if first > 0:
        hint += f", or run only the {first} steps before it with --steps {first}"
    return ConfigurationError(
        f"{step_label(s.index, s.stud)} is unreachable: {s.unreachable or 'no robot reaches it'}"
        f" ({len(unreachable)} of the {len(todo)} requested steps are unreachable); {hint}"
    )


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
) -> dict[str, Any]:
    """Run (or resume) an assembly; returns its summary.

    The assembly is stored under ``name`` (default: the plan's folder, the profile and
    the seed). Running the same name again resumes after its completed steps, if the
    plan's and the skill's content and the options of :data:`RESUME_KEYS` are the same
    (``steps`` and ``stop_on_failure`` may change); otherwise it is refused
    (:class:`~timbertwin.twin.resume.ResumeMismatchError`). An exception or Ctrl-C
    during the run marks the assembly ``"failed"`` with the reason (``summary
    ["failure"]``) and ends the run: the summary is returned, with ``status``
    ``"failed"``; the next run of the name resumes it.
    """
    import numpy as np

    from timbertwin.store import open_store
    from timbertwin.twin.admittance import AdaptationConfig
    from timbertwin.twin.resume import check_resumable, sha256_of_json
    from timbertwin.twin.sequencer import RetryPolicy, Sequencer
    from timbertwin.twin.sim.assembly import SimAssemblyCell, SimulatedHuman
    from timbertwin.twin.sim.profiles import get_profile
    from timbertwin.twin.skill import load_skill

    plan = load_plan(plan_path)
    skill = load_skill(skill_path)
    prof = get_profile(profile)
    n_plan = len(plan.steps)
    if steps is not None and not 1 <= steps <= n_plan:
        raise ConfigurationError(
            f"--steps {steps}: the plan {plan_path} has {n_plan} steps; give a count from 1 "
            f"to {n_plan}, or leave --steps out to run them all"
        )
    todo = list(plan.steps[:steps] if steps else plan.steps)
    cell = SimAssemblyCell(
        plan,
        skill,
        profile=prof,
        rng=np.random.default_rng(seed),
        adaptation=AdaptationConfig() if adaptation else None,
    )
    if any(s.robot is None for s in todo):
        raise _unreachable_error(plan, todo)
    name = name or f"{plan_path.parent.name or 'plan'}-{profile}-{seed}"
    plan_dict = json.loads(plan.to_json())
    config = {
        "plan": str(plan_path),
        "skill": str(skill_path),
        "plan_sha256": sha256_of_json(plan_dict),
        "skill_sha256": sha256_of_json(skill.to_dict()),
        "steps": len(todo),
        "profile": profile,
        "seed": seed,
        "max_retries": max_retries,
        "collaboration": collaboration,
        "adaptation": adaptation,
        "stop_on_failure": stop_on_failure,
    }
    t0 = time.perf_counter()
    with open_store(db) as store:
        existing = store.find_assembly(name)
        if existing is None:
            design_id = store.add_design(name, plan_dict, dict(plan.design))
            assembly_id = store.create_assembly(design_id, name, config)
        else:
            check_resumable(
                "assembly",
                name,
                existing.config,
                config,
                keys=RESUME_KEYS,
                labels=_RESUME_LABELS,
                proceed=f"give another --name to start a new assembly (this one is in {store.url})",
            )
            assembly_id = existing.id
            if existing.status != "running":
                store.reopen_assembly(assembly_id)
        human = SimulatedHuman(cell) if collaboration else None
        policy = RetryPolicy(
            max_retries=max_retries, collaboration=collaboration, stop_on_failure=stop_on_failure
        )
        before = store.completed_steps(assembly_id)
        results: list[Any] = []

        def on_step(r: Any) -> None:
            results.append(r)
            if progress is not None:
                progress(r)

        seq = Sequencer(
            cell, policy=policy, human=human, store=store, assembly_id=assembly_id, on_step=on_step
        )
        failure: dict[str, Any] | None = None
        try:
            seq.run(todo)
        except (Exception, KeyboardInterrupt) as e:  # recorded, then reported as failed
            ran = before | {r.index for r in results}
            crashed = next((s for s in todo if s.index not in ran), None)
            interrupted = isinstance(e, KeyboardInterrupt)
            failure = {
                "step": None if crashed is None else int(crashed.index),
                "stud": None if crashed is None else str(crashed.stud),
                "kind": "interrupted" if interrupted else "error",
                "reason": "interrupted (Ctrl-C)" if interrupted else f"{type(e).__name__}: {e}",
            }
            store.add_event("assembly", "failed", failure, assembly_id=assembly_id)
        done = store.completed_steps(assembly_id)
        if failure is not None:
            status = "failed"
        else:
            status = "finished" if all(s.index in done for s in todo) else "stopped"
        summary: dict[str, Any] = {
            "assembly": name,
            "assembly_id": assembly_id,
            "database": store.url,
            "steps_requested": len(todo),
            "steps_completed": len([s for s in todo if s.index in done]),
            "ran_now": [r.to_dict() for r in results],
            "status": status,
            "wall_time_s": time.perf_counter() - t0,
        }
        if failure is not None:
            summary["failure"] = failure
        fa = sum(a.classification == "false_accept" for r in results for a in r.attempts)
        summary["false_accepts"] = fa
        # accepted and released, but the physics says the stud left its seat afterwards
        summary["lost_after_release"] = sorted(
            i for i, truth in cell.released.items() if i in done and not truth["placed"]
        )
        store.finish_assembly(
            assembly_id, {k: v for k, v in summary.items() if k != "ran_now"}, status=status
        )
    return summary


def _print_step(r: Any) -> None:
    attempts = ", ".join(
        f"{a.mode}:{'ok' if a.ok else a.verdict.get('outcome', 'failed')}" for a in r.attempts
    )
    extra = f" [{attempts}]" if attempts else ""
    msg = f" — {r.message}" if r.message else ""
    print(f"  {r.label}: {r.status.value}{extra}{msg}", flush=True)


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
