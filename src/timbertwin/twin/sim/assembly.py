"""Running a design's assembly plan in the simulated cell, step by step.

What is simulated, and what is not (honest scope; docs/twin.md, "What `timbertwin
assemble` simulates"):

* an **interlocking** step (``insert_skill``) is simulated in full physics: a fresh
  simulated cell for the robot the plan assigned, in that robot's base frame, with the
  taught inserted stud (not the plan's own) and the plan's receiving stud where it was
  built (:attr:`SimAssemblyCell.built`; the profile's drawn misplacement if it was not
  built in this run), and around them the execution cell as it is at that step
  (:mod:`timbertwin.twin.sim.execution_cell`): the plan's tables and support blocks,
  the other robot parked, every stud built so far fixed where it truly lies. One draw
  of the disturbance profile (grasp offset, clearance, friction, sensor noise and
  drift); the stud to insert is handed into the gripper by the stock feed at the
  re-posed skill's start (``pick`` and ``approach`` are that hand-over); the skill,
  aimed at the receiving stud as localized (``targets="as_built"``) or as designed
  (``"nominal"``), runs with force adaptation, is judged, and the ground truth is read;
  the arm, the tool or the held stud touching anything but the held stud's receiving
  stud and supports is a protective stop; ``release`` opens the gripper, the physics
  says whether the stud stays seated and locked, and the vision localization measures
  it (the twin's check of the seat, and the stud as built);
* a **place** step (layered joints, first studs) runs in physics with
  ``place_physics`` (:mod:`timbertwin.twin.sim.place_step`); otherwise it is checked
  kinematically: every pose
  of the step must have an IK solution for the assigned robot, and the arm's link model
  must keep clear of the tables, the supports, the parked robot and the studs built
  (no stud physics); its stud as built is the design pose with one draw of the
  profile's placement error;
* ``screw`` drives each of the step's screws into the structure as it lies
  (:mod:`timbertwin.twin.sim.screwing`): only where both layers are under it and the
  step's robot puts its screwdriver on it on an IK branch clear of the cell as built;
  where no robot's screwdriver reaches, the human of collaboration mode drives it, or it
  is left for the human. A screw driven is a fixing weld where the stud is physics' own
  (a place step's, the plan's own interlocking stud), welded before the gripper opens.

Retries re-grasp the stud in physics (:mod:`timbertwin.twin.sim.regrasp`: carried to the
robot's stock feed, put down, aligned by the feed's jig with a new grasp offset from the
profile, taken again and carried back to the skill's start); the simulated human of
collaboration mode pushes the receiving stud towards where the step aims with bounded
force (:mod:`timbertwin.twin.sim.human_push`), as the paper's operator realigns it by
hand.
"""

from __future__ import annotations

import math
import queue
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from timbertwin.design.frames import frame_dict, frame_from_dict
from timbertwin.design.joint import CrossLapJoint
from timbertwin.design.plan import step_label
from timbertwin.errors import (
    ConfigurationError,
    DesignError,
    NotSupportedError,
    SkillError,
    TimbertwinError,
    UnreachableError,
)
from timbertwin.spatial import Pose
from timbertwin.twin.admittance import AdaptationConfig
from timbertwin.twin.evaluation import EvaluationThresholds, GroundTruth
from timbertwin.twin.localization import LocalizationConfig, measure_pose
from timbertwin.twin.probe import ProbeConfig
from timbertwin.twin.retarget import planar_correction
from timbertwin.twin.services import (
    GripperRequest,
    ScrewRequest,
    ServiceContext,
    ServiceRegistry,
    ServiceResponse,
    default_registry,
)
from timbertwin.twin.sim.profiles import DisturbanceProfile
from timbertwin.twin.sim.teach import TeachService
from timbertwin.twin.skill import Skill, joint_of, tcp_goal_for_joint, tcp_start_for_joint
from timbertwin.twin.skill_services import (
    BackOutRequest,
    BackOutService,
    InsertSkillRequest,
    InsertSkillService,
    LearnService,
    thresholds_for,
)


@dataclass(frozen=True, kw_only=True)
class HandOverRequest:
    """``pick``/``approach`` in the simulated cell: the feed hands the stud over."""

    note: str = ""


@dataclass(frozen=True, kw_only=True, eq=False)
class KinematicCheckRequest:
    """``place`` (and moves of place steps): every pose must have an IK solution."""

    poses_base: tuple[Pose, ...]
    labels: tuple[str, ...]


class HandOverService:
    """The stock feed of the simulated cell: the stud is already in the gripper."""

    def __init__(self, name: str) -> None:
        self.name = name

    def __call__(self, ctx: ServiceContext, request: HandOverRequest) -> ServiceResponse:
        robot: Any = ctx.robot
        if robot is None:
            return ServiceResponse(ok=True, message="kinematic step")
        try:
            grasped = robot.grasped_stud()
        except NotSupportedError:  # no grip sensor: nothing tells that the stud is held
            grasped = None
        ok = grasped is not None
        return ServiceResponse(ok=ok, message="" if ok else "no stud in the gripper")


class KinematicCheckService:
    """IK check of a place step's poses (UR10e, TCP 0.20 m along flange z)."""

    name = "kinematic_check"

    def __call__(self, ctx: ServiceContext, request: KinematicCheckRequest) -> ServiceResponse:
        from timbertwin.robot.sim.cell import ToolSpec
        from timbertwin.robot.ur10e import READY_JOINTS_RAD, inverse_kinematics

        T_tcp_flange = ToolSpec().tcp_in_flange.inverse()
        q = READY_JOINTS_RAD
        for label, T in zip(request.labels, request.poses_base, strict=True):
            try:
                q = inverse_kinematics(T @ T_tcp_flange, q)
            except UnreachableError as e:
                return ServiceResponse(ok=False, message=f"{label}: {e}")
        return ServiceResponse(ok=True, message="checked kinematically (no stud physics)")


class SimulatedHuman:
    """Collaboration mode in the simulated cell: realign the receiving stud by hand, or
    guide a layered stud into its slots by hand (:meth:`SimAssemblyCell.assist_by_hand`),
    and confirm."""

    def __init__(self, cell: SimAssemblyCell) -> None:
        self.cell = cell
        self.assisted: list[int] = []

    def assist(self, ctx: ServiceContext, step: Any, reason: str) -> bool:
        self.assisted.append(int(step.index))
        return self.cell.assist_by_hand(ctx)


def hand_instructions(step: Any) -> str:
    """What the operator is asked to do in collaboration mode for ``step``: guide a
    layered stud into its slots in free drive, or realign an interlocking step's
    receiving stud."""
    label = step_label(step.index, step.stud)
    if "insert_skill" not in tuple(getattr(step, "services", ())):
        return (
            f"{label} would not drop into its slots after the automatic retries. The robot "
            "holds it above its seat in free drive: guide it by hand over the slots of the "
            "studs below and lower it in, then confirm: the twin looks at it and screws it. "
            "Abort fails the step."
        )
    return (
        f"{label} failed after the automatic retries. Realign the receiving stud to its "
        "design position by hand and check the stud in the gripper, then confirm: the "
        "robot backs out, re-grasps and inserts once more. Abort fails the step."
    )


class ConsoleHuman:
    """Collaboration mode on a real cell: ask the operator at the console."""

    def assist(self, ctx: ServiceContext, step: Any, reason: str) -> bool:
        answer = input(
            f"{step_label(step.index, step.stud)} needs help: {reason}\n"
            f"{hand_instructions(step)}\nType 'ok' when done (anything else aborts): "
        )
        return answer.strip().lower() == "ok"


class WebHuman:
    """Collaboration mode from a web page: post what failed and what to do, wait for a click.

    :meth:`assist` calls ``on_prompt(prompt)`` with the step (``index``, ``stud``,
    ``label``), ``reason`` (what failed) and ``instructions`` (what to do), then blocks
    until :meth:`answer` is called (from the server's thread) or :meth:`cancel` (an
    abort). On confirmation ``on_confirm(ctx)`` runs, if given: in the simulated cell
    the hand does what the operator's would have (nobody can reach into the
    simulation), :meth:`SimAssemblyCell.assist_by_hand`; on a real cell, nothing.
    """

    def __init__(
        self,
        on_prompt: Callable[[dict[str, Any]], None],
        *,
        on_confirm: Callable[[ServiceContext], bool] | None = None,
    ) -> None:
        self.on_prompt = on_prompt
        self.on_confirm = on_confirm
        self._answers: queue.Queue[bool] = queue.Queue()
        self.assisted: list[int] = []

    def assist(self, ctx: ServiceContext, step: Any, reason: str) -> bool:
        label = step_label(step.index, step.stud)
        self.on_prompt(
            {
                "index": int(step.index),
                "stud": str(step.stud),
                "label": label,
                "reason": reason,
                "instructions": hand_instructions(step),
            }
        )
        ok = self._answers.get()
        if ok:
            self.assisted.append(int(step.index))
            if self.on_confirm is not None:
                ok = self.on_confirm(ctx)
        return ok

    def answer(self, confirm: bool) -> None:
        """The operator's answer: True to confirm, False to abort the step."""
        self._answers.put(bool(confirm))

    def cancel(self) -> None:
        """Stop waiting (the assembly is being aborted): the step is not confirmed."""
        self._answers.put(False)


@dataclass(frozen=True)
class BuiltStud:
    """A stud as built: where it truly lies (the simulation's account) and where the
    cell's vision localization measured it (what the twin knows), world frame, in the
    plan's stud frame.

    ``source`` is ``"physics"`` (an interlocking step: the released stud at rest in the
    joint cell) or ``"drawn"`` (a place step, checked kinematically: the design pose
    with one draw of the profile's placement error, in the stud's frame).
    """

    stud: str
    step: int
    source: str
    T_world_true: Pose
    T_world_measured: Pose
    localization: dict[str, Any] = field(default_factory=dict)
    #: the physics' ground truth after the release (``seated``, ``locked``, ``placed``);
    #: empty for a drawn stud
    truth: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {
            "stud": self.stud,
            "step": self.step,
            "source": self.source,
            "T_world_stud_true": frame_dict(self.T_world_true),
            "T_world_stud_measured": frame_dict(self.T_world_measured),
            "localization": dict(self.localization),
            "truth": dict(self.truth),
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> BuiltStud:
        return cls(
            str(d["stud"]),
            int(d["step"]),
            str(d["source"]),
            frame_from_dict(d["T_world_stud_true"]),
            frame_from_dict(d["T_world_stud_measured"]),
            dict(d.get("localization", {})),
            dict(d.get("truth", {})),
        )


#: What an interlocking step targets: the design's joint frame (``"nominal"``) or the
#: joint frame on the receiving stud as localized after it was built (``"as_built"``).
TARGETS = ("as_built", "nominal")


@dataclass
class _StepState:
    robot: Any = None
    built: Any = None  # the joint as built in this step's cell
    T_world_joint: Pose | None = None  # nominal, in the robot's base frame
    step: int = -1
    payload: Any = None  # tool + stud, as the twin knows them
    stud: Any = None  # the stud alone (the hand-over's load)
    T_world_base: Pose | None = None  # the step's robot base
    T_Igen_Iplan: Pose | None = None  # the cell's (taught) inserted stud -> the plan's stud
    receiving: str = ""  # the plan's receiving stud of the primary joint
    T_joint_rplan: Pose | None = None  # the primary joint's frame -> the plan's receiving stud
    T_world_joint_aim: Pose | None = None  # what the skill is aimed at (the grasp as seen)
    grasp_offset: Pose | None = None  # the step's draw of the feed's pick variation


def check_skill_fits_plan(skill: Skill, plan: Any) -> None:
    """Refuse a skill taught on a joint other than the plan's (stud section, joint params)."""
    joint = joint_of(skill)
    for stud in plan.studs:
        for dim in ("width_m", "height_m"):
            a, b = float(getattr(stud, dim)), float(getattr(joint, dim))
            if abs(a - b) > 1e-6:
                raise SkillError(
                    f"the skill does not fit the plan's joint: it was taught on studs with "
                    f"{dim} = {b * 1e3:.1f} mm, stud {stud.name} has {a * 1e3:.1f} mm"
                )
    design_joint = plan.design.get("joint") if isinstance(plan.design, dict) else None
    if isinstance(design_joint, dict):
        ok, why = skill.fits(design_joint)
        if not ok:
            raise SkillError(f"the skill does not fit the plan's joint: {why}")


def receiving_as_planned(joint: CrossLapJoint, plan: Any, step: Any) -> CrossLapJoint:
    """The taught joint with the receiving stud of the step's primary joint as the plan
    has it: its length and where the crossing lies along it (``receiving_length_m``,
    ``receiving_offset_m``). The receiving stud is fixed in the joint cell, so only its
    extent changes: a taught 0.5 m stud centred on a crossing near a robot's base would
    pass through the robot, where the plan's stud does not. The inserted stud stays
    the taught one (the skill's grasp).

    Raises:
        DesignError: the plan's receiving stud does not lie along the joint frame's x
            axis through the crossing.
    """
    studs = {s.name: s for s in plan.studs}
    k = step.joints.index(step.primary_joint)
    name = str(step.receiving[k])
    T_j_r = step.T_world_joints[k].inverse() @ studs[name].T_world_stud
    along = T_j_r.rotation_matrix[:, 0]
    if abs(T_j_r.position[1]) > 1e-3 or abs(T_j_r.position[2]) > 1e-3 or abs(along[0]) < 0.999:
        raise DesignError(
            f"{step_label(step.index, step.stud)}: the receiving stud {name} does not lie "
            f"along the x axis of joint {step.primary_joint}'s frame"
        )
    return replace(
        joint,
        receiving_length_m=float(studs[name].length_m),
        receiving_offset_m=float(-T_j_r.position[0]),
    )


def sensor_of(d: Any) -> Any:
    """The wrist sensor of one draw of the profile (a
    :class:`~timbertwin.twin.sim.profiles.Disturbance`): its noise and bias drift."""
    from timbertwin.robot.sim import SensorSpec

    drift = [float(v) for v in d.bias_drift_per_s]
    return SensorSpec(
        noise_force_n=d.noise_force_n,
        noise_torque_nm=d.noise_torque_nm,
        bias_drift_force_n_s=(drift[0], drift[1], drift[2]),
        bias_drift_torque_nm_s=(drift[3], drift[4], drift[5]),
    )


#: How often the arm's contacts are read in an interlocking step's cell [Hz]; each one
#: is a protective stop (the real arm's collision detection) and is counted. Chosen a
#: priori: a contact lasting 40 ms or more is seen.
ARM_CONTACT_HZ = 25.0


DEFAULT_ADAPTATION = AdaptationConfig()
"""The force adaptation an insertion runs with unless told otherwise."""


class SimAssemblyCell:
    """The :class:`~timbertwin.twin.sequencer.Cell` of a design's plan in simulation.

    ``adaptation`` is the insertions' force coupling (eqs. 16-17), by default
    :data:`DEFAULT_ADAPTATION`; ``None`` runs them in pure position control (no
    coupling), as :class:`~timbertwin.twin.skill_services.InsertSkillRequest` does.
    """

    #: studs built by steps of the other robot still running at the current step's
    #: start (:attr:`standing`); none until a step starts
    _running: frozenset[str] | set[str] = frozenset()

    def __init__(
        self,
        plan: Any,
        skill: Skill,
        *,
        profile: DisturbanceProfile,
        rng: np.random.Generator,
        adaptation: AdaptationConfig | None = DEFAULT_ADAPTATION,
        thresholds: EvaluationThresholds | None = None,
        targets: str = "as_built",
        localization: LocalizationConfig | None = None,
        structure: bool = True,
        place_physics: bool = False,
        interleave: bool = True,
        plan_studs: bool = False,
        feed_pick: bool = False,
    ) -> None:
        if targets not in TARGETS:
            raise ConfigurationError(f"targets must be one of {TARGETS}, got {targets!r}")
        self.targets = targets
        #: the plan's tables, the other robots (parked) and every stud built so far in
        #: each interlocking step's physics (:mod:`timbertwin.twin.sim.execution_cell`);
        #: False: the step's two studs and the generic table alone (the older cell)
        self.structure = bool(structure)
        #: place steps in physics (:mod:`timbertwin.twin.sim.place_step`; needs
        #: ``structure``); False: checked kinematically, their studs drawn
        self.place_physics = bool(place_physics) and self.structure
        #: interlocking steps insert the plan's own studs (their notched geometry, mass
        #: and grasp; the skill at the taught grasp's point over the crossing) instead
        #: of the taught pair (needs ``place_physics``, for the plan's geometries), each
        #: screwed where it lies while held. Off by default: what it gives is measured
        #: in BENCHMARKS.md ("Whole truss"; docs/twin.md, "The plan's own studs in
        #: interlocking steps")
        if plan_studs and not self.place_physics:
            raise ConfigurationError(
                "plan_studs needs the place steps in physics (the plan's notched geometry): "
                "drop --kinematic-place, or --plan-studs"
            )
        self.plan_studs = bool(plan_studs)
        #: an interlocking step's stud is picked from its robot's stock feed in physics
        #: (:func:`~timbertwin.twin.sim.regrasp.pick_at_feed`) and carried to the skill's
        #: start through the cell as built, instead of handed into the gripper there
        #: (needs ``structure``; the taught stud, not ``plan_studs``)
        self.feed_pick = bool(feed_pick) and self.structure and not self.plan_studs
        from timbertwin.twin.sim.place_step import PlaceStepPhysics

        self._placer = PlaceStepPhysics(self)
        self.localization = localization or LocalizationConfig()
        #: the localization's noise, a generator of its own (the physics' draws untouched)
        self.localization_rng = rng.spawn(1)[0]
        #: the look at a receiving stud's joint before an insertion, another one
        self.joint_look_rng = rng.spawn(1)[0]
        #: stud name -> how it was built (this run, or restored on resume)
        self.built: dict[str, BuiltStud] = {}
        self.plan = plan
        self.skill = skill
        self.joint = joint_of(skill)
        self.profile = profile
        self.rng = rng
        self.adaptation = adaptation  # None: pure position control
        self.thresholds = thresholds or thresholds_for(skill)
        self._bases = {r.name: r.T_world_base for r in plan.cell.robots}
        self._state = _StepState()
        self._current: Any = None
        #: step index -> the arm contacts read in its cells (``ARM_CONTACT_HZ``), each
        #: ``{"t": s, "arm": body, "other": body}``; the cell is the joint's alone
        self.robot_contacts: dict[int, list[dict[str, Any]]] = {}
        #: simulated seconds of every physics cell opened (interlocking steps)
        self.sim_time_s = 0.0
        #: step index -> simulated seconds of its physics cells
        self.step_sim_s: dict[int, float] = {}
        #: step index -> what its robot swept in its physics
        #: (:func:`~timbertwin.twin.sim.sweep.sweep_of`, the world frame)
        self.sweeps: dict[int, list[Any]] = {}
        from timbertwin.design.schedule import Dispatcher

        #: the two robots at once (:class:`~timbertwin.design.schedule.Dispatcher`):
        #: each step's start on the build's timeline, the studs in place by then (a
        #: step no robot reaches fails without a place on it); None when no step has a
        #: robot
        self.dispatch: Dispatcher | None = None
        steps = getattr(plan, "steps", None)
        if (
            steps is not None
            and hasattr(plan, "precedence")
            and any(s.robot is not None for s in steps)
        ):
            self.dispatch = Dispatcher(plan)
        #: run the steps in the order that lets the two robots work at once
        #: (:meth:`next_step`); False: in the plan's order
        self.interleave = bool(interleave)
        self._running = set()
        #: step index -> per insertion attempt, the measured |F| [N] and |M| [N·m] over
        #: time [s] (downsampled), for the assembly report
        self.wrench_traces: dict[int, list[dict[str, list[float]]]] = {}
        self._link_spheres: Any = None
        #: step index -> its screws as checked (:meth:`check_screws`; for the plan's own
        #: interlocking studs, before the gripper opened)
        self._screw_checks: dict[int, list[Any]] = {}
        self._step_of = {str(x.stud): x for x in (getattr(plan, "steps", None) or ())}
        self._blocks: dict[str, Any] | None = None
        self._traced: Any = None
        #: every push of the simulated human (:meth:`realign_receiving`), in order
        self.human_pushes: list[dict[str, Any]] = []
        #: collaborative screwing: the human drives a screw the screwdriver does not
        #: reach (:meth:`check_screws`); set from collaboration mode by
        #: :func:`~timbertwin.twin.sim.assembly_run.run_plan_assembly`
        self.human_screws = False
        #: every screw the simulated human drove, in order
        self.human_screwing: list[dict[str, Any]] = []
        #: every layered stud the simulated human guided by hand, in order
        self.human_guides: list[dict[str, Any]] = []
        #: the simulated human's hand, a generator of its own
        self.human_rng = rng.spawn(1)[0]
        #: step index -> the physics' ground truth after the gripper opened (``release``)
        self.released: dict[int, dict[str, Any]] = {}
        self.registry: ServiceRegistry = default_registry()
        self.insert = InsertSkillService()
        self.registry.register(self.insert)
        self._skill_back_out = BackOutService(self.insert)
        self.registry.register(self._back_out, "back_out")
        self.registry.register(self._regrasp, "regrasp")
        self._hand_over_pick = HandOverService("pick")
        self.registry.register(self._pick, "pick")
        self.registry.register(HandOverService("approach"))
        self._kinematic = KinematicCheckService()
        self.registry.register(self._place, "place")
        self.registry.register(self._release, "release", replace=True)
        self._screwdriver = self.registry.get("screw") if "screw" in self.registry else None
        self.registry.register(self._screw, "screw", replace=True)
        self.registry.register(TeachService())
        self.registry.register(LearnService())
        check_skill_fits_plan(skill, plan)

    # --- cell protocol --------------------------------------------------------------
    def next_step(self, steps: list[Any]) -> Any:
        """The step to run next, of ``steps`` (those not yet run, in the plan's order):
        with :attr:`interleave`, the one that can start first on the two robots'
        timeline (:meth:`~timbertwin.design.schedule.Dispatcher.next_step`), so that one
        robot's steps run while the other's do where the precedence and the zones allow;
        otherwise the plan's next."""
        nobody = [s for s in steps if s.robot is None]
        if nobody:  # fails at once and takes no robot's time (go on past failures only)
            return nobody[0]
        if self.dispatch is None or not self.interleave:
            return steps[0]
        try:
            return self.dispatch.next_step(steps)
        except ConfigurationError:
            return steps[0]

    @property
    def standing(self) -> dict[str, BuiltStud]:
        """The studs in place at the current step's start on the two robots' timeline
        (:attr:`built` but those the other robot is still placing)."""
        if not self._running:
            return self.built
        return {n: b for n, b in self.built.items() if n not in self._running}

    def begin_step(self, step: Any) -> ServiceContext:
        self._close_robot()
        self._current = step
        if step.robot is None:
            raise UnreachableError(f"{step_label(step.index, step.stud)}: {step.unreachable}")
        if self.dispatch is not None:
            t0 = self.dispatch.start(step)
            self._running = {s.stud for s in self.dispatch.steps if s.end_s > t0}
        T_base_world = self._bases[step.robot].inverse()
        self._state = _StepState()
        if step.mode != "insert_skill":
            if not (self.place_physics and step.mode == "place"):
                return ServiceContext(robot=None)
            robot = self._placer.begin(step)
            self._state = _StepState(
                robot, step=int(step.index), T_world_base=self._bases[step.robot]
            )
            return ServiceContext(robot=robot)
        from timbertwin.twin.sim.joint_cell import (
            joint_cell_spec,
            open_joint_cell,
            payloads_for_cell,
        )

        k = step.joints.index(step.primary_joint)
        d = self.profile.draw(self.rng)
        T_target_joint, placement_error, receiving = self._joint_target(step, k, d)
        T_world_joint = T_base_world @ T_target_joint
        T_j_i = step.T_world_joints[k].inverse() @ step.T_world_stud_target
        base = None
        if self.structure:
            from timbertwin.robot.sim import SimSceneSpec
            from timbertwin.twin.sim.execution_cell import step_fixtures

            base = SimSceneSpec(
                table=None, fixtures=step_fixtures(self.plan, step.robot, T_base_world)
            )
        joint = receiving_as_planned(self.joint, self.plan, step)
        as_planned = self._plan_studs_in_joint(step, k, joint, receiving) if self.plan_studs else {}
        spec = joint_cell_spec(
            joint,
            T_world_joint,
            placement_error=placement_error,
            grasp_offset=d.grasp_offset,
            clearance_m=d.clearance_m,
            friction=d.friction,
            base=base,
            **as_planned,
        )
        held_may_touch = None
        if self.structure:
            from timbertwin.twin.sim.execution_cell import (
                built_stud_scene_studs,
                feed_scene_studs,
                support_scene_name,
                support_scene_studs,
            )
            from timbertwin.twin.sim.joint_cell import RECEIVING_STUD

            others = built_stud_scene_studs(
                self.plan,
                self.standing,
                (receiving, str(step.stud)),
                T_base_world,
                self._placer.pieces() if self.place_physics else None,
            )
            blocks = support_scene_studs(self._support_blocks(), T_base_world)
            feeds = feed_scene_studs(self.plan, T_base_world)
            spec = replace(
                spec, cell=spec.cell.with_studs(spec.cell.studs + blocks + feeds + others)
            )
            studs = {s.name: s for s in self.plan.studs}
            rests_on = getattr(studs.get(str(step.stud)), "supports", ())
            # its receiving stud, the supports it is screwed to, and its own feed's shelf
            # (where a re-grasp puts it down)
            from timbertwin.twin.sim.execution_cell import built_scene_name, feed_scene_name

            # with the plan's notched stud, its other partners built so far too (its
            # layered notches rest on them)
            partners = (
                {
                    built_scene_name(j.inserted if j.receiving == step.stud else j.receiving)
                    for j in self.plan.joints
                    if step.stud in (j.inserted, j.receiving)
                }
                if self.plan_studs
                else set()
            )
            names = {x.name for x in spec.cell.studs}
            held_may_touch = (
                RECEIVING_STUD,
                *(support_scene_name(n) for n in rests_on),
                *(s.name for s in feeds if s.name == feed_scene_name(step.robot)),
                *sorted(n for n in partners if n in names),
            )
        sensor = sensor_of(d)
        robot = open_joint_cell(
            spec,
            rng=self.rng,
            sensor=sensor,
            arm_contact_hz=ARM_CONTACT_HZ,
            stop_on_arm_contact=True,
            held_stud_may_touch=held_may_touch,
            record_motion=self.dispatch is not None,
        )
        robot.arm_contact_log.clear()  # the start branch's choice is not a contact
        if not spec.T_tcp_control.isclose(Pose(), atol_m=1e-9, atol_rad=1e-9):
            from timbertwin.robot.control_point import ControlPoint

            # the skill runs at the taught grasp's point over the crossing
            robot = ControlPoint(robot, spec.T_tcp_control)
        payload, stud = payloads_for_cell(spec)
        aim = T_world_joint
        if self.targets == "as_built" and not self._picks_in_physics(step):
            aim = self._grasp_aim(robot, T_world_joint)  # else after the pick
        self._state = _StepState(
            robot,
            spec.joint,
            T_world_joint,
            int(step.index),
            payload,
            stud,
            T_world_base=self._bases[step.robot],
            T_Igen_Iplan=self.joint.T_joint_inserted_final.inverse() @ T_j_i,
            receiving=receiving,
            T_joint_rplan=self._joint_to_stud(step, k, receiving),
            T_world_joint_aim=aim,
            grasp_offset=d.grasp_offset,
        )
        return ServiceContext(robot=robot)

    def _feed_of(self, step: Any) -> Pose | None:
        """The step's robot's stock feed (world), or None."""
        feeds = {r.name: getattr(r, "T_world_feed", None) for r in self.plan.cell.robots}
        return feeds.get(step.robot) if step is not None else None

    def _taught_stud_in_feed(self, step: Any) -> Pose:
        """The taught stud's frame lying in the step's robot's feed (its base frame): the
        stud runs along its y, it lies along the feed's x."""
        from timbertwin.spatial import quat_wxyz_from_axis_angle

        turn = Pose((0.0, 0.0, 0.0), quat_wxyz_from_axis_angle((0.0, 0.0, 1.0), math.pi / 2))
        feed = self._feed_of(step)
        assert feed is not None
        T: Pose = self._bases[step.robot].inverse() @ feed @ turn
        return T

    def _carry_planner(self, step: Any) -> Any:
        """The checked joint moves of a carry to and from the stock feed in ``step``'s
        cell (:class:`~timbertwin.twin.sim.carry.CarryPlanner`): the cell as built
        (:meth:`_arm_world`) and every feed's shelf, in the robot's base frame."""
        from timbertwin.design.geometry import BoxObstacles
        from timbertwin.robot.sim.cell import ToolSpec
        from timbertwin.robot.ur10e_links import ur10e_link_spheres
        from timbertwin.twin.sim.carry import CarryPlanner, held_stud_spheres
        from timbertwin.twin.sim.execution_cell import feed_shelf_boxes

        shelves = feed_shelf_boxes(self.plan)
        world = self._arm_world(step)
        if shelves:
            world = world.concat(BoxObstacles.from_boxes(shelves, "feed"))
        T_flange_tcp = ToolSpec().tcp_in_flange
        j = self.joint
        T_flange_stud = T_flange_tcp @ j.T_inserted_tcp.inverse()
        return CarryPlanner(
            world.transformed(self._bases[step.robot].inverse()),
            ur10e_link_spheres(),
            held_stud_spheres(T_flange_stud, j.inserted_length_m, j.width_m, j.height_m),
            T_flange_tcp.inverse(),
        )

    def _picks_in_physics(self, step: Any) -> bool:
        return (
            self.feed_pick
            and step is not None
            and step.mode == "insert_skill"
            and self._feed_of(step) is not None
        )

    def _pick(self, ctx: ServiceContext, request: HandOverRequest) -> ServiceResponse:
        """``pick``: with :attr:`feed_pick`, an interlocking step's stud taken from the
        stock feed in physics and carried to the skill's start
        (:func:`~timbertwin.twin.sim.regrasp.pick_at_feed`), then looked at in the
        gripper (as-built targets); otherwise the hand-over at the start."""
        step, st = self._current, self._state
        robot: Any = ctx.robot
        if robot is None or not self._picks_in_physics(step) or st.grasp_offset is None:
            resp: ServiceResponse = self._hand_over_pick(ctx, request)
            return resp
        from timbertwin.twin.sim.joint_cell import INSERTED_STUD
        from timbertwin.twin.sim.regrasp import pick_at_feed

        T_stud_feed = self._taught_stud_in_feed(step)
        why = pick_at_feed(
            robot,
            INSERTED_STUD,
            T_stud_feed @ self.joint.T_inserted_tcp,
            T_stud_feed @ st.grasp_offset,
            self._carry_planner(step),
        )
        ctx.emit("pick", "at the stock feed", {"error": why})
        if why:
            return ServiceResponse(ok=False, message=f"pick at the stock feed: {why}")
        if self.targets == "as_built" and st.T_world_joint is not None:
            st.T_world_joint_aim = self._grasp_aim(robot, st.T_world_joint)
        return ServiceResponse(ok=True, message="picked at the stock feed")

    def _plan_studs_in_joint(
        self, step: Any, k: int, joint: CrossLapJoint, receiving: str
    ) -> dict[str, Any]:
        """The step's two studs as the plan has them, for :func:`~timbertwin.twin.sim.
        joint_cell.joint_cell_spec`: each stud's own notched pieces (the plan's
        geometry, :meth:`PlaceStepPhysics.geometries
        <timbertwin.twin.sim.place_step.PlaceStepPhysics.geometries>`) outside the
        joint's region, in the joint cell's frames (R's, I's); the inserted stud's mass
        (pine of its volume) and centre, and the plan's grasp on it."""
        from timbertwin.design.geometry import transform_piece
        from timbertwin.twin.sim.place_cell import stud_mass_kg

        geoms = self._placer.geometries()
        name_j = str(step.joints[k])
        studs = {s.name: s for s in self.plan.studs}
        T_j_i = step.T_world_joints[k].inverse() @ step.T_world_stud_target
        T_Ig_Ip = joint.T_joint_inserted_final.inverse() @ T_j_i
        T_j_r = step.T_world_joints[k].inverse() @ studs[receiving].T_world_stud
        T_Rg_Rp = joint.T_joint_receiving.inverse() @ T_j_r

        def body(name: str, T: Pose) -> tuple[Any, ...]:
            g = geoms[name]
            return tuple(
                transform_piece(p, T)
                for p, tag in zip(g.collision_pieces, g.collision_tags, strict=True)
                if not tag.startswith(f"{name_j}:")
            )

        c = T_Ig_Ip.position
        return {
            "receiving_body": body(receiving, T_Rg_Rp),
            "inserted_body": body(str(step.stud), T_Ig_Ip),
            "T_inserted_tcp": T_Ig_Ip @ step.T_stud_tcp,
            "stud_mass_kg": stud_mass_kg(tuple(geoms[str(step.stud)].collision_pieces)),
            "com_in_inserted_m": (float(c[0]), float(c[1]), float(c[2])),
        }

    def _grasp_aim(self, robot: Any, T_world_joint: Pose) -> Pose:
        """The joint frame the skill is aimed at so that the stud, not the TCP, reaches
        the joint: the twin looks at the stud in the gripper before the insertion (the
        localization's stated noise) and takes the grasp's in-plane part as seen
        (along and across the tool's x, y, and the turn about its axis; the tool points
        down), so that a turned grasp does not turn the stud in its slot, whose far
        crossings would move by the turn times 0.3-0.6 m."""
        from timbertwin.spatial import quat_wxyz_from_axis_angle
        from timbertwin.twin.sim.joint_cell import INSERTED_STUD

        T_tcp = robot.get_tcp_pose()
        M = measure_pose(robot.stud_pose(INSERTED_STUD), self.localization, self.localization_rng)
        T_tcp_i_nom = self.joint.T_inserted_tcp.inverse()
        E = T_tcp_i_nom @ (T_tcp.inverse() @ M).inverse()  # TCP frame
        x = E.rotation_matrix[:, 0]
        yaw = math.atan2(float(x[1]), float(x[0]))
        E_planar = Pose(
            (float(E.position[0]), float(E.position[1]), 0.0),
            quat_wxyz_from_axis_angle((0.0, 0.0, 1.0), yaw),
        )
        T_joint_tcp = T_world_joint.inverse() @ tcp_goal_for_joint(self.joint, T_world_joint)
        return T_world_joint @ T_joint_tcp @ E_planar @ T_joint_tcp.inverse()

    def _joint_to_stud(self, step: Any, k: int, stud: str) -> Pose | None:
        """``T_joint_stud``: the step's joint ``k`` (design) to the plan's stud ``stud``."""
        studs = {st.name: st for st in self.plan.studs}
        if stud not in studs:
            return None
        T: Pose = step.T_world_joints[k].inverse() @ studs[stud].T_world_stud
        return T

    def _support_blocks(self) -> dict[str, Any]:
        """The plan's support blocks (world frame, by name), made once."""
        if self._blocks is None:
            from timbertwin.twin.sim.execution_cell import support_blocks_of

            self._blocks = support_blocks_of(self.plan)
        return self._blocks

    def _joint_target(self, step: Any, k: int, d: Any) -> tuple[Pose, Pose, str]:
        """Where the robot aims the step's primary joint (world), where the receiving
        stud really is relative to that (the cell's placement error, joint frame), and
        the receiving stud's name.

        The receiving stud lies as it was built (:attr:`built`); the twin aims at the
        joint frame on it as localized at the joint just before the step
        (``targets="as_built"``: :func:`planar_correction` and the height measured
        there) or as designed (``"nominal"``). A receiving stud not built in this run
        lies at its design pose with the profile's drawn placement error ``d`` (the
        joint cell's own model).
        """
        T_world_joint = step.T_world_joints[k]
        # aligned with step.joints
        receiving = str(step.receiving[k]) if k < len(step.receiving) else ""
        built = self.standing.get(receiving)
        if built is None:
            return T_world_joint, d.placement_error, receiving
        T_design_r = {st.name: st for st in self.plan.studs}[receiving].T_world_stud
        T_r_j = T_design_r.inverse() @ T_world_joint
        T_true_joint = built.T_world_true @ T_r_j
        target = T_world_joint
        if self.targets == "as_built":
            # the receiving stud localized at the joint just before the insertion: one
            # look at the crossing, the localization's stated noise there (from the
            # stud's centre, 0.1° of tilt over a 0.5 m lever would be 0.9 mm of height)
            T_look = measure_pose(T_true_joint, self.localization, self.joint_look_rng)
            T_look_r = T_look @ T_r_j.inverse()  # the receiving stud as that look puts it
            target = planar_correction(T_design_r, T_look_r) @ T_world_joint
            # and the joint's height as seen there (0.3 mm of noise: an interlocking
            # stud settles lower in its seats, or sags towards a crossing it does not
            # rest on, by more than that)
            dz = float(T_look.position[2] - T_world_joint.position[2])
            if self.place_physics:
                # the structure aims its studs (the place steps in physics): the joint's
                # play used to bring the stud's later crossings where they are needed
                C = self._structure_joint_aim(step, k, receiving, T_look_r)
                if C is not None:
                    target = C @ T_world_joint
            target = Pose((0.0, 0.0, dz)) @ target
        return target, target.inverse() @ T_true_joint, receiving

    def _structure_joint_aim(
        self, step: Any, k: int, receiving: str, T_look_r: Pose
    ) -> Pose | None:
        """The interlocking stud's correction in the structure re-targeted as a whole
        (:func:`~timbertwin.twin.retarget.retarget_structure`, the joint's play half
        used: within half its clearance of the receiving stud as looked at), the built
        studs looked at at their open crossings first."""
        from timbertwin.twin.retarget import retarget_structure
        from timbertwin.twin.sim.place_step import crossing_looks

        seen = crossing_looks(self.plan, self.standing, (self.localization, self.joint_look_rng))
        seen[str(step.joints[k])] = (receiving, T_look_r)
        r = retarget_structure(
            self.plan,
            {n: b.T_world_measured for n, b in self.standing.items()},
            seen_at=seen,
            interlock_margin_m=0.5 * self.joint.clearance_m,
        )
        return r.corrections.get(str(step.stud))

    def request(self, service: str, step: Any, attempt: int) -> Any:
        st = self._state
        if service == "insert_skill":
            assert st.T_world_joint is not None
            return InsertSkillRequest(
                skill=self.skill,
                T_world_joint=st.T_world_joint_aim or st.T_world_joint,
                adaptation=self.adaptation,
                thresholds=self.thresholds,
                payload=st.payload,
                handover=st.stud,
                probe=ProbeConfig(),
            )
        if service == "back_out":
            return BackOutRequest(result=None)
        if service == "release":
            return GripperRequest(closed=False)
        if service == "screw":
            T = step.T_world_joints[0] if step.T_world_joints else step.T_world_stud_target
            return ScrewRequest(T_world_screw=T)
        if service == "place":
            T_base_world = self._bases[step.robot].inverse()
            poses = (step.T_world_tcp_pick, step.T_world_tcp_approach, step.T_world_tcp_target)
            return KinematicCheckRequest(
                poses_base=tuple(T_base_world @ T for T in poses),
                labels=("pick", "approach", "target"),
            )
        return HandOverRequest(note=service)

    def ground_truth(self, step: Any) -> GroundTruth | None:
        st = self._state
        if st.robot is None:
            return None
        if self._placer.state is not None:
            seated, locked = self._placer.ground_truth(st.robot)
            return GroundTruth(seated=seated, locked=locked)
        self._trace_wrench(step)
        from timbertwin.twin.sim.joint_cell import joint_state

        seated, locked = joint_state(st.robot, st.built)
        return GroundTruth(seated=seated, locked=locked)

    def _trace_wrench(self, step: Any) -> None:
        """Keep the last insertion's measured force and torque magnitudes, about 200
        samples of each (the sequencer asks for the ground truth after each attempt)."""
        res = self.insert.last_result
        if res is None or res is self._traced or res.t.shape[0] == 0:
            return
        self._traced = res
        n = res.t.shape[0]
        k = np.arange(0, n, max(1, n // 200))
        w = res.wrench_ext[k]
        self.wrench_traces.setdefault(int(step.index), []).append(
            {
                "t": np.round(res.t[k], 3).tolist(),
                "force_n": np.round(np.linalg.norm(w[:, :3], axis=1), 2).tolist(),
                "torque_nm": np.round(np.linalg.norm(w[:, 3:], axis=1), 3).tolist(),
            }
        )

    def _close_robot(self) -> None:
        """Disconnect the current step's robot, keeping its arm contacts and sim time."""
        st = self._state
        if st.robot is None:
            return
        log = self.robot_contacts.setdefault(st.step, [])
        log.extend({"t": t, "arm": a, "other": o} for t, a, o in st.robot.arm_contact_log)
        t = float(st.robot.get_time())
        self.sim_time_s += t
        self.step_sim_s[st.step] = self.step_sim_s.get(st.step, 0.0) + t
        if st.robot.motion_log and st.T_world_base is not None:
            from timbertwin.twin.sim.sweep import sweep_of

            pieces = {x.name: x.pieces for x in st.robot.cell.studs}
            self.sweeps.setdefault(st.step, []).append(
                sweep_of(st.robot.motion_log, st.T_world_base, pieces)
            )
        st.robot.disconnect()
        self._state = _StepState()
        self._placer.state = None

    def end_step(self, step: Any) -> dict[str, Any] | None:
        self._close_robot()
        record: dict[str, Any] = {}
        if self.dispatch is not None:
            from timbertwin.design.schedule import step_duration, unsimulated_duration

            cfg = self.dispatch.config
            i = int(step.index)
            took = (
                self.step_sim_s[i]
                + unsimulated_duration(step, cfg, pick_simulated=self._picks_in_physics(step))
                if i in self.step_sim_s
                else step_duration(step, cfg)  # no physics: the motion model's time
            )
            s = self.dispatch.finish(step, took)
            self._running = set()
            record["timeline"] = {
                "start_s": round(s.start_s, 3),
                "duration_s": round(s.duration_s, 3),
                "measured": i in self.step_sim_s,
                "waited_for": s.waited_for,
            }
        contacts = self.robot_contacts.get(int(step.index), [])
        traces = self.wrench_traces.get(int(step.index))
        if traces:
            record["wrench"] = traces
        if contacts:
            record["robot_contacts"] = contacts[:20]
            record["robot_contact_count"] = len(contacts)
        pushes = [p for p in self.human_pushes if p["step"] == int(step.index)]
        if pushes:
            record["human_pushes"] = pushes
        guides = [g for g in self.human_guides if g["step"] == int(step.index)]
        if guides:
            record["human_guides"] = guides
        screws = self._screw_checks.get(int(step.index))
        if screws:
            record["screws"] = [c.to_dict() for c in screws]
        built = self.built.get(str(step.stud))
        if built is not None and built.step == int(step.index):
            record["as_built"] = built.to_dict()
        return record or None

    def two_robots(self) -> dict[str, Any] | None:
        """The build on the two robots' timeline (:attr:`dispatch`): each step's start and
        time (its physics' simulated seconds and the motion model's for what the physics
        does not run; the model's alone for a step without physics), the makespan against
        the same steps one after another, and, for every two steps of different robots
        that overlap on the timeline, the least clearance between what their robots
        swept (:func:`~timbertwin.twin.sim.sweep.clearance`; None where a step ran no
        physics). None without a dispatcher."""
        if self.dispatch is None:
            return None
        import numpy as np

        from timbertwin.twin.sim.sweep import Sweep, clearance

        def merged(i: int) -> Sweep | None:
            parts = self.sweeps.get(i)
            if not parts:
                return None
            return Sweep(
                np.concatenate([p.points_m for p in parts]),
                np.concatenate([p.radii_m for p in parts]),
            )

        sched = self.dispatch.schedule()
        out = sched.to_dict()
        pairs: list[dict[str, Any]] = []
        S = sorted(sched.steps, key=lambda x: x.start_s)
        for k, a in enumerate(S):
            for b in S[k + 1 :]:
                if a.robot == b.robot or not (a.start_s < b.end_s and b.start_s < a.end_s):
                    continue
                sa, sb = merged(a.index), merged(b.index)
                c = None if sa is None or sb is None else clearance(sa, sb)
                pairs.append(
                    {
                        "steps": [a.index, b.index],
                        "overlap_s": round(min(a.end_s, b.end_s) - max(a.start_s, b.start_s), 3),
                        "clearance_m": None if c is None else round(c, 4),
                    }
                )
        known = [float(p["clearance_m"]) for p in pairs if p["clearance_m"] is not None]
        out["concurrent_pairs"] = pairs
        out["min_clearance_m"] = min(known) if known else None
        out["timing"] = "measured"
        return out

    def restore_timeline(self, records: list[tuple[int, dict[str, Any]]]) -> None:
        """The steps an earlier run of this assembly completed (resume), on the two
        robots' timeline at the times they took then (``(index, record["timeline"])``
        each), so that the steps run now start after them. What their robots swept is
        not kept: their pairs have no clearance."""
        if self.dispatch is None:
            return
        steps = {int(s.index): s for s in self.plan.steps}
        for i, t in sorted(records, key=lambda r: float(r[1].get("start_s", 0.0))):
            step = steps.get(int(i))
            if step is None or step.robot is None:
                continue
            self.dispatch.restore(
                step, float(t["start_s"]), float(t["duration_s"]), str(t.get("waited_for", ""))
            )

    def restore_built(self, records: list[dict[str, Any]]) -> None:
        """Studs built by an earlier run of this assembly (resume): their
        :meth:`BuiltStud.to_dict` as stored with their steps."""
        for r in records:
            b = BuiltStud.from_dict(r)
            self.built[b.stud] = b

    def _place(self, ctx: ServiceContext, request: KinematicCheckRequest) -> ServiceResponse:
        """``place`` of a layered step: the IK check, then the stud as built: its design
        pose with one draw of the profile's placement error (no stud physics), measured
        by the localization."""
        step = self._current
        if ctx.robot is not None and self._placer.state is not None:
            return self._placer.place(ctx, step)
        resp = self._kinematic(ctx, request)
        if not resp.ok or step is None:
            return resp
        hit = self._place_arm_contact(step, request)
        if hit is not None:
            self.robot_contacts.setdefault(int(step.index), []).append(
                {"t": math.nan, "arm": hit.link, "other": hit.obstacle, "kinematic": True}
            )
            return ServiceResponse(
                ok=False,
                message=f"protective stop: at the {request.labels[hit.sample]} pose, {hit.why()}",
            )
        d = self.profile.draw(self.rng)
        e = d.placement_error  # in the stud's frame: along, across, about the vertical
        T_true = step.T_world_stud_target @ e
        T_meas = measure_pose(T_true, self.localization, self.localization_rng)
        built = BuiltStud(str(step.stud), int(step.index), "drawn", T_true, T_meas)
        self.built[built.stud] = built
        ctx.emit("as_built", f"{step_label(step.index, step.stud)} placed", built.to_dict())
        return resp

    def _place_arm_contact(
        self, step: Any, request: KinematicCheckRequest, *, all_clear: bool = False
    ) -> Any:
        """A place step's arm against the cell as it is (kinematic, no physics): the
        UR10e's link spheres (:mod:`timbertwin.robot.ur10e_links`) at the step's poses,
        on the first IK branch that keeps them out of the table tops and of every stud
        built so far where it really lies (:attr:`built`, full boxes); None if a branch
        does, else the contact of the branch nearest the ready pose (a
        :class:`~timbertwin.robot.link_clearance.LinkHit`: it is a protective stop).
        The held stud and the gripper are not part of the model. With
        :attr:`structure`, the other robots parked
        (:func:`~timbertwin.twin.sim.execution_cell.parked_robot_obstacles`) and the
        plan's support blocks are obstacles too. ``all_clear``: return instead the
        list of every IK branch (joints (6,) at the first pose) that keeps clear."""
        from timbertwin.robot.sim.cell import ToolSpec

        T_base_world = self._bases[step.robot].inverse()
        T_tcp_flange = ToolSpec().tcp_in_flange.inverse()
        flanges = [T @ T_tcp_flange for T in request.poses_base]
        obstacles = self._arm_world(step).transformed(T_base_world)
        return self._arm_branches(flanges, obstacles, all_clear=all_clear)

    def _arm_world(self, step: Any, with_stud: Pose | None = None) -> Any:
        """The obstacles (world) of the arm's kinematic check in ``step``: the table
        tops, every stud standing but the step's own (``with_stud``: the step's own too,
        lying there), and with :attr:`structure` the parked robots and support blocks."""
        from timbertwin.design.geometry import Box, BoxObstacles
        from timbertwin.design.obstacles import table_boxes

        studs = {st.name: st for st in self.plan.studs}

        def box(name: str, T: Pose) -> Box:
            s = studs[name]
            return Box(0.5 * np.array([s.length_m, s.width_m, s.height_m]), T, name=f"stud {name}")

        boxes = [
            box(b.stud, b.T_world_true)
            for b in self.standing.values()
            if b.stud != str(step.stud) and b.stud in studs
        ]
        if with_stud is not None:
            boxes.append(box(str(step.stud), with_stud))
        world = table_boxes(self.plan.cell)
        if boxes:
            world = world.concat(BoxObstacles.from_boxes(boxes, "stud"))
        if self.structure:
            from timbertwin.twin.sim.execution_cell import parked_robot_obstacles

            parked = parked_robot_obstacles(self.plan, str(step.robot))
            if parked is not None:
                world = world.concat(parked)
            blocks = self._support_blocks()
            if blocks:
                world = world.concat(BoxObstacles.from_boxes(list(blocks.values()), "support"))
        return world

    def _arm_branches(self, flanges: list[Pose], obstacles: Any, *, all_clear: bool) -> Any:
        """The first IK branch that holds every flange pose (base frame) in turn with the
        link spheres out of ``obstacles`` (base frame): None if one does, else the
        contact of the branch nearest the ready pose (None too if no branch reaches;
        see :meth:`_place_arm_contact`). ``all_clear``: every branch that keeps clear."""
        from timbertwin.robot.link_clearance import first_link_hit
        from timbertwin.robot.ur10e import (
            READY_JOINTS_RAD,
            inverse_kinematics,
            inverse_kinematics_all,
        )
        from timbertwin.robot.ur10e_links import ur10e_link_spheres

        if self._link_spheres is None:
            self._link_spheres = ur10e_link_spheres()
        first = None
        clear: list[Any] = []
        for q0 in inverse_kinematics_all(flanges[0], READY_JOINTS_RAD):
            qs = [q0]
            try:
                for T in flanges[1:]:
                    qs.append(inverse_kinematics(T, qs[-1]))
            except UnreachableError:
                continue
            hit = first_link_hit(self._link_spheres, np.array(qs), obstacles, 0.0)
            if hit is None:
                if not all_clear:
                    return None
                clear.append(q0)
            first = first or hit
        return clear if all_clear else first

    # --- the screws -----------------------------------------------------------------
    def screwdriver_reach(self, step: Any, T_world_screw: Pose, T_world_stud: Pose) -> str:
        """Empty if the step's robot can put its screwdriver on the screw
        (:func:`~timbertwin.twin.sim.screwing.screwdriver_flange_poses`, one of its turns
        about the screw's axis) on an IK branch whose link spheres keep out of the cell
        as built, the stud at ``T_world_stud`` included; else why not."""
        from timbertwin.twin.sim.screwing import screwdriver_flange_poses

        T_base_world = self._bases[step.robot].inverse()
        obstacles = self._arm_world(step, with_stud=T_world_stud).transformed(T_base_world)
        hit = None
        for T_flange in screwdriver_flange_poses(T_world_screw):
            flanges = [T_base_world @ T_flange]
            if self._arm_branches(flanges, obstacles, all_clear=True):
                return ""
            hit = hit or self._arm_branches(flanges, obstacles, all_clear=False)
        # no turn of the screwdriver is clear: the contact of the first that reaches
        return hit.why() if hit is not None else "out of the arm's reach"

    def check_screws(self, step: Any, T_world_stud: Pose) -> list[Any]:
        """Each of the step's screws (:attr:`step.screws`) against the structure as it
        lies with the step's stud at ``T_world_stud`` (true): both layers under it
        (:func:`~timbertwin.twin.sim.screwing.layers_under`) and, where they are, the
        screwdriver's reach (:meth:`screwdriver_reach`)."""
        from dataclasses import replace as _replace

        from timbertwin.twin.sim.screwing import layers_under, screw_site

        blocks = self._support_blocks()
        true = {n: b.T_world_true for n, b in self.standing.items()}
        out = []
        for screw in getattr(step, "screws", ()):
            site = screw_site(self.plan, str(step.stud), str(screw), blocks)
            c = layers_under(
                self.plan, str(step.stud), str(screw), T_world_stud, true, blocks, site=site
            )
            other, p = site
            unseen = [n for n in (str(step.stud), other) if not self._physics_reaches(n, p)]
            if unseen:
                c = _replace(c, unjudged=unseen)
            if c.layers_ok and step.robot is not None:
                c = _replace(c, reach=self.screwdriver_reach(step, c.T_world_screw, T_world_stud))
                if c.reach:
                    c = _replace(c, by_hand=self.human_screws, no_robot=self._no_robot_reaches(c))
            out.append(c)
        return out

    def _no_robot_reaches(self, check: Any) -> bool:
        """No robot of the cell has an IK solution that puts its screwdriver on the
        screw (:func:`~timbertwin.twin.sim.screwing.any_robot_reaches`)."""
        from timbertwin.twin.sim.screwing import any_robot_reaches

        return not any_robot_reaches(check.T_world_screw, self._bases.values())

    def _physics_reaches(self, stud: str, p: np.ndarray) -> bool:
        """Whether the stud's pose as built is the physics' at its design point ``p``
        (3,): False where an interlocking step inserted the taught stud in its place
        (the default, not :attr:`plan_studs`) and ``p`` lies beyond that stud's reach
        from the crossing. There the plan's stud is the taught one's pose carried along,
        not where anything holds it."""
        step = self._step_of.get(stud)
        if step is None or step.mode != "insert_skill" or self.plan_studs:
            return True
        joints = {j.name: j for j in self.plan.joints}
        j = joints.get(str(step.primary_joint))
        s = {x.name: x for x in self.plan.studs}.get(stud)
        if j is None or s is None:
            return True
        axis = np.asarray(s.T_world_stud.rotation_matrix[:, 0])
        along = abs(float((np.asarray(p) - np.asarray(j.T_world_joint.position)) @ axis))
        reach = 0.5 * self.joint.inserted_length_m - abs(self.joint.inserted_offset_m)
        return bool(along <= reach)

    def screws_response(self, ctx: ServiceContext, step: Any, checks: list[Any]) -> ServiceResponse:
        """The ``screw`` service's answer from the checks of :meth:`check_screws` (each
        emitted as a ``screw`` event)."""
        self._screw_checks[int(step.index)] = list(checks)
        for c in checks:
            ctx.emit("screw", f"{step_label(step.index, step.stud)} {c.screw}", c.to_dict())
            if c.ok and c.by_hand:
                record = {"step": int(step.index), "screw": c.screw, "why": c.reach}
                if record not in self.human_screwing:
                    self.human_screwing.append(record)
                    ctx.emit("human", f"screw {c.screw} driven by hand", record)
        bad = [c.why() for c in checks if not c.ok and not c.left_for_hand]
        if bad:
            return ServiceResponse(ok=False, message="not screwed: " + "; ".join(bad))
        left = [c.screw for c in checks if c.left_for_hand]
        driven = sum(c.ok for c in checks)
        msg = f"{driven} screw(s) driven into the structure as it lies"
        if left:
            msg += f"; left for the human (no robot's screwdriver reaches): {', '.join(left)}"
        return ServiceResponse(ok=True, message=msg)

    # --- simulated recovery and help ------------------------------------------------
    def _back_out(self, ctx: ServiceContext, request: BackOutRequest) -> ServiceResponse:
        """The skill's back-out, or a physics place step's lift back to its start."""
        if ctx.robot is not None and self._placer.state is not None:
            return self._placer.lift(ctx, self._current)
        resp: ServiceResponse = self._skill_back_out(ctx, request)
        return resp

    def _regrasp(self, ctx: ServiceContext, request: Any) -> ServiceResponse:
        """Put the stud in the feed and take it again: a new grasp offset is drawn.

        With :attr:`structure` the robot does it in physics
        (:func:`~timbertwin.twin.sim.regrasp.regrasp_at_feed`: to its stock feed and
        back through the cell as built); without, the stud is set in the gripper again
        at the new offset where the TCP is."""
        from timbertwin.twin.sim.joint_cell import INSERTED_STUD, weight_support_wrench

        robot: Any = ctx.robot
        if robot is None:
            return ServiceResponse(ok=True)
        if self._placer.state is not None:  # a physics place step keeps its grasp
            return ServiceResponse(ok=True, message="kept: the next place looks at it again")
        d = self.profile.draw(self.rng)
        step = self._current
        feed = self._feed_of(step)
        if self.structure and feed is not None and self._placer.state is None:
            from timbertwin.twin.sim.regrasp import regrasp_at_feed

            T_stud_feed = self._taught_stud_in_feed(step)
            st = self._state
            back = None
            if st.built is not None and st.T_world_joint is not None:
                # the retry's start
                back = tcp_start_for_joint(st.built, st.T_world_joint_aim or st.T_world_joint)
            why = regrasp_at_feed(
                robot,
                INSERTED_STUD,
                T_stud_feed @ self.joint.T_inserted_tcp,
                T_stud_feed @ d.grasp_offset,
                back,
                self._carry_planner(step) if self.feed_pick else None,
            )
            ctx.emit("regrasp", "at the stock feed", {"error": why})
            return ServiceResponse(ok=not why, message=f"re-grasp: {why}" if why else "")
        robot.apply_stud_wrench(INSERTED_STUD, weight_support_wrench(robot, INSERTED_STUD))
        robot.set_gripper(False)
        # the grasp from where the TCP is now: relieved of the stud, the arm springs back,
        # and the drawn offset is what is applied
        T_tcp = robot.get_tcp_pose()
        T_stud = T_tcp @ self.joint.T_inserted_tcp.inverse() @ d.grasp_offset
        robot.set_stud_pose(INSERTED_STUD, T_stud)
        robot.apply_stud_wrench(INSERTED_STUD, weight_support_wrench(robot, INSERTED_STUD))
        robot.set_gripper(True)
        robot.apply_stud_wrench(INSERTED_STUD, np.zeros(6))
        robot.zero_ft_sensor()
        ok = robot.grasped_stud() == INSERTED_STUD
        return ServiceResponse(ok=ok, message="" if ok else "re-grasp failed")

    def _screw(self, ctx: ServiceContext, request: ScrewRequest) -> ServiceResponse:
        """The step's screws into the structure as it lies (:mod:`.screwing`): a physics
        place step's, and the plan's own interlocking stud's, were checked and driven (a
        fixing weld) before the gripper opened and are reported here; an interlocking
        step's (the taught stud) and a kinematic place step's are checked on the stud as
        built. Without a robot: the simulated screwdriver."""
        step = self._current
        if ctx.robot is not None and self._placer.state is not None:
            return self._placer.screw(ctx, step)
        if ctx.robot is not None and self.plan_studs:
            checks = self._screw_checks.get(int(step.index))
            if checks is not None:
                return self.screws_response(ctx, step, checks)
            ok = bool(self.released.get(self._state.step, {}).get("screwed"))
            return ServiceResponse(
                ok=ok,
                message="screwed where it lay before the gripper opened" if ok else "not screwed",
            )
        built = self.built.get(str(step.stud)) if step is not None else None
        screws = tuple(getattr(step, "screws", ()))
        if step is not None and step.robot is not None and built is not None and screws:
            return self.screws_response(ctx, step, self.check_screws(step, built.T_world_true))
        if self._screwdriver is None:
            return ServiceResponse(ok=False, message="no screwdriver service")
        resp: ServiceResponse = self._screwdriver(ctx, request)
        return resp

    def _release(self, ctx: ServiceContext, request: GripperRequest) -> ServiceResponse:
        robot: Any = ctx.robot
        if robot is None:
            return ServiceResponse(ok=True, message="kinematic step")
        if self._placer.state is not None:
            return self._placer.release(ctx, self._current)
        from timbertwin.twin.sim.joint_cell import release_and_read_ground_truth

        # the twin cannot see this (a real cell would not know): the physics' word on
        # whether the released stud stayed in place, kept beside the verdict
        try:
            # the plan's own long stud hangs on its one joint: it is screwed there while
            # held (its screws, or one at the joint where the plan has none), as a place
            # step's stud is; the taught symmetric stud is let go and pulled
            screwed = self.plan_studs
            step = self._current
            if self.plan_studs and step is not None and tuple(getattr(step, "screws", ())):
                # the plan's screws, where the stud lies held: driven if both layers are
                # under one and the screwdriver reaches it
                st = self._state
                assert st.T_world_base is not None and st.T_Igen_Iplan is not None
                from timbertwin.twin.sim.joint_cell import INSERTED_STUD

                T_held = st.T_world_base @ robot.stud_pose(INSERTED_STUD) @ st.T_Igen_Iplan
                checks = self.check_screws(step, T_held)
                self._screw_checks[int(step.index)] = checks
                screwed = any(c.ok for c in checks)
            truth = release_and_read_ground_truth(
                robot, self._state.built, settle_s=0.3, screwed=screwed
            )
        except TimbertwinError as e:
            return ServiceResponse(ok=False, message=str(e))
        self.released[self._state.step] = truth
        ctx.emit("ground_truth", "after release", truth)
        return self._localize_released(ctx, truth)

    def _localize_released(self, ctx: ServiceContext, truth: dict[str, Any]) -> ServiceResponse:
        """The vision localization of the released pair: the twin's check of the seat
        (:func:`~timbertwin.twin.localization.check_localized`) and the stud as built."""
        from timbertwin.twin.sim.joint_cell import INSERTED_STUD, localize_released_pair

        st, step = self._state, self._current
        if step is None or st.T_world_base is None or st.T_Igen_Iplan is None:
            return ServiceResponse(ok=True)
        T_i = Pose.from_dict(truth["poses_at_rest"][INSERTED_STUD])
        # the joint as this cell has it (the receiving stud's length and the crossing's
        # place along it are the plan's), at the design's clearance (the twin does not
        # know this pair's): the deviation then is the stud's, not the crossing's offset
        design = (
            self.joint
            if st.built is None
            else replace(st.built, clearance_m=self.joint.clearance_m)
        )
        m_i, check = localize_released_pair(truth, design, self.localization, self.localization_rng)
        built = BuiltStud(
            str(step.stud),
            int(step.index),
            "physics",
            st.T_world_base @ T_i @ st.T_Igen_Iplan,
            st.T_world_base @ m_i @ st.T_Igen_Iplan,
            check.to_dict(),
            {k: bool(truth[k]) for k in ("seated", "locked", "placed")},
        )
        self.built[built.stud] = built
        data = {**built.to_dict(), "ground_truth": truth}
        ctx.emit("as_built", f"{step_label(step.index, step.stud)} released", data)
        if not check.ok:
            return ServiceResponse(ok=False, message="localized: " + "; ".join(check.reasons))
        return ServiceResponse(ok=True)

    @property
    def placing_in_physics(self) -> bool:
        """A physics place step is in progress."""
        return self._placer.state is not None

    def assist_by_hand(self, ctx: ServiceContext) -> bool:
        """What the simulated human's hand does in collaboration mode: a physics place
        step's stud guided into its slots (:meth:`PlaceStepPhysics.guide
        <timbertwin.twin.sim.place_step.PlaceStepPhysics.guide>`), or an interlocking
        step's receiving stud realigned (:meth:`realign_receiving`)."""
        if self.placing_in_physics:
            return self._placer.guide(ctx, self._current)
        return self.realign_receiving(ctx)

    def realign_receiving(self, ctx: ServiceContext) -> bool:
        """The simulated human pushes the receiving stud towards where the step aims,
        with bounded force (:func:`~timbertwin.twin.sim.human_push.push_fixed_stud`): it
        may stop short where the stud in the gripper pushes back. The stud stays where
        the hand left it, in this cell and in the twin's account of the structure
        (:attr:`built`, measured again by the localization); the push is kept in
        :attr:`human_pushes`. Confirms (True) in every case: the human did what a hand
        can, the next attempt tells."""
        st = self._state
        if st.robot is None or st.T_world_joint is None:
            return True
        from timbertwin.twin.sim.human_push import push_fixed_stud
        from timbertwin.twin.sim.joint_cell import RECEIVING_STUD

        push = push_fixed_stud(
            st.robot, RECEIVING_STUD, st.T_world_joint @ st.built.T_joint_receiving
        )
        record = {"step": st.step, **push.to_dict()}
        self.human_pushes.append(record)
        ctx.emit("human", "the receiving stud pushed by hand", record)
        built = self.built.get(st.receiving)
        if built is not None and st.T_world_base is not None and st.T_joint_rplan is not None:
            T_cell_joint = st.robot.stud_pose(RECEIVING_STUD) @ st.built.T_joint_receiving.inverse()
            T_true = st.T_world_base @ T_cell_joint @ st.T_joint_rplan
            T_meas = measure_pose(T_true, self.localization, self.localization_rng)
            self.built[st.receiving] = replace(built, T_world_true=T_true, T_world_measured=T_meas)
        return True
