"""The simulated cell for one cross-lap joint, with the disturbance hooks of a campaign.

The robot (and the skill) know only the nominal joint pose ``T_world_joint``; the
physics gets the disturbed one:

* **placement error** ``placement_error`` (in the joint frame): the receiving stud R
  lies at ``T_world_joint @ placement_error @ T_joint_receiving``;
* **grasp offset** ``grasp_offset`` (in the inserted stud's frame): the inserted stud I
  sits in the gripper at ``T_world_tcp @ inv(T_inserted_tcp) @ grasp_offset`` instead
  of ``T_world_tcp @ inv(T_inserted_tcp)``;
* **clearance** ``clearance_m``: the joint's geometry is rebuilt with it (the
  manufacturing tolerance of this pair of studs), the nominal path is unchanged;
* **friction** ``friction``: wood on wood, both studs.

Sensor noise and bias are the sensor's (``SimRobot(sensor=SensorSpec(...))``).

:func:`open_joint_cell` opens a :class:`~timbertwin.robot.sim.SimRobot` on such a cell
with I already in the gripper at the path's start; :func:`joint_state` is the ground
truth (seated and locked) read from the physics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from timbertwin.design.joint import CrossLapJoint
from timbertwin.errors import ConfigurationError
from timbertwin.robot.sim.cell import SceneStud, SimSceneSpec
from timbertwin.robot.ur10e import READY_JOINTS_RAD, inverse_kinematics
from timbertwin.spatial import FloatArray, Pose
from timbertwin.twin.localization import (
    SEATED_MARGIN_M,
    SEATED_TURN_SHARE,
    LocalizationCheck,
    LocalizationConfig,
    SeatedLimits,
    check_localized,
    is_seated,
    measure_pose,
    relative_deviation,
)
from timbertwin.twin.phases import GRAVITY_M_S2, Payload
from timbertwin.twin.skill import tcp_goal_for_joint, tcp_start_for_joint

if TYPE_CHECKING:
    from timbertwin.robot.sim import SensorSpec, SimRobot, WrenchLimit

__all__ = [
    "INSERTED_STUD",
    "RECEIVING_STUD",
    "SEATED_MARGIN_M",
    "SEATED_TURN_SHARE",
    "JointCellSpec",
    "SeatedLimits",
    "clear_protective_stop",
    "extraction_directions",
    "is_seated",
    "joint_deviation",
    "joint_region_pieces",
    "joint_state",
    "localize_released_pair",
    "make_joint_cell",
    "open_joint_cell",
    "payloads_for_cell",
    "pull_test",
    "release_and_read_ground_truth",
    "weight_support_wrench",
]

#: Stud names in a joint cell.
RECEIVING_STUD = "receiving"
INSERTED_STUD = "inserted"

#: Ground truth (docs/twin.md, "Ground truth"), fixed before any constant of the twin was
#: tuned. *Seated*: :class:`~timbertwin.twin.localization.SeatedLimits` (the definition
#: lives with the twin, which judges the localized pose against it).
#: *Interlocked*: after the release, with the tool withdrawn, a pull of ``PULL_FORCE_N`` at
#: the crossing along each extraction direction (straight out along the joint normal, and
#: out along I's channel) for ``PULL_S`` moves the hole centre (relative to R) by less than
#: the joint's play ``2c`` plus ``PULL_COMPLIANCE_M`` (soft contact). A stud that is not
#: locked leaves the joint under the pull (it is stopped at ``PULL_ESCAPE_M``).
PULL_FORCE_N = 50.0
PULL_S = 0.25
PULL_COMPLIANCE_M = 1.0e-3
PULL_ESCAPE_M = 0.010
#: How far the tool withdraws (world +z) after the release, before the pulls [m].
RETREAT_M = 0.06


def joint_deviation(robot: Any, joint: CrossLapJoint) -> dict[str, float]:
    """I's deviation from its design pose relative to R, in the joint frame (continuous):
    :func:`~timbertwin.twin.localization.relative_deviation` of the physics' poses."""
    T_r_i = robot.stud_pose(RECEIVING_STUD).inverse() @ robot.stud_pose(INSERTED_STUD)
    return relative_deviation(T_r_i, joint)


@dataclass(frozen=True, eq=False)
class JointCellSpec:
    """A joint cell: the :class:`SimSceneSpec` plus what was put into it.

    Attributes:
        cell: the MuJoCo cell (R fixed at the disturbed pose, I at the grasp pose).
        joint: the joint as built (clearance applied).
        T_world_joint: the nominal joint pose (what the robot knows).
        placement_error: R's error in the joint frame.
        grasp_offset: I's offset in the gripper, in I's frame.
        start_joints: arm joints (6,) [rad] with the TCP at the path's start.
        T_tcp_control: the skill's control point in the TCP frame (identity: the TCP):
            where the taught TCP is on I (``joint.T_inserted_tcp``, over the crossing)
            when the gripper holds I elsewhere (a plan's grasp along a long stud); the
            skill runs there (:class:`~timbertwin.robot.control_point.ControlPoint`).
        com_in_inserted_m: I's centre of mass in I's frame, as designed [m].
    """

    cell: SimSceneSpec
    joint: CrossLapJoint
    T_world_joint: Pose
    placement_error: Pose
    grasp_offset: Pose
    start_joints: FloatArray
    T_tcp_control: Pose = field(default_factory=Pose)
    com_in_inserted_m: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def T_world_joint_true(self) -> Pose:
        """The joint frame where R really is."""
        return self.T_world_joint @ self.placement_error

    @property
    def start_tcp(self) -> Pose:
        """Nominal ``T_world_tcp`` of the control point (the skill's TCP) at the path's
        start."""
        return tcp_start_for_joint(self.joint, self.T_world_joint)

    @property
    def start_tcp_physical(self) -> Pose:
        """Nominal ``T_world_tcp`` of the robot's own TCP at the path's start."""
        T: Pose = self.start_tcp @ self.T_tcp_control.inverse()
        return T

    @property
    def goal_tcp(self) -> Pose:
        """Nominal ``T_world_tcp`` at the final pose."""
        return tcp_goal_for_joint(self.joint, self.T_world_joint)

    def to_dict(self) -> dict[str, Any]:
        return {
            "T_world_joint": self.T_world_joint.to_dict(),
            "placement_error": self.placement_error.to_dict(),
            "grasp_offset": self.grasp_offset.to_dict(),
            "clearance_m": self.joint.clearance_m,
            "friction": self.cell.stud(RECEIVING_STUD).friction,
        }


def joint_cell_spec(
    joint: CrossLapJoint,
    T_world_joint: Pose,
    *,
    placement_error: Pose | None = None,
    grasp_offset: Pose | None = None,
    clearance_m: float | None = None,
    friction: float | None = None,
    base: SimSceneSpec | None = None,
    stud_mass_kg: float | None = None,
    receiving_body: tuple[Any, ...] | None = None,
    inserted_body: tuple[Any, ...] | None = None,
    T_inserted_tcp: Pose | None = None,
    com_in_inserted_m: tuple[float, float, float] | None = None,
) -> JointCellSpec:
    """Build the cell for one joint (see the module docstring for the disturbances).

    Args:
        joint: the joint (its clearance is replaced by ``clearance_m`` if given).
        T_world_joint: nominal joint pose; the joint frame's z must point up.
        placement_error: R's pose error in the joint frame (default none).
        grasp_offset: I's pose error in the gripper, in I's frame (default none).
        clearance_m: this pair's clearance [m] (default: the joint's).
        friction: wood-on-wood friction (default: the ``SceneStud`` default).
        base: the cell to add the studs to (its own studs are dropped).
        stud_mass_kg: mass of I (default: pine at 500 kg/m³ of its bounding box).
        receiving_body, inserted_body: the rest of a stud as a plan has it (convex
            pieces in R's, I's frame; its other notches), around the joint's own
            region: the joint's pieces there (:func:`joint_region_pieces`, with this
            pair's clearance) and these elsewhere instead of the joint's plain studs.
        T_inserted_tcp: the gripper's grasp on I (the TCP in I's frame; default the
            taught ``joint.T_inserted_tcp``); the skill then runs at the taught grasp's
            point (:attr:`JointCellSpec.T_tcp_control`).
        com_in_inserted_m: I's centre of mass in I's frame (default its origin).

    Raises:
        ConfigurationError: unreachable start pose, a stud into the table, bad values.
    """
    placement_error = Pose() if placement_error is None else placement_error
    grasp_offset = Pose() if grasp_offset is None else grasp_offset
    if clearance_m is not None:
        if not (math.isfinite(clearance_m) and clearance_m > 0):
            raise ConfigurationError(f"clearance_m must be > 0, got {clearance_m}")
        joint = replace(joint, clearance_m=float(clearance_m))
    base = SimSceneSpec() if base is None else base
    kw: dict[str, Any] = {}
    if friction is not None:
        if not (math.isfinite(friction) and friction >= 0):
            raise ConfigurationError(f"friction must be >= 0, got {friction}")
        kw["friction"] = float(friction)
    T_world_r = T_world_joint @ placement_error @ joint.T_joint_receiving
    r_region, i_region = joint_region_pieces(joint)
    r_pieces = (
        tuple(joint.receiving_pieces()) if receiving_body is None else (*receiving_body, *r_region)
    )
    i_pieces = (
        tuple(joint.inserted_pieces()) if inserted_body is None else (*inserted_body, *i_region)
    )
    receiving = SceneStud(RECEIVING_STUD, r_pieces, T_world_r, fixed=True, **kw)
    T_i_tcp = joint.T_inserted_tcp if T_inserted_tcp is None else T_inserted_tcp
    T_tcp_control = T_i_tcp.inverse() @ joint.T_inserted_tcp
    point = tcp_start_for_joint(joint, T_world_joint)  # the control point's start
    T_world_i = point @ joint.T_inserted_tcp.inverse() @ grasp_offset
    start_tcp = point @ T_tcp_control.inverse()
    if stud_mass_kg is None:
        stud_mass_kg = 500.0 * joint.width_m * joint.height_m * joint.inserted_length_m
    inserted = SceneStud(
        INSERTED_STUD,
        i_pieces,
        T_world_i,
        fixed=False,
        mass_kg=float(stud_mass_kg),
        rgba=(0.62, 0.74, 0.86, 1.0),
        **kw,
    )
    T_base_flange = base.base_pose.inverse() @ start_tcp @ base.tool.tcp_in_flange.inverse()
    q0 = inverse_kinematics(T_base_flange, READY_JOINTS_RAD)
    cell = replace(base, studs=(receiving, inserted), initial_joints=q0)
    com = (0.0, 0.0, 0.0) if com_in_inserted_m is None else com_in_inserted_m
    return JointCellSpec(
        cell,
        joint,
        T_world_joint,
        placement_error,
        grasp_offset,
        q0,
        T_tcp_control,
        (float(com[0]), float(com[1]), float(com[2])),
    )


def joint_region_pieces(joint: CrossLapJoint) -> tuple[tuple[Any, ...], tuple[Any, ...]]:
    """The joint's own pieces around the crossing (R's neck and shoulders, I's hole and
    channel) as short studs, in R's and I's frames: what a plan's stud has in the
    joint's region, the rest of it being its own (``receiving_body``,
    ``inserted_body`` of :func:`joint_cell_spec`). The short studs run 10 mm past the
    region, the least :class:`~timbertwin.design.joint.CrossLapJoint` allows (a plan
    leaves 14-15 mm there)."""
    r_half = joint._shoulder_x + joint.lead_in_m + 0.0101
    i_half = joint.profile_half_length_m + joint.lead_in_m + 0.0101
    short = replace(
        joint,
        receiving_length_m=2.0 * r_half,
        receiving_offset_m=0.0,
        inserted_length_m=2.0 * i_half,
        inserted_offset_m=0.0,
    )
    from timbertwin.design.geometry import transform_piece

    at_r = Pose((joint.receiving_offset_m, 0.0, 0.0))
    at_i = Pose((0.0, joint.inserted_offset_m, 0.0))
    return (
        tuple(transform_piece(p, at_r) for p in short.receiving_pieces()),
        tuple(transform_piece(p, at_i) for p in short.inserted_pieces()),
    )


def payloads_for_cell(spec: JointCellSpec) -> tuple[Payload, Payload]:
    """``(tool + stud, stud)`` as the twin knows them (:class:`Payload`, TCP frame).

    The tool from its specification (mass, centre of mass in the flange frame, the TCP
    offset along flange z); the stud from the design: its mass and its centre
    (:attr:`JointCellSpec.com_in_inserted_m`) held at the *nominal* grasp. Both in the
    frame of the skill's control point (:attr:`JointCellSpec.T_tcp_control`; the TCP
    when the stud is held as taught). The drawn grasp offset is unknown to the twin and
    ignored (1 mm of COM error is 0.01 N·m).
    """

    tool = spec.cell.tool
    c_tcp = np.asarray(tool.com_m, dtype=np.float64) - np.array([0.0, 0.0, tool.tcp_offset_m])
    c = spec.T_tcp_control.inverse().transform_points(c_tcp)
    tool_load = Payload(float(tool.mass_kg), (float(c[0]), float(c[1]), float(c[2])))
    com = spec.joint.T_inserted_tcp.inverse().transform_points(
        np.asarray(spec.com_in_inserted_m, dtype=np.float64)
    )
    stud = Payload(
        float(spec.cell.stud(INSERTED_STUD).mass_kg),
        (float(com[0]), float(com[1]), float(com[2])),
    )
    return Payload.combined(tool_load, stud), stud


def make_joint_cell(
    joint: CrossLapJoint,
    T_world_joint: Pose,
    *,
    placement_error: Pose | None = None,
    grasp_offset: Pose | None = None,
    clearance_m: float | None = None,
    friction: float | None = None,
    base: SimSceneSpec | None = None,
) -> SimSceneSpec:
    """The scene of :func:`joint_cell_spec` (open it with :func:`open_joint_cell`)."""
    return joint_cell_spec(
        joint,
        T_world_joint,
        placement_error=placement_error,
        grasp_offset=grasp_offset,
        clearance_m=clearance_m,
        friction=friction,
        base=base,
    ).cell


def weight_support_wrench(robot: SimRobot, name: str) -> FloatArray:
    """The wrench (6,) at a free stud's origin, world frame, that carries its weight.

    What the stock feed (or a hand) does while the fingers close: the weight's opposite,
    ``m g`` up, *at the centre of mass*, given to ``apply_stud_wrench`` (which applies at
    the origin) with the moment of the offset. A force at the origin alone turns a stud
    whose notch is off its centre (the notch moves the centre of mass along the stud)
    while the fingers close, before the weld freezes it (BENCHMARKS.md, "Measured notes
    moved from docstrings"). Valid for the stud's current pose.
    """
    c = robot.stud_center_of_mass(name)
    o = robot.stud_pose(name).position
    f = np.array([0.0, 0.0, robot.cell.stud(name).mass_kg * GRAVITY_M_S2])
    return np.concatenate([f, np.cross(c - o, f)])


#: How close the TCP must hold the path's start once the stud is grasped and the arm has
#: settled, for a start branch of the arm to be used [m], [rad]: half the execution's
#: start tolerance (10 mm / 5°), so that the skill starts with margin. Chosen a priori.
START_HOLD_TOLERANCE_M = 0.005
START_HOLD_TOLERANCE_RAD = math.radians(2.5)


def start_branches(spec: JointCellSpec) -> list[FloatArray]:
    """Every IK solution (6,) [rad] of the arm with the TCP at the path's start, inside
    the joint limits: the spec's own (nearest the ready pose) first, then the others,
    nearest the ready pose first."""
    from timbertwin.robot.ur10e import inverse_kinematics_all

    cell = spec.cell
    start = cell.base_pose.inverse() @ _start_tcp(spec) @ cell.tool.tcp_in_flange.inverse()
    q0 = np.asarray(spec.start_joints, dtype=np.float64)
    out = [q0]
    for q in inverse_kinematics_all(start, READY_JOINTS_RAD):
        if float(np.max(np.abs(q - q0))) > 1e-6:
            out.append(np.asarray(q, dtype=np.float64))
    return out


def _start_tcp(spec: JointCellSpec) -> Pose:
    return spec.start_tcp_physical


def open_joint_cell(
    cell: SimSceneSpec | JointCellSpec,
    *,
    rng: np.random.Generator | None = None,
    sensor: SensorSpec | None = None,
    wrench_limit: WrenchLimit | None = None,
    **kwargs: Any,
) -> SimRobot:
    """Connect a :class:`SimRobot` on a joint cell and grasp I where it lies.

    The stud is held up against gravity (:func:`weight_support_wrench`) while the
    fingers close, so it is welded to the tool exactly at its (offset) grasp pose; then
    the F/T sensor is zeroed. The caller closes the robot (use it as a context manager).

    For a :class:`JointCellSpec` the arm starts on the spec's IK branch unless that
    branch touches anything but the stud in its gripper (:meth:`SimRobot.arm_contacts`:
    a link through a stud, the table, a fixture), or does not hold the TCP within
    :data:`START_HOLD_TOLERANCE_M` / :data:`START_HOLD_TOLERANCE_RAD` of the path's
    start once the stud is grasped (or its gripper does not reach the stud to grasp it);
    then the next branch of :func:`start_branches` that does both is used, as a robot
    programmer would choose another arm configuration. If no branch does, the spec's own
    is used (and the execution meets what it touches).
    """
    if not isinstance(cell, JointCellSpec):
        return _open_and_grasp(cell, rng, sensor, wrench_limit, kwargs)
    branches = start_branches(cell)
    start = _start_tcp(cell)
    for q in branches:
        try:
            robot = _open_and_grasp(
                replace(cell.cell, initial_joints=q), rng, sensor, wrench_limit, kwargs
            )
        except ConfigurationError:  # the gripper does not reach the stud on this branch
            continue
        contacts = robot.arm_contacts(grasp_stud=INSERTED_STUD)
        dp, da = robot.get_tcp_pose().distance(start)
        if not contacts and dp <= START_HOLD_TOLERANCE_M and da <= START_HOLD_TOLERANCE_RAD:
            return robot
        robot.disconnect()
    return _open_and_grasp(cell.cell, rng, sensor, wrench_limit, kwargs)


def _open_and_grasp(
    spec: SimSceneSpec,
    rng: np.random.Generator | None,
    sensor: SensorSpec | None,
    wrench_limit: WrenchLimit | None,
    kwargs: dict[str, Any],
) -> SimRobot:
    from timbertwin.robot.sim import SimRobot
    from timbertwin.robot.sim.robot import WrenchLimit as _WrenchLimit

    robot = SimRobot(
        cell=spec,
        rng=rng,
        sensor=sensor,
        wrench_limit=_WrenchLimit() if wrench_limit is None else wrench_limit,
        **kwargs,
    )
    robot.connect()
    stud = spec.stud(INSERTED_STUD)
    T0 = stud.pose
    robot.set_stud_pose(INSERTED_STUD, T0)
    robot.apply_stud_wrench(INSERTED_STUD, weight_support_wrench(robot, INSERTED_STUD))
    robot.set_gripper(True)
    robot.apply_stud_wrench(INSERTED_STUD, np.zeros(6))
    if robot.grasped_stud() != INSERTED_STUD:
        robot.disconnect()
        raise ConfigurationError(
            "the inserted stud could not be grasped at the path's start: the grasp offset "
            "is larger than the gripper's grasp tolerance"
        )
    robot.step_idle(0.05)
    robot.zero_ft_sensor()
    return robot


def joint_state(robot: Any, joint: CrossLapJoint) -> tuple[bool, bool]:
    """Ground truth by geometry alone: ``(seated, locked)`` (no pull; while held too).

    Both are judged on I's pose *relative to R* (a misplaced R does not count against
    the stud): **seated** by :func:`is_seated` with the joint's :class:`SeatedLimits`;
    **locked** (geometric): the hole's centre is on R's neck axis (within the clearance
    + 0.5 mm) and the turn about the neck axis is within half the lock angle, where the
    channel is turned away from the flats. The campaign's *interlocked* is the pull test
    of :func:`release_and_read_ground_truth` instead.

    Args:
        robot: a connected SimRobot of a joint cell (``stud_pose`` is used).
        joint: the joint (with the cell's clearance).
    """
    dev = joint_deviation(robot, joint)
    seated = is_seated(dev, SeatedLimits.for_joint(joint))
    locked = (
        dev["radial_mm"] <= (joint.clearance_m + 0.5e-3) * 1e3
        and abs(math.radians(dev["turn_deg"])) < 0.5 * joint.lock_angle_rad
    )
    return seated, locked


def _hole_in_r(robot: Any, joint: CrossLapJoint) -> FloatArray:
    """I's hole centre in R's frame [m]."""
    T_r_i = robot.stud_pose(RECEIVING_STUD).inverse() @ robot.stud_pose(INSERTED_STUD)
    hole: FloatArray = (T_r_i @ Pose((0.0, joint.inserted_offset_m, 0.0))).position
    return hole


def extraction_directions(robot: Any, joint: CrossLapJoint) -> dict[str, FloatArray]:
    """World directions (unit, (3,)) in which I leaves the joint if it is not locked.

    ``normal``: out along the joint normal (R's +z, the way I came in); ``channel``: out
    along I's channel (from the mouth to the hole, I's frame), which a stud that is not
    turned slides out along.
    """
    R_r = robot.stud_pose(RECEIVING_STUD).rotation_matrix
    R_i = robot.stud_pose(INSERTED_STUD).rotation_matrix
    d2 = joint._d2  # channel direction, hole to mouth, in I's (y, z)
    out = {"normal": R_r[:, 2], "channel": -(R_i @ np.array([0.0, d2[0], d2[1]]))}
    return {k: v / np.linalg.norm(v) for k, v in out.items()}


def pull_test(
    robot: Any,
    joint: CrossLapJoint,
    direction_world: FloatArray,
    *,
    force_n: float = PULL_FORCE_N,
    duration_s: float = PULL_S,
    escape_m: float = PULL_ESCAPE_M,
) -> float:
    """Pull the released I at its crossing along ``direction_world``; its largest move [m].

    The force acts at I's hole centre (a force at I's origin plus the moment of the
    offset), so the pull does not turn I about the neck. It is removed after
    ``duration_s`` or once the hole centre moved ``escape_m`` relative to R, and the stud
    is left 0.1 s to come to rest.
    """
    T_w_i = robot.stud_pose(INSERTED_STUD)
    r = T_w_i.rotation_matrix @ np.array([0.0, joint.inserted_offset_m, 0.0])
    f = force_n * np.asarray(direction_world, dtype=np.float64)
    p0 = _hole_in_r(robot, joint)
    moved = 0.0
    step = float(robot.control_period_s)
    robot.apply_stud_wrench(INSERTED_STUD, np.concatenate([f, np.cross(r, f)]))
    try:
        for _ in range(max(1, round(duration_s / (5 * step)))):
            robot.step_idle(5 * step)
            moved = max(moved, float(np.linalg.norm(_hole_in_r(robot, joint) - p0)))
            if moved > escape_m:
                break
    finally:
        robot.apply_stud_wrench(INSERTED_STUD, np.zeros(6))
    robot.step_idle(0.1)
    return moved


def clear_protective_stop(robot: Any) -> None:
    """A protective stop the robot is in is let come to rest (0.1 s) and reset, as the
    operator's reset on the pendant; nothing if there is none."""
    if robot.get_safety_status().protective_stop:
        robot.step_idle(0.1)
        robot.reset_protective_stop()


def _withdraw_tool(robot: Any, *, duration_s: float = 0.3) -> str:
    """Move the open tool ``RETREAT_M`` straight up off the released stud (a smooth
    servo path over ``duration_s``); "" or why it could not."""
    from timbertwin.design.joint_path import smoothstep5
    from timbertwin.errors import TimbertwinError

    T = robot.get_tcp_pose()
    n = max(1, round(duration_s / float(robot.control_period_s)))
    try:
        for k in range(1, n + 1):
            up = RETREAT_M * float(smoothstep5(k / n))
            robot.servo_cartesian(Pose(T.position + np.array([0.0, 0.0, up]), T.quat_wxyz))
        robot.step_idle(0.05)
    except TimbertwinError as e:
        return str(e)
    return ""


def release_and_read_ground_truth(
    robot: Any,
    built: CrossLapJoint,
    *,
    settle_s: float = 0.3,
    pull: bool = True,
    screwed: bool = False,
) -> dict[str, Any]:
    """Open the gripper, let the stud settle, withdraw the tool, pull: the ground truth.

    The one way a campaign's ground truth is read (docs/twin.md, "Ground truth"):

    1. the deviation while held (:func:`joint_deviation`);
    2. a protective stop is let come to rest (0.1 s) and reset; the gripper opens and the
       stud is left ``settle_s`` of physics; the tool withdraws ``RETREAT_M`` up;
    3. **seated**: the deviation at rest (:func:`is_seated`, :class:`SeatedLimits`);
    4. **interlocked**: :func:`pull_test` along each of :func:`extraction_directions`,
       each move below ``2c + PULL_COMPLIANCE_M``.

    Args:
        robot: a connected SimRobot of a joint cell, the inserted stud in the gripper.
        built: the joint as built in the cell (with this pair's clearance).
        settle_s: physics time after the release before the stud is judged [s].
        pull: run the pull test (False: *locked* is the geometric check of
            :func:`joint_state`, e.g. where the tool cannot withdraw).
        screwed: the stud is screwed where it is, held, before the gripper opens (a
            fixing weld); the tool withdraws, and *locked* is the geometric check (a
            pull would test the screw, not the lock).

    Returns:
        ``seated``, ``locked`` (interlocked by the pull test), ``placed`` (both),
        ``locked_geometric``, the deviations at rest (``deviation``) and while held
        (``deviation_while_held``), the limits (``seated_limits``), each pull's move
        (``pull_move_mm``), ``position_error_mm``, ``angle_error_deg`` (at rest; and
        ``..._while_held``), ``roll_after_release_deg`` (the turn on release),
        ``poses_at_rest`` (both studs' poses after the withdraw, before the pulls), and
        ``withdraw_error`` when the tool could not withdraw (then no pull was made).
    """
    limits = SeatedLimits.for_joint(built)
    held = joint_deviation(robot, built)
    held_seated, held_locked = joint_state(robot, built)
    clear_protective_stop(robot)
    if screwed:
        robot.fix_stud(INSERTED_STUD)
    robot.set_gripper(False)
    robot.step_idle(settle_s)
    withdraw_error = _withdraw_tool(robot) if pull or screwed else "no pull test asked"
    rest = joint_deviation(robot, built)
    poses_at_rest = {
        RECEIVING_STUD: robot.stud_pose(RECEIVING_STUD).to_dict(),
        INSERTED_STUD: robot.stud_pose(INSERTED_STUD).to_dict(),
    }
    seated = is_seated(rest, limits)
    _, locked_geometric = joint_state(robot, built)
    pulls: dict[str, float] = {}
    if not withdraw_error and not screwed:
        for name, d in extraction_directions(robot, built).items():
            pulls[name] = pull_test(robot, built, d) * 1e3
        play_mm = (2.0 * built.clearance_m + PULL_COMPLIANCE_M) * 1e3
        locked = all(v < play_mm for v in pulls.values())
    else:
        locked = locked_geometric
    out: dict[str, Any] = {
        "seated": bool(seated),
        "locked": bool(locked),
        "placed": bool(seated and locked),
        "locked_geometric": bool(locked_geometric),
        "seated_while_held": bool(held_seated),
        "locked_while_held": bool(held_locked),
        "deviation": rest,
        "deviation_while_held": held,
        "seated_limits": limits.to_dict(),
        "pull_move_mm": pulls,
        "pull_force_n": PULL_FORCE_N,
        "position_error_mm": rest["position_error_mm"],
        "angle_error_deg": rest["angle_error_deg"],
        "position_error_while_held_mm": held["position_error_mm"],
        "angle_error_while_held_deg": held["angle_error_deg"],
        "roll_after_release_deg": rest["turn_deg"] - held["turn_deg"],
        # both studs' poses at rest, before the pulls (what a vision localization sees)
        "poses_at_rest": poses_at_rest,
    }
    if withdraw_error:
        out["withdraw_error"] = withdraw_error
    if screwed:
        out["screwed"] = True
    return out


def localize_released_pair(
    truth: dict[str, Any],
    design_joint: CrossLapJoint,
    config: LocalizationConfig,
    rng: np.random.Generator,
) -> tuple[Pose, LocalizationCheck]:
    """The cell's vision localization of a released pair, from the ground truth's
    ``poses_at_rest`` (:func:`release_and_read_ground_truth`): both studs measured with
    ``config``'s noise (R first, then I), judged against ``design_joint``
    (:func:`~timbertwin.twin.localization.check_localized`). Returns I's measured pose
    (the cell's frame) and the check."""
    poses = truth["poses_at_rest"]
    m_r = measure_pose(Pose.from_dict(poses[RECEIVING_STUD]), config, rng)
    m_i = measure_pose(Pose.from_dict(poses[INSERTED_STUD]), config, rng)
    return m_i, check_localized(m_r, m_i, design_joint, config)
