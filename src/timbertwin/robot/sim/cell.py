"""What the simulated cell contains: frozen, validated specifications.

Frames and heights (one convention for the whole cell):

* ``world``: z up, **z = 0 is the table top**. The robot base stands on the table at
  ``SimSceneSpec.base_pose`` (default: the world origin, so ``T_world_base = identity``).
* A stud's pieces are given in the stud frame; ``SceneStud.pose`` is ``T_world_stud``.
* The tool: ``T_flange_tcp`` = a translation ``ToolSpec.tcp_offset_m`` along the flange
  z axis (z points out of the flange). The TCP is the midpoint between the two parallel
  grippers (``gripper_spacing_m`` apart along tool x) and lies on the top face of a
  grasped stud; the fingers close along tool y.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, replace

import numpy as np

from timbertwin.design.geometry import Box, ConvexPiece, pieces_bounds
from timbertwin.errors import ConfigurationError
from timbertwin.robot.ur10e import READY_JOINTS_RAD, check_joints
from timbertwin.spatial import FloatArray, Pose

_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_\-]*$")

#: Contact parameters that keep 0.5 mm clearances meaningful (docs/joint.md).
DEFAULT_SOLREF = (0.004, 1.0)
DEFAULT_SOLIMP = (0.95, 0.99, 0.0005, 0.5, 2.0)


def _positive(name: str, value: float) -> float:
    v = float(value)
    if not math.isfinite(v) or v <= 0:
        raise ConfigurationError(f"{name} must be a finite number > 0, got {value!r}")
    return v


@dataclass(frozen=True, eq=False)
class SceneStud:
    """One stud in the cell.

    Attributes:
        name: identifier (letters, digits, ``_``, ``-``; starts with a letter).
        pieces: convex pieces in the stud frame [m] (a union; see ``design.geometry``).
        pose: ``T_world_stud`` at the start.
        fixed: True for a stud that is part of the built structure (does not move unless
            teleported with ``SimRobot.set_stud_pose``); False for a free rigid body.
        mass_kg: mass of a free stud [kg] (pine, 60 x 60 x 500 mm: about 0.8 kg).
        friction: sliding friction coefficient against everything (wood: 0.3-0.5).
        solref: MuJoCo contact ``solref`` (time constant [s], damping ratio); a negative
            pair means direct stiffness / damping (wood compliance, press fits).
        solimp: MuJoCo contact ``solimp`` (5 values).
        rgba: colour.
    """

    name: str
    pieces: tuple[ConvexPiece, ...]
    pose: Pose = field(default_factory=Pose)
    fixed: bool = False
    mass_kg: float = 0.8
    friction: float = 0.4
    solref: tuple[float, float] = DEFAULT_SOLREF
    solimp: tuple[float, float, float, float, float] = DEFAULT_SOLIMP
    rgba: tuple[float, float, float, float] = (0.85, 0.68, 0.45, 1.0)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not _NAME.match(self.name):
            raise ConfigurationError(
                f"stud name must start with a letter and contain only letters, digits, "
                f"'_' or '-'; got {self.name!r}"
            )
        pieces = tuple(self.pieces)
        if not pieces or not all(isinstance(p, ConvexPiece) for p in pieces):
            raise ConfigurationError(
                f"stud {self.name!r}: pieces must be a non-empty list of Box / ConvexHull"
            )
        object.__setattr__(self, "pieces", pieces)
        if not isinstance(self.pose, Pose):
            raise ConfigurationError(f"stud {self.name!r}: pose must be a Pose (T_world_stud)")
        _positive(f"stud {self.name!r}: mass_kg", self.mass_kg)
        f = float(self.friction)
        if not math.isfinite(f) or f < 0:
            raise ConfigurationError(f"stud {self.name!r}: friction must be >= 0, got {f}")
        if len(self.solref) != 2 or len(self.solimp) != 5 or len(self.rgba) != 4:
            raise ConfigurationError(f"stud {self.name!r}: solref needs 2 values, solimp 5, rgba 4")

    def bounds_in_stud(self) -> FloatArray:
        """Axis-aligned bounds ``[[min xyz], [max xyz]]`` (2, 3) [m] in the stud frame."""
        return pieces_bounds(list(self.pieces))

    def world_vertices(self, pose: Pose | None = None) -> FloatArray:
        """All piece vertices (N, 3) [m] in the world at ``pose`` (default ``self.pose``)."""
        T = self.pose if pose is None else pose
        return T.transform_points(np.concatenate([p.vertices() for p in self.pieces]))


def box_stud(
    name: str,
    pose: Pose,
    length_m: float = 0.5,
    width_m: float = 0.06,
    height_m: float = 0.06,
    **kwargs: object,
) -> SceneStud:
    """A plain rectangular stud: length along stud x, origin at its centre."""
    half = [
        _positive("length_m", length_m) / 2,
        _positive("width_m", width_m) / 2,
        _positive("height_m", height_m) / 2,
    ]
    return SceneStud(name, (Box(np.array(half), name=f"{name}_box"),), pose, **kwargs)  # type: ignore[arg-type]


def top_grasp_in_stud(stud: SceneStud) -> Pose:
    """``T_stud_tcp`` for grasping a stud from above at the centre of its top face.

    The tool z axis points down into the stud (stud -z), tool x runs along stud x (the
    grippers straddle the length), so the rotation is a half turn about stud x.
    """
    lo, hi = stud.bounds_in_stud()
    c = 0.5 * (lo + hi)
    return Pose([c[0], c[1], hi[2]], [0.0, 1.0, 0.0, 0.0])


@dataclass(frozen=True)
class ToolSpec:
    """The end effector: flange adapter, a beam with two parallel grippers.

    Attributes:
        tcp_offset_m: flange origin to TCP along flange z [m].
        gripper_spacing_m: distance between the two grippers along tool x [m] (paper: 0.2).
        mass_kg: tool mass [kg]; com_m: its centre of mass in the flange frame [m].
        finger_open_half_gap_m: half the opening between the finger pads [m].
        close_time_s: time a pneumatic gripper takes to close or open [s].
        grasp_tolerance_m: how far [m] the TCP may be from a stud's top face (and from
            its outline) for ``set_gripper(True)`` to grasp it.
    """

    tcp_offset_m: float = 0.20
    gripper_spacing_m: float = 0.20
    mass_kg: float = 2.0
    com_m: tuple[float, float, float] = (0.0, 0.0, 0.10)
    finger_open_half_gap_m: float = 0.045
    close_time_s: float = 0.2
    grasp_tolerance_m: float = 0.015

    def __post_init__(self) -> None:
        for n in (
            "tcp_offset_m",
            "gripper_spacing_m",
            "mass_kg",
            "finger_open_half_gap_m",
            "grasp_tolerance_m",
        ):
            _positive(f"ToolSpec.{n}", getattr(self, n))
        if self.tcp_offset_m < 0.1:
            raise ConfigurationError(
                f"ToolSpec.tcp_offset_m must be >= 0.1 m (the adapter and beam), "
                f"got {self.tcp_offset_m}"
            )
        if not 0 <= float(self.close_time_s) < 5:
            raise ConfigurationError("ToolSpec.close_time_s must be in [0, 5) s")

    @property
    def tcp_in_flange(self) -> Pose:
        """``T_flange_tcp``."""
        return Pose([0.0, 0.0, self.tcp_offset_m])


@dataclass(frozen=True)
class TableSpec:
    """The table; its top is the plane world z = 0.

    Attributes:
        center_xy_m: centre of the top in world x, y [m].
        size_xy_m: length and width of the top [m].
        thickness_m: thickness of the top plate [m]; height_m: floor to top [m] (visual).
        friction: sliding friction of the top.
    """

    center_xy_m: tuple[float, float] = (-0.55, 0.0)
    size_xy_m: tuple[float, float] = (1.9, 2.0)
    thickness_m: float = 0.04
    height_m: float = 0.85
    friction: float = 0.5

    def __post_init__(self) -> None:
        _positive("TableSpec.size_xy_m[0]", self.size_xy_m[0])
        _positive("TableSpec.size_xy_m[1]", self.size_xy_m[1])
        _positive("TableSpec.thickness_m", self.thickness_m)
        _positive("TableSpec.height_m", self.height_m)

    def contains_xy(self, xy: FloatArray) -> FloatArray:
        """Boolean mask (N,) of points (N, 2) over the table top."""
        c = np.asarray(self.center_xy_m)
        h = 0.5 * np.asarray(self.size_xy_m)
        return np.asarray(np.all(np.abs(xy - c) <= h, axis=-1))


@dataclass(frozen=True, eq=False)
class Fixture:
    """A fixed part of the cell other than the table and the studs: another table, a
    support block, a parked robot. Its geometry is given in the cell's world frame; it
    collides with the arm, the tool and free studs (not with the table, fixed studs or
    other fixtures: MuJoCo does not collide static bodies with each other).

    Attributes:
        name: identifier (the body is ``fixture_<name>``; letters, digits, ``_``, ``-``).
        boxes: oriented boxes (:class:`~timbertwin.design.geometry.Box`, ``pose`` in the
            world frame).
        cylinders: ``(p0, p1, radius)`` cylinders between two world points [m].
        friction: sliding friction coefficient.
        rgba: colour.
    """

    name: str
    boxes: tuple[Box, ...] = ()
    cylinders: tuple[tuple[tuple[float, float, float], tuple[float, float, float], float], ...] = ()
    friction: float = 0.5
    rgba: tuple[float, float, float, float] = (0.55, 0.56, 0.6, 1.0)

    def __post_init__(self) -> None:
        if not _NAME.match(self.name):
            raise ConfigurationError(
                f"fixture name {self.name!r}: letters, digits, '_' and '-', starting with a letter"
            )
        object.__setattr__(self, "boxes", tuple(self.boxes))
        cyl = []
        for p0, p1, r in self.cylinders:
            a, b = np.asarray(p0, dtype=np.float64), np.asarray(p1, dtype=np.float64)
            if a.shape != (3,) or b.shape != (3,) or not np.all(np.isfinite(np.r_[a, b])):
                raise ConfigurationError(f"fixture {self.name!r}: cylinder ends must be 3 numbers")
            if float(np.linalg.norm(b - a)) <= 1e-9:
                raise ConfigurationError(f"fixture {self.name!r}: a cylinder has no length")
            _positive(f"fixture {self.name!r} cylinder radius", r)
            cyl.append((tuple(float(v) for v in a), tuple(float(v) for v in b), float(r)))
        object.__setattr__(self, "cylinders", tuple(cyl))
        if not self.boxes and not self.cylinders:
            raise ConfigurationError(f"fixture {self.name!r} has no geometry")


def _default_studs() -> tuple[SceneStud, ...]:
    receiving = box_stud(
        "receiving", Pose([-0.80, 0.25, 0.03], [math.sqrt(0.5), 0, 0, math.sqrt(0.5)]), fixed=True
    )
    inserted = box_stud("inserted", DEFAULT_STOCK_POSE)
    return (receiving, inserted)


#: Where the stud to insert lies at the start of the default cell (``T_world_stud``).
DEFAULT_STOCK_POSE = Pose([-0.75, -0.40, 0.03])


@dataclass(frozen=True, eq=False)
class SimSceneSpec:
    """A whole cell: robot base pose, table, studs, stock position, tool, start joints.

    Validated on construction: unique stud names, no stud reaching into the table top
    (:class:`~timbertwin.errors.ConfigurationError` naming the stud), start joints
    within the limits.

    Attributes:
        base_pose: ``T_world_base`` of the UR10e (on the table: z = 0).
        table: the table; None for a cell whose tables are :attr:`fixtures` (the plan's
            execution cell: several tables, turned in the robot's frame).
        studs: studs placed from data.
        stock_pose: ``T_world_stud`` of the stock position where a stud to insert waits.
        tool: the end effector.
        initial_joints: start joints (6,) [rad] (default: tool pointing down).
        timestep_s: physics step [s] (1 ms); the control period is 2 steps.
        fixtures: fixed parts besides the table and the studs (:class:`Fixture`).
    """

    base_pose: Pose = field(default_factory=Pose)
    table: TableSpec | None = field(default_factory=TableSpec)
    studs: tuple[SceneStud, ...] = field(default_factory=_default_studs)
    stock_pose: Pose = DEFAULT_STOCK_POSE
    tool: ToolSpec = field(default_factory=ToolSpec)
    initial_joints: FloatArray = field(default_factory=lambda: READY_JOINTS_RAD.copy())
    timestep_s: float = 0.001
    fixtures: tuple[Fixture, ...] = ()

    def __post_init__(self) -> None:
        fixtures = tuple(self.fixtures)
        object.__setattr__(self, "fixtures", fixtures)
        for fx in fixtures:
            if not isinstance(fx, Fixture):
                raise ConfigurationError(f"fixtures must be Fixture values, got {type(fx)}")
        fnames = [fx.name for fx in fixtures]
        fdup = {n for n in fnames if fnames.count(n) > 1}
        if fdup:
            raise ConfigurationError(f"fixture names must be unique; repeated: {sorted(fdup)}")
        studs = tuple(self.studs)
        object.__setattr__(self, "studs", studs)
        names = [s.name for s in studs]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise ConfigurationError(f"stud names must be unique; repeated: {sorted(dup)}")
        for s in studs:
            if not isinstance(s, SceneStud):
                raise ConfigurationError(f"studs must be SceneStud values, got {type(s)}")
            if self.table is not None:
                check_stud_above_table(s, self.table)
        q = check_joints(self.initial_joints, "SimSceneSpec.initial_joints")
        q.setflags(write=False)
        object.__setattr__(self, "initial_joints", q)
        if not 0.0002 <= float(self.timestep_s) <= 0.002:
            raise ConfigurationError(
                f"SimSceneSpec.timestep_s must be in [0.2, 2] ms, got {self.timestep_s} s"
            )
        if abs(round(0.002 / self.timestep_s) * self.timestep_s - 0.002) > 1e-12:
            raise ConfigurationError("SimSceneSpec.timestep_s must divide the 2 ms control period")

    def stud(self, name: str) -> SceneStud:
        """The stud called ``name``."""
        for s in self.studs:
            if s.name == name:
                return s
        raise ConfigurationError(
            f"no stud {name!r} in the cell; studs: {[s.name for s in self.studs]}"
        )

    def with_studs(self, studs: tuple[SceneStud, ...] | list[SceneStud]) -> SimSceneSpec:
        """A copy with other studs (validated again)."""
        return replace(self, studs=tuple(studs))


def check_stud_above_table(
    stud: SceneStud, table: TableSpec, pose: Pose | None = None, tolerance_m: float = 1e-4
) -> None:
    """Refuse a stud (at ``pose``, default its own) that reaches into the table top.

    Raises:
        ConfigurationError: naming the stud, how deep it reaches and where the top is.
    """
    v = stud.world_vertices(pose)
    over = table.contains_xy(v[:, :2])
    z_low = v[over, 2]
    if z_low.size and float(z_low.min()) < -tolerance_m:
        depth = -float(z_low.min())
        raise ConfigurationError(
            f"stud {stud.name!r} reaches {depth * 1e3:.2f} mm into the table (lowest point "
            f"z = {-depth:.4f} m; the table top is the plane z = 0): place it on or above it"
        )
