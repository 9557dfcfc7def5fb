"""Two robots at the same time: a schedule of the plan with a shared-zone reservation.

Each step runs on the robot the plan assigned. A step may start once every stud that
precedes its stud in the precedence graph is in place and its robot is free; it may run
while a step of another robot runs only if their **zones** are apart. A step's zone is
the plan-view space its robot and its stud sweep: points along the TCP's whole motion
(the pick at the stock feed, the approach, the insertion path, the target), the held
stud's two ends at each of them, and points along the arm from the robot's base to the
TCP, each grown by :attr:`ScheduleConfig.zone_radius_m` (the arm's half-width and a
clearance). Two zones are apart when no two of their points are closer than twice that
radius: a reservation of plan space, conservative in height (a stud passing above
another's arm counts as a conflict).

Step times come from a motion model (:class:`ScheduleConfig`: the TCP at a constant
speed along the step's poses, the gripper, the skill's duration, each screw), chosen a
priori and the same for the sequential and the parallel schedule, so the share of time
saved depends on the plan and not on the model's absolute speed.

This is a plan: the simulated cell runs the steps one after another (each interlocking
step in a cell of its own, docs/twin.md), so the saving is that of the schedule, not a
measured one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from timbertwin.errors import ConfigurationError
from timbertwin.spatial import FloatArray


@dataclass(frozen=True)
class ScheduleConfig:
    """The motion model and the zone size (all chosen a priori, none tuned).

    Attributes:
        tcp_speed_m_s: the TCP's speed between poses [m/s] (a quarter of the UR10e's
            1 m/s tool speed limit: a collaborative cell's moderate speed).
        gripper_s: one gripper closing or opening [s].
        insert_s: one learned insertion as executed [s]: the default skill with its
            settling, press and hand-over (BENCHMARKS.md, "Simulated cell throughput").
        screw_s: one screw driven [s].
        lift_m: lift above the pick and the target before and after [m].
        zone_radius_m: half-width of a zone around its points [m]: the UR10e forearm's
            radius (about 0.06 m) and 0.19 m of clearance.
        arm_points: points along the arm from the base to the TCP, per pose.
    """

    tcp_speed_m_s: float = 0.25
    gripper_s: float = 1.0
    insert_s: float = 10.8
    screw_s: float = 8.0
    lift_m: float = 0.15
    zone_radius_m: float = 0.25
    arm_points: int = 6

    def __post_init__(self) -> None:
        for name in ("tcp_speed_m_s", "zone_radius_m"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ConfigurationError(f"ScheduleConfig.{name} must be > 0, got {v}")
        for name in ("gripper_s", "insert_s", "screw_s", "lift_m"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ConfigurationError(f"ScheduleConfig.{name} must be >= 0, got {v}")
        if self.arm_points < 2:
            raise ConfigurationError(
                f"ScheduleConfig.arm_points must be >= 2, got {self.arm_points}"
            )


@dataclass(frozen=True)
class ScheduledStep:
    """One step in the schedule: its times [s] and what it waited for."""

    index: int
    stud: str
    robot: str
    start_s: float
    duration_s: float
    waited_for: str  # "" or why it started later than its predecessors allowed

    @property
    def end_s(self) -> float:
        return self.start_s + self.duration_s

    def to_dict(self) -> dict[str, Any]:
        return {
            "index": self.index,
            "stud": self.stud,
            "robot": self.robot,
            "start_s": self.start_s,
            "duration_s": self.duration_s,
            "waited_for": self.waited_for,
        }


@dataclass(frozen=True)
class Schedule:
    """The plan's steps on their robots: sequential and in parallel."""

    steps: tuple[ScheduledStep, ...]
    sequential_s: float
    config: ScheduleConfig

    @property
    def makespan_s(self) -> float:
        return max((s.end_s for s in self.steps), default=0.0)

    @property
    def saved_share(self) -> float:
        """The share of the sequential time the parallel schedule saves."""
        return 1.0 - self.makespan_s / self.sequential_s if self.sequential_s > 0 else 0.0

    def to_dict(self) -> dict[str, Any]:
        return {
            "sequential_s": self.sequential_s,
            "two_robots_s": self.makespan_s,
            "saved_share": self.saved_share,
            "steps": [s.to_dict() for s in self.steps],
        }


def step_duration(step: Any, config: ScheduleConfig) -> float:
    """The motion model's time of one step [s] (module docstring)."""
    pts = [step.T_world_tcp_pick.position, step.T_world_tcp_approach.position]
    pts += [T.position for T in step.T_world_tcp_path]
    pts.append(step.T_world_tcp_target.position)
    path = float(np.sum(np.linalg.norm(np.diff(np.array(pts), axis=0), axis=1)))
    travel = path + 4.0 * config.lift_m  # up and down at the pick and at the target
    t = travel / config.tcp_speed_m_s + 2.0 * config.gripper_s
    if step.mode == "insert_skill":
        t += config.insert_s
    return t + config.screw_s * len(step.screws)


def step_zone(
    step: Any, stud_length_m: float, T_world_base: Any, config: ScheduleConfig
) -> FloatArray:
    """The plan-view points (n, 2) [m] of a step's zone (module docstring)."""
    poses = [step.T_world_tcp_pick, step.T_world_tcp_approach, *step.T_world_tcp_path]
    poses.append(step.T_world_tcp_target)
    tcp = np.array([T.position[:2] for T in poses])
    # the held stud's ends: the stud's axis (its x) through the TCP's grasp
    T_tcp_stud = step.T_stud_tcp.inverse()
    ends = []
    for T in poses:
        T_stud = T @ T_tcp_stud
        axis = T_stud.rotation_matrix[:, 0][:2]
        c = T_stud.position[:2]
        ends += [c + 0.5 * stud_length_m * axis, c - 0.5 * stud_length_m * axis]
    base = np.asarray(T_world_base.position[:2], dtype=float)
    s = np.linspace(0.0, 1.0, config.arm_points)[:, None]
    arm = (base[None, None, :] + s[None] * (tcp[:, None, :] - base[None, None, :])).reshape(-1, 2)
    return np.concatenate([tcp, np.array(ends), arm])


def zones_apart(a: FloatArray, b: FloatArray, config: ScheduleConfig) -> bool:
    """True when no point of zone ``a`` is within ``2 * zone_radius_m`` of one of ``b``."""
    d2 = np.sum((a[:, None, :] - b[None, :, :]) ** 2, axis=2)
    return bool(np.min(d2) >= (2.0 * config.zone_radius_m) ** 2)


def schedule_plan(plan: Any, config: ScheduleConfig | None = None) -> Schedule:
    """Schedule ``plan`` (an :class:`~timbertwin.design.plan.AssemblyPlan`) on its robots.

    Steps are taken in the plan's order (a topological order of the precedence graph);
    each starts at the earliest time at which its stud's predecessors are in place, its
    robot is free, and no step of another robot whose zone it meets is running.

    Raises:
        ConfigurationError: a step has no robot (an unreachable step cannot be scheduled).
    """
    config = config or ScheduleConfig()
    bases = {r.name: r.T_world_base for r in plan.cell.robots}
    length = {s.name: float(s.length_m) for s in plan.studs}
    preds: dict[str, set[str]] = {}
    for a, b in plan.precedence:
        preds.setdefault(str(b), set()).add(str(a))
    done_at: dict[str, float] = {}
    robot_free: dict[str, float] = {}
    placed: list[tuple[ScheduledStep, FloatArray]] = []
    out: list[ScheduledStep] = []
    sequential = 0.0
    for step in plan.steps:
        if step.robot is None:
            raise ConfigurationError(
                f"step {step.index + 1} ({step.stud}) has no robot: the plan cannot be scheduled"
            )
        dur = step_duration(step, config)
        sequential += dur
        zone = step_zone(step, length[step.stud], bases[step.robot], config)
        t = max([done_at.get(p, 0.0) for p in preds.get(step.stud, ())] + [0.0])
        t = max(t, robot_free.get(step.robot, 0.0))
        ready = t
        waited = ""
        while True:
            clash = [
                o
                for o, z in placed
                if o.robot != step.robot
                and o.start_s < t + dur
                and t < o.end_s
                and not zones_apart(zone, z, config)
            ]
            if not clash:
                break
            t = max(o.end_s for o in clash)
            waited = "the zone of step " + ", ".join(str(o.index + 1) for o in clash)
        s = ScheduledStep(
            int(step.index), str(step.stud), str(step.robot), t, dur, waited if t > ready else ""
        )
        placed.append((s, zone))
        out.append(s)
        done_at[step.stud] = s.end_s
        robot_free[step.robot] = s.end_s
    return Schedule(tuple(out), sequential, config)
