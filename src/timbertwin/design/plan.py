"""The assembly plan: steps, the precedence graph and the order the twin executes.

``AssemblyPlan`` is a frozen value with its JSON (schema ``timbertwin.assembly_plan``,
version 1, documented field by field in ``docs/design.md``); its records (studs,
joints, steps) are in :mod:`timbertwin.design.records`. Units: metres, radians, newtons.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from timbertwin.design.cell import ExecutionCellSpec
from timbertwin.design.frames import frame_dict, frame_from_dict
from timbertwin.design.records import OPERATIONS as OPERATIONS
from timbertwin.design.records import AssemblyStep as AssemblyStep
from timbertwin.design.records import JointRecord as JointRecord
from timbertwin.design.records import StepMode as StepMode
from timbertwin.design.records import StudRecord as StudRecord
from timbertwin.design.records import step_label as step_label
from timbertwin.design.records import step_number as step_number
from timbertwin.errors import DesignError
from timbertwin.spatial import Pose

SCHEMA = "timbertwin.assembly_plan"
SCHEMA_VERSION = 1


@dataclass(frozen=True, eq=False)
class AssemblyPlan:
    """Everything the twin needs to build the truss.

    Attributes:
        studs, joints: all studs and placed joints.
        steps: one per stud, in ``order``.
        precedence: edges ``(before, after)`` by stud name: every crossing (R before I)
            and every blocking (a stud whose insertion path would hit another goes first).
        order: stud names in execution order (a topological order of ``precedence``).
        cell: the cell the steps were assigned in.
        T_world_truss: where the truss frame lies in the world.
        design: the parameters the design came from (for the record).
        checks: counts of what was verified (collision checks, samples, ...).
    """

    studs: tuple[StudRecord, ...]
    joints: tuple[JointRecord, ...]
    steps: tuple[AssemblyStep, ...]
    precedence: tuple[tuple[str, str], ...]
    order: tuple[str, ...]
    cell: ExecutionCellSpec
    T_world_truss: Pose
    design: dict[str, Any] = field(default_factory=dict)
    checks: dict[str, int] = field(default_factory=dict)

    def __post_init__(self) -> None:
        names = [s.name for s in self.studs]
        if sorted(self.order) != sorted(names):
            raise DesignError("plan order must name every stud exactly once")
        if tuple(s.stud for s in self.steps) != self.order:
            raise DesignError("plan steps must follow the order")
        violated = respects_precedence(self.order, self.precedence)
        if violated is not None:
            raise DesignError(f"plan order violates precedence {violated[0]} -> {violated[1]}")

    def step_of(self, stud: str) -> AssemblyStep:
        """The step that places a stud."""
        for s in self.steps:
            if s.stud == stud:
                return s
        raise DesignError(f"no stud {stud!r} in the plan")

    @property
    def unreachable_steps(self) -> list[AssemblyStep]:
        """Steps no robot could do."""
        return [s for s in self.steps if s.robot is None]

    def to_dict(self) -> dict[str, Any]:
        """The plan as plain JSON-able data (schema in ``docs/design.md``)."""
        return {
            "schema": SCHEMA,
            "version": SCHEMA_VERSION,
            "units": {"length": "m", "angle": "rad", "force": "N"},
            "T_world_truss": frame_dict(self.T_world_truss),
            "design": self.design,
            "cell": self.cell.to_dict(),
            "studs": [s.to_dict() for s in self.studs],
            "joints": [j.to_dict() for j in self.joints],
            "precedence": [list(e) for e in self.precedence],
            "order": list(self.order),
            "steps": [s.to_dict() for s in self.steps],
            "checks": self.checks,
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> AssemblyPlan:
        """Read plan data; refuses another schema or a newer version."""
        if d.get("schema") != SCHEMA:
            raise DesignError(
                f"not an assembly plan: schema {d.get('schema')!r}, expected {SCHEMA!r}"
            )
        v = d.get("version")
        if not isinstance(v, int) or v < 1 or v > SCHEMA_VERSION:
            raise DesignError(f"assembly plan version {v!r} is not supported (1..{SCHEMA_VERSION})")
        try:
            return cls(
                studs=tuple(StudRecord.from_dict(s) for s in d["studs"]),
                joints=tuple(JointRecord.from_dict(j) for j in d["joints"]),
                steps=tuple(AssemblyStep.from_dict(s) for s in d["steps"]),
                precedence=tuple((str(a), str(b)) for a, b in d["precedence"]),
                order=tuple(d["order"]),
                cell=ExecutionCellSpec.from_dict(d["cell"]),
                T_world_truss=frame_from_dict(d["T_world_truss"]),
                design=dict(d.get("design", {})),
                checks={str(k): int(v) for k, v in d.get("checks", {}).items()},
            )
        except (KeyError, TypeError, ValueError) as e:
            raise DesignError(f"assembly plan is malformed: {type(e).__name__}: {e}") from e

    def to_json(self, *, indent: int | None = 1) -> str:
        """The plan as JSON text (schema in ``docs/design.md``)."""
        return json.dumps(self.to_dict(), indent=indent)

    @classmethod
    def from_json(cls, text: str) -> AssemblyPlan:
        """Read a plan written by :meth:`to_json` (exact round trip)."""
        try:
            data = json.loads(text)
        except json.JSONDecodeError as e:
            raise DesignError(f"assembly plan is not valid JSON: {e}") from e
        if not isinstance(data, dict):
            raise DesignError("assembly plan JSON must be an object")
        return cls.from_dict(data)


def respects_precedence(
    order: tuple[str, ...] | list[str], edges: tuple[tuple[str, str], ...] | list[tuple[str, str]]
) -> tuple[str, str] | None:
    """The first edge ``(a, b)`` with ``b`` before ``a`` in ``order``, or None."""
    pos = {s: i for i, s in enumerate(order)}
    for a, b in edges:
        if pos[a] >= pos[b]:
            return a, b
    return None
