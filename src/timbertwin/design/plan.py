"""The assembly plan: steps, the precedence graph and the order the twin executes.

``AssemblyPlan`` is a frozen value, written to and read from JSON by
:mod:`timbertwin.design.exchange` (schema ``timbertwin.assembly_plan`` version 1).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

from timbertwin.design.cell import ExecutionCellSpec
from timbertwin.errors import DesignError
from timbertwin.spatial import Pose

StepMode = Literal["insert_skill", "place"]

#: The operations a step may name, in execution order; the twin maps them onto its
#: services (pick/release: gripper; approach: move_ptp; insert_skill: the CDMP skill
#: re-posed to the joint frame; place: move_linear; screw: screwdriver).
OPERATIONS = ("pick", "approach", "insert_skill", "place", "release", "screw")


def step_number(index: int) -> int:
    """The number a person reads for the step at 0-based ``index``: steps count from 1.

    Code, ``plan.json`` and the store keep 0-based indices; every drawing, message,
    report and flag a person reads numbers steps from 1, converted here only.
    """
    return index + 1


def step_label(index: int, stud: str | None = None) -> str:
    """``"step 3 (stud S05)"``: the step at 0-based ``index`` as a person reads it."""
    return f"step {step_number(index)}" + (f" (stud {stud})" if stud else "")


@dataclass(frozen=True, eq=False)
class StudRecord:
    """A stud as the twin and the fabrication see it.

    Attributes:
        name: ``"S07"``.
        family: ``"alpha"`` or ``"beta"`` (net family).
        length_m, width_m, height_m: dimensions [m].
        T_world_stud: target pose of the stud frame (centre, x along, z up).
        force_n: axial force under the design load [N], tension positive.
        stress_ratio: utilisation under the design load.
        supports: names of the supports the stud is screwed to.
    """

    name: str
    family: str
    length_m: float
    width_m: float
    height_m: float
    T_world_stud: Pose
    force_n: float
    stress_ratio: float
    supports: tuple[str, ...] = ()


@dataclass(frozen=True, eq=False)
class JointRecord:
    """A placed cross-lap joint: ``kind`` interlocking or layered, R and I by name."""

    name: str
    kind: str
    receiving: str
    inserted: str
    T_world_joint: Pose
    angle_rad: float


@dataclass(frozen=True, eq=False)
class AssemblyStep:
    """One stud put in place.

    Attributes:
        index: position in the execution order (0-based; people read
            :attr:`label`, numbered from 1).
        stud: stud name.
        robot: the robot that reaches every pose of the step, or None (unreachable).
        mode: ``"insert_skill"`` (interlocks at ``primary_joint``) or ``"place"``
            (straight down into layered joints, onto the table or a support).
        receiving: names of the studs it is inserted into (all already in place).
        joints: the joints it closes (names); ``primary_joint`` among them or None.
        T_world_stud_target: the stud's target pose.
        T_stud_tcp: the grasp: TCP in the stud frame (tool z into the top face).
        T_world_tcp_target: TCP at the target.
        T_world_tcp_pick: TCP at the stock feed.
        T_world_tcp_approach: TCP at the start of the insertion path.
        T_world_tcp_path: TCP along the insertion path (approach ... target).
        T_world_joints: frames of the joints it closes, same order as ``joints``.
        screws: what is screwed after insertion (layered joints, support hubs).
        services: the operations, in order (see :data:`OPERATIONS`).
        unreachable: why no robot could do the step ("" if one could).
    """

    index: int
    stud: str
    robot: str | None
    mode: StepMode
    receiving: tuple[str, ...]
    joints: tuple[str, ...]
    primary_joint: str | None
    T_world_stud_target: Pose
    T_stud_tcp: Pose
    T_world_tcp_target: Pose
    T_world_tcp_pick: Pose
    T_world_tcp_approach: Pose
    T_world_tcp_path: tuple[Pose, ...]
    T_world_joints: tuple[Pose, ...]
    screws: tuple[str, ...]
    services: tuple[str, ...]
    unreachable: str = ""

    def __post_init__(self) -> None:
        bad = [s for s in self.services if s not in OPERATIONS]
        if bad:
            raise DesignError(f"{self.label}: unknown operations {bad}; known: {OPERATIONS}")
        if self.primary_joint is not None and self.primary_joint not in self.joints:
            raise DesignError(f"{self.label}: primary joint must be one of its joints")

    @property
    def label(self) -> str:
        """``"step 3 (stud S05)"``: numbered from 1, with the stud (:func:`step_label`)."""
        return step_label(self.index, self.stud)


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

    def to_json(self, *, indent: int | None = 1) -> str:
        """The plan as JSON (schema in ``docs/design.md``)."""
        from timbertwin.design.exchange import plan_to_json

        return plan_to_json(self, indent=indent)

    @classmethod
    def from_json(cls, text: str) -> AssemblyPlan:
        """Read a plan written by :meth:`to_json` (exact round trip)."""
        from timbertwin.design.exchange import plan_from_json

        return plan_from_json(text)


def respects_precedence(
    order: tuple[str, ...] | list[str], edges: tuple[tuple[str, str], ...] | list[tuple[str, str]]
) -> tuple[str, str] | None:
    """The first edge ``(a, b)`` with ``b`` before ``a`` in ``order``, or None."""
    pos = {s: i for i, s in enumerate(order)}
    for a, b in edges:
        if pos[a] >= pos[b]:
            return a, b
    return None
