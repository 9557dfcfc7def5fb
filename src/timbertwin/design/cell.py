"""The execution cell: robots, their bases, the stock feeds and the truss placement.

The paper's execution cell (section 4.2): two UR10e on three tables covering 4.6 m.
The design layer knows no kinematics (it may import only ``spatial``): a plan asks
an injected reachability check ``reach(T_base_tcp) -> bool`` per robot; the command
wires in the UR10e inverse kinematics (:func:`timbertwin.robot.ur10e.inverse_kinematics`).
A motion check may also check the robot's own links against each step's obstacles
(:class:`ArmMotion`, :mod:`timbertwin.design.obstacles`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from timbertwin.design.frames import frame_dict, frame_from_dict
from timbertwin.design.geometry import BoxObstacles
from timbertwin.errors import DesignError
from timbertwin.spatial import Pose, quat_wxyz_from_axis_angle

#: ``reach(T_base_tcp) -> bool``: can this robot put its TCP there within joint limits?
ReachCheck = Callable[[Pose], bool]

#: ``follow(T_base_tcp_seq) -> (k, why)``: can this robot move its TCP through these poses
#: in order, as one continuous motion (one IK branch, joint limits with a margin)? ``k`` is
#: the index of the first pose it cannot follow and ``why`` says why; ``(-1, "")`` if it
#: follows them all.
MotionCheck = Callable[[Sequence[Pose]], tuple[int, str]]

#: ``follow_among(T_base_tcp_seq, obstacles) -> (k, why)``: as :data:`MotionCheck`, and
#: the robot's own links (arm and tool, not the held stud) clear of ``obstacles``, boxes
#: in the robot's base frame, at every pose.
ObstacleMotionCheck = Callable[[Sequence[Pose], BoxObstacles], tuple[int, str]]


class ArmMotion:
    """A motion check that can also check the robot's links against obstacles.

    It is a :data:`MotionCheck` (called with poses only, it checks them with no
    obstacles), so every caller of a motion check accepts it; a caller that knows the
    obstacles of a step asks :meth:`among` (or :func:`motion_among`) for the check of
    that step. Built from ``follow_among`` (:data:`ObstacleMotionCheck`), e.g. the UR10e's
    (``timbertwin.cli.design.ur10e_motion``).
    """

    def __init__(self, follow_among: ObstacleMotionCheck) -> None:
        self._follow_among = follow_among

    def follow_among(self, poses: Sequence[Pose], obstacles: BoxObstacles) -> tuple[int, str]:
        """``(k, why)`` of the poses with the links clear of ``obstacles`` (base frame)."""
        return self._follow_among(poses, obstacles)

    def __call__(self, poses: Sequence[Pose]) -> tuple[int, str]:
        return self.follow_among(poses, BoxObstacles.empty())

    def among(self, obstacles: BoxObstacles) -> MotionCheck:
        """The motion check of one step: these obstacles (base frame) at every pose."""

        def follow(poses: Sequence[Pose]) -> tuple[int, str]:
            return self.follow_among(poses, obstacles)

        return follow


def motion_among(follow: MotionCheck, obstacles: BoxObstacles) -> MotionCheck:
    """The check of a step with ``obstacles`` (base frame): :meth:`ArmMotion.among` for
    an :class:`ArmMotion`; any other motion check has no link model and is returned
    as it is (the obstacles are not checked by it)."""
    if isinstance(follow, ArmMotion):
        return follow.among(obstacles)
    return follow


@dataclass(frozen=True, eq=False)
class RobotSpec:
    """One robot: ``name``, its base in the world, its stock feed (where studs are
    picked: the stud frame of a stud waiting there) and its model name."""

    name: str
    T_world_base: Pose
    T_world_feed: Pose
    model: str = "UR10e"

    def __post_init__(self) -> None:
        if not self.name or not self.name.replace("_", "").isalnum():
            raise DesignError(f"robot name must be alphanumeric (with _), got {self.name!r}")

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "model": self.model,
            "T_world_base": frame_dict(self.T_world_base),
            "T_world_feed": frame_dict(self.T_world_feed),
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> RobotSpec:
        return cls(
            name=str(d["name"]),
            model=str(d.get("model", "UR10e")),
            T_world_base=frame_from_dict(d["T_world_base"]),
            T_world_feed=frame_from_dict(d["T_world_feed"]),
        )


@dataclass(frozen=True, eq=False)
class ExecutionCellSpec:
    """Robots and tables of the execution cell, in the world frame (z up, metres).

    Attributes:
        robots: the robots, by preference when several reach a step.
        tables_m: table tops as ``(x0, y0, x1, y1)`` rectangles [m] at ``z = table_height_m``.
        table_height_m: height of the table tops [m] (the world frame is on the floor,
            or on the table top when this is 0). The plan's collision check treats the
            plane ``z = table_height_m`` as an obstacle.
        support_height_m: the truss slab rests on support blocks (a jig) this high on
            the table [m], so that the tilted approach of an interlocking stud, whose
            short end dips below the slab, passes above the table top.
    """

    robots: tuple[RobotSpec, ...]
    tables_m: tuple[tuple[float, float, float, float], ...] = ()
    table_height_m: float = 0.0
    support_height_m: float = 0.0
    extras: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        names = [r.name for r in self.robots]
        if not names or len(set(names)) != len(names):
            raise DesignError(f"a cell needs at least one robot and unique names, got {names}")
        if not (math.isfinite(self.table_height_m) and math.isfinite(self.support_height_m)):
            raise DesignError("table_height_m and support_height_m must be finite")
        if not 0.0 <= self.support_height_m <= 1.0:
            raise DesignError(
                f"support_height_m must be in [0, 1] m (blocks under the slab), "
                f"got {self.support_height_m}"
            )

    @property
    def slab_bottom_m(self) -> float:
        """Height of the truss slab's underside in the world [m]: table top plus supports."""
        return self.table_height_m + self.support_height_m

    def robot(self, name: str) -> RobotSpec:
        """The robot of that name."""
        for r in self.robots:
            if r.name == name:
                return r
        raise DesignError(f"no robot {name!r} in the cell; robots: {[r.name for r in self.robots]}")

    def to_dict(self) -> dict[str, Any]:
        return {
            "robots": [r.to_dict() for r in self.robots],
            "tables_m": [list(t) for t in self.tables_m],
            "table_height_m": self.table_height_m,
            "support_height_m": self.support_height_m,
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> ExecutionCellSpec:
        return cls(
            robots=tuple(RobotSpec.from_dict(r) for r in d["robots"]),
            tables_m=tuple(
                (float(t[0]), float(t[1]), float(t[2]), float(t[3])) for t in d.get("tables_m", [])
            ),
            table_height_m=float(d.get("table_height_m", 0.0)),
            support_height_m=float(d.get("support_height_m", 0.0)),
        )


#: Support blocks under the slab in the paper cell [m]: the tilted approach of an
#: interlocking stud dips its short end up to about 7 cm below the slab (20° lock angle,
#: the short part of a stud up to ~0.2 m past its crossing), so 0.10 m leaves > 2 cm.
PAPER_SUPPORT_HEIGHT_M = 0.10


def paper_cell(
    table_height_m: float = 0.0, support_height_m: float = PAPER_SUPPORT_HEIGHT_M
) -> ExecutionCellSpec:
    """The paper's execution cell: three 1.533 m × 2.0 m tables in a row (4.6 m) and two
    UR10e facing each other across the middle table, each with a stock feed beside it.

    World frame: x along the tables, y across, z up from the table top (``table_height_m``
    shifts everything up). Robot A is clamped to the near long edge (y = -0.05 m) and
    robot B to the far one (y = 2.05 m), both at the middle of the row (x = 2.3 m), so
    that together they reach a 2.6 m × 1.9 m truss centred on the tables (a UR10e reaches
    about 1.25 m with its TCP pointing down 0.2 m past the flange). The truss lies flat
    on support blocks ``support_height_m`` high (:data:`PAPER_SUPPORT_HEIGHT_M`).
    Each feed holds the next stud on a shelf at table height beside its robot, 0.7 m
    to the side and 0.45 m outwards (the stud frame of the waiting 60 mm stud).
    """
    z = table_height_m
    q_b = quat_wxyz_from_axis_angle(np.array([0.0, 0.0, 1.0]), math.pi)
    return ExecutionCellSpec(
        robots=(
            RobotSpec("ur10e_a", Pose((2.3, -0.05, z)), Pose((1.6, -0.5, z + 0.03))),
            RobotSpec("ur10e_b", Pose((2.3, 2.05, z), q_b), Pose((3.0, 2.5, z + 0.03), q_b)),
        ),
        tables_m=((0.0, 0.0, 1.533, 2.0), (1.533, 0.0, 3.067, 2.0), (3.067, 0.0, 4.6, 2.0)),
        table_height_m=z,
        support_height_m=support_height_m,
    )


def always_reachable(T_base_tcp: Pose) -> bool:
    """A reach check that accepts every pose (no kinematics: plans without robots)."""
    return True


def motion_from_reach(reach: ReachCheck) -> MotionCheck:
    """A motion check from a pose check: every pose reachable (no branch continuity)."""

    def follow(poses: Sequence[Pose]) -> tuple[int, str]:
        for k, T in enumerate(poses):
            if not reach(T):
                return k, "out of reach"
        return -1, ""

    return follow


def within_sphere(radius_m: float = 1.3) -> ReachCheck:
    """A crude reach check: TCP within ``radius_m`` of the base origin (tests, sketches)."""

    def reach(T_base_tcp: Pose) -> bool:
        return float(np.linalg.norm(T_base_tcp.position)) <= radius_m

    return reach


def cell_from_json(text: str, source: str = "the cell file") -> ExecutionCellSpec:
    """A cell from JSON: the plan's ``cell`` object (docs/design.md, "Cell file").

    Keys: ``robots`` (list of ``name``, ``model``, ``T_world_base``, ``T_world_feed``
    frames), ``tables_m`` (``[x0, y0, x1, y1]`` rectangles, ``x0 < x1``, ``y0 < y1``),
    ``table_height_m``, ``support_height_m`` and optionally ``tool_offset_m`` (the TCP
    along the flange z axis [m], kept in :attr:`ExecutionCellSpec.extras`).

    Raises:
        DesignError: not JSON, a key missing or of the wrong type, a bad value
            (names the key and ``source``).
    """
    try:
        d = json.loads(text)
    except json.JSONDecodeError as e:
        raise DesignError(f"{source} is not JSON: {e}") from e
    if not isinstance(d, dict):
        raise DesignError(f"{source} must hold one JSON object, got {type(d).__name__}")
    known = {"robots", "tables_m", "table_height_m", "support_height_m", "tool_offset_m"}
    unknown = sorted(set(d) - known)
    if unknown:
        raise DesignError(f"{source}: unknown keys {unknown}; allowed: {sorted(known)}")
    robots = d.get("robots")
    if not isinstance(robots, list) or not robots:
        raise DesignError(f"{source}: 'robots' must be a non-empty list of robots")
    for k, r in enumerate(robots):
        missing = [
            x
            for x in ("name", "T_world_base", "T_world_feed")
            if not isinstance(r, dict) or x not in r
        ]
        if missing:
            raise DesignError(f"{source}: robots[{k}] lacks {missing}")
    for k, t in enumerate(d.get("tables_m", [])):
        ok = isinstance(t, list) and len(t) == 4 and all(isinstance(v, int | float) for v in t)
        if not ok or not (t[0] < t[2] and t[1] < t[3]):
            raise DesignError(
                f"{source}: tables_m[{k}] must be [x0, y0, x1, y1] with x0 < x1, y0 < y1; got {t}"
            )
    for key in ("table_height_m", "support_height_m", "tool_offset_m"):
        if key in d and (not isinstance(d[key], int | float) or not math.isfinite(d[key])):
            raise DesignError(f"{source}: {key} must be a number, got {d[key]!r}")
    if "tool_offset_m" in d and not 0.0 <= d["tool_offset_m"] <= 1.0:
        raise DesignError(f"{source}: tool_offset_m must be in [0, 1] m, got {d['tool_offset_m']}")
    try:
        cell = ExecutionCellSpec.from_dict(d)
    except (KeyError, TypeError, ValueError) as e:
        raise DesignError(f"{source}: {e}") from e
    if "tool_offset_m" in d:
        cell.extras["tool_offset_m"] = float(d["tool_offset_m"])
    return cell


def cell_to_json(cell: ExecutionCellSpec, tool_offset_m: float | None = None) -> str:
    """The cell as the JSON :func:`cell_from_json` reads (2-space indent), with
    ``tool_offset_m`` if given (else the one in ``cell.extras``, if any)."""
    d = cell.to_dict()
    tool = tool_offset_m if tool_offset_m is not None else cell.extras.get("tool_offset_m")
    if tool is not None:
        d["tool_offset_m"] = float(tool)
    return json.dumps(d, indent=2) + "\n"
