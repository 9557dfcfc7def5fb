"""Kinesthetic teaching in the simulated cell (paper section 5.1, eqs. 1–2).

1. **Eq. 1, free drive.** The arm is gravity compensated and back-drivable; a
   :class:`~timbertwin.twin.sim.operator.SimulatedOperator` guides the gripper by a
   wrench on it (``apply_operator_wrench``) along the joint's ideal insertion path, with
   human variability drawn from a seeded ``rng``. Time, TCP pose and joint angles are
   recorded every control period (500 Hz).
2. **Eq. 2, replay.** The recorded *joint* trajectory is replayed in position control
   from the same start (a fresh cell, or the robot after retracing the recording
   backwards) and the measured, zeroed ``wrench_ext`` is recorded on the same time
   vector (:mod:`timbertwin.twin.replay`, which works on any backend).

Both go into one :class:`~timbertwin.demo.Demonstration` (``joints`` and ``wrench``
filled), which :func:`~timbertwin.demo.save_demonstration` writes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from timbertwin.demo import DemoMetadata, Demonstration
from timbertwin.design.joint import CrossLapJoint, JointPhase
from timbertwin.errors import (
    ConfigurationError,
    DemonstrationError,
    NotSupportedError,
)
from timbertwin.robot.base import Robot
from timbertwin.spatial import FloatArray, Pose, quat_error
from timbertwin.twin.replay import replay_wrench, retrace
from timbertwin.twin.services import ServiceContext, ServiceResponse
from timbertwin.twin.sim.joint_cell import JointCellSpec, joint_state, open_joint_cell
from timbertwin.twin.sim.operator import OperatorVariability, SimulatedOperator
from timbertwin.twin.skill import joint_params, tcp_path_for_joint

if TYPE_CHECKING:
    from timbertwin.robot.sim import SimSceneSpec

__all__ = [
    "OperatorVariability",
    "SimulatedOperator",
    "TeachRequest",
    "TeachResponse",
    "TeachService",
    "joint_state",
    "operator_for_joint",
    "record_free_drive",
    "teach_demonstration",
]

#: Relative operator speed per path phase: people slow down where parts touch.
PHASE_SPEED: dict[JointPhase, float] = {
    JointPhase.APPROACH: 1.0,
    JointPhase.ALIGNMENT: 0.3,
    JointPhase.INTERLOCKING: 0.4,
    JointPhase.FINAL: 0.4,
}
#: Distance before the end of the approach over which the operator slows down to the
#: alignment speed [m] (the parts may touch there: the lead-ins start before the entry).
SLOW_DOWN_M = 0.03


def phase_speed_for_path(position: FloatArray, phase: FloatArray) -> FloatArray:
    """Relative speed (n,) along a TCP path: :data:`PHASE_SPEED`, ramped down before contact."""
    speed = np.array([PHASE_SPEED[JointPhase(int(k))] for k in phase])
    approach = np.flatnonzero(np.asarray(phase) == int(JointPhase.APPROACH))
    if approach.size:
        end = position[approach[-1]]
        d = np.linalg.norm(position[approach] - end, axis=1)
        slow = PHASE_SPEED[JointPhase.ALIGNMENT]
        ramp = np.clip(d / SLOW_DOWN_M, 0.0, 1.0)
        speed[approach] = slow + (speed[approach] - slow) * ramp
    return speed


def operator_for_joint(
    joint: CrossLapJoint,
    T_world_joint: Pose,
    *,
    rng: np.random.Generator,
    variability: OperatorVariability | None = None,
    n_path: int = 400,
) -> SimulatedOperator:
    """A simulated operator whose intended path is the joint's ideal TCP path.

    The intended ``T_world_tcp`` is ``T_world_joint @ path.pose(u) @ T_inserted_tcp``
    (the nominal joint pose: the operator sees the real parts, but aims for the design),
    at the relative speeds of :func:`phase_speed_for_path`.
    """
    position, quat_wxyz, phase = tcp_path_for_joint(joint, T_world_joint, n_path)
    return SimulatedOperator(
        position,
        quat_wxyz,
        rng=rng,
        variability=variability,
        phase_speed=phase_speed_for_path(position, phase),
    )


def _felt_wrench(robot: Robot, applied: FloatArray) -> FloatArray:
    """What the operator's hand feels of the contact.

    The noise-free external wrench where the robot has one (``true_wrench_ext``, which
    includes the hand's own wrench ``applied``: subtracted), else the measured one.
    """
    try:
        return np.asarray(robot.true_wrench_ext(), dtype=np.float64) - applied
    except NotSupportedError:
        return np.asarray(robot.get_wrench_ext(), dtype=np.float64)


def record_free_drive(
    robot: Robot, operator: SimulatedOperator, *, max_duration_s: float | None = None
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Eq. 1: guide the robot in free drive by the operator's hand and record at 500 Hz.

    Args:
        robot: a connected robot with ``apply_operator_wrench(w6)`` and
            ``step_idle(duration_s)`` (the simulated cell; a real UR is guided by a real
            person), holding the part at the operator's start.
        operator: the simulated operator (stepped here).
        max_duration_s: give up after this long [s] (default: 4 × the nominal
            duration + 10 s).

    Returns:
        ``(t (T,) [s], position (T, 3) [m], quat_wxyz (T, 4), joints (T, 6) [rad])``,
        ``t`` starting at 0, one sample per control period.

    Raises:
        ConfigurationError: the robot cannot be driven by an operator wrench.
        DemonstrationError: the operator did not reach the end of the path in time.
    """
    try:
        robot.apply_operator_wrench(np.zeros(6))
    except NotSupportedError as e:
        raise ConfigurationError(
            f"{e}: simulated teaching needs the simulated cell (SimRobot); on a real "
            "robot a person guides it"
        ) from e
    apply, idle = robot.apply_operator_wrench, robot.step_idle
    dt = float(robot.control_period_s)
    var = operator.variability
    if max_duration_s is None:
        max_duration_s = 4.0 * var.duration_s + 10.0
    n_max = round(max_duration_s / dt)
    t = np.empty(n_max + 1)
    pos = np.empty((n_max + 1, 3))
    quat = np.empty((n_max + 1, 4))
    joints = np.empty((n_max + 1, 6))
    robot.set_free_drive(True)
    try:
        prev, applied = _take_hold(robot, operator, dt)
        felt = _felt_wrench(robot, applied)
        n = 0
        for k in range(n_max + 1):
            pose = robot.get_tcp_pose()
            t[k] = k * dt
            pos[k] = pose.position
            quat[k] = pose.quat_wxyz
            joints[k] = robot.get_joint_positions()
            n = k + 1
            if operator.done:
                break
            velocity = (pose.position - prev.position) / dt
            omega = quat_error(pose.quat_wxyz, prev.quat_wxyz) / dt
            prev = pose
            operator.step(dt, felt)
            applied = operator.hand_wrench(pose, velocity, omega, dt)
            apply(applied)
            idle(dt)
            felt = _felt_wrench(robot, applied)
    finally:
        apply(np.zeros(6))
        robot.set_free_drive(False)
    if not operator.done:
        raise DemonstrationError(
            f"the simulated operator did not finish the path within {max_duration_s:.1f} s "
            f"(progress {operator.progress_m / operator.length:.0%}): the part is stuck; "
            "check the cell (placement, clearance) or lower the operator's variability"
        )
    return t[:n], pos[:n], quat[:n], joints[:n]


#: Before recording, the operator takes the part's weight until the TCP is this still.
HOLD_STILL_M_S = 2.0e-4
#: ... for this long [s]; at most :data:`HOLD_MAX_S` [s] in all.
HOLD_STILL_S = 0.2
HOLD_MAX_S = 3.0


def _take_hold(robot: Robot, operator: SimulatedOperator, dt: float) -> tuple[Pose, FloatArray]:
    """The operator grips the arm in free drive and holds it still before recording.

    A person grabs the robot, takes the part's weight, and only then presses record.
    Without this the recording starts while the arm sinks under the payload, and a DMP
    started at rest cannot follow that initial velocity: its transient (time constant
    ``tau / sqrt(alpha beta)``, about 1 s) leaves the learned skill off the
    demonstration at the first contact (by how much: BENCHMARKS.md, "Measured notes
    moved from docstrings").
    The hand pulls to the path's start (``operator.intended`` is not advanced) with its
    slow hold correction until the TCP stays under :data:`HOLD_STILL_M_S`.

    Returns:
        ``(pose, applied)``: the TCP pose after the hold and the hand's last wrench (6,).
    """
    apply = robot.apply_operator_wrench
    idle = robot.step_idle
    prev = robot.get_tcp_pose()
    applied = np.zeros(6)
    still = 0.0
    for _ in range(round(HOLD_MAX_S / dt)):
        pose = robot.get_tcp_pose()
        velocity = (pose.position - prev.position) / dt
        omega = quat_error(pose.quat_wxyz, prev.quat_wxyz) / dt
        prev = pose
        still = still + dt if float(np.linalg.norm(velocity)) < HOLD_STILL_M_S else 0.0
        if still >= HOLD_STILL_S:
            break
        applied = operator.hand_wrench(pose, velocity, omega, dt)
        apply(applied)
        idle(dt)
    return prev, applied


def teach_demonstration(
    robot_or_cell: Robot | SimSceneSpec | JointCellSpec,
    joint: CrossLapJoint,
    T_world_joint: Pose,
    *,
    rng: np.random.Generator,
    variability: OperatorVariability | None = None,
    n_path: int = 400,
    replay: bool = True,
    robot_kwargs: dict[str, Any] | None = None,
) -> Demonstration:
    """Teach one joint assembly kinesthetically (eq. 1) and replay it for the wrench (eq. 2).

    Args:
        robot_or_cell: a connected robot holding the inserted stud at the path's start
            (it is retraced back there before the replay), or a joint cell from
            :func:`~timbertwin.twin.sim.joint_cell.joint_cell_spec` /
            :func:`~timbertwin.twin.sim.joint_cell.make_joint_cell`: a fresh
            :class:`~timbertwin.robot.sim.SimRobot` is opened by
            :func:`~timbertwin.twin.sim.joint_cell.open_joint_cell` for the recording and
            another one for the replay.
        joint: the joint being demonstrated.
        T_world_joint: its nominal pose in the world (what the operator aims for).
        rng: generator for the operator's habits (and the simulated sensor's noise
            when a cell is given).
        variability: the operator's habits (default :class:`OperatorVariability`).
        n_path: samples of the ideal path.
        replay: record eq. 2 (else the demonstration has no wrench).
        robot_kwargs: extra keyword arguments for ``SimRobot`` (e.g. ``sensor=``).

    Returns:
        The demonstration: ``t``, TCP ``position``/``quat_wxyz`` (world), ``joints`` and,
        with ``replay``, the replayed ``wrench`` (world, at the TCP).
    """
    operator = operator_for_joint(
        joint, T_world_joint, rng=rng, variability=variability, n_path=n_path
    )
    var = operator.variability
    meta = DemoMetadata(
        source="simulated-operator",
        robot="UR10e",
        frame="world",
        extra={
            "nominal_duration_s": var.duration_s,
            "n_pauses": operator.n_pauses,
            "tremor_mm": var.tremor_m * 1e3,
            "deviation_mm": var.deviation_m * 1e3,
            "T_world_joint": T_world_joint.to_dict(),
            "joint": joint_params(joint),
        },
    )
    if isinstance(robot_or_cell, Robot):
        robot = robot_or_cell
        t, p, q, j = record_free_drive(robot, operator)
        demo = Demonstration(t, p, q, joints=j, metadata=meta)
        if not replay:
            return demo
        retrace(robot, demo)
        return demo.with_wrench(replay_wrench(robot, demo))
    kwargs = dict(robot_kwargs or {})
    with open_joint_cell(robot_or_cell, rng=rng, **kwargs) as sim:
        t, p, q, j = record_free_drive(sim, operator)
    demo = Demonstration(t, p, q, joints=j, metadata=meta)
    if not replay:
        return demo
    with open_joint_cell(robot_or_cell, rng=rng, **kwargs) as sim:
        wrench = replay_wrench(sim, demo)
    return demo.with_wrench(wrench)


@dataclass(frozen=True, kw_only=True, eq=False)
class TeachRequest:
    """Record a kinesthetic demonstration of ``joint`` at ``T_world_joint`` (eqs. 1–2).

    Attributes:
        joint: the joint's parameters (:func:`~timbertwin.twin.skill.joint_params`).
        T_world_joint: where the joint stands in the teaching cell.
        seed: seed of the (simulated) operator's habits.
        replay: also replay the joints to record the wrench (eq. 2).
    """

    joint: dict[str, object]
    T_world_joint: Pose
    seed: int = 0
    replay: bool = True


@dataclass(frozen=True, kw_only=True, eq=False)
class TeachResponse(ServiceResponse):
    demonstration: object = None


class TeachService:
    """``teach``: a (simulated) operator guides the connected robot in free drive."""

    name = "teach"

    def __call__(self, ctx: ServiceContext, request: TeachRequest) -> TeachResponse:
        robot = ctx.require_robot()
        t0 = robot.get_time()
        joint = CrossLapJoint(**request.joint)  # type: ignore[arg-type]
        demo = teach_demonstration(
            robot,
            joint,
            request.T_world_joint,
            rng=np.random.default_rng(request.seed),
            replay=request.replay,
        )
        ctx.emit(
            "teach", f"demonstration of {demo.n_samples} samples", {"duration_s": demo.duration_s}
        )
        return TeachResponse(ok=True, duration_s=robot.get_time() - t0, demonstration=demo)
