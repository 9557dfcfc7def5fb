"""The sequencer: runs an assembly plan step by step through the twin's services.

For each step, the cell opens a :class:`~timbertwin.twin.services.ServiceContext`,
and the sequencer calls the step's services in order by name (``pick``,
``approach``, ``insert_skill``, ``release``, ``screw``, ...), with requests that the
cell builds from the step. A failed recoverable service (the skill, judged by the
evaluation of section 6.2) goes through recovery:

1. retry, at most ``policy.max_retries`` times: ``back_out`` along the reversed path,
   ``regrasp`` the stud from the fixture, execute again;
2. collaboration mode: the step is paused and the human is asked to assist (in the
   simulated cell a simulated human realigns the receiving stud, as in the paper);
   after the human's confirmation the stud is backed out, re-grasped, and the service
   executed once more;
3. otherwise the step fails (and the assembly stops, by default).

Each finished step is written to the store; running the same assembly again resumes
after its last completed step.
"""

from __future__ import annotations

import enum
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Protocol

from timbertwin.design.plan import step_label
from timbertwin.errors import ConfigurationError, TimbertwinError
from timbertwin.twin.evaluation import GroundTruth, classify
from timbertwin.twin.services import ServiceContext, ServiceRegistry


class StepStatus(enum.StrEnum):
    DONE = "done"  # completed without help
    ASSISTED = "assisted"  # completed in collaboration mode
    FAILED = "failed"


class StepLike(Protocol):
    """What the sequencer needs of a plan step."""

    @property
    def index(self) -> int: ...

    @property
    def services(self) -> Sequence[str]: ...


@dataclass(frozen=True, kw_only=True)
class RetryPolicy:
    """How failures are handled.

    Attributes:
        max_retries: automatic re-executions (back out, re-grasp, execute) per step.
        collaboration: ask the human after the retries.
        stop_on_failure: stop the assembly at a failed step (else go on to the next).
        recoverable: services whose failure triggers recovery; a failure of any other
            service fails the step at once.
    """

    max_retries: int = 1
    collaboration: bool = True
    stop_on_failure: bool = True
    recoverable: frozenset[str] = frozenset({"insert_skill"})

    def __post_init__(self) -> None:
        if self.max_retries < 0:
            raise ConfigurationError(f"max_retries must be >= 0, got {self.max_retries}")


@dataclass(frozen=True)
class Attempt:
    """One call of a recoverable service."""

    service: str
    mode: str  # "first", "retry" or "collaboration"
    ok: bool
    verdict: dict[str, Any] = field(default_factory=dict)
    ground_truth: dict[str, Any] | None = None
    classification: str = "unknown"
    message: str = ""

    def to_dict(self) -> dict[str, Any]:
        return {
            "service": self.service,
            "mode": self.mode,
            "ok": self.ok,
            "verdict": self.verdict,
            "ground_truth": self.ground_truth,
            "classification": self.classification,
            "message": self.message,
        }


@dataclass(frozen=True)
class StepResult:
    """How a step ended: ``index`` 0-based as in the plan; people read :attr:`label`."""

    index: int
    status: StepStatus
    attempts: tuple[Attempt, ...] = ()
    message: str = ""
    stud: str = ""
    #: what the cell reports of the step when it ends (``Cell.end_step``), e.g. the
    #: as-built pose of the placed stud; stored with the step
    record: dict[str, Any] = field(default_factory=dict)

    @property
    def label(self) -> str:
        """``"step 3 (stud S05)"``, numbered from 1 (:func:`~timbertwin.design.plan.step_label`)."""
        return step_label(self.index, self.stud or None)

    def to_dict(self) -> dict[str, Any]:
        return {
            "index": self.index,
            "stud": self.stud,
            "status": self.status.value,
            "attempts": [a.to_dict() for a in self.attempts],
            "message": self.message,
            **({"record": self.record} if self.record else {}),
        }


class Cell(Protocol):
    """A cell the sequencer can run steps in (the simulated cell, a real one)."""

    registry: ServiceRegistry

    def begin_step(self, step: Any) -> ServiceContext: ...

    def request(self, service: str, step: Any, attempt: int) -> Any: ...

    def ground_truth(self, step: Any) -> GroundTruth | None: ...

    def end_step(self, step: Any) -> dict[str, Any] | None:
        """Close the step; what it returns is stored with the step (or None)."""
        ...

    # optional: ``next_step(remaining) -> step`` picks the order the steps run in


class Human(Protocol):
    """The person in collaboration mode."""

    def assist(self, ctx: ServiceContext, step: Any, reason: str) -> bool:
        """Help with ``step`` (e.g. realign the receiving stud); True once confirmed."""
        ...


class StepStore(Protocol):
    def completed_steps(self, assembly_id: int) -> set[int]: ...

    def record_step(
        self, assembly_id: int, step_index: int, status: str, attempts: int, data: dict[str, Any]
    ) -> Any: ...

    def add_event(
        self,
        kind: str,
        message: str,
        data: Mapping[str, Any] | None = None,
        campaign_id: int | None = None,
        execution_id: int | None = None,
        assembly_id: int | None = None,
    ) -> Any: ...


class Sequencer:
    """Runs plan steps on a cell with evaluation, retries and collaboration mode."""

    def __init__(
        self,
        cell: Cell,
        *,
        policy: RetryPolicy | None = None,
        human: Human | None = None,
        store: StepStore | None = None,
        assembly_id: int | None = None,
        on_step: Callable[[StepResult], None] | None = None,
        before_step: Callable[[Any], None] | None = None,
    ) -> None:
        """``before_step(step)`` is called before each step runs: it may block (a pause)
        or raise (an abort); ``on_step(result)`` after each step is recorded."""
        if (store is None) != (assembly_id is None):
            raise ConfigurationError("give both store and assembly_id, or neither")
        self.cell = cell
        self.policy = policy or RetryPolicy()
        if self.policy.collaboration and human is None:
            raise ConfigurationError(
                "collaboration mode needs a human (or policy.collaboration=False)"
            )
        self.human = human
        self.store = store
        self.assembly_id = assembly_id
        self.on_step = on_step
        self.before_step = before_step

    def _emit(self, kind: str, message: str, data: dict[str, Any]) -> None:
        if self.store is not None:
            self.store.add_event(kind, message, data, assembly_id=self.assembly_id)

    def run(self, steps: Sequence[Any]) -> list[StepResult]:
        """Run the steps, skipping those the store has as completed: in order, or in the
        order the cell's ``next_step(remaining)`` picks if it has one (two robots at
        once: :meth:`SimAssemblyCell.next_step
        <timbertwin.twin.sim.assembly.SimAssemblyCell.next_step>`)."""
        done: set[int] = set()
        if self.store is not None and self.assembly_id is not None:
            done = self.store.completed_steps(self.assembly_id)
        results: list[StepResult] = []
        pick = getattr(self.cell, "next_step", None)
        remaining = [s for s in steps if s.index not in done]
        while remaining:
            step = pick(remaining) if pick is not None else remaining[0]
            remaining.remove(step)
            if self.before_step is not None:
                self.before_step(step)
            result = self.run_step(step)
            results.append(result)
            if self.store is not None and self.assembly_id is not None:
                self.store.record_step(
                    self.assembly_id,
                    step.index,
                    result.status.value,
                    len(result.attempts),
                    result.to_dict(),
                )
            if self.on_step is not None:
                self.on_step(result)
            if result.status is StepStatus.FAILED and self.policy.stop_on_failure:
                self._emit(
                    "assembly",
                    f"stopped at {step_label(step.index, step.stud)}",
                    {"message": result.message},
                )
                break
        return results

    def _begin(self, step: Any, attempts: list[Attempt]) -> tuple[ServiceContext | None, bool]:
        """Open the step in the cell (pick the stud, reach the start). A step that cannot
        start is a failed attempt like any other: tried again (a new pick) up to
        ``max_retries`` times, then the human is asked, then it fails.
        Returns the context (None: it could not start) and whether the human helped."""
        if getattr(step, "robot", "") is None:  # the plan's: no robot reaches it
            why = getattr(step, "unreachable", "") or "no robot reaches it"
            msg = f"cannot start: no robot of the plan reaches it: {why}"
            attempts.append(Attempt("begin", "first", False, message=msg))
            self._emit("step", f"{step_label(step.index, step.stud)}: {msg}", {"mode": "first"})
            return None, False  # neither a retry nor the human gives it a robot
        modes = ["first"] + ["retry"] * self.policy.max_retries
        if self.policy.collaboration:
            modes.append("collaboration")
        for mode in modes:
            if mode == "collaboration":
                assert self.human is not None
                reason = attempts[-1].message
                self._emit(
                    "collaboration",
                    f"{step_label(step.index, step.stud)}: asking the human",
                    {"reason": reason},
                )
                ctx0 = ServiceContext(robot=None)
                ctx0.emit = self._emit
                if not self.human.assist(ctx0, step, reason):
                    attempts.append(
                        Attempt("begin", mode, False, message=f"human did not confirm: {reason}")
                    )
                    return None, False
            try:
                ctx = self.cell.begin_step(step)
            except TimbertwinError as e:
                msg = f"cannot start: {e}"
                attempts.append(Attempt("begin", mode, False, message=msg))
                self._emit("step", f"{step_label(step.index, step.stud)}: {msg}", {"mode": mode})
                continue
            return ctx, mode == "collaboration"
        return None, False

    def run_step(self, step: Any) -> StepResult:
        attempts: list[Attempt] = []
        ctx, assisted = self._begin(step, attempts)
        if ctx is None:
            return StepResult(
                step.index, StepStatus.FAILED, tuple(attempts), attempts[-1].message, step.stud
            )
        ctx.emit = self._emit
        try:
            result = self._run_services(ctx, step, attempts, assisted)
        finally:
            record = self.cell.end_step(step) or {}
        return replace(result, record=record)

    def _run_services(
        self, ctx: ServiceContext, step: Any, attempts: list[Attempt], assisted: bool
    ) -> StepResult:
        """The step's services in order, a failed recoverable one through recovery."""
        for name in step.services:
            ok, msg = self._call(ctx, step, name, "first", attempts)
            if ok:
                continue
            if name not in self.policy.recoverable:
                return StepResult(
                    step.index, StepStatus.FAILED, tuple(attempts), f"{name}: {msg}", step.stud
                )
            for _ in range(self.policy.max_retries):
                self._recover(ctx, step)
                ok, msg = self._call(ctx, step, name, "retry", attempts)
                if ok:
                    break
            if not ok and self.policy.collaboration:
                assert self.human is not None
                self._emit(
                    "collaboration",
                    f"{step_label(step.index, step.stud)}: asking the human",
                    {"reason": msg},
                )
                self._back_out(ctx, step)
                if self.human.assist(ctx, step, msg):
                    self._regrasp(ctx, step)
                    ok, msg = self._call(ctx, step, name, "collaboration", attempts)
                    assisted = ok
                else:
                    msg = f"human did not confirm: {msg}"
            if not ok:
                return StepResult(
                    step.index, StepStatus.FAILED, tuple(attempts), f"{name}: {msg}", step.stud
                )
        status = StepStatus.ASSISTED if assisted else StepStatus.DONE
        return StepResult(step.index, status, tuple(attempts), stud=step.stud)

    def _call(
        self, ctx: ServiceContext, step: Any, name: str, mode: str, log: list[Attempt]
    ) -> tuple[bool, str]:
        request = self.cell.request(name, step, len(log))
        resp = self.cell.registry.call(name, ctx, request)
        ok = bool(getattr(resp, "ok", True))
        msg = str(getattr(resp, "message", ""))
        if name in self.policy.recoverable:
            verdict = getattr(resp, "verdict", None)
            truth = self.cell.ground_truth(step)
            vdict = verdict.to_dict() if verdict is not None else {}
            cls = classify(verdict, truth) if verdict is not None else "unknown"
            if cls == "false_accept":
                self._emit(
                    "false_accept",
                    f"FALSE ACCEPT at {step_label(step.index, step.stud)}",
                    {"verdict": vdict},
                )
            log.append(
                Attempt(
                    name, mode, ok, vdict, truth.to_dict() if truth is not None else None, cls, msg
                )
            )
        return ok, msg

    def _back_out(self, ctx: ServiceContext, step: Any) -> None:
        if "back_out" in self.cell.registry:
            self.cell.registry.call("back_out", ctx, self.cell.request("back_out", step, 0))

    def _regrasp(self, ctx: ServiceContext, step: Any) -> None:
        if "regrasp" in self.cell.registry:
            self.cell.registry.call("regrasp", ctx, self.cell.request("regrasp", step, 0))

    def _recover(self, ctx: ServiceContext, step: Any) -> None:
        self._back_out(ctx, step)
        self._regrasp(ctx, step)
