"""Sequencer logic on a scripted cell: retries, collaboration mode, resume."""

from dataclasses import dataclass, field
from typing import Any

import pytest

from timbertwin.errors import ConfigurationError
from timbertwin.twin.evaluation import GroundTruth, Outcome, Verdict
from timbertwin.twin.sequencer import RetryPolicy, Sequencer, StepStatus
from timbertwin.twin.services import ServiceContext, ServiceRegistry, ServiceResponse


@dataclass(frozen=True)
class Step:
    index: int
    services: tuple[str, ...] = ("pick", "approach", "insert_skill", "release")
    stud: str = "S00"


@dataclass(frozen=True, kw_only=True)
class SkillResponse(ServiceResponse):
    verdict: Verdict | None = None


class ScriptedCell:
    """Insertion outcomes scripted per step: a list of booleans, one per attempt."""

    def __init__(self, script: dict[int, list[bool]], fixed_by_human: bool = True) -> None:
        self.script = {k: list(v) for k, v in script.items()}
        self.fixed_by_human = fixed_by_human
        self.calls: list[tuple[int, str]] = []
        self.helped: set[int] = set()
        self.last_ok = False
        self.registry = ServiceRegistry()
        for name in ("pick", "approach", "release", "back_out", "regrasp"):
            self.registry.register(self._plain(name), name)
        self.registry.register(self._insert, "insert_skill")
        self._current = -1

    def _plain(self, name: str) -> Any:
        def service(ctx: ServiceContext, request: Any) -> ServiceResponse:
            self.calls.append((self._current, name))
            return ServiceResponse(ok=True)

        return service

    def _insert(self, ctx: ServiceContext, request: Any) -> SkillResponse:
        self.calls.append((self._current, "insert_skill"))
        plan = self.script.get(self._current, [])
        ok = plan.pop(0) if plan else (self._current in self.helped and self.fixed_by_human)
        self.last_ok = ok
        v = Verdict(Outcome.SUCCESS if ok else Outcome.FORCE_EXCEEDED)
        return SkillResponse(ok=ok, message="" if ok else "force exceeded", verdict=v)

    def begin_step(self, step: Step) -> ServiceContext:
        self._current = step.index
        return ServiceContext(robot=None)

    def request(self, service: str, step: Step, attempt: int) -> dict[str, Any]:
        return {"service": service, "attempt": attempt}

    def ground_truth(self, step: Step) -> GroundTruth:
        return GroundTruth(seated=self.last_ok, locked=self.last_ok)

    def end_step(self, step: Step) -> None:
        self._current = -1


class Human:
    def __init__(self, cell: ScriptedCell, confirm: bool = True) -> None:
        self.cell = cell
        self.confirm = confirm
        self.asked: list[int] = []

    def assist(self, ctx: ServiceContext, step: Step, reason: str) -> bool:
        self.asked.append(step.index)
        self.cell.helped.add(step.index)
        return self.confirm


@dataclass
class MemoryStore:
    steps: dict[int, dict[str, Any]] = field(default_factory=dict)
    events: list[tuple[str, str]] = field(default_factory=list)

    def completed_steps(self, assembly_id: int) -> set[int]:
        return {i for i, d in self.steps.items() if d["status"] != "failed"}

    def record_step(self, assembly_id, step_index, status, attempts, data):
        self.steps[step_index] = {"status": status, "attempts": attempts, "data": data}

    def add_event(self, kind, message, data=None, **kw):
        self.events.append((kind, message))


def test_all_steps_succeed_first_time():
    cell = ScriptedCell({0: [True], 1: [True]})
    results = Sequencer(cell, human=Human(cell)).run([Step(0), Step(1)])
    assert [r.status for r in results] == [StepStatus.DONE, StepStatus.DONE]
    assert [n for _, n in cell.calls] == ["pick", "approach", "insert_skill", "release"] * 2


def test_a_failure_is_retried_after_backing_out_and_regrasping():
    cell = ScriptedCell({0: [False, True]})
    (r,) = Sequencer(cell, human=Human(cell), policy=RetryPolicy(max_retries=1)).run([Step(0)])
    assert r.status is StepStatus.DONE
    assert [a.mode for a in r.attempts] == ["first", "retry"]
    names = [n for _, n in cell.calls]
    i = names.index("insert_skill")
    assert names[i : i + 4] == ["insert_skill", "back_out", "regrasp", "insert_skill"]


def test_forced_failure_goes_to_collaboration_and_the_assembly_resumes():
    cell = ScriptedCell({0: [True], 1: [False, False], 2: [True]})
    human = Human(cell)
    store = MemoryStore()
    seq = Sequencer(cell, human=human, store=store, assembly_id=1)
    results = seq.run([Step(0), Step(1, stud="S07"), Step(2)])
    assert human.asked == [1]
    assert [r.status for r in results] == [StepStatus.DONE, StepStatus.ASSISTED, StepStatus.DONE]
    assert [a.mode for a in results[1].attempts] == ["first", "retry", "collaboration"]
    # people read steps from 1, with the stud; the index stays 0-based in the store
    assert ("collaboration", "step 2 (stud S07): asking the human") in store.events
    assert results[1].label == "step 2 (stud S07)" and 1 in store.steps
    assert store.steps[1]["status"] == "assisted"


def test_unconfirmed_help_fails_the_step_and_stops_then_resume_continues():
    cell = ScriptedCell({0: [True], 1: [False, False]})
    human = Human(cell, confirm=False)
    store = MemoryStore()
    results = Sequencer(cell, human=human, store=store, assembly_id=1).run(
        [Step(0), Step(1), Step(2)]
    )
    assert [r.status for r in results] == [StepStatus.DONE, StepStatus.FAILED]
    assert "human did not confirm" in results[1].message
    assert 2 not in store.steps  # stopped
    # the operator fixes things; the assembly resumes after its last completed step
    cell2 = ScriptedCell({1: [True], 2: [True]})
    results2 = Sequencer(cell2, human=Human(cell2), store=store, assembly_id=1).run(
        [Step(0), Step(1), Step(2)]
    )
    assert [r.index for r in results2] == [1, 2]
    assert {i for i, _ in cell2.calls} == {1, 2}


def test_a_non_recoverable_failure_fails_at_once():
    cell = ScriptedCell({})
    cell.registry.register(
        lambda ctx, req: ServiceResponse(ok=False, message="no stud in the feed"),
        "pick",
        replace=True,
    )
    (r,) = Sequencer(cell, human=Human(cell)).run([Step(0)])
    assert r.status is StepStatus.FAILED and r.message == "pick: no stud in the feed"


def test_configuration_errors():
    cell = ScriptedCell({})
    with pytest.raises(ConfigurationError, match="needs a human"):
        Sequencer(cell)
    with pytest.raises(ConfigurationError, match="both store and assembly_id"):
        Sequencer(cell, human=Human(cell), store=MemoryStore())
    with pytest.raises(ConfigurationError, match="max_retries"):
        RetryPolicy(max_retries=-1)
    with pytest.raises(ConfigurationError, match="no service named 'screw'"):
        Sequencer(cell, human=Human(cell)).run([Step(0, ("screw",))])


class StartFailingCell(ScriptedCell):
    """``begin_step`` raises for the first ``n_fail`` tries of step 1 (the stud cannot be
    picked or the robot cannot reach the start), then the step runs."""

    def __init__(self, script: dict[int, list[bool]], n_fail: int) -> None:
        super().__init__(script)
        self.n_fail = n_fail
        self.begun: list[int] = []

    def begin_step(self, step: Step) -> ServiceContext:
        self.begun.append(step.index)
        if step.index == 1 and self.n_fail > 0:
            self.n_fail -= 1
            from timbertwin.errors import SkillError

            raise SkillError("the robot's TCP is 11.7 mm from the skill's start")
        return super().begin_step(step)


def test_a_step_that_cannot_start_is_retried_like_any_failure():
    cell = StartFailingCell({0: [True], 1: [True]}, n_fail=1)
    (_, r1) = Sequencer(cell, human=Human(cell), policy=RetryPolicy(max_retries=1)).run(
        [Step(0), Step(1)]
    )
    assert r1.status is StepStatus.DONE
    assert [(a.service, a.mode, a.ok) for a in r1.attempts][:1] == [("begin", "first", False)]
    assert "cannot start" in r1.attempts[0].message and cell.begun.count(1) == 2


def test_a_step_that_never_starts_goes_to_the_human_then_fails_and_the_assembly_goes_on():
    cell = StartFailingCell({0: [True], 1: [True], 2: [True]}, n_fail=10)
    human = Human(cell)
    store = MemoryStore()
    policy = RetryPolicy(max_retries=1, stop_on_failure=False)
    results = Sequencer(cell, human=human, policy=policy, store=store, assembly_id=1).run(
        [Step(0), Step(1), Step(2)]
    )
    assert [r.status for r in results] == [StepStatus.DONE, StepStatus.FAILED, StepStatus.DONE]
    assert [a.mode for a in results[1].attempts] == ["first", "retry", "collaboration"]
    assert human.asked == [1] and results[1].message.startswith("cannot start:")
    assert store.steps[1]["status"] == "failed" and store.steps[2]["status"] == "done"
    # by default the assembly stops there, recorded, without an exception
    cell2 = StartFailingCell({0: [True]}, n_fail=10)
    out = Sequencer(cell2, human=Human(cell2)).run([Step(0), Step(1), Step(2)])
    assert [r.status for r in out] == [StepStatus.DONE, StepStatus.FAILED]


def test_a_step_that_cannot_start_fails_when_the_human_does_not_confirm():
    cell = StartFailingCell({1: [True]}, n_fail=10)
    (r,) = Sequencer(cell, human=Human(cell, confirm=False)).run([Step(1)])
    assert r.status is StepStatus.FAILED and "human did not confirm" in r.message
