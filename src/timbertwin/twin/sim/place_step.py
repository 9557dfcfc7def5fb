"""A place step of a plan in physics, for :class:`~timbertwin.twin.sim.assembly.SimAssemblyCell`.

The cell and the motion are :mod:`timbertwin.twin.sim.place_cell`'s. What the twin does
in it, service by service:

* ``begin_step``: the cell as built, the stud handed over at the path's start (the
  approach above its seat), the arm on an IK branch that touches nothing and holds the
  start (as for an interlocking step);
* ``place``: with as-built targets, the twin aims the stud where the structure as
  localized, re-targeted all at once, wants it (:func:`structure_aim`: its crossings
  with the studs built centred in the slots as far as the rest allows, and the
  crossings still to come kept within half the play) and looks at the stud in the
  gripper first, at its centre and at each of its joints (:func:`held_stud_look`), so
  that the grasp offset is corrected; with nominal targets it aims at the design with
  the nominal grasp. The stud is turned over its seat and lowered straight into it
  (:func:`~.place_cell.lower_into`), then
  localized while held: not seated (:func:`~.place_cell.is_seated`) fails the call,
  and the sequencer's retry lifts it back to its start (:meth:`PlaceStepPhysics.lift`)
  for another ``place`` with fresh looks;
* ``release``: the stud is screwed where it lies before the gripper opens (a fixing
  weld at its pose: a stud screwed to one support, or resting on crossings to one side
  of its centre, would tip once let go; the plan's ``screw`` comes after ``release``,
  the screwdriver is on the same tool), if one of its screws can be driven there
  (:meth:`~timbertwin.twin.sim.assembly.SimAssemblyCell.check_screws`: both layers under
  it, the screwdriver reaching it); else it is let go unscrewed. The gripper opens, the
  tool withdraws; the physics' pose is the stud as built and the ground truth
  (``seated``, ``placed``), the localization measures it;
* ``screw``: reports the screws as checked (it fails where one could not be driven and a
  robot might have: the layers apart, or the step's robot blocked).

The held stud or the arm touching anything but the stud's partners and supports is a
protective stop, counted like the interlocking steps' robot contacts.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from timbertwin.design.plan import step_label
from timbertwin.spatial import Pose, quat_wxyz_from_axis_angle
from timbertwin.twin.localization import measure_pose
from timbertwin.twin.services import ServiceContext, ServiceResponse

__all__ = [
    "PlaceState",
    "PlaceStepPhysics",
    "crossing_looks",
    "hand_aim",
    "held_stud_look",
    "structure_aim",
]


def crossing_looks(
    plan: Any, built: Mapping[str, Any], look: tuple[Any, np.random.Generator]
) -> dict[str, tuple[str, Pose]]:
    """One look at each built stud at each of its joints with a stud not yet built (the
    localization's stated noise there): by joint name, the built stud and its pose as
    that look puts it (``seen_at`` of
    :func:`~timbertwin.twin.retarget.retarget_structure`)."""
    studs = {s.name: s for s in plan.studs}
    seen: dict[str, tuple[str, Pose]] = {}
    for j in plan.joints:
        if j.kind not in ("layered", "interlocking"):
            continue
        if (j.receiving in built) == (j.inserted in built):
            continue
        name = str(j.receiving if j.receiving in built else j.inserted)
        if name not in studs:
            continue
        T_r_j = studs[name].T_world_stud.inverse() @ j.T_world_joint
        T_look = measure_pose(built[name].T_world_true @ T_r_j, look[0], look[1])
        seen[str(j.name)] = (name, T_look @ T_r_j.inverse())
    return seen


def structure_aim(
    step: Any,
    plan: Any,
    built: Mapping[str, Any],
    look: tuple[Any, np.random.Generator] | None = None,
) -> tuple[Pose, float, float]:
    """Where the twin aims a layered stud with as-built targets: its correction in
    :func:`~timbertwin.twin.retarget.retarget_structure` of everything not yet built
    against the studs built so far as *localized* (``T_world_measured``). With ``look``
    (a :class:`~timbertwin.twin.localization.LocalizationConfig` and its generator),
    each built stud is first looked at at each of its joints with a stud not yet built
    (:func:`crossing_looks`), just before the step (the stated noise there, as for an interlocking
    step's receiving stud): a crossing 0.5 m from the stud's centre would otherwise carry
    the localization's angle noise over that lever (0.1° is 0.9 mm, half the slot's
    play). Returns the correction, the stud's largest slot offset at crossings with
    built studs as aimed [m], and the re-targeted structure's largest excess over the
    margin [m]."""
    from timbertwin.twin.retarget import retarget_structure

    seen = crossing_looks(plan, built, look) if look is not None else {}
    measured = {n: b.T_world_measured for n, b in built.items()}
    r = retarget_structure(plan, measured, seen_at=seen, now=str(step.stud))
    name = str(step.stud)
    return r.corrections.get(name, Pose()), r.worst.get(name, 0.0), r.excess_m


def hand_aim(step: Any, plan: Any, true: Mapping[str, Pose]) -> Pose:
    """Where a human fitting the stud of ``step`` by hand puts it (a planar correction
    of its design pose, world): centred in the slots of the studs built under and over
    it, as they truly lie (``true``, by name), as far as they agree; what is not built
    yet plays no part (a fitter fits what is in front of them). The re-targeting of
    :func:`~timbertwin.twin.retarget.retarget_structure` on the stud and its built
    partners alone."""
    from types import SimpleNamespace

    from timbertwin.twin.retarget import retarget_structure

    name = str(step.stud)
    joints = [
        j
        for j in plan.joints
        if name in (j.inserted, j.receiving)
        and (j.receiving if j.inserted == name else j.inserted) in true
    ]
    keep = {name} | {str(j.receiving) for j in joints} | {str(j.inserted) for j in joints}
    sub = SimpleNamespace(studs=[s for s in plan.studs if s.name in keep], joints=joints)
    r = retarget_structure(sub, {n: true[n] for n in keep if n in true}, now=name)
    return r.corrections.get(name, Pose())


def held_stud_look(
    T_stud: Pose,
    T_joints: list[Pose],
    T_stud_design: Pose,
    look: tuple[Any, np.random.Generator],
) -> Pose:
    """The held stud as the twin sees it before it is lowered (``T_stud``, true, in the
    frame of ``T_joints``, the stud's design joints, and ``T_stud_design``: the robot's
    base frame, z up as the designer places every base, the plane x, y): one look at
    the stud, then one at the stud at each joint, combined: the planar pose (x, y, the
    turn about the vertical) that best agrees with the centre look's position and turn
    and the joints' positions, each weighted by its stated noise (weighted least squares,
    small turns). So the crossings are seen within about a look's position noise, not its
    angle noise over the 0.2-0.5 m from the stud's centre; joints close together on one
    end add little to the turn, and the centre look keeps it."""
    cfg, rng = look
    M = measure_pose(T_stud, cfg, rng)
    sp, sa = float(cfg.noise_position_m), float(cfg.noise_angle_rad)
    if not T_joints or sp <= 0.0:
        return M
    local = [T_stud_design.inverse().transform_points(T.position) for T in T_joints]
    c = np.asarray(M.position[:2], float)
    rows, rhs = [np.array([1.0, 0.0, 0.0]) / sp, np.array([0.0, 1.0, 0.0]) / sp], [0.0, 0.0]
    if sa > 0.0:
        rows.append(np.array([0.0, 0.0, 1.0]) / sa)
        rhs.append(0.0)
    for p in local:
        pred = np.asarray(M.transform_points(p), float)[:2]
        seen = np.asarray(measure_pose(T_stud @ Pose(p), cfg, rng).position, float)[:2]
        v = pred - c
        rows += [np.array([1.0, 0.0, -v[1]]) / sp, np.array([0.0, 1.0, v[0]]) / sp]
        rhs += [float(seen[0] - pred[0]) / sp, float(seen[1] - pred[1]) / sp]
    u = np.linalg.lstsq(np.array(rows), np.array(rhs), rcond=None)[0]
    R = Pose((0.0, 0.0, 0.0), quat_wxyz_from_axis_angle((0.0, 0.0, 1.0), float(u[2])))
    fit = Pose((c[0] + u[0], c[1] + u[1], 0.0)) @ R @ Pose((-c[0], -c[1], 0.0))
    return fit @ M


@dataclass
class PlaceState:
    """A physics place step in progress (the robot's base frame unless named world)."""

    step: int
    T_world_base: Pose
    T_stud_design: Pose  # the stud's design pose
    T_stud_aim: Pose  # where the twin aims it
    T_stud_tcp: Pose  # the plan's grasp
    aim_miss_m: float = 0.0  # the aim's largest slot offset at a built partner
    excess_m: float = 0.0  # the re-targeted structure's largest excess over the margin
    lowered: dict[str, Any] | None = None
    screwed: bool = False
    #: the step's screws as checked before the gripper opened (:mod:`.screwing`)
    screw_checks: list[Any] = field(default_factory=list)
    T_tcp_start: Pose | None = None  # the path's start, where a retry lifts the stud to
    tries: int = 0  # the place service's calls in this step
    guided: dict[str, Any] | None = None  # the human's hand guide (collaboration mode)


class PlaceStepPhysics:
    """The place steps of a :class:`~timbertwin.twin.sim.assembly.SimAssemblyCell`."""

    def __init__(self, cell: Any) -> None:
        self.cell = cell
        self.state: PlaceState | None = None
        self._geoms: dict[str, Any] | None = None

    def geometries(self) -> dict[str, Any]:
        """The plan's notched studs, made once."""
        if self._geoms is None:
            from timbertwin.design.table_check import plan_stud_geometries

            self._geoms = plan_stud_geometries(self.cell.plan)
        return self._geoms

    def pieces(self) -> dict[str, tuple[Any, ...]]:
        return {k: tuple(g.collision_pieces) for k, g in self.geometries().items()}

    # --- begin ----------------------------------------------------------------------
    def begin(self, step: Any) -> Any:
        """Open the step's cell with the stud in the gripper; the connected robot."""
        from timbertwin.robot.sim import SimSceneSpec
        from timbertwin.robot.ur10e import READY_JOINTS_RAD, inverse_kinematics_all
        from timbertwin.twin.sim.execution_cell import (
            built_scene_name,
            built_stud_scene_studs,
            step_fixtures,
            support_scene_name,
            support_scene_studs,
        )
        from timbertwin.twin.sim.joint_cell import INSERTED_STUD, open_joint_cell
        from timbertwin.twin.sim.place_cell import notched_scene_stud, plan_grasp_offset

        c = self.cell
        d = c.profile.draw(c.rng)
        T_world_base = c._bases[step.robot]
        T_base_world = T_world_base.inverse()
        aim, worst, excess = (
            structure_aim(step, c.plan, c.standing, (c.localization, c.joint_look_rng))
            if c.targets == "as_built"
            else (Pose(), 0.0, 0.0)
        )
        T_stud_design = T_base_world @ step.T_world_stud_target
        T_stud_aim = T_base_world @ aim @ step.T_world_stud_target
        path = list(step.T_world_tcp_path) or [step.T_world_tcp_approach]
        start_tcp = T_base_world @ aim @ path[0]
        T_stud_start = start_tcp @ step.T_stud_tcp.inverse() @ plan_grasp_offset(d.grasp_offset)
        pieces = self.pieces()
        placed = notched_scene_stud(
            INSERTED_STUD,
            pieces[str(step.stud)],
            T_stud_start,
            fixed=False,
            friction=d.friction,
            rgba=(0.62, 0.74, 0.86, 1.0),
        )
        others = built_stud_scene_studs(c.plan, c.standing, (str(step.stud),), T_base_world, pieces)
        blocks = support_scene_studs(c._support_blocks(), T_base_world)
        scene = SimSceneSpec(
            table=None,
            fixtures=step_fixtures(c.plan, step.robot, T_base_world),
            studs=(placed, *blocks, *others),
        )
        studs = {s.name: s for s in c.plan.studs}
        may_touch = tuple(
            [built_scene_name(str(n)) for n in step.receiving if str(n) in c.standing]
            + [support_scene_name(n) for n in getattr(studs[str(step.stud)], "supports", ())]
        )
        from timbertwin.twin.sim.assembly import ARM_CONTACT_HZ, sensor_of

        sensor = sensor_of(d)
        from timbertwin.twin.sim.joint_cell import (
            START_HOLD_TOLERANCE_M,
            START_HOLD_TOLERANCE_RAD,
        )

        flange = start_tcp @ scene.tool.tcp_in_flange.inverse()
        branches = list(inverse_kinematics_all(flange, READY_JOINTS_RAD))
        # the branches the link model finds clear along the way down first (a branch
        # clear at the start may fold onto the table lower down)
        from timbertwin.twin.sim.assembly import KinematicCheckRequest

        goal_tcp = T_stud_aim @ step.T_stud_tcp
        req = KinematicCheckRequest(poses_base=(start_tcp, goal_tcp), labels=("start", "goal"))
        clear = c._place_arm_contact(step, req, all_clear=True)
        key = [any(np.allclose(q, k) for k in clear) for q in branches]
        branches = [q for q, k in zip(branches, key, strict=True) if k] + [
            q for q, k in zip(branches, key, strict=True) if not k
        ]
        if not branches:
            from timbertwin.errors import UnreachableError

            raise UnreachableError(
                f"{step_label(step.index, step.stud)}: the path's start has no IK solution"
            )
        robot = None
        for q in branches:
            robot = open_joint_cell(
                replace(scene, initial_joints=np.asarray(q)),
                rng=c.rng,
                sensor=sensor,
                arm_contact_hz=ARM_CONTACT_HZ,
                stop_on_arm_contact=True,
                held_stud_may_touch=may_touch,
                record_motion=c.dispatch is not None,
            )
            dp, da = robot.get_tcp_pose().distance(start_tcp)
            clear = not robot.arm_contacts(grasp_stud=INSERTED_STUD)
            if clear and dp <= START_HOLD_TOLERANCE_M and da <= START_HOLD_TOLERANCE_RAD:
                break
            if q is not branches[-1]:
                robot.disconnect()
        assert robot is not None
        robot.arm_contact_log.clear()  # the branch's choice is not a contact
        self.state = PlaceState(
            int(step.index),
            T_world_base,
            T_stud_design,
            T_stud_aim,
            step.T_stud_tcp,
            worst,
            excess,
            T_tcp_start=start_tcp,
        )
        return robot

    # --- services -------------------------------------------------------------------
    def place(self, ctx: ServiceContext, step: Any) -> ServiceResponse:
        """Aim, lower, look: see the module docstring."""
        from timbertwin.twin.sim.joint_cell import INSERTED_STUD
        from timbertwin.twin.sim.place_cell import lower_into

        c, st = self.cell, self.state
        robot: Any = ctx.robot
        assert st is not None and robot is not None
        if st.guided is not None:  # the human has laid it by hand: the twin only looks
            return self._look_seated(robot, st, "guided by hand")
        if st.tries > 0 and c.targets == "as_built":
            # a retry: the structure looked at again (its crossings, fresh looks)
            aim, st.aim_miss_m, st.excess_m = structure_aim(
                step, c.plan, c.standing, (c.localization, c.joint_look_rng)
            )
            st.T_stud_aim = st.T_world_base.inverse() @ aim @ step.T_world_stud_target
        st.tries += 1
        if c.targets == "as_built":  # look at the stud in the gripper: the grasp as it is
            # at every joint of the stud, those it receives too: spread along it
            mine = [j for j in c.plan.joints if str(step.stud) in (j.inserted, j.receiving)]
            M = held_stud_look(
                robot.stud_pose(INSERTED_STUD),
                [st.T_world_base.inverse() @ j.T_world_joint for j in mine],
                st.T_stud_design,
                (c.localization, c.localization_rng),
            )
            T_stud_tcp = M.inverse() @ robot.get_tcp_pose()
        else:
            T_stud_tcp = st.T_stud_tcp
        st.lowered = lower_into(robot, st.T_stud_aim @ T_stud_tcp)
        st.lowered["aim_miss_mm"] = st.aim_miss_m * 1e3
        st.lowered["retarget_excess_mm"] = st.excess_m * 1e3
        ctx.emit("place", f"{step_label(step.index, step.stud)} lowered", st.lowered)
        if robot.get_safety_status().protective_stop:
            return ServiceResponse(
                ok=False, message=f"protective stop: {robot.get_safety_status().reason}"
            )
        return self._look_seated(robot, st, "placed in physics")

    def _look_seated(self, robot: Any, st: PlaceState, done: str) -> ServiceResponse:
        """The held stud localized: seated at its design height and tilt, or why not."""
        from timbertwin.twin.sim.joint_cell import INSERTED_STUD
        from timbertwin.twin.sim.place_cell import seat_deviation

        c = self.cell
        seen = measure_pose(robot.stud_pose(INSERTED_STUD), c.localization, c.localization_rng)
        dz, tilt = seat_deviation(seen, st.T_stud_design)
        from timbertwin.twin.sim.place_cell import SEAT_HEIGHT_TOL_M, SEAT_TILT_TOL_RAD

        if abs(dz) > SEAT_HEIGHT_TOL_M or tilt > SEAT_TILT_TOL_RAD:
            why = ""
            if st.aim_miss_m > 0.0:
                why = (
                    f"; aimed with a slot offset of {st.aim_miss_m * 1e3:.1f} mm at its "
                    "farthest partner as localized"
                )
            return ServiceResponse(
                ok=False,
                message=(
                    f"localized: the stud rests {dz * 1e3:+.1f} mm from its seat's height, "
                    f"tilted {math.degrees(tilt):.2f}° (at most "
                    f"{SEAT_HEIGHT_TOL_M * 1e3:.0f} mm, {math.degrees(SEAT_TILT_TOL_RAD):.0f}°)"
                    f"{why}"
                ),
            )
        return ServiceResponse(ok=True, message=done)

    def guide(self, ctx: ServiceContext, step: Any) -> bool:
        """Collaboration mode: the human guides the held stud into its slots by hand
        (:func:`~timbertwin.twin.sim.human_push.guide_held_stud`), aiming where its
        slots in the built studs truly are (:func:`hand_aim`: the human sees the slots,
        not the twin's localization of them). True when the human sees it seated (and
        confirms); the next ``place`` then only looks at it."""
        from timbertwin.twin.sim.human_push import guide_held_stud
        from timbertwin.twin.sim.joint_cell import INSERTED_STUD
        from timbertwin.twin.sim.place_cell import is_seated

        c, st = self.cell, self.state
        robot: Any = ctx.robot
        if st is None or robot is None:
            return False
        C = hand_aim(step, c.plan, {n: b.T_world_true for n, b in c.standing.items()})
        T_goal = st.T_world_base.inverse() @ C @ step.T_world_stud_target
        g = guide_held_stud(
            robot,
            INSERTED_STUD,
            T_goal,
            lambda T: is_seated(T, st.T_stud_design),
            c.human_rng,
        )
        record = {"step": int(step.index), **g.to_dict()}
        c.human_guides.append(record)
        ctx.emit(
            "human",
            f"{step_label(step.index, step.stud)} guided by hand"
            + ("" if g.seated else ": it would not drop into its slots"),
            record,
        )
        if g.seated:
            st.guided = record
        return g.seated

    def lift(self, ctx: ServiceContext, step: Any) -> ServiceResponse:
        """The place step's back-out: the held stud lifted straight back to the path's
        start (with the same guarded stop), for the next ``place`` to look and lower
        again."""
        from timbertwin.twin.sim.place_cell import lift_out

        st = self.state
        robot: Any = ctx.robot
        assert st is not None and robot is not None and st.T_tcp_start is not None
        if robot.get_safety_status().protective_stop:
            return ServiceResponse(ok=False, message="protective stop: cannot lift")
        out = lift_out(robot, st.T_tcp_start)
        ctx.emit("back_out", f"{step_label(step.index, step.stud)} lifted to its start", out)
        ok = not out["stopped_by"]
        return ServiceResponse(ok=ok, message="" if ok else f"lift: {out['stopped_by']}")

    def release(self, ctx: ServiceContext, step: Any) -> ServiceResponse:
        """Screw, open, withdraw; the stud as built (see the module docstring)."""
        from timbertwin.twin.sim.assembly import BuiltStud
        from timbertwin.twin.sim.joint_cell import (
            INSERTED_STUD,
            _withdraw_tool,
            clear_protective_stop,
        )
        from timbertwin.twin.sim.place_cell import is_seated, seat_deviation

        c, st = self.cell, self.state
        robot: Any = ctx.robot
        assert st is not None and robot is not None
        clear_protective_stop(robot)
        # the screws, driven while the stud is held: each where both layers are under it
        # and the screwdriver reaches it (a stud without screws is welded as it lies)
        screws = tuple(getattr(step, "screws", ()))
        if screws:
            st.screw_checks = c.check_screws(step, st.T_world_base @ robot.stud_pose(INSERTED_STUD))
        if not screws or any(ch.ok for ch in st.screw_checks):
            robot.fix_stud(INSERTED_STUD)
            st.screwed = True
        robot.set_gripper(False)
        robot.step_idle(0.3)
        withdraw = _withdraw_tool(robot)
        T_true = robot.stud_pose(INSERTED_STUD)
        dz, tilt = seat_deviation(T_true, st.T_stud_design)
        seated = is_seated(T_true, st.T_stud_design)
        truth = {
            "seated": seated,
            "locked": seated,
            "placed": seated,
            "height_mm": dz * 1e3,
            "tilt_deg": math.degrees(tilt),
            "withdraw_error": withdraw,
        }
        c.released[int(step.index)] = truth
        ctx.emit("ground_truth", "after release", truth)
        T_world_true = st.T_world_base @ T_true
        T_meas = measure_pose(T_world_true, c.localization, c.localization_rng)
        built = BuiltStud(
            str(step.stud),
            int(step.index),
            "physics",
            T_world_true,
            T_meas,
            {},
            {k: bool(truth[k]) for k in ("seated", "locked", "placed")},
        )
        c.built[built.stud] = built
        ctx.emit("as_built", f"{step_label(step.index, step.stud)} released", built.to_dict())
        return ServiceResponse(ok=True)

    def screw(self, ctx: ServiceContext, step: Any) -> ServiceResponse:
        """The screws as :meth:`release` checked and drove them."""
        st = self.state
        if st is not None and st.screw_checks:
            resp: ServiceResponse = self.cell.screws_response(ctx, step, st.screw_checks)
            return resp
        ok = st is not None and st.screwed
        return ServiceResponse(
            ok=ok,
            message="screwed where it lay before the gripper opened" if ok else "not screwed",
        )

    def ground_truth(self, robot: Any) -> tuple[bool, bool]:
        from timbertwin.twin.sim.joint_cell import INSERTED_STUD
        from timbertwin.twin.sim.place_cell import is_seated

        st = self.state
        assert st is not None
        seated = is_seated(robot.stud_pose(INSERTED_STUD), st.T_stud_design)
        return seated, seated
