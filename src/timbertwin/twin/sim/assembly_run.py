"""One assembly run in the simulated cell, stored and resumable: the one path.

``timbertwin assemble`` and ``timbertwin serve`` both run an assembly with
:func:`run_plan_assembly`: open (or resume) its record in the store, run the plan's
steps through the :class:`~timbertwin.twin.sequencer.Sequencer` on a
:class:`~timbertwin.twin.sim.assembly.SimAssemblyCell`, record a crash, an interrupt or
an abort as ``failed`` with its reason, and return the summary. The callers differ only
in where the plan comes from, who the human of collaboration mode is, and what watches
the run (``progress``, ``before_step``, ``make_cell``).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from typing import Any

from timbertwin.design.plan import step_label
from timbertwin.errors import ConfigurationError, TimbertwinError
from timbertwin.twin.resume import check_resumable, sha256_of_json

#: what identifies an assembly run besides its name: resuming needs all of them equal
RESUME_KEYS: tuple[str, ...] = (
    "plan_sha256",
    "skill_sha256",
    "profile",
    "seed",
    "max_retries",
    "collaboration",
    "adaptation",
    "targets",
    "place_physics",
    "plan_studs",
    "feed_pick",
)
RESUME_LABELS = {
    "plan_sha256": "plan (the content of the plan file)",
    "skill_sha256": "skill (the content of the skill file)",
    "profile": "--profile",
    "seed": "--seed",
    "max_retries": "--max-retries",
    "collaboration": "collaboration (--no-collaboration)",
    "adaptation": "adaptation (--no-adaptation)",
    "targets": "--targets",
    "place_physics": "--place-physics",
    "plan_studs": "--plan-studs",
    "feed_pick": "--feed-pick",
}


class AssemblyAborted(TimbertwinError):
    """The operator aborted the assembly (raised by a ``before_step`` hook or a watcher)."""


def unreachable_error(plan: Any, todo: list[Any]) -> ConfigurationError:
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
    hint += "; --continue-on-failure builds the others, these steps failed"
    return ConfigurationError(
        f"{step_label(s.index, s.stud)} is unreachable: {s.unreachable or 'no robot reaches it'}"
        f" ({len(unreachable)} of the {len(todo)} requested steps are unreachable); {hint}"
    )


def run_plan_assembly(
    plan: Any,
    skill: Any,
    *,
    db: str | None,
    name: str,
    plan_source: str,
    skill_source: str,
    steps: int | None = None,
    profile: str = "paper",
    seed: int = 0,
    max_retries: int = 1,
    collaboration: bool = True,
    adaptation: bool = True,
    stop_on_failure: bool = True,
    progress: Callable[[Any], None] | None = None,
    human: Callable[[Any], Any] | None = None,
    make_cell: Callable[..., Any] | None = None,
    before_step: Callable[[Any], None] | None = None,
    on_start: Callable[[int, list[Any]], None] | None = None,
    targets: str = "as_built",
    as_built_path: str | None = None,
    place_physics: bool = False,
    plan_studs: bool = False,
    feed_pick: bool = False,
) -> dict[str, Any]:
    """Run (or resume) the assembly ``name`` of ``plan`` with ``skill``; returns its summary.

    Running the same name again resumes after its completed steps, if the plan's and
    the skill's content and the options of :data:`RESUME_KEYS` are the same (``steps``
    and ``stop_on_failure`` may change); otherwise it is refused
    (:class:`~timbertwin.twin.resume.ResumeMismatchError`). An exception, Ctrl-C or an
    :class:`AssemblyAborted` during the run marks the assembly ``"failed"`` with the
    reason (``summary["failure"]``, ``kind`` ``"error"``, ``"interrupted"`` or
    ``"aborted"``); the next run of the name resumes it.

    Args:
        plan, skill: the :class:`~timbertwin.design.plan.AssemblyPlan` and the
            :class:`~timbertwin.twin.skill.Skill`.
        plan_source, skill_source: where they came from (a path, a store id), recorded.
        steps: run only the plan's first ``steps`` steps (a count; None: all).
        progress: called with each finished step's
            :class:`~timbertwin.twin.sequencer.StepResult`.
        human: ``human(cell)`` -> the human of collaboration mode (default: the
            :class:`~timbertwin.twin.sim.assembly.SimulatedHuman`).
        make_cell: called like :class:`~timbertwin.twin.sim.assembly.SimAssemblyCell`
            (default: that class).
        before_step: called with each step before it runs (may block, or raise
            :class:`AssemblyAborted`).
        on_start: called with the assembly's id and the steps to run, once it is open.
        targets: ``"as_built"`` (aim each interlocking step at the receiving stud as
            localized) or ``"nominal"`` (at the design), :data:`~timbertwin.twin.sim.
            assembly.TARGETS`.
        place_physics: run the place steps in physics
            (:mod:`timbertwin.twin.sim.place_step`) instead of checking them
            kinematically with a drawn placement error.
        plan_studs: the interlocking steps insert the plan's own studs (their notched
            geometry, mass and grasp; needs ``place_physics``), not the taught pair
            (:attr:`~timbertwin.twin.sim.assembly.SimAssemblyCell.plan_studs`).
        feed_pick: an interlocking step's stud is picked from the stock feed in physics
            and carried to the skill's start
            (:attr:`~timbertwin.twin.sim.assembly.SimAssemblyCell.feed_pick`).
        as_built_path: write the structure as built there
            (:func:`~timbertwin.twin.as_built.as_built_plan`; ``summary["as_built"]``).
    """
    import numpy as np

    from timbertwin.store import open_store
    from timbertwin.twin.admittance import AdaptationConfig
    from timbertwin.twin.sequencer import RetryPolicy
    from timbertwin.twin.sim.assembly import SimAssemblyCell, SimulatedHuman
    from timbertwin.twin.sim.profiles import get_profile

    prof = get_profile(profile)
    todo = _steps_to_run(plan, steps, plan_source)
    extra: dict[str, Any] = {"plan_studs": True} if plan_studs else {}
    if feed_pick:
        extra["feed_pick"] = True
    cell = (make_cell or SimAssemblyCell)(
        plan,
        skill,
        profile=prof,
        rng=np.random.default_rng(seed),
        adaptation=AdaptationConfig() if adaptation else None,
        targets=targets,
        place_physics=place_physics,
        **extra,
    )
    if stop_on_failure and any(s.robot is None for s in todo):
        raise unreachable_error(plan, todo)
    plan_dict = json.loads(plan.to_json())
    config = {
        "plan": plan_source,
        "skill": skill_source,
        "plan_sha256": sha256_of_json(plan_dict),
        "skill_sha256": sha256_of_json(skill.to_dict()),
        "steps": len(todo),
        "profile": profile,
        "seed": seed,
        "max_retries": max_retries,
        "collaboration": collaboration,
        "adaptation": adaptation,
        "targets": targets,
        "place_physics": bool(place_physics),
        **({"plan_studs": True} if plan_studs else {}),
        **({"feed_pick": True} if feed_pick else {}),
        "stop_on_failure": stop_on_failure,
    }
    t0 = time.perf_counter()
    with open_store(db) as store:
        assembly_id = _open_assembly(store, name, plan, plan_dict, config)
        from timbertwin.twin.as_built import as_built_plan, built_records, deviations

        if hasattr(cell, "restore_built"):  # studs built by an earlier run of this assembly
            cell.restore_built(built_records(store.steps(assembly_id)))
        if hasattr(cell, "restore_timeline"):  # and where they lie on the timeline
            cell.restore_timeline(_timeline_records(store, assembly_id))
        helper: Any = None
        if hasattr(cell, "human_screws"):  # collaborative screwing, where the tool cannot
            cell.human_screws = bool(collaboration)
        if collaboration:
            helper = human(cell) if human is not None else SimulatedHuman(cell)
        policy = RetryPolicy(
            max_retries=max_retries,
            collaboration=collaboration,
            stop_on_failure=stop_on_failure,
            # a physics place step not seated is lifted and tried again, looked at anew
            recoverable=RetryPolicy.recoverable | ({"place"} if place_physics else set()),
        )
        results, failure = _run_steps(
            cell,
            store,
            assembly_id,
            todo,
            policy=policy,
            human=helper,
            progress=progress,
            before_step=before_step,
            on_start=on_start,
        )
        summary = _summary(store, name, assembly_id, todo, results, failure, cell.released, t0)
        built = as_built_plan(plan_dict, store.steps(assembly_id))
        summary.update(_built_counts(built))
        summary.update(_robot_contacts(store.steps(assembly_id)))
        summary.update(_screws(store.steps(assembly_id)))
        summary["sim_time_s"] = float(getattr(cell, "sim_time_s", math.nan))
        summary["schedule"] = _schedule(plan)
        if hasattr(cell, "two_robots"):
            summary["two_robots"] = cell.two_robots()
        summary["deviations"] = deviations(built)
        if as_built_path is not None:
            from pathlib import Path

            out = Path(as_built_path)
            out.parent.mkdir(parents=True, exist_ok=True)
            out.write_text(json.dumps(built, indent=1, allow_nan=False))
            summary["as_built"] = str(out)
        store.finish_assembly(
            assembly_id,
            {k: v for k, v in summary.items() if k != "ran_now"},
            status=summary["status"],
        )
    return summary


def _built_counts(built: dict[str, Any]) -> dict[str, Any]:
    """``studs_total``, ``studs_placed`` (in the structure after the last step, by the
    simulation's account: a physics stud seated and locked, a drawn one placed) and
    ``studs_placed_physics`` (of ``studs_physics``, those built in physics: the
    interlocking ones, and the placed ones with ``place_physics``)."""
    studs = built.get("studs", [])
    placed = physics = physics_placed = 0
    for st in studs:
        a = st.get("as_built", {})
        if not a.get("measured") or a.get("status") == "failed":
            continue
        if a.get("source") == "physics":
            physics += 1
            ok = bool(a.get("truth", {}).get("placed"))
            physics_placed += ok
            placed += ok
        else:
            placed += 1
    return {
        "studs_total": len(studs),
        "studs_placed": placed,
        "studs_physics": physics,
        "studs_placed_physics": physics_placed,
    }


def _schedule(plan: Any) -> dict[str, Any] | None:
    """The plan on its robots at once (:func:`~timbertwin.design.schedule.schedule_plan`),
    or None if it cannot be scheduled (a step without a robot)."""
    from timbertwin.design.schedule import schedule_plan
    from timbertwin.errors import ConfigurationError

    try:
        return schedule_plan(plan).to_dict()
    except ConfigurationError:
        return None


def _robot_contacts(steps: list[Any]) -> dict[str, Any]:
    """``robot_contacts``: the arm contacts of the assembly's stored steps (every run of
    it: read in the physics of interlocking steps, found by the link model in place
    steps), and ``robot_contact_steps``: the steps (numbered
    from 1) that had any."""
    total, where = 0, []
    for r in sorted(steps, key=lambda r: int(r.step_index)):
        rec = r.data.get("record") if isinstance(r.data, dict) else None
        n = int(rec.get("robot_contact_count", 0)) if isinstance(rec, dict) else 0
        if n:
            total += n
            where.append(int(r.step_index) + 1)
    return {"robot_contacts": total, "robot_contact_steps": where}


def _timeline_records(store: Any, assembly_id: int) -> list[tuple[int, dict[str, Any]]]:
    """``(index, timeline)`` of each step an earlier run completed (the sequencer skips
    them), from its stored record."""
    done = store.completed_steps(assembly_id)
    out = []
    for r in store.steps(assembly_id):
        if int(r.step_index) not in done or not isinstance(r.data, dict):
            continue
        rec = r.data.get("record")
        t = rec.get("timeline") if isinstance(rec, dict) else None
        if isinstance(t, dict) and "start_s" in t and "duration_s" in t:
            out.append((int(r.step_index), t))
    return out


def _screws(steps: list[Any]) -> dict[str, Any]:
    """``screws``: the screws of the assembly's stored steps as the cell checked them
    (:mod:`timbertwin.twin.sim.screwing`): ``driven`` (by a robot), ``by_hand`` (the
    human, where no screwdriver reaches), ``left_for_hand`` (no robot reaches it and no
    human was there: by name, ``"S17 J24"``) and ``not_driven`` (the layers not under
    it, or the step's robot blocked), each ``"stud screw"``; the largest gap between the
    layers where it was judged [mm]."""
    out: dict[str, Any] = {"driven": 0, "by_hand": [], "left_for_hand": [], "not_driven": []}
    gaps: list[float] = []
    for r in sorted(steps, key=lambda r: int(r.step_index)):
        rec = r.data.get("record") if isinstance(r.data, dict) else None
        checks = rec.get("screws", []) if isinstance(rec, dict) else []
        stud = str(r.data.get("stud", "")) if isinstance(r.data, dict) else ""
        for c in checks:
            name = f"{stud} {c['screw']}".strip()
            if c.get("gap_judged") and math.isfinite(float(c.get("gap_mm", math.nan))):
                gaps.append(abs(float(c["gap_mm"])))
            if c.get("left_for_hand"):
                out["left_for_hand"].append(name)
            elif not c.get("ok"):
                out["not_driven"].append(name)
            elif c.get("by_hand"):
                out["by_hand"].append(name)
            else:
                out["driven"] += 1
    out["max_gap_mm"] = max(gaps) if gaps else None
    return {"screws": out}


def _run_steps(
    cell: Any,
    store: Any,
    assembly_id: int,
    todo: list[Any],
    *,
    policy: Any,
    human: Any,
    progress: Callable[[Any], None] | None,
    before_step: Callable[[Any], None] | None,
    on_start: Callable[[int, list[Any]], None] | None,
) -> tuple[list[Any], dict[str, Any] | None]:
    """Run ``todo`` through a :class:`~timbertwin.twin.sequencer.Sequencer` on ``cell``;
    returns the step results and the failure record (None unless an exception or
    Ctrl-C ended the run; then it is also stored as an event)."""
    from timbertwin.twin.sequencer import Sequencer

    before = store.completed_steps(assembly_id)
    results: list[Any] = []

    def on_step(r: Any) -> None:
        results.append(r)
        if progress is not None:
            progress(r)

    seq = Sequencer(
        cell,
        policy=policy,
        human=human,
        store=store,
        assembly_id=assembly_id,
        on_step=on_step,
        before_step=before_step,
    )
    if on_start is not None:
        on_start(assembly_id, todo)
    failure: dict[str, Any] | None = None
    try:
        seq.run(todo)
    except (Exception, KeyboardInterrupt) as e:  # recorded, then reported as failed
        failure = _failure(e, todo, before | {r.index for r in results})
        store.add_event("assembly", "failed", failure, assembly_id=assembly_id)
    return results, failure


def _steps_to_run(plan: Any, steps: int | None, plan_source: str) -> list[Any]:
    """The plan's first ``steps`` steps (all for None); a count outside 1..n is refused."""
    n_plan = len(plan.steps)
    if steps is not None and not 1 <= steps <= n_plan:
        raise ConfigurationError(
            f"--steps {steps}: the plan {plan_source} has {n_plan} steps; give a count from 1 "
            f"to {n_plan}, or leave --steps out to run them all"
        )
    return list(plan.steps[:steps] if steps else plan.steps)


def _open_assembly(
    store: Any, name: str, plan: Any, plan_dict: dict[str, Any], config: dict[str, Any]
) -> int:
    """The id of assembly ``name``: created with its design, or found, checked to be
    resumable (:data:`RESUME_KEYS`) and reopened."""
    existing = store.find_assembly(name)
    if existing is None:
        design_id = store.add_design(name, plan_dict, dict(plan.design))
        return int(store.create_assembly(design_id, name, config))
    # assemblies stored before place steps could run in physics ran them kinematically
    stored = {"place_physics": False, **existing.config}
    check_resumable(
        "assembly",
        name,
        stored,
        config,
        keys=RESUME_KEYS,
        labels=RESUME_LABELS,
        proceed=f"give another --name to start a new assembly (this one is in {store.url})",
    )
    if existing.status != "running":
        store.reopen_assembly(existing.id)
    return int(existing.id)


def _failure(e: BaseException, todo: list[Any], ran: set[int]) -> dict[str, Any]:
    """What a crash, Ctrl-C or abort records: the step it hit (the first not run) and why."""
    crashed = next((s for s in todo if s.index not in ran), None)
    kind = (
        "interrupted"
        if isinstance(e, KeyboardInterrupt)
        else "aborted"
        if isinstance(e, AssemblyAborted)
        else "error"
    )
    reason = {
        "interrupted": "interrupted (Ctrl-C)",
        "aborted": f"aborted by the operator: {e}",
    }.get(kind, f"{type(e).__name__}: {e}")
    return {
        "step": None if crashed is None else int(crashed.index),
        "stud": None if crashed is None else str(crashed.stud),
        "kind": kind,
        "reason": reason,
    }


def _summary(
    store: Any,
    name: str,
    assembly_id: int,
    todo: list[Any],
    results: list[Any],
    failure: dict[str, Any] | None,
    released: dict[int, dict[str, Any]],
    t0: float,
) -> dict[str, Any]:
    """The run's summary: status, steps, wall time since ``t0`` (``time.perf_counter``),
    false accepts, studs lost after their release."""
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
    summary["false_accepts"] = sum(
        a.classification == "false_accept" for r in results for a in r.attempts
    )
    # accepted and released, but the physics says the stud left its seat afterwards
    summary["lost_after_release"] = sorted(
        i for i, truth in released.items() if i in done and not truth["placed"]
    )
    return summary
