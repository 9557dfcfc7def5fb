"""One campaign execution in the simulated cell (the default campaign executor).

For one :class:`~timbertwin.experiments.campaign.ExecutionSpec`: build the joint cell
with the drawn disturbances (the receiving stud misplaced, the inserted stud offset in
the gripper, this pair's clearance and friction, the F/T sensor's noise and bias drift),
then call the twin's own ``insert_skill`` service on it, as an assembly does: the skill
re-posed rigidly to the *nominal* joint pose (the robot knows nothing else), executed
with the force coupling (arm ``adaptive``) or without (arm ``position``), judged by pose
and force (section 6.2). Then the stud is released and the physics says whether it is
seated and locked (the ground truth, :mod:`timbertwin.twin.sim.joint_cell`).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from timbertwin.design.joint import CrossLapJoint
from timbertwin.errors import TimbertwinError
from timbertwin.experiments.campaign import ExecutionOutcome, ExecutionSpec, Executor
from timbertwin.spatial import FloatArray, Pose
from timbertwin.twin.admittance import AdaptationConfig
from timbertwin.twin.evaluation import (
    EvaluationThresholds,
    ProbeTolerances,
    judge_by_thresholds,
    with_localization,
)
from timbertwin.twin.localization import LocalizationConfig
from timbertwin.twin.probe import ProbeConfig
from timbertwin.twin.skill import Skill, tcp_goal_for_joint


@dataclass(frozen=True)
class SimExecutionSettings:
    """Everything a worker needs besides the spec (plain dicts: cheap to pickle).

    Attributes:
        skill: :meth:`Skill.to_dict` of the learned skill.
        adaptation: :meth:`AdaptationConfig.to_dict` (the adaptive arm's compliance).
        thresholds: :meth:`EvaluationThresholds.to_dict` of the verdict.
        settle_s: time after the skill's duration for the DMP to converge [s].
        timeseries_hz: rate at which the executed series are stored [Hz].
        release_s: time the released stud is left alone before the ground truth [s].
        handover_s: the adaptive arm's hand-over before the gripper opens (the joint
            takes the stud's weight, :func:`~timbertwin.twin.execution.execute_skill`) [s].
        gravity_compensation: remove the known payload's (tool + stud) weight change
            from the measured wrench, both arms (a measurement, like UR's payload
            setting; the position arm does not use the wrench for control).
        bias_estimation: estimate the F/T bias drift while the part is in free space
            (:func:`free_space_window_s`) and remove it (both arms, a measurement). Off
            by default: a short skill's free-space window is short, and its slope,
            extrapolated over the rest of the execution, tilts the held stud
            (BENCHMARKS.md, "Measured notes moved from docstrings").
        press_force_n: the adaptive arm's press before the hand-over
            (:class:`~timbertwin.twin.phases.Press`, along the *nominal*
            joint normal) [N]; 0: no press (hand-over to the stud's weight only).
        press_s: duration of the press [s].
        release_force_n: press force left when the gripper opens [N].
        press_dither_n, press_dither_hz: the press's decaying sideways dither (peak [N],
            frequency [Hz]; :class:`~timbertwin.twin.phases.Press`).
        probe: :meth:`ProbeConfig.to_dict` of the extraction probe made before the
            release, every arm; None: no probe (then the twin's verdict is ``floor``).
        probe_tolerances: :meth:`ProbeTolerances.to_dict` of the twin's verdict.
        paper_thresholds: :meth:`EvaluationThresholds.to_dict` of the paper's verdict
            (:func:`~timbertwin.twin.evaluation.paper_thresholds`); None: not judged.
        localization: :meth:`LocalizationConfig.to_dict` of the vision localization
            after the release (with a probe, the twin's verdict is then ``probe_vision``:
            the probe verdict, then the localized turn and tilt,
            :mod:`timbertwin.twin.localization`); None: no localization.

    ``thresholds`` give the verdict ``floor`` (the replay threshold with the 35 N floor,
    the twin's verdict before the probe); every execution is judged by every verdict
    (``metrics["verdicts"]``), the twin's own (``probe_vision``; ``probe`` without a
    localization; ``floor`` without a probe) is the stored ``verdict``.
    """

    skill: dict[str, Any]
    adaptation: dict[str, float] = field(default_factory=lambda: AdaptationConfig().to_dict())
    thresholds: dict[str, float] = field(default_factory=lambda: EvaluationThresholds().to_dict())
    settle_s: float = 0.5
    timeseries_hz: float = 50.0
    release_s: float = 0.3
    handover_s: float = 0.3
    gravity_compensation: bool = True
    bias_estimation: bool = False
    press_force_n: float = 30.0
    press_s: float = 1.5
    release_force_n: float = 10.0
    press_dither_n: float = 45.0
    press_dither_hz: float = 2.0
    probe: dict[str, float] | None = field(default_factory=lambda: ProbeConfig().to_dict())
    probe_tolerances: dict[str, float] = field(default_factory=lambda: ProbeTolerances().to_dict())
    paper_thresholds: dict[str, float] | None = None
    localization: dict[str, float] | None = field(
        default_factory=lambda: LocalizationConfig().to_dict()
    )


@dataclass(frozen=True)
class ArmSetup:
    """What one arm of the ablation runs (README, "The ablation").

    Attributes:
        coupling: the PI force coupling (eqs. 16-17) on the DMP's acceleration.
        press: the press with dither before the release (only with the coupling).
        handover: the hand-over of the stud's weight to the joint (only with the coupling).
        modulation: ``"rigid"`` re-posing or ``"paper"`` (eqs. 9-15 as written).
    """

    coupling: bool
    press: bool
    handover: bool
    modulation: str = "rigid"


#: The ablation: position control; the coupling alone; the coupling with press and
#: hand-over (the twin's execution); the same with the paper's modulation.
ARM_SETUPS: dict[str, ArmSetup] = {
    "position": ArmSetup(coupling=False, press=False, handover=False),
    "coupling": ArmSetup(coupling=True, press=False, handover=False),
    "adaptive": ArmSetup(coupling=True, press=True, handover=True),
    "adaptive_paper": ArmSetup(coupling=True, press=True, handover=True, modulation="paper"),
}


def joint_from_params(params: dict[str, Any]) -> CrossLapJoint:
    """The joint a skill was taught on, from its stored parameters."""
    return CrossLapJoint(**params)


def free_space_window_s(skill: Skill, joint: CrossLapJoint, *, margin_m: float = 0.03) -> float:
    """How long the skill's part is surely in free space [s], from the design's path.

    The first time the taught DMP (re-posing does not change timing) comes within
    ``margin_m`` of the end of the design path's approach phase (the lead-ins may
    touch from there on), minus 0.3 s; 0 if that is never far enough.
    """
    from timbertwin.design.joint import JointPhase
    from timbertwin.twin.skill import tcp_path_for_joint

    pos, _, phase = tcp_path_for_joint(joint, skill.T_world_joint_taught)
    approach = np.flatnonzero(phase == int(JointPhase.APPROACH))
    if approach.size == 0:
        return 0.0
    end = pos[approach[-1]]
    traj = skill.dmp.rollout(dt=0.01)
    near = np.flatnonzero(np.linalg.norm(traj.position - end, axis=1) < margin_m)
    if near.size == 0:
        return 0.0
    return max(0.0, float(traj.t[near[0]]) - 0.3)


def _downsample(a: FloatArray, step: int) -> FloatArray:
    return np.ascontiguousarray(a[::step])


def _request(settings: SimExecutionSettings, spec: ExecutionSpec, skill: Skill, cell: Any) -> Any:
    """The ``insert_skill`` request of one execution: what the twin would send."""
    from timbertwin.twin.sim.joint_cell import payloads_for_cell
    from timbertwin.twin.skill_services import InsertSkillRequest

    load, stud = payloads_for_cell(cell)
    arm = ARM_SETUPS[spec.arm]
    press = None
    if arm.press and settings.press_force_n > 0:
        press = {
            "force_n": settings.press_force_n,
            "duration_s": settings.press_s,
            "release_force_n": settings.release_force_n,
            "dither_force_n": settings.press_dither_n,
            "dither_hz": settings.press_dither_hz,
        }
    joint = joint_from_params(skill.joint)
    return InsertSkillRequest(
        skill=skill,
        T_world_joint=spec.T_world_joint,
        adaptation=AdaptationConfig(**settings.adaptation) if arm.coupling else None,
        thresholds=EvaluationThresholds(**settings.thresholds),
        settle_s=settings.settle_s,
        payload=load if settings.gravity_compensation else None,
        handover=stud if arm.handover else None,
        handover_s=settings.handover_s if arm.handover else 0.0,
        press=press,
        bias_window_s=free_space_window_s(skill, joint) if settings.bias_estimation else 0.0,
        modulation="paper" if arm.modulation == "paper" else "rigid",
        probe=None if settings.probe is None else ProbeConfig(**settings.probe),
        probe_tolerances=ProbeTolerances(**settings.probe_tolerances),
    )


def judge_all(
    settings: SimExecutionSettings, metrics: dict[str, Any], *, stopped: bool
) -> dict[str, dict[str, Any]]:
    """The threshold verdicts of one execution from its stored numbers: ``floor`` (the
    settings' thresholds) and ``paper`` (if ``settings.paper_thresholds``)."""

    def by_thresholds(th: dict[str, float]) -> dict[str, Any]:
        v = judge_by_thresholds(metrics, EvaluationThresholds(**th), protective_stop=stopped)
        return {**v.to_dict(), "metrics": {}}

    out = {"floor": by_thresholds(settings.thresholds)}
    if settings.paper_thresholds is not None:
        out["paper"] = by_thresholds(settings.paper_thresholds)
    return out


def _setup_error(message: str, goal: Pose) -> ExecutionOutcome:
    return ExecutionOutcome(
        verdict={"outcome": "setup_error", "accepted": False, "reasons": [message], "metrics": {}},
        ground_truth={"seated": False, "locked": False, "placed": False, "cause": "setup_error"},
        metrics={"goal_tcp": goal.to_dict(), "error": message},
    )


def _cause(truth: dict[str, Any], stopped: bool, peak_force_n: float, limit_n: float) -> str:
    """Why a stud is not placed ("" if it is)."""
    if truth["placed"]:
        return ""
    if stopped:
        return "protective_stop"
    if not truth["seated"]:
        return "jammed" if peak_force_n > limit_n else "not_seated"
    return "not_locked"


def run_sim_execution(settings: SimExecutionSettings, spec: ExecutionSpec) -> ExecutionOutcome:
    """One execution: the twin's ``insert_skill`` service in a freshly disturbed joint cell.

    Never raises for a failed insertion. The cell gets the drawn disturbances (the robot
    knows only the nominal joint pose); after the service the stud is released and the
    physics says whether it is placed (:func:`release_and_read_ground_truth`).
    """
    from timbertwin.robot.sim import SensorSpec
    from timbertwin.twin.services import ServiceContext
    from timbertwin.twin.sim.joint_cell import (
        joint_cell_spec,
        open_joint_cell,
        release_and_read_ground_truth,
    )
    from timbertwin.twin.skill_services import InsertSkillService

    skill = Skill.from_dict(settings.skill)
    d = spec.disturbance
    sensor = SensorSpec(
        noise_force_n=d.noise_force_n,
        noise_torque_nm=d.noise_torque_nm,
        bias_drift_force_n_s=tuple(float(v) for v in d.bias_drift_per_s[:3]),  # type: ignore[arg-type]
        bias_drift_torque_nm_s=tuple(float(v) for v in d.bias_drift_per_s[3:]),  # type: ignore[arg-type]
    )
    cell = joint_cell_spec(
        joint_from_params(skill.joint),
        spec.T_world_joint,
        placement_error=d.placement_error,
        grasp_offset=d.grasp_offset,
        clearance_m=d.clearance_m,
        friction=d.friction,
    )
    request = _request(settings, spec, skill, cell)
    try:
        robot = open_joint_cell(cell, rng=np.random.default_rng(spec.seed), sensor=sensor)
    except TimbertwinError as e:
        nominal = tcp_goal_for_joint(joint_from_params(skill.joint), spec.T_world_joint)
        return _setup_error(str(e), nominal)
    with robot:
        response = InsertSkillService()(ServiceContext(robot), request)
        truth = release_and_read_ground_truth(robot, cell.joint, settle_s=settings.release_s)
    result, verdict, goal = response.result, response.verdict, response.goal_tcp
    if result is None and goal is not None:  # the skill could not start: nothing commanded
        return _setup_error(response.message, goal)
    if result is None or verdict is None or goal is None:  # the service always sets them
        raise TimbertwinError(f"insert_skill gave no execution: {response.message}")
    skill_w = result.skill_wrench_ext
    peak_f = float(np.max(np.linalg.norm(skill_w[:, :3], axis=1))) if len(skill_w) else 0.0
    peak_m = float(np.max(np.linalg.norm(skill_w[:, 3:], axis=1))) if len(skill_w) else 0.0
    limit_n = EvaluationThresholds(**settings.thresholds).force_n
    truth["cause"] = _cause(
        truth, result.stopped, verdict.metrics.get("peak_force_n", 0.0), limit_n
    )
    metrics = {
        "goal_tcp": goal.to_dict(),
        **verdict.metrics,
        "duration_s": float(result.t[-1]) if result.n_samples else 0.0,
        "protective_stop": bool(result.stopped),
        "stop_reason": result.stop_reason,
        # the skill's peaks (the press after it is commanded, see ExecutionResult)
        "peak_force_n": peak_f,
        "peak_torque_nm": peak_m,
        "press_peak_force_n": result.peak_force_n,
        # when the commanded press began (adaptive arm) [s]; None: no press
        "press_start_s": float(result.press_start_s)
        if math.isfinite(result.press_start_s)
        else None,
        "measured_peak_force_n": peak_f,
        "modulation": request.modulation,
    }
    probe = None if response.probe is None else response.probe.to_dict()
    if probe is not None:
        metrics["probe"] = probe
    verdicts = judge_all(settings, {**verdict.metrics, **metrics}, stopped=result.stopped)
    method = "probe" if settings.probe is not None else "floor"
    if method == "probe":
        verdicts["probe"] = {**verdict.to_dict(), "metrics": {}}
        if settings.localization is not None and "poses_at_rest" in truth:
            check = localize_released(settings, spec, truth, joint_from_params(skill.joint))
            metrics["localization"] = check.to_dict()
            verdict = with_localization(verdict, check)
            method = "probe_vision"
            verdicts[method] = {**verdict.to_dict(), "metrics": {}}
    metrics["verdicts"] = verdicts
    own = {**verdict.to_dict(), "method": method}
    dt = float(robot.control_period_s)
    return ExecutionOutcome(own, truth, metrics, _stored_series(settings, result, dt))


def localize_released(
    settings: SimExecutionSettings,
    spec: ExecutionSpec,
    truth: dict[str, Any],
    design_joint: CrossLapJoint,
) -> Any:
    """The vision localization of the released pair (:mod:`timbertwin.twin.localization`):
    both studs' poses at rest measured with the stated noise (a generator of its own,
    from the execution's seed, so the physics' draws are untouched), judged against the
    design joint."""
    from timbertwin.twin.sim.joint_cell import localize_released_pair

    assert settings.localization is not None
    config = LocalizationConfig(**settings.localization)
    rng = np.random.default_rng([int(spec.seed), LOCALIZATION_STREAM])
    return localize_released_pair(truth, design_joint, config, rng)[1]


#: the localization noise's generator stream, beside the execution's seed
LOCALIZATION_STREAM = 0x10CA1


def _stored_series(settings: SimExecutionSettings, result: Any, dt: float) -> dict[str, FloatArray]:
    """The executed series (control period ``dt``), at ``settings.timeseries_hz``."""
    step = max(1, round(1.0 / (settings.timeseries_hz * dt)))
    return {
        "t": _downsample(result.t, step),
        "commanded_position": _downsample(result.commanded_position, step),
        "measured_position": _downsample(result.measured_position, step),
        "measured_quat_wxyz": _downsample(result.measured_quat_wxyz, step),
        "wrench_ext": _downsample(result.wrench_ext, step),
        "coupling": _downsample(result.coupling, step),
    }


def make_sim_executor(settings: SimExecutionSettings) -> Executor:
    """A picklable executor for :func:`~timbertwin.experiments.campaign.run_campaign`."""
    return functools.partial(run_sim_execution, settings)


def reachable_filter(skill: Skill, *, n_checks: int = 12) -> Any:
    """A pose filter: every sampled pose of the re-posed skill has an IK solution."""
    from timbertwin.robot.sim.cell import ToolSpec
    from timbertwin.robot.ur10e import READY_JOINTS_RAD, inverse_kinematics
    from timbertwin.twin.skill import tcp_goal_for_joint

    joint = joint_from_params(skill.joint)
    T_tcp_flange = ToolSpec().tcp_in_flange.inverse()
    traj = skill.dmp.rollout(dt=0.01)
    idx = np.linspace(0, len(traj.t) - 1, n_checks).round().astype(int)
    T_goal_taught = skill.dmp.goal

    def ok(T_world_joint: Pose) -> bool:
        goal = tcp_goal_for_joint(joint, T_world_joint)
        T = goal @ T_goal_taught.inverse()
        q = READY_JOINTS_RAD
        try:
            for i in idx:
                p = Pose(traj.position[i], traj.quat_wxyz[i])
                q = inverse_kinematics(T @ p @ T_tcp_flange, q)
        except TimbertwinError:
            return False
        return True

    return ok


def with_profile_thresholds(settings: SimExecutionSettings, **kw: float) -> SimExecutionSettings:
    """A copy with some thresholds replaced."""
    return replace(settings, thresholds={**settings.thresholds, **kw})
