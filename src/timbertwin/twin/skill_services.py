"""The learning-by-demonstration service and its recovery services (any Robot backend).

* ``insert_skill``: the demonstrated insertion re-posed to the joint pose from the
  design (rigid modulation, eqs. 9–15), executed with the PI force coupling
  (eqs. 16–17), judged by the evaluation of section 6.2. Its response carries the
  executed positional and dynamic signals and the verdict.
* ``back_out``: the last execution's *measured* path replayed backwards, relative to
  where the TCP is now, yielding to contact forces with the execution's own admittance
  (the retry of section 6.2 starts by backing out along the reversed path; the joint
  "leaves no margin for the studs to be moved or removed unless the reversed trajectory
  is applied", section 3).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from timbertwin.dmp.cartesian import Method
from timbertwin.errors import ProtectiveStopError, RobotError
from timbertwin.robot.base import Robot
from timbertwin.spatial import Pose
from timbertwin.twin.admittance import AdaptationConfig, PathAdmittance
from timbertwin.twin.evaluation import (
    EvaluationThresholds,
    Outcome,
    ProbeTolerances,
    Verdict,
    evaluate_execution,
    evaluate_with_probe,
)
from timbertwin.twin.execution import ExecutionResult, StartPoseError, execute_skill
from timbertwin.twin.learning import LearnedSkill, Preprocessing, learn_skill
from timbertwin.twin.phases import GravityCompensation, Payload, Press
from timbertwin.twin.probe import ProbeConfig, ProbeResult, extraction_probe
from timbertwin.twin.services import ServiceContext, ServiceResponse
from timbertwin.twin.skill import Skill, joint_of, tcp_goal_for_joint


@dataclass(frozen=True, kw_only=True, eq=False)
class InsertSkillRequest:
    """Insert the grasped stud into the joint at ``T_world_joint`` with ``skill``.

    Attributes:
        skill: the learned skill (and the joint it was taught on).
        T_world_joint: the joint's nominal pose from the design.
        adaptation: the force coupling's compliance; None = pure position control.
        thresholds: the verdict's tolerances (default: from the skill's replay wrench).
        settle_s: time after the skill's duration for the DMP to converge [s].
        payload: the load below the sensor (tool + stud) whose weight change is removed
            from the measured wrench (as UR's ``setPayload``); None: the zeroed reading.
        handover: the stud (:class:`Payload`) whose weight the joint takes over before
            the gripper opens (only with ``adaptation``).
        handover_s: duration of that hand-over [s].
        press: press the stud into its seat along the *nominal* joint normal before the
            hand-over: the keyword arguments of :meth:`Press.for_joint_frame` (empty:
            the defaults of :class:`~timbertwin.twin.phases.Press`); None: no press.
            Only with ``adaptation``. The verdict's force check uses the skill's own
            wrench, not the commanded press.
        bias_window_s: estimate and remove the sensor's bias drift over the first
            seconds, where the stud is surely in free space (0: off;
            :class:`~timbertwin.twin.phases.BiasDriftEstimate`).
        modulation: how the skill is re-posed to the joint (``"rigid"``, or
            ``"paper"``: eqs. 9-15 as written, started from the robot's measured pose).
        probe: run the extraction probe once the skill has settled, before the press
            and hand-over (:func:`~timbertwin.twin.probe.extraction_probe`, along the
            nominal joint normal; the press then settles the stud again), and judge by it
            (:func:`~timbertwin.twin.evaluation.evaluate_with_probe` with
            ``probe_tolerances``); None: no probe, the verdict is the threshold
            check of ``thresholds``.
        probe_tolerances: the pose checks of the probe verdict (default
            :class:`~timbertwin.twin.evaluation.ProbeTolerances`).
    """

    skill: Skill
    T_world_joint: Pose
    adaptation: AdaptationConfig | None = field(default_factory=AdaptationConfig)
    thresholds: EvaluationThresholds | None = None
    settle_s: float = 0.5
    payload: Payload | None = None
    handover: Payload | None = None
    handover_s: float = 0.3
    press: Mapping[str, float] | None = field(default_factory=dict)
    bias_window_s: float = 0.0
    modulation: Method = "rigid"
    probe: ProbeConfig | None = None
    probe_tolerances: ProbeTolerances | None = None


@dataclass(frozen=True, kw_only=True, eq=False)
class InsertSkillResponse(ServiceResponse):
    verdict: Verdict | None = None
    result: ExecutionResult | None = None
    goal_tcp: Pose | None = None
    probe: ProbeResult | None = None
    #: the threshold check (``thresholds``), also when the verdict is the probe's
    threshold_verdict: Verdict | None = None


def thresholds_for(skill: Skill) -> EvaluationThresholds:
    """The force threshold from the skill's replay average (section 6.2), default tolerances."""
    f, m = skill.replay_mean_force_n, skill.replay_mean_torque_nm
    if np.isfinite(f) and np.isfinite(m):
        w = np.zeros((1, 6))
        w[0, 0], w[0, 3] = f, m
        return EvaluationThresholds.from_replay(w)
    return EvaluationThresholds()


class InsertSkillService:
    """``insert_skill``: re-pose, execute with force adaptation, evaluate."""

    name = "insert_skill"

    def __init__(self) -> None:
        self.last_result: ExecutionResult | None = None
        self.last_request: InsertSkillRequest | None = None

    def __call__(self, ctx: ServiceContext, request: InsertSkillRequest) -> InsertSkillResponse:
        robot = ctx.require_robot()
        self.last_request = request
        t0 = robot.get_time()
        joint = joint_of(request.skill)
        goal = tcp_goal_for_joint(joint, request.T_world_joint)
        if request.modulation == "paper":
            moved = request.skill.dmp.modulated(
                goal=goal, method="paper", start=robot.get_tcp_pose()
            )
        else:
            moved = request.skill.dmp.modulated(goal=goal, method=request.modulation)
        coupling = None if request.adaptation is None else request.adaptation.make_coupling(moved)
        press = (
            Press.for_joint_frame(request.T_world_joint.rotation_matrix, **request.press)
            if request.press is not None and coupling is not None
            else None
        )
        probes: list[ProbeResult] = []
        at_release = None
        if request.probe is not None:
            probe_config, normal = request.probe, request.T_world_joint.rotation_matrix[:, 2]

            def at_release(r: Robot, commanded: Pose) -> None:
                probes.append(extraction_probe(r, commanded, normal, config=probe_config))

        try:
            result = execute_skill(
                robot,
                moved,
                coupling,
                settle_s=request.settle_s,
                payload=request.payload,
                handover=request.handover,
                handover_s=request.handover_s,
                bias_window_s=request.bias_window_s,
                press=press,
                at_release=at_release,
            )
        except StartPoseError as e:
            # a step that cannot start is a failed execution (retry, then the human)
            self.last_result = None
            verdict = Verdict(Outcome.NOT_STARTED, {}, (f"cannot start: {e}",))
            ctx.emit("verdict", "insert_skill: not_started", verdict.to_dict())
            return InsertSkillResponse(
                ok=False,
                message=verdict.reasons[0],
                duration_s=robot.get_time() - t0,
                verdict=verdict,
                goal_tcp=goal,
            )
        self.last_result = result
        probe = probes[0] if probes else None
        thresholds = request.thresholds or thresholds_for(request.skill)
        by_thresholds = evaluate_execution(
            final_tcp=result.final_pose,
            goal_tcp=goal,
            T_world_joint=request.T_world_joint,
            wrench_ext=result.skill_wrench_ext,
            thresholds=thresholds,
            protective_stop=result.stopped,
        )
        verdict = by_thresholds
        if request.probe is not None:
            verdict = evaluate_with_probe(
                by_thresholds.metrics,
                None if probe is None else probe.to_dict(),
                request.probe_tolerances or ProbeTolerances(),
                protective_stop=result.stopped,
            )
        ctx.emit("verdict", f"insert_skill: {verdict.outcome.value}", verdict.to_dict())
        return InsertSkillResponse(
            ok=verdict.accepted,
            message="; ".join(verdict.reasons),
            duration_s=robot.get_time() - t0,
            verdict=verdict,
            result=result,
            goal_tcp=goal,
            probe=probe,
            threshold_verdict=by_thresholds,
        )


@dataclass(frozen=True, kw_only=True, eq=False)
class BackOutRequest:
    """Replay ``result``'s measured path backwards (every ``stride``-th sample).

    Attributes:
        result: the execution to back out of (None: the insert service's last one).
        stride: replay every ``stride``-th sample.
        compliant: yield to the contact forces as the execution did
            (:class:`~timbertwin.twin.admittance.PathAdmittance` with the execution's
            :class:`AdaptationConfig` and payload); an execution in pure position
            control is backed out of in position control, and so is every one when
            False.
    """

    result: ExecutionResult | None
    stride: int = 1
    compliant: bool = True


def back_out_path(result: ExecutionResult, T_world_tcp_now: Pose, stride: int = 1) -> list[Pose]:
    """The poses of a back-out: the measured path reversed, carried to where the TCP is.

    Sample ``k`` is ``T_now · M_end⁻¹ · M_k`` (``M``: the measured TCP poses), so the
    stud retraces, in its own frame, the motion by which it went in, from wherever it
    is now. The measured path, not the commanded one: under contact the commanded path
    runs ahead of the stud (the force coupling and the press command it into the wood,
    and a position controller lags under load). Followed stiffly, the measured path
    still jammed a seated, turned stud like the commanded one (BENCHMARKS.md, "Whole
    truss"); :class:`BackOutService` yields along it.
    """
    n = result.measured_position.shape[0]
    if n == 0:
        return []
    ks = list(range(n - 1, -1, -max(1, stride)))
    if ks[-1] != 0:
        ks.append(0)  # the path ends where the execution began
    M_end_inv = Pose(result.measured_position[-1], result.measured_quat_wxyz[-1]).inverse()
    L = T_world_tcp_now @ M_end_inv
    return [L @ Pose(result.measured_position[k], result.measured_quat_wxyz[k]) for k in ks]


class BackOutService:
    """``back_out``: along the reversed measured path (:func:`back_out_path`), yielding
    to the contact forces with the execution's own admittance (translation only).

    Why it yields: retraced in position control, a seated, turned stud was pulled up
    against the neck while still turned (its path had been measured under the
    insertion's own contact forces, which now push the other way) and the joint held
    it down until the 150 N protective stop (BENCHMARKS.md, "Whole truss"). The force
    is the measured ``wrench_ext`` with the sensor's zero of the execution kept (taken
    at its start, the stud in free space) and the payload's weight change removed, so
    it reads zero again once the stud is free.
    """

    name = "back_out"

    def __init__(self, insert: InsertSkillService | None = None) -> None:
        self.insert = insert

    def __call__(self, ctx: ServiceContext, request: BackOutRequest) -> ServiceResponse:
        robot = ctx.require_robot()
        result = request.result or (self.insert.last_result if self.insert else None)
        if result is None or result.n_samples == 0:
            return ServiceResponse(ok=True, message="nothing to back out of")
        ins = self.insert
        last = ins.last_request if ins is not None and result is ins.last_result else None
        adaptation = last.adaptation if (request.compliant and last is not None) else None
        t0 = robot.get_time()
        if robot.get_safety_status().protective_stop:
            robot.reset_protective_stop()
        admittance = gravity = None
        if adaptation is not None:
            admittance = PathAdmittance(adaptation, float(robot.control_period_s))
            if last is not None and last.payload is not None:
                R_zero = Pose(result.measured_position[0], result.measured_quat_wxyz[0])
                gravity = GravityCompensation(last.payload, R_zero.rotation_matrix)
        try:
            for T in back_out_path(result, robot.get_tcp_pose(), request.stride):
                if admittance is None:
                    robot.servo_cartesian(T)
                    continue
                w = robot.get_wrench_ext()
                if gravity is not None:
                    w = gravity.remove(w, robot.get_tcp_matrix()[:3, :3])
                robot.servo_cartesian(Pose(T.position + admittance.step(w), T.quat_wxyz))
        except (RobotError, ProtectiveStopError) as e:
            return ServiceResponse(ok=False, message=f"back out failed: {e}")
        return ServiceResponse(ok=True, duration_s=robot.get_time() - t0)


# --- teach and learn ---------------------------------------------------------------


@dataclass(frozen=True, kw_only=True, eq=False)
class LearnRequest:
    """Fit the Cartesian DMP (eqs. 3–8) to ``demonstration`` (a Demonstration).

    Attributes:
        demonstration: the recording (eq. 1, with the replay wrench of eq. 2 if any).
        joint: the joint's parameters; T_world_joint: its pose during teaching.
        n_basis: basis functions per dimension; name: the skill's name.
        preprocessing: resampling / low-pass before the fit
            (:class:`~timbertwin.twin.learning.Preprocessing`; default: none).
        force: accept a skill beyond :data:`~timbertwin.twin.learning.REPRODUCTION_BOUND`
            or the goal check (the response is then ok, its message lists the problems).
    """

    demonstration: object
    joint: dict[str, object]
    T_world_joint: Pose
    n_basis: int = 50
    name: str = "insertion"
    preprocessing: Preprocessing | None = None
    force: bool = False


@dataclass(frozen=True, kw_only=True, eq=False)
class LearnResponse(ServiceResponse):
    skill: Skill | None = None
    learned: LearnedSkill | None = None


class LearnService:
    """``learn``: no robot needed; the skill carries its joint and replay wrench.

    The same path as ``timbertwin learn`` (:func:`~timbertwin.twin.learning.learn_skill`):
    a skill beyond the reproduction bound or the goal check is refused (``ok=False``,
    no skill) unless ``force``.
    """

    name = "learn"

    def __call__(self, ctx: ServiceContext, request: LearnRequest) -> LearnResponse:
        from timbertwin.demo import Demonstration

        demo = request.demonstration
        if not isinstance(demo, Demonstration):
            return LearnResponse(ok=False, message="learn needs a Demonstration")
        learned = learn_skill(
            demo,
            joint=request.joint,
            T_world_joint=request.T_world_joint,
            n_basis=request.n_basis,
            name=request.name,
            preprocessing=request.preprocessing,
        )
        message = "; ".join(learned.problems)
        if learned.problems and not request.force:
            ctx.emit(
                "learn", f"skill {request.name} refused: {message}", learned.reproduction.to_dict()
            )
            return LearnResponse(ok=False, message=message, learned=learned)
        ctx.emit(
            "learn",
            f"skill {request.name} learned",
            {"tau_s": learned.skill.dmp.tau, **learned.reproduction.to_dict()},
        )
        return LearnResponse(ok=True, message=message, skill=learned.skill, learned=learned)
