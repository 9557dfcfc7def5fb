"""The assembly steps: the grasp, each step's poses and operations, and its robot.

Each step goes to the first robot of the cell (nearest base first) whose reach check
accepts every pose of the step (the pick at its stock feed, 0.15 m above it, and
samples of the TCP path), or is reported unreachable with, per robot, the first pose
it fails. A motion check with a link model (:class:`~timbertwin.design.cell.ArmMotion`)
also keeps the robot's links clear of the step's obstacles
(:mod:`timbertwin.design.obstacles`: tables, support blocks, the studs built before it).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from timbertwin.design.cell import (
    ArmMotion,
    ExecutionCellSpec,
    MotionCheck,
    ReachCheck,
    always_reachable,
    motion_among,
    motion_from_reach,
)
from timbertwin.design.geometry import BoxObstacles
from timbertwin.design.obstacles import StepObstacles, step_obstacles
from timbertwin.design.options import PlanOptions
from timbertwin.design.placement import JointPlacement
from timbertwin.design.reciprocal import ReciprocalStructure
from timbertwin.design.records import AssemblyStep, StudRecord
from timbertwin.spatial import FloatArray, Pose, format_position, quat_wxyz_from_matrix

#: The grasp: TCP on the stud's top face at its centre, tool z into the stud, x along it
#: (the two grippers, 0.2 m apart, straddle the centre).
_R_STUD_TCP = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])


def grasp(height_m: float, along_m: float = 0.0) -> Pose:
    """``T_stud_tcp`` for a stud of that height, ``along_m`` from its centre along it."""
    return Pose.from_rotation_matrix((float(along_m), 0.0, 0.5 * height_m), _R_STUD_TCP)


def feed_pick(T_world_feed: Pose, T_stud_tcp: Pose) -> Pose:
    """The TCP picking a stud at its stock feed: the stud lies in the feed with its grasp
    over the feed's point (the feed's jig sets each stud by where it is grasped, as the
    simulated re-grasp puts it down), so a stud grasped off its centre, over its
    crossing, is picked where every other one is."""
    p = T_stud_tcp.position
    return T_world_feed @ Pose((0.0, float(p[1]), float(p[2])), T_stud_tcp.quat_wxyz)


def stud_grasp(
    structure: ReciprocalStructure,
    i: int,
    primary: JointPlacement | None,
    opt: PlanOptions,
) -> Pose:
    """The grasp of stud ``i``: its centre, or with ``opt.interlock_grasp ==
    "crossing"`` an interlocking stud over its primary joint's crossing."""
    if opt.interlock_grasp != "crossing" or primary is None:
        return grasp(structure.height_m)
    x = (structure.studs[i].T_truss_stud.inverse() @ primary.T_truss_joint).position[0]
    return grasp(structure.height_m, float(x))


def _poses(M: FloatArray) -> tuple[Pose, ...]:
    """Poses of homogeneous matrices (K, 4, 4), the rotations converted in one batch."""
    q = quat_wxyz_from_matrix(M[:, :3, :3])
    return tuple(Pose(M[k, :3, 3], q[k]) for k in range(len(M)))


Reach = ReachCheck | Mapping[str, ReachCheck] | None
Motion = MotionCheck | Mapping[str, MotionCheck] | None


def _motion_for(reach: Reach, motion: Motion, name: str) -> MotionCheck:
    """The robot's motion check: ``motion`` if it names one, else its pose check."""
    m = motion.get(name) if isinstance(motion, Mapping) else motion
    if m is not None:
        return m
    if reach is None:
        return motion_from_reach(always_reachable)
    if isinstance(reach, Mapping):
        return motion_from_reach(reach.get(name, always_reachable))
    return motion_from_reach(reach)


def step_motion(
    tcp_path: tuple[Pose, ...], samples: int, retreat_m: float, retreat_samples: int
) -> list[tuple[str, Pose]]:
    """The poses a robot follows in one continuous motion for a step, labelled.

    The skill's (or drop's) path from its start (``path sample 0``, the pose the robot
    approaches) to the target, ``samples`` of it, then the retreat after release:
    straight up ``retreat_m`` [m] in ``retreat_samples`` steps.
    """
    idx = np.unique(np.linspace(0, len(tcp_path) - 1, samples).round().astype(int))
    out = [(f"path sample {int(j)}", tcp_path[int(j)]) for j in idx]
    target = tcp_path[-1]
    for k in range(1, retreat_samples + 1):
        out.append(
            (
                f"retreat {k}/{retreat_samples}",
                Pose((0.0, 0.0, retreat_m * k / retreat_samples)) @ target,
            )
        )
    return out


def pick_motion(pick: Pose, lift_m: float) -> list[tuple[str, Pose]]:
    """Down onto the stud at the feed and back up: above pick, pick, above pick."""
    above = Pose((0.0, 0.0, lift_m)) @ pick
    return [("above pick", above), ("pick", pick), ("above pick", above)]


def first_failure(
    follow: MotionCheck,
    motion: list[tuple[str, Pose]],
    T_base_world: Pose,
    obstacles: BoxObstacles | None = None,
) -> tuple[str, Pose, str] | None:
    """The first pose of ``motion`` (labelled world poses) that the robot whose base is
    ``T_base_world.inverse()`` cannot follow: ``(label, T_world_tcp, why)``, or None.

    ``obstacles`` (world frame), if given, go to the check in the base frame
    (:func:`~timbertwin.design.cell.motion_among`): its links must keep clear of them."""
    if obstacles is not None:
        follow = motion_among(follow, obstacles.transformed(T_base_world))
    k, why = follow([T_base_world @ T for _, T in motion])
    if k < 0:
        return None
    return motion[k][0], motion[k][1], why


class PickChecks:
    """One robot's pick at its feed (:func:`pick_motion`), before step after step.

    Without a link model the answer is the same for every step (asked once). With one,
    the pick before step k is checked among the obstacles of step k, and those of an
    earlier step are a prefix of them: a pick clear among step k's is clear among any
    earlier step's, one blocked among step k's is blocked among any later step's (a
    branch clear of more boxes is clear of fewer). Answers are reused so; a failure
    that is not known exactly is asked (its ``why`` is the one of that step).
    """

    def __init__(self, follow: MotionCheck, pick: Pose, T_base_world: Pose) -> None:
        self._follow = follow
        self._motion = pick_motion(pick, 0.15)
        self._T_base_world = T_base_world
        self._links = isinstance(follow, ArmMotion)
        self._clear_upto = -1  # clear among the obstacles of every step <= this
        self._blocked_from: int | None = None  # blocked for every step >= this
        self._failures: dict[int, tuple[str, Pose, str] | None] = {}

    def _ask(self, k: int, obstacles: BoxObstacles | None) -> tuple[str, Pose, str] | None:
        key = k if self._links else -1
        if key not in self._failures:
            obs = obstacles if self._links else None
            self._failures[key] = first_failure(self._follow, self._motion, self._T_base_world, obs)
        bad = self._failures[key]
        if bad is None:
            self._clear_upto = max(self._clear_upto, k)
        elif self._blocked_from is None or k < self._blocked_from:
            self._blocked_from = k
        return bad

    def clear(self, k: int, obstacles: BoxObstacles | None) -> bool:
        """Is the pick before step ``k`` (among ``obstacles``, step k's) clear?"""
        if k <= self._clear_upto:
            return True
        if self._links and self._blocked_from is not None and k >= self._blocked_from:
            return False
        return self._ask(k, obstacles) is None

    def failure(self, k: int, obstacles: BoxObstacles | None) -> tuple[str, Pose, str] | None:
        """``(label, T_world_tcp, why)`` of the pick before step ``k``, or None if clear."""
        if self.clear(k, obstacles):
            return None
        return self._ask(k, obstacles)


def _assign(
    cell: ExecutionCellSpec,
    reach: Reach,
    motion: Motion,
    step_poses: list[tuple[str, Pose]],
    T_world_stud: Pose,
    T_stud_tcp: Pose,
    picks: dict[str, PickChecks],
    k: int = 0,
    obstacles: BoxObstacles | None = None,
) -> tuple[str | None, Pose, str]:
    """First robot (nearest base first) that follows step ``k``'s motion and its pick.

    ``obstacles``: the step's, world frame (the pick, before the step, among the same).
    ``picks`` keeps each robot's pick answers (:class:`PickChecks`)."""
    robots = sorted(
        cell.robots,
        key=lambda r: float(np.linalg.norm(r.T_world_base.position - T_world_stud.position)),
    )
    why: list[str] = []
    first_pick = feed_pick(robots[0].T_world_feed, T_stud_tcp)
    for r in robots:
        follow = _motion_for(reach, motion, r.name)
        pick = feed_pick(r.T_world_feed, T_stud_tcp)
        T_base_world = r.T_world_base.inverse()
        bad = first_failure(follow, step_poses, T_base_world, obstacles)
        if bad is None:
            # one robot's picks at one point share their answers
            key = f"{r.name}@{float(pick.position[0]):.6f},{float(pick.position[1]):.6f}"
            if key not in picks:
                picks[key] = PickChecks(follow, pick, T_base_world)
            bad = picks[key].failure(k, obstacles)
        if bad is None:
            return r.name, pick, ""
        label, T, reason = bad
        rel = (T_base_world @ T).position
        why.append(
            f"{r.name} cannot reach the {label} pose: TCP at "
            f"{format_position(T.position, 'world')}, "
            f"{float(np.hypot(rel[0], rel[1])):.3f} m from its base axis ({reason})"
        )
    return None, first_pick, "; ".join(why)


def step_motions(
    structure: ReciprocalStructure,
    paths: Mapping[int, FloatArray],
    order: list[int],
    T_world_truss: Pose,
    opt: PlanOptions,
    primary: Mapping[int, JointPlacement | None] | None = None,
) -> list[tuple[tuple[Pose, ...], list[tuple[str, Pose]]]]:
    """Per step (studs in ``order``): its TCP path in the world and the labelled poses a
    robot follows for it (:func:`step_motion`), as :func:`make_steps` checks them (each
    stud at :func:`stud_grasp`; ``primary``: its interlocking joint, if any)."""
    M_world_truss = T_world_truss.as_matrix()
    out = []
    for i in order:
        prim = primary.get(i) if primary is not None else None
        M_stud_tcp = stud_grasp(structure, i, prim, opt).as_matrix()
        tcp_path = _poses(M_world_truss @ paths[i] @ M_stud_tcp)
        poses = step_motion(tcp_path, opt.reach_samples, opt.retreat_m, opt.retreat_samples)
        out.append((tcp_path, poses))
    return out


def _operations(mode: str, screws: tuple[str, ...]) -> tuple[str, ...]:
    """The step's operations in order (:data:`~timbertwin.design.records.OPERATIONS`)."""
    ops = ["pick", "approach", "insert_skill" if mode == "insert_skill" else "place"]
    ops.append("release")
    if screws:
        ops.append("screw")
    return tuple(ops)


def make_steps(
    structure: ReciprocalStructure,
    decided: Mapping[int, JointPlacement],
    modes: Mapping[int, str],
    primary: Mapping[int, JointPlacement | None],
    paths: Mapping[int, FloatArray],
    order: list[int],
    records: tuple[StudRecord, ...],
    cell: ExecutionCellSpec,
    T_world_truss: Pose,
    reach: Reach,
    opt: PlanOptions,
    motion: Motion = None,
    *,
    motions: list[tuple[tuple[Pose, ...], list[tuple[str, Pose]]]] | None = None,
    obstacles: StepObstacles | None = None,
) -> tuple[AssemblyStep, ...]:
    """One step per stud in ``order``: its world poses, operations and robot.

    Args:
        structure: the structure.
        decided: every placed joint, by crossing index.
        modes, primary, paths: per stud index, ``"insert_skill"``/``"place"``, the
            interlocking joint (or None) and ``T_truss_stud`` along its path (K, 4, 4).
        order: stud indices in execution order.
        records: the stud records (for the supports a step screws to).
        cell: the cell; T_world_truss: where the truss lies.
        reach: ``reach(T_base_tcp) -> bool``, one for all robots or one per robot name.
        opt: path samples, retreat height and samples of the reach check.
        motion: ``follow(T_base_tcp_seq) -> (k, why)``, one for all robots or per robot
            name; where given it checks the step's motion instead of ``reach``.
        motions: :func:`step_motions` of these arguments, if already made.
        obstacles: :func:`~timbertwin.design.obstacles.step_obstacles` of these
            arguments, if already made: step ``k`` and its pick are checked among the
            tables, the support blocks and the studs of steps ``0..k-1``.
    """
    studs = structure.studs
    if motions is None:
        motions = step_motions(structure, paths, order, T_world_truss, opt, primary)
    if obstacles is None:
        obstacles = step_obstacles(cell, structure, T_world_truss, records, order)
    picks: dict[str, PickChecks] = {}
    steps = []
    for k, i in enumerate(order):
        mine = sorted((jp for jp in decided.values() if jp.inserted == i), key=lambda j: j.crossing)
        prim = primary[i]
        T_stud_tcp = stud_grasp(structure, i, prim, opt)
        T_world_stud = T_world_truss @ studs[i].T_truss_stud
        tcp_path, poses = motions[k]
        robot, pick, why = _assign(
            cell, reach, motion, poses, T_world_stud, T_stud_tcp, picks,
            k, obstacles.of_step(k),
        )  # fmt: skip
        screws = tuple(jp.name for jp in mine if jp.kind == "layered") + records[i].supports
        steps.append(
            AssemblyStep(
                index=k,
                stud=studs[i].name,
                robot=robot,
                mode="insert_skill" if modes[i] == "insert_skill" else "place",
                receiving=tuple(studs[jp.receiving].name for jp in mine),
                joints=tuple(jp.name for jp in mine),
                primary_joint=prim.name if prim is not None else None,
                T_world_stud_target=T_world_stud,
                T_stud_tcp=T_stud_tcp,
                T_world_tcp_target=T_world_stud @ T_stud_tcp,
                T_world_tcp_pick=pick,
                T_world_tcp_approach=tcp_path[0],
                T_world_tcp_path=tcp_path,
                T_world_joints=tuple(T_world_truss @ jp.T_truss_joint for jp in mine),
                screws=screws,
                services=_operations(modes[i], screws),
                unreachable=why,
            )
        )
    return tuple(steps)
