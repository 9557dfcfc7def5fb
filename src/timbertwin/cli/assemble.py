"""``timbertwin assemble``: execute a design's assembly plan in the simulated cell.

Runs the plan's steps in order through the twin's sequencer: pick, approach, the
demonstrated insertion skill with force adaptation (interlocking joints, simulated in
physics), place (layered joints, checked kinematically), release, screw. A failed
insertion is retried (back out, re-grasp) and then handed to the (simulated) human
in collaboration mode. Every step is recorded in the database; running the same
``--name`` again resumes after the last completed step. See
``timbertwin.twin.sim_assembly`` for exactly what is simulated.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

from timbertwin.cli._common import add_db_option, add_json_option, print_json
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
    p.add_argument("--steps", type=int, default=None, help="run only the first N steps")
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
    """Run (or resume) an assembly; returns its summary."""
    import numpy as np

    from timbertwin.experiments.profiles import get_profile
    from timbertwin.store import open_store
    from timbertwin.twin.execution_coupling import AdaptationConfig
    from timbertwin.twin.sequencer import RetryPolicy, Sequencer
    from timbertwin.twin.sim_assembly import SimAssemblyCell, SimulatedHuman
    from timbertwin.twin.skill import load_skill

    plan = load_plan(plan_path)
    skill = load_skill(skill_path)
    prof = get_profile(profile)
    if steps is not None and steps < 1:
        raise ConfigurationError(f"--steps must be >= 1, got {steps}")
    todo = list(plan.steps[:steps] if steps else plan.steps)
    cell = SimAssemblyCell(
        plan,
        skill,
        profile=prof,
        rng=np.random.default_rng(seed),
        adaptation=AdaptationConfig() if adaptation else None,
    )
    unreachable = [s for s in todo if s.robot is None]
    if unreachable:
        s = unreachable[0]
        raise ConfigurationError(
            f"step {s.index} (stud {s.stud}) is unreachable: {s.unreachable}; "
            f"{len(unreachable)} of the {len(todo)} requested steps are (use --steps to run fewer)"
        )
    name = name or f"{plan_path.parent.name or 'plan'}-{profile}-{seed}"
    config = {
        "plan": str(plan_path),
        "skill": str(skill_path),
        "steps": len(todo),
        "profile": profile,
        "seed": seed,
        "max_retries": max_retries,
        "collaboration": collaboration,
        "adaptation": adaptation,
    }
    t0 = time.perf_counter()
    with open_store(db) as store:
        existing = store.find_assembly(name)
        if existing is None:
            design_id = store.add_design(name, json.loads(plan.to_json()), dict(plan.design))
            assembly_id = store.create_assembly(design_id, name, config)
        else:
            assembly_id = existing.id
        human = SimulatedHuman(cell) if collaboration else None
        policy = RetryPolicy(
            max_retries=max_retries, collaboration=collaboration, stop_on_failure=stop_on_failure
        )
        seq = Sequencer(
            cell, policy=policy, human=human, store=store, assembly_id=assembly_id, on_step=progress
        )
        results = seq.run(todo)
        done = store.completed_steps(assembly_id)
        status = "finished" if all(s.index in done for s in todo) else "stopped"
        summary = {
            "assembly": name,
            "assembly_id": assembly_id,
            "database": store.url,
            "steps_requested": len(todo),
            "steps_completed": len([s for s in todo if s.index in done]),
            "ran_now": [r.to_dict() for r in results],
            "status": status,
            "wall_time_s": time.perf_counter() - t0,
        }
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
    print(f"  step {r.index:3d}: {r.status.value}{extra}{msg}", flush=True)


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
            print(
                "!!! studs accepted but not seated and locked after release (ground truth): "
                f"steps {summary['lost_after_release']} !!!"
            )
    return 0 if summary["status"] == "finished" else 1
