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

:func:`schedule_plan` is the plan's schedule on the model's times. The simulated cell
dispatches a build's steps with the same :class:`Dispatcher` as they run, each step's time
the one measured in its physics (:mod:`timbertwin.twin.sim.assembly`): the two robots'
steps overlap on the build's timeline, while their physics run one after another.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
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


def unsimulated_duration(
    step: Any, config: ScheduleConfig, *, pick_simulated: bool = False
) -> float:
    """The motion model's time of what a step's physics in the simulated cell does not
    run [s]: the pick at the stock feed (down, the gripper closing, up) and the carry
    to the approach, where the physics takes the stud over (unless ``pick_simulated``:
    the physics picked it), and each screw driven."""
    if pick_simulated:
        return config.screw_s * len(step.screws)
    travel = float(
        np.linalg.norm(
            np.asarray(step.T_world_tcp_approach.position)
            - np.asarray(step.T_world_tcp_pick.position)
        )
    )
    t = (travel + 2.0 * config.lift_m) / config.tcp_speed_m_s + config.gripper_s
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


class Dispatcher:
    """Steps dispatched to the robots at once with a shared-zone reservation, as they
    run.

    :meth:`next_step` picks which step runs next (the one that can start first).
    :meth:`start` gives the time at which a step may start: once every stud that
    precedes its stud is in place, its robot is free, the step dispatched before it has
    started (steps start in the order they are dispatched, so that a twin which runs the
    steps' physics one after another in that order meets, at each step, exactly the
    studs in place at its start), and no step of another robot whose zone meets its
    zone is still running (a reservation of its zone until it ends; it waits for the
    first such step to end and looks again). :meth:`finish` records how long it took:
    the motion model's time for a plan, the time measured in the simulated cell for a
    build. No step's own duration is needed to start it, as for a real cell's
    reservation.
    """

    def __init__(self, plan: Any, config: ScheduleConfig | None = None) -> None:
        self.config = config or ScheduleConfig()
        self._bases = {r.name: r.T_world_base for r in plan.cell.robots}
        self._length = {s.name: float(s.length_m) for s in plan.studs}
        self._preds: dict[str, set[str]] = {}
        for a, b in plan.precedence:
            self._preds.setdefault(str(b), set()).add(str(a))
        self._done_at: dict[str, float] = {}
        self._robot_free: dict[str, float] = {}
        self._last_start = 0.0
        self._open: dict[int, tuple[ScheduledStep, FloatArray]] = {}
        self._done: list[tuple[ScheduledStep, FloatArray]] = []
        self._pending: set[str] = set()
        self.steps: list[ScheduledStep] = []

    def _zone(self, step: Any) -> FloatArray:
        return step_zone(step, self._length[str(step.stud)], self._bases[step.robot], self.config)

    def _earliest(self, step: Any) -> tuple[float, str, FloatArray]:
        if step.robot is None:
            raise ConfigurationError(
                f"step {step.index + 1} ({step.stud}) has no robot: the plan cannot be scheduled"
            )
        zone = self._zone(step)
        t = max([self._done_at.get(p, 0.0) for p in self._preds.get(str(step.stud), ())] + [0.0])
        t = max(t, self._robot_free.get(step.robot, 0.0), self._last_start)
        ready = t
        waited = ""
        while True:
            clash = [
                o
                for o, z in self._done
                if o.robot != step.robot
                and o.start_s <= t < o.end_s
                and not zones_apart(zone, z, self.config)
            ]
            if not clash:
                break
            t = min(o.end_s for o in clash)
            waited = "the zone of step " + ", ".join(str(o.index + 1) for o in clash)
        return t, (waited if t > ready else ""), zone

    def ready(self, step: Any) -> bool:
        """Every stud that precedes ``step``'s stud has had its step finished (placed, or
        failed), of those in this dispatch; studs outside it count as in place."""
        return all(
            p in self._done_at or p not in self._pending
            for p in self._preds.get(str(step.stud), ())
        )

    def next_step(self, steps: Sequence[Any]) -> Any:
        """Of ``steps`` (not yet run, in the plan's order), the one to run next: of those
        :meth:`ready`, the one that can start first (the plan's order breaks ties), so
        that the robots' steps interleave where the precedence lets them.

        Raises:
            ConfigurationError: none is ready (a precedence cycle, or a step of a stud
                whose predecessor is not among them and not finished).
        """
        self._pending = {str(s.stud) for s in steps} | {str(s.stud) for s, _ in self._open.values()}
        best = None
        for s in steps:
            if not self.ready(s):
                continue
            t = self._earliest(s)[0]
            if best is None or t < best[0] - 1e-9:
                best = (t, s)
        if best is None:
            raise ConfigurationError("no step is ready to run: the precedence has a cycle")
        return best[1]

    def start(self, step: Any) -> float:
        """The time [s] at which ``step`` starts (the class docstring); asking again for
        a step started and not finished gives the same time.

        Raises:
            ConfigurationError: the step has no robot.
        """
        if int(step.index) in self._open:
            return self._open[int(step.index)][0].start_s
        t, waited, zone = self._earliest(step)
        s = ScheduledStep(int(step.index), str(step.stud), str(step.robot), t, 0.0, waited)
        self._open[int(step.index)] = (s, zone)
        self._last_start = t
        return t

    def finish(self, step: Any, duration_s: float) -> ScheduledStep:
        """``step`` (started) took ``duration_s``: its stud is in place at its end."""
        if int(step.index) not in self._open:
            self.start(step)
        if not (math.isfinite(duration_s) and duration_s >= 0):
            raise ConfigurationError(f"a step's duration must be >= 0, got {duration_s}")
        s, zone = self._open.pop(int(step.index))
        s = ScheduledStep(s.index, s.stud, s.robot, s.start_s, float(duration_s), s.waited_for)
        self._done.append((s, zone))
        self.steps.append(s)
        self._done_at[s.stud] = s.end_s
        self._robot_free[s.robot] = s.end_s
        return s

    def restore(
        self, step: Any, start_s: float, duration_s: float, waited_for: str = ""
    ) -> ScheduledStep:
        """``step``, finished by an earlier run of the build (a resume), at the times it
        took then: later steps wait for it as for one finished now."""
        if not (math.isfinite(start_s) and start_s >= 0 and math.isfinite(duration_s)):
            raise ConfigurationError(f"a restored step needs finite times, got {start_s}")
        if duration_s < 0:
            raise ConfigurationError(f"a step's duration must be >= 0, got {duration_s}")
        s = ScheduledStep(
            int(step.index),
            str(step.stud),
            str(step.robot),
            float(start_s),
            float(duration_s),
            waited_for,
        )
        self._done.append((s, self._zone(step)))
        self.steps.append(s)
        self._done_at[s.stud] = s.end_s
        self._robot_free[s.robot] = max(self._robot_free.get(s.robot, 0.0), s.end_s)
        self._last_start = max(self._last_start, s.start_s)
        return s

    def in_place_by(self, t: float) -> set[str]:
        """The studs of the steps finished by time ``t``."""
        return {s.stud for s in self.steps if s.end_s <= t}

    def schedule(self) -> Schedule:
        """The steps finished so far: their times, and their sum one at a time."""
        return Schedule(
            tuple(self.steps), float(sum(s.duration_s for s in self.steps)), self.config
        )


def schedule_plan(
    plan: Any, config: ScheduleConfig | None = None, *, interleave: bool = True
) -> Schedule:
    """Schedule ``plan`` (an :class:`~timbertwin.design.plan.AssemblyPlan`) on its robots
    with the motion model's step times (:class:`Dispatcher`): the next step the one that
    can start first (:meth:`Dispatcher.next_step`), or with ``interleave=False`` the
    plan's own order.

    Raises:
        ConfigurationError: a step has no robot (an unreachable step cannot be scheduled).
    """
    d = Dispatcher(plan, config)
    todo = list(plan.steps)
    while todo:
        step = d.next_step(todo) if interleave else todo[0]
        todo.remove(step)
        d.start(step)
        d.finish(step, step_duration(step, d.config))
    return d.schedule()
