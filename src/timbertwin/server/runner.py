"""Assemblies and campaigns, each in a background thread of the process that runs it.

The server runs them in a worker process (:mod:`.worker`), where these classes run as
they would in the server; with ``worker="thread"`` they run in the server's process.

An assembly runs :func:`~timbertwin.twin.sim.assembly_run.run_plan_assembly` (the path
of ``timbertwin assemble``) on a :class:`LiveCell`: the simulated assembly cell whose
step robots are :class:`~timbertwin.server.live.ObservedRobot` and whose service calls
are published to the live state. Pause takes effect between steps; abort stops the
running skill at its next published sample, the collaboration prompt, or the next step,
and is recorded as ``failed`` (``kind`` ``"aborted"``). A campaign runs
:func:`~timbertwin.experiments.campaign_run.run_stored_campaign` (the path of
``timbertwin campaign``).
"""

from __future__ import annotations

import threading
import traceback
from typing import Any, Protocol

from timbertwin.design.plan import step_label
from timbertwin.errors import ConfigurationError
from timbertwin.server.jsonio import to_jsonable
from timbertwin.server.live import ObservedRobot, link_points_world, ready_robots
from timbertwin.server.progress import CampaignProgress
from timbertwin.spatial import Pose
from timbertwin.twin.services import ServiceContext, ServiceRegistry
from timbertwin.twin.sim.assembly import SimAssemblyCell, WebHuman
from timbertwin.twin.sim.assembly_run import AssemblyAborted, run_plan_assembly


class Publisher(Protocol):
    """Where a run publishes its live state: a :class:`~timbertwin.server.live.LiveState`,
    or, in a worker process, the channel to the server (:mod:`.worker`)."""

    def publish(self, **fields: Any) -> None: ...


class _WatchedRegistry(ServiceRegistry):
    """The cell's registry, telling the live state which service runs."""

    def __init__(self, inner: ServiceRegistry, on_call: Any) -> None:
        super().__init__()
        self._inner = inner
        self._on_call = on_call

    def register(self, service: Any, name: str | None = None, *, replace: bool = False) -> None:
        self._inner.register(service, name, replace=replace)

    def names(self) -> list[str]:
        return self._inner.names()

    def get(self, name: str) -> Any:
        return self._inner.get(name)

    def __contains__(self, name: object) -> bool:
        return name in self._inner

    def call(self, name: str, ctx: ServiceContext, request: Any) -> Any:
        self._on_call(name)
        return self._inner.call(name, ctx, request)


class LiveCell(SimAssemblyCell):
    """The simulated assembly cell, watched: what the page and the stream show."""

    def __init__(self, plan: Any, skill: Any, *, run: AssemblyRun, **kwargs: Any) -> None:
        super().__init__(plan, skill, **kwargs)
        self.run = run
        self.registry = _WatchedRegistry(self.registry, run.on_service)
        self._step: Any = None
        self._T_tcp_stud = Pose.identity()

    def begin_step(self, step: Any) -> ServiceContext:
        self._step = step
        ctx = super().begin_step(step)
        if ctx.robot is not None and self._state.T_world_joint is not None:
            from timbertwin.twin.skill import tcp_goal_for_joint

            T_world_base = self._bases[step.robot]
            # the stud rides on the TCP as the design has it at the goal (nominal grasp)
            T_world_goal = T_world_base @ tcp_goal_for_joint(self.joint, self._state.T_world_joint)
            self._T_tcp_stud = T_world_goal.inverse() @ step.T_world_stud_target
            ctx.robot = ObservedRobot(  # type: ignore[assignment]
                ctx.robot,
                lambda robot: self.run.on_sample(step, T_world_base, robot, self._T_tcp_stud),
                check=self.run.check_abort,
            )
        return ctx

    def _release(self, ctx: ServiceContext, request: Any) -> Any:
        """Release (the cell localizes the stud and records it as built), then publish
        the stud as measured (the twin) and the physics' ground truth."""
        step = self._step
        resp = super()._release(ctx, request)
        if step is not None:
            truth = self.released.get(int(step.index))
            built = self.built.get(str(step.stud))
            measured = None if built is None else built.T_world_measured
            self.run.on_built(step, measured, truth)
        return resp


class AssemblyRun:
    """One assembly in a background thread, its controls, and what it publishes."""

    def __init__(
        self,
        *,
        plan: Any,
        skill: Any,
        live: Publisher,
        db: str | None,
        name: str,
        plan_source: str,
        skill_source: str,
        options: dict[str, Any],
        web_human: bool = True,
    ) -> None:
        self.plan = plan
        self.skill = skill
        self.live = live
        self.db = db
        self.name = name
        self.options = options
        self._plan_source = plan_source
        self._skill_source = skill_source
        self._lock = threading.Lock()
        self._resume = threading.Event()
        self._resume.set()
        self._abort = threading.Event()
        self.status = "starting"
        self.assembly_id: int | None = None
        self.summary: dict[str, Any] | None = None
        self.error: str | None = None
        self.prompt: dict[str, Any] | None = None
        self.current: dict[str, Any] | None = None
        self.steps: dict[int, dict[str, Any]] = {}  # index -> what the page shows
        self.human: WebHuman | None = None
        self._web_human = web_human
        self._robots = ready_robots(plan)
        self._thread = threading.Thread(target=self._main, name=f"assembly-{name}", daemon=True)

    # --- controls (server threads) ---------------------------------------------------
    def start(self) -> None:
        self._thread.start()

    def pause(self) -> None:
        self._require_active("pause")
        self._resume.clear()
        self._set_status("paused" if self.status in ("running", "starting") else self.status)

    def resume(self) -> None:
        self._require_active("resume")
        self._resume.set()
        if self.status == "paused":
            self._set_status("running")

    def abort(self) -> None:
        self._require_active("abort")
        self._abort.set()
        self._resume.set()
        if self.human is not None:
            self.human.cancel()

    def answer(self, confirm: bool) -> None:
        if self.prompt is None or self.human is None:
            raise ConfigurationError("no step is waiting for the operator")
        self.prompt = None
        self._set_status("running")
        self.human.answer(confirm)

    def join(self, timeout: float | None = None) -> None:
        self._thread.join(timeout)

    @property
    def active(self) -> bool:
        return self._thread.is_alive() or self.status == "starting"

    def _require_active(self, what: str) -> None:
        if not self._thread.is_alive():
            raise ConfigurationError(f"cannot {what}: the assembly is {self.status}")

    # --- hooks (the assembly thread) -------------------------------------------------
    def check_abort(self) -> None:
        if self._abort.is_set():
            raise AssemblyAborted("abort requested from the page or the API")

    def _before_step(self, step: Any) -> None:
        while not self._resume.wait(0.1):
            self.check_abort()
        self.check_abort()
        self.current = {
            "index": int(step.index),
            "stud": str(step.stud),
            "label": step_label(step.index, step.stud),
            "mode": step.mode,
            "service": None,
        }
        self.steps[int(step.index)] = {**self.steps.get(int(step.index), {}), "state": "running"}
        self._publish()

    def on_service(self, name: str) -> None:
        if self.current is not None:
            self.current = {**self.current, "service": name}
        self._publish()

    def on_sample(self, step: Any, T_world_base: Pose, robot: Any, T_tcp_stud: Pose) -> None:
        q = robot.get_joint_positions()
        self._robots = {
            **self._robots,
            step.robot: {"joints": q.tolist(), "links_world": link_points_world(T_world_base, q)},
        }
        T_world_tcp = T_world_base @ robot.get_tcp_pose()
        moving = None
        if robot.grasped_stud() is not None:
            moving = {"stud": str(step.stud), "T": to_jsonable(T_world_tcp @ T_tcp_stud)}
        self.live.publish(
            robots=self._robots,
            wrench_ext=to_jsonable(robot.get_wrench_ext()),
            t_sim=float(robot.get_time()),
            moving=moving,
        )

    def on_built(self, step: Any, measured: Pose | None, truth: dict[str, Any] | None) -> None:
        entry = self.steps.setdefault(int(step.index), {})
        if measured is not None:
            entry["T_world_stud_measured"] = to_jsonable(measured)
        if truth is not None:
            entry["ground_truth"] = truth
        self.live.publish(moving=None)

    def _on_prompt(self, prompt: dict[str, Any]) -> None:
        self.prompt = prompt
        self._set_status("awaiting_operator")

    def _progress(self, result: Any) -> None:
        d = result.to_dict()
        last = result.attempts[-1] if result.attempts else None
        entry = self.steps.setdefault(int(result.index), {})
        entry.update(
            state=d["status"],
            message=d["message"],
            attempts=len(result.attempts),
            verdict=None if last is None else last.verdict,
            classification=None if last is None else last.classification,
        )
        self._publish()

    def _on_start(self, assembly_id: int, todo: list[Any]) -> None:
        self.assembly_id = assembly_id
        for s in todo:
            self.steps.setdefault(int(s.index), {"state": "pending"})
        self._set_status("running" if self._resume.is_set() else "paused")

    def _make_human(self, cell: Any) -> Any:
        from timbertwin.twin.sim.assembly import SimulatedHuman

        if not self._web_human:
            return SimulatedHuman(cell)
        self.human = WebHuman(self._on_prompt, on_confirm=cell.assist_by_hand)
        return self.human

    def _make_cell(self, plan: Any, skill: Any, **kwargs: Any) -> LiveCell:
        return LiveCell(plan, skill, run=self, **kwargs)

    def _main(self) -> None:
        try:
            self.summary = run_plan_assembly(
                self.plan,
                self.skill,
                db=self.db,
                name=self.name,
                plan_source=self._plan_source,
                skill_source=self._skill_source,
                progress=self._progress,
                human=self._make_human,
                make_cell=self._make_cell,
                before_step=self._before_step,
                on_start=self._on_start,
                **self.options,
            )
            self._set_status(self.summary["status"])
            failure = self.summary.get("failure")
            if failure is not None and failure.get("kind") == "aborted":
                self._set_status("aborted")
        except Exception as e:  # a refusal before the run (resume mismatch, ...)
            self.error = f"{type(e).__name__}: {e}"
            self._set_status("error")
            traceback.print_exc()
        finally:
            self.current = None
            self.prompt = None
            self._publish()

    # --- state -----------------------------------------------------------------------
    def _set_status(self, status: str) -> None:
        with self._lock:
            self.status = status
        self._publish()

    def state(self) -> dict[str, Any]:
        """What ``GET /api/assembly`` answers and the stream carries."""
        return {
            "name": self.name,
            "assembly_id": self.assembly_id,
            "status": self.status,
            "current": self.current,
            "prompt": self.prompt,
            # copies: the entries change while a stream (or the worker's sender) reads
            "steps": {str(k): dict(v) for k, v in sorted(self.steps.items())},
            "error": self.error,
            "summary": None
            if self.summary is None
            else {k: v for k, v in self.summary.items() if k != "ran_now"},
        }

    def _publish(self) -> None:
        self.live.publish(assembly=self.state(), robots=self._robots)


class CampaignRun(CampaignProgress):
    """One campaign in a background thread; progress counted as executions are stored."""

    def __init__(
        self,
        *,
        skill: Any,
        db: str | None,
        options: dict[str, Any],
        on_change: Any = None,
    ) -> None:
        super().__init__(options)
        self.skill = skill
        self.db = db
        self._on_change = on_change
        self._thread = threading.Thread(target=self._main, name="campaign", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def join(self, timeout: float | None = None) -> None:
        self._thread.join(timeout)

    @property
    def active(self) -> bool:
        return self._thread.is_alive()

    def _on_result(self, spec: Any, outcome: Any) -> None:
        self.done += 1
        if self._on_change is not None:
            self._on_change(self)

    def _main(self) -> None:
        from timbertwin.experiments.campaign_run import run_stored_campaign

        try:
            self.summary = run_stored_campaign(
                self.skill, db=self.db, progress=False, on_result=self._on_result, **self.options
            )
            self.status = "finished"
        except Exception as e:
            self.error = f"{type(e).__name__}: {e}"
            self.status = "error"
