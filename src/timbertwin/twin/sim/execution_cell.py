"""What of the execution cell is in an interlocking step's physics besides its two studs.

Each interlocking step runs in a MuJoCo cell of its own, in the assigned robot's base
frame (:mod:`timbertwin.twin.sim.joint_cell`). What is built persists between steps as
the twin's account of the structure (:class:`~timbertwin.twin.sim.assembly.BuiltStud`,
where each stud truly lies), and every step's cell is made from it, so the step meets
the cell as it is:

* the plan's **tables** (their tops, :func:`~timbertwin.design.obstacles.table_boxes`),
  turned into the robot's frame (:func:`table_fixture`);
* every robot's **stock feed**, a shelf under its waiting stud (:func:`feed_scene_studs`);
* every **other robot** of the plan, parked at :data:`PARKED_JOINTS_RAD` (upright, its
  tool over its base) while this one works: its links and tool as the cylinders of the
  project's UR10e model (:data:`~timbertwin.robot.ur10e_links.UR10E_LINK_CYLINDERS`;
  its grippers' housings are not modelled) (:func:`parked_robot_fixture`);
* the plan's **support blocks** where the design puts them
  (:func:`~timbertwin.design.table_check.plan_support_blocks`), as fixed bodies named
  ``support_<label>`` (:func:`support_scene_studs`);
* every **stud built so far**, fixed where it truly lies, with the plan's notches
  (:func:`~timbertwin.design.table_check.plan_stud_geometries`; the receiving stud of an
  interlocking step has its joint's geometry instead) (:func:`built_stud_scene_studs`).

Nothing in these collides with each other (static bodies); the arm, its tool and the
held stud collide with all of them, and each such contact is a protective stop
(``SimRobot(held_stud_may_touch=...)``), except the held stud's with its receiving stud
and with the support blocks the plan screws it to (it is meant to rest on them).
"""

from __future__ import annotations

import hashlib
import re
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from timbertwin.design.geometry import Box, BoxObstacles
from timbertwin.robot.sim.cell import Fixture, SceneStud
from timbertwin.robot.ur10e import HOME_JOINTS_RAD
from timbertwin.robot.ur10e_links import UR10E_LINK_CYLINDERS, link_frames, tool_cylinders
from timbertwin.spatial import Pose, quat_wxyz_from_matrix

__all__ = [
    "BUILT_PREFIX",
    "FEED_SHELF_M",
    "PARKED_JOINTS_RAD",
    "built_scene_name",
    "built_stud_scene_studs",
    "feed_scene_name",
    "feed_scene_stud",
    "feed_scene_studs",
    "feed_shelf_box",
    "feed_shelf_boxes",
    "parked_robot_boxes",
    "parked_robot_fixture",
    "parked_robot_obstacles",
    "scene_name",
    "step_fixtures",
    "support_blocks_of",
    "support_scene_name",
    "support_scene_studs",
    "table_fixture",
]

#: Where a robot waits while the other works: the UR home pose (arm upright over its
#: base), the pose that takes the least of the shared space. A choice, not tuned.
PARKED_JOINTS_RAD = HOME_JOINTS_RAD

#: Scene name of a built stud: ``built_<plan name>`` (apart from the joint cell's
#: ``receiving`` and ``inserted``).
BUILT_PREFIX = "built_"
_VALID = re.compile(r"^[A-Za-z][A-Za-z0-9_\-]*$")  # a SceneStud's name
_UNSAFE = re.compile(r"[^A-Za-z0-9_\-]")

_BUILT_RGBA = (0.8, 0.66, 0.48, 1.0)
_ROBOT_RGBA = (0.62, 0.66, 0.7, 1.0)


def table_fixture(plan: Any, T_frame_world: Pose) -> Fixture:
    """The plan's table tops as one fixture, in the frame ``T_frame_world`` maps into."""
    from timbertwin.design.obstacles import table_boxes

    tb = table_boxes(plan.cell)
    boxes = tuple(
        Box(np.asarray(h), T_frame_world @ Pose(c, quat_wxyz_from_matrix(R)), name=n)
        for h, c, R, n in zip(tb.half_m, tb.centre_m, tb.rotation, tb.names, strict=True)
    )
    return Fixture("tables", boxes=boxes, rgba=(0.62, 0.6, 0.56, 1.0))


def _parked_cylinders(
    T_frame_base: Pose, q: Iterable[float] = PARKED_JOINTS_RAD, gripper_spacing_m: float = 0.20
) -> list[tuple[tuple[float, float, float], tuple[float, float, float], float]]:
    frames = link_frames(np.asarray(list(q), dtype=np.float64))[0]
    out = []
    M = T_frame_base.as_matrix()
    for c in UR10E_LINK_CYLINDERS + tool_cylinders(gripper_spacing_m):
        T = M @ frames[c.frame]
        p0 = T[:3, :3] @ np.asarray(c.p0_m) + T[:3, 3]
        p1 = T[:3, :3] @ np.asarray(c.p1_m) + T[:3, 3]
        out.append(
            (
                (float(p0[0]), float(p0[1]), float(p0[2])),
                (float(p1[0]), float(p1[1]), float(p1[2])),
                float(c.radius_m),
            )
        )
    return out


def parked_robot_fixture(name: str, T_frame_base: Pose) -> Fixture:
    """Robot ``name`` parked at :data:`PARKED_JOINTS_RAD`, its base at ``T_frame_base``."""
    return Fixture(
        f"robot_{name}", cylinders=tuple(_parked_cylinders(T_frame_base)), rgba=_ROBOT_RGBA
    )


def parked_robot_boxes(name: str, T_frame_base: Pose) -> list[Box]:
    """The parked robot for a kinematic link check: each of its cylinders as the box
    round it (:class:`~timbertwin.design.geometry.Box`, axis along the box's x)."""
    out = []
    for k, (p0, p1, r) in enumerate(_parked_cylinders(T_frame_base)):
        a, b = np.asarray(p0), np.asarray(p1)
        x = (b - a) / np.linalg.norm(b - a)
        helper = np.array([0.0, 0.0, 1.0]) if abs(x[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
        y = np.cross(helper, x)
        y /= np.linalg.norm(y)
        R = np.column_stack([x, y, np.cross(x, y)])
        half = np.array([0.5 * float(np.linalg.norm(b - a)), r, r])
        out.append(
            Box(half, Pose(0.5 * (a + b), quat_wxyz_from_matrix(R)), name=f"robot {name} [{k}]")
        )
    return out


#: The stock feed's shelf under a waiting stud: length, width, thickness [m] (the feed
#: frame's x, y, z); its top carries a 60 mm stud at the feed pose (the plan's
#: ``T_world_feed`` is the waiting stud's frame). A modelling choice.
FEED_SHELF_M = (0.8, 0.25, 0.04)


def feed_shelf_box(T_frame_feed: Pose, stud_height_m: float, name: str = "") -> Box:
    """The stock feed's shelf under its waiting stud (``T_frame_feed``), as a box in that
    frame's parent."""
    lx, ly, lz = FEED_SHELF_M
    centre = T_frame_feed @ Pose((0.0, 0.0, -0.5 * stud_height_m - 0.5 * lz))
    return Box(np.array([0.5 * lx, 0.5 * ly, 0.5 * lz]), centre, name=name)


def feed_shelf_boxes(plan: Any) -> list[Box]:
    """Every robot's feed shelf in the world (:func:`feed_shelf_box`), named
    ``"feed shelf <robot>"``."""
    h = _stud_height(plan)
    return [
        feed_shelf_box(r.T_world_feed, h, f"feed shelf {r.name}")
        for r in plan.cell.robots
        if getattr(r, "T_world_feed", None) is not None
    ]


def _stud_height(plan: Any) -> float:
    return float(plan.studs[0].height_m) if plan.studs else 0.06


def feed_scene_stud(name: str, T_frame_feed: Pose, stud_height_m: float) -> SceneStud:
    """Robot ``name``'s stock feed shelf under its waiting stud (``T_frame_feed``), a
    fixed body named ``feed_<robot>`` (a stud it holds may be put down on it)."""
    shelf = feed_shelf_box(T_frame_feed, stud_height_m)
    scene = feed_scene_name(name)
    box = Box(shelf.half_extents_m, name=f"{scene}_box")
    return SceneStud(scene, (box,), shelf.pose, fixed=True, rgba=(0.3, 0.55, 0.35, 1.0))


def feed_scene_studs(plan: Any, T_base_world: Pose) -> tuple[SceneStud, ...]:
    """Every robot's stock feed shelf (:func:`feed_scene_stud`), in the robot's frame."""
    h = _stud_height(plan)
    return tuple(
        feed_scene_stud(r.name, T_base_world @ r.T_world_feed, h)
        for r in plan.cell.robots
        if getattr(r, "T_world_feed", None) is not None
    )


def step_fixtures(plan: Any, robot: str, T_base_world: Pose) -> tuple[Fixture, ...]:
    """The tables and every other robot of the plan (parked), in ``robot``'s base frame."""
    out = [table_fixture(plan, T_base_world)] if plan.cell.tables_m else []
    for r in plan.cell.robots:
        if r.name != robot:
            out.append(parked_robot_fixture(r.name, T_base_world @ r.T_world_base))
    return tuple(out)


def built_stud_scene_studs(
    plan: Any,
    built: Mapping[str, Any],
    exclude: Iterable[str],
    T_base_world: Pose,
    pieces: Mapping[str, tuple[Any, ...]] | None = None,
) -> tuple[SceneStud, ...]:
    """Every stud built so far but ``exclude``, fixed where it truly lies (its
    ``T_world_true``), in the robot's base frame; named ``built_<stud>``. Its shape is
    ``pieces[stud]`` (the plan's notched stud, stud frame) if given, else its full box."""
    studs = {s.name: s for s in plan.studs}
    skip = set(exclude)
    out = []
    for name in sorted(built):
        if name in skip or name not in studs:
            continue
        s = studs[name]
        half = 0.5 * np.array([s.length_m, s.width_m, s.height_m])
        shape = (
            tuple(pieces[name]) if pieces and name in pieces else (Box(half, name=f"{name}_box"),)
        )
        out.append(
            SceneStud(
                built_scene_name(name),
                shape,
                T_base_world @ built[name].T_world_true,
                fixed=True,
                rgba=_BUILT_RGBA,
            )
        )
    return tuple(out)


def support_blocks_of(plan: Any) -> dict[str, Box]:
    """The plan's support blocks in the world by the names its studs use (``"support
    A"``), or none if no stud names a support."""
    from timbertwin.design.table_check import plan_support_blocks

    if not any(getattr(s, "supports", ()) for s in plan.studs):
        return {}
    return plan_support_blocks(plan)


def scene_name(prefix: str, name: str) -> str:
    """The scene's name for a cell's object named ``name`` (any string, e.g. a support
    ``"-1,1"`` of a proposed cell): ``prefix + name`` if a scene name may be that
    (:class:`~timbertwin.robot.sim.cell.SceneStud`: a letter, then letters, digits,
    ``_`` or ``-``); otherwise every other character replaced by ``_`` and a short hash
    of the name added, so that two names stay two."""
    plain = f"{prefix}{name}"
    if _VALID.match(plain):
        return plain
    digest = hashlib.sha1(str(name).encode()).hexdigest()[:6]
    return f"{prefix or 'x_'}{_UNSAFE.sub('_', str(name))}_{digest}"


def built_scene_name(stud: str) -> str:
    """A built stud's scene name: ``"S05"`` -> ``"built_S05"``."""
    return scene_name(BUILT_PREFIX, stud)


def feed_scene_name(robot: str) -> str:
    """A robot's stock feed's scene name: ``"ur10e_a"`` -> ``"feed_ur10e_a"``."""
    return scene_name("feed_", robot)


def support_scene_name(support: str) -> str:
    """A support's scene name: ``"support A"`` -> ``"support_A"``; a name that cannot be
    one (``"-1,1"``) -> ``"support__1_1_<hash>"``."""
    plain = support.replace(" ", "_")
    return plain if _VALID.match(plain) else scene_name("support_", support)


def support_scene_studs(blocks: Mapping[str, Box], T_base_world: Pose) -> tuple[SceneStud, ...]:
    """The support blocks (world frame, by name) as fixed bodies in the robot's frame."""
    return tuple(
        SceneStud(
            support_scene_name(name),
            (Box(box.half_extents_m, name=f"{support_scene_name(name)}_box"),),
            T_base_world @ box.pose,
            fixed=True,
            friction=0.5,
            rgba=(0.55, 0.56, 0.6, 1.0),
        )
        for name, box in sorted(blocks.items())
    )


def parked_robot_obstacles(plan: Any, robot: str) -> BoxObstacles | None:
    """The plan's other robots, parked, as boxes in the world (a place step's check)."""
    boxes: list[Box] = []
    for r in plan.cell.robots:
        if r.name != robot:
            boxes += parked_robot_boxes(r.name, r.T_world_base)
    return BoxObstacles.from_boxes(boxes, "robot") if boxes else None
