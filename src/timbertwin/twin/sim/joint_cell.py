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
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from timbertwin.design.joint import CrossLapJoint
from timbertwin.errors import ConfigurationError
from timbertwin.robot.sim.cell import SceneStud, SimSceneSpec
from timbertwin.robot.ur10e import READY_JOINTS_RAD, inverse_kinematics
from timbertwin.spatial import FloatArray, Pose, quat_error
from timbertwin.twin.phases import GRAVITY_M_S2, Payload
from timbertwin.twin.skill import tcp_goal_for_joint, tcp_start_for_joint

if TYPE_CHECKING:
    from timbertwin.robot.sim import SensorSpec, SimRobot, WrenchLimit

__all__ = [
    "INSERTED_STUD",
    "RECEIVING_STUD",
    "JointCellSpec",
    "joint_state",
    "make_joint_cell",
    "open_joint_cell",
    "payloads_for_cell",
    "release_and_read_ground_truth",
]

#: Stud names in a joint cell.
RECEIVING_STUD = "receiving"
INSERTED_STUD = "inserted"

#: Ground-truth tolerance of "seated" (paper: CNC tolerance 0.5 mm; a seated stud is
#: within the clearance of its final pose, plus margin).
SEATED_TOLERANCE_M = 1.0e-3
SEATED_TOLERANCE_RAD = math.radians(1.0)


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
    """

    cell: SimSceneSpec
    joint: CrossLapJoint
    T_world_joint: Pose
    placement_error: Pose
    grasp_offset: Pose
    start_joints: FloatArray

    @property
    def T_world_joint_true(self) -> Pose:
        """The joint frame where R really is."""
        return self.T_world_joint @ self.placement_error

    @property
    def start_tcp(self) -> Pose:
        """Nominal ``T_world_tcp`` at the path's start."""
        return tcp_start_for_joint(self.joint, self.T_world_joint)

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
    receiving = SceneStud(
        RECEIVING_STUD, tuple(joint.receiving_pieces()), T_world_r, fixed=True, **kw
    )
    start_tcp = tcp_start_for_joint(joint, T_world_joint)
    T_world_i = start_tcp @ joint.T_inserted_tcp.inverse() @ grasp_offset
    if stud_mass_kg is None:
        stud_mass_kg = 500.0 * joint.width_m * joint.height_m * joint.inserted_length_m
    inserted = SceneStud(
        INSERTED_STUD,
        tuple(joint.inserted_pieces()),
        T_world_i,
        fixed=False,
        mass_kg=float(stud_mass_kg),
        rgba=(0.62, 0.74, 0.86, 1.0),
        **kw,
    )
    T_base_flange = base.base_pose.inverse() @ start_tcp @ base.tool.tcp_in_flange.inverse()
    q0 = inverse_kinematics(T_base_flange, READY_JOINTS_RAD)
    cell = replace(base, studs=(receiving, inserted), initial_joints=q0)
    return JointCellSpec(cell, joint, T_world_joint, placement_error, grasp_offset, q0)


def payloads_for_cell(spec: JointCellSpec) -> tuple[Payload, Payload]:
    """``(tool + stud, stud)`` as the twin knows them (:class:`Payload`, TCP frame).

    The tool from its specification (mass, centre of mass in the flange frame, the TCP
    offset along flange z); the stud from the design: its mass and its centre (the
    origin of I's frame) held at the *nominal* grasp ``T_inserted_tcp``. The drawn grasp
    offset is unknown to the twin and ignored (1 mm of COM error is 0.01 N·m).
    """

    tool = spec.cell.tool
    c = np.asarray(tool.com_m, dtype=np.float64) - np.array([0.0, 0.0, tool.tcp_offset_m])
    tool_load = Payload(float(tool.mass_kg), (float(c[0]), float(c[1]), float(c[2])))
    com = spec.joint.T_inserted_tcp.inverse().position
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


def open_joint_cell(
    cell: SimSceneSpec | JointCellSpec,
    *,
    rng: np.random.Generator | None = None,
    sensor: SensorSpec | None = None,
    wrench_limit: WrenchLimit | None = None,
    **kwargs: Any,
) -> SimRobot:
    """Connect a :class:`SimRobot` on a joint cell and grasp I where it lies.

    The stud is held up against gravity (``apply_stud_wrench``) while the fingers
    close, so it is welded to the tool exactly at its (offset) grasp pose; then the F/T
    sensor is zeroed. The caller closes the robot (use it as a context manager).
    """
    from timbertwin.robot.sim import SimRobot
    from timbertwin.robot.sim.robot import WrenchLimit as _WrenchLimit

    spec = cell.cell if isinstance(cell, JointCellSpec) else cell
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
    robot.apply_stud_wrench(INSERTED_STUD, [0.0, 0.0, stud.mass_kg * GRAVITY_M_S2, 0.0, 0.0, 0.0])
    robot.set_stud_pose(INSERTED_STUD, T0)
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


def joint_state(
    robot: Any,
    joint: CrossLapJoint,
    T_world_joint: Pose | None = None,
    *,
    tolerance_m: float = SEATED_TOLERANCE_M,
    tolerance_rad: float = SEATED_TOLERANCE_RAD,
) -> tuple[bool, bool]:
    """Ground truth from the physics: ``(seated, locked)``.

    Both are judged on I's pose *relative to R* (so a misplaced R does not count
    against the stud), ``T_R_I`` against its design value
    ``inv(T_joint_receiving) @ T_joint_inserted_final``:

    * **seated**: within ``tolerance_m`` and ``tolerance_rad`` of the final pose;
    * **locked**: the interlocking rotation is done: the hole's centre is on R's neck
      axis (within the clearance + 0.5 mm, in the joint's y-z plane) and the remaining
      rotation about the neck axis is below half the lock angle, where the channel is
      turned away from the flats and no translation can pull I out.

    Args:
        robot: a connected SimRobot of a joint cell (``stud_pose`` is used).
        joint: the joint (with the cell's clearance).
        T_world_joint: unused (kept for symmetry with the other functions).
    """
    del T_world_joint
    T_w_r = robot.stud_pose(RECEIVING_STUD)
    T_w_i = robot.stud_pose(INSERTED_STUD)
    T_r_i = T_w_r.inverse() @ T_w_i
    T_r_i_goal = joint.T_joint_receiving.inverse() @ joint.T_joint_inserted_final
    d_m, d_rad = T_r_i.distance(T_r_i_goal)
    seated = d_m <= tolerance_m and d_rad <= tolerance_rad
    # In the joint frame (R's frame is J shifted along x): I's hole centre and tilt.
    T_j_i = joint.T_joint_receiving @ T_r_i
    hole = T_j_i @ Pose((0.0, joint.inserted_offset_m, 0.0))  # hole centre in J
    off_axis = float(np.hypot(hole.position[1], hole.position[2]))
    rot = quat_error(T_j_i.quat_wxyz, joint.T_joint_inserted_final.quat_wxyz)
    locked = (
        off_axis <= joint.clearance_m + 0.5e-3 and abs(float(rot[0])) < 0.5 * joint.lock_angle_rad
    )
    return seated, locked


def release_and_read_ground_truth(
    robot: Any, built: CrossLapJoint, *, settle_s: float = 0.3
) -> dict[str, Any]:
    """Open the gripper, let the stud settle, and read the ground truth: the one way.

    Read while held (before the gripper opens) and after ``settle_s`` of physics with
    the stud released, both relative to the receiving stud. A protective stop is first
    let come to rest (0.1 s) and reset, so the gripper can open.

    Args:
        robot: a connected SimRobot of a joint cell, the inserted stud in the gripper.
        built: the joint as built in the cell (with this pair's clearance).
        settle_s: physics time after the release before the stud is judged [s].

    Returns:
        ``seated``, ``locked``, ``placed`` (both) after the release, the same while held
        (``seated_while_held``, ``locked_while_held``), the deviations from the design's
        relative pose (``position_error_mm``, ``angle_error_deg``, and ``..._while_held``)
        and the turn about the neck axis on release (``roll_after_release_deg``).
    """
    T_goal = built.T_joint_receiving.inverse() @ built.T_joint_inserted_final
    held_seated, held_locked = joint_state(robot, built)
    T_held = robot.stud_pose(RECEIVING_STUD).inverse() @ robot.stud_pose(INSERTED_STUD)
    held_m, held_rad = T_held.distance(T_goal)
    if robot.get_safety_status().protective_stop:
        robot.step_idle(0.1)
        robot.reset_protective_stop()
    robot.set_gripper(False)
    robot.step_idle(settle_s)
    seated, locked = joint_state(robot, built)
    T_r_i = robot.stud_pose(RECEIVING_STUD).inverse() @ robot.stud_pose(INSERTED_STUD)
    err_m, err_rad = T_r_i.distance(T_goal)
    # the stud's turn from held to released in R's frame; x: about the neck axis [rad]
    roll_rad = float(quat_error(T_r_i.quat_wxyz, T_held.quat_wxyz)[0])
    return {
        "seated": bool(seated),
        "locked": bool(locked),
        "placed": bool(seated and locked),
        "seated_while_held": bool(held_seated),
        "locked_while_held": bool(held_locked),
        "position_error_mm": float(err_m * 1e3),
        "angle_error_deg": float(math.degrees(err_rad)),
        "position_error_while_held_mm": float(held_m * 1e3),
        "angle_error_while_held_deg": float(math.degrees(held_rad)),
        "roll_after_release_deg": math.degrees(roll_rad),
    }
