"""A cell proposed for a plan: where to put robots so that every step is reachable.

``plan_design(..., propose_robots=True)`` (``timbertwin design --propose-cell``) keeps
the cell's tables, table height, supports and tool, and where the truss lies, and
replaces its robots by UR10e chosen by a greedy set cover over candidate base poses:

1. Candidates (:mod:`.cell_candidates`): base positions every ``PROPOSE_GRID_M`` along
   every table edge, ``PROPOSE_OFFSETS_M`` outside it (0.05 m: clamped to the edge, as in
   the paper cell; farther: on a stand beside the table), none on a table (but see
   item 4), every base on a riser :data:`PROPOSE_RISER_M` above the table, each base axis
   :data:`~timbertwin.design.truss_pose.BASE_CLEARANCE_M` clear of every stud in plan
   (the rule the paper cell and the placement search keep). A base faces its table
   (its y axis along the edge's inward normal, as the paper's robots) and has the
   paper's stock feed (:data:`FEED_IN_BASE_M`: 0.7 m to one side, 0.45 m outwards, at
   the base's height + 0.03 m), on the first side, then turned by :data:`FEED_YAWS_DEG`
   (base and feed together), whose pick the robot reaches and whose pick point is
   clear of the studs as well (the gripper comes down from above).
2. Screening, only to order the candidates: a step counts for a candidate if every TCP
   position of its motion lies in the annulus
   :data:`~timbertwin.design.truss_pose.SCREEN_REACH_M` about its base axis.
3. Greedy: each round the :data:`PROPOSE_TRIES` candidates that screen the most
   uncovered steps (ties: the larger summed slack, then the earlier candidate) go
   through the planner's own motion check (:func:`~timbertwin.design.steps.first_failure`
   over the step's motion, and the pick before it, among the step's obstacles when the
   check has a link model, as the assignment does); the one that follows the most
   uncovered steps is placed, and candidates within :data:`ROBOT_SPACING_M` of a placed
   base or feed are dropped. No randomness: the same plan gives the same cell.
4. When no candidate beside the tables follows one more step and steps are left, bases
   on the tables are tried for them, once: every ``PROPOSE_GRID_M`` over each
   table, kept by the rules of item 1 (on the riser, the base axis and its feed
   :data:`~timbertwin.design.truss_pose.BASE_CLEARANCE_M` clear of every stud in plan,
   the pick reached), each base facing the truss's plan centre; the greedy of item 3
   goes on over them (spaced from the robots already placed) until every step is
   covered or none follows one more. Such a base stands where the truss leaves the
   table free, which may be an opening inside the truss: the robot is then ringed by
   studs once they are built (it leaves the cell upwards). A plan that the candidates
   beside the tables cover never reaches this item (its cell is as before).

The assignment of the steps to the placed robots is then the planner's
(:func:`~timbertwin.design.steps.make_steps`, nearest base first), on a motion check that
keeps every answer given during the search (:class:`MemoMotion`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from timbertwin.design.cell import ArmMotion, ExecutionCellSpec, MotionCheck, RobotSpec
from timbertwin.design.cell_candidates import (
    PROPOSE_OFFSETS_M,
    BoolArray,
    Candidates,
    edge_candidates,
    inside_any,
    inside_outline,
    rot,
    screen_slack,
    table_candidates,
)
from timbertwin.design.geometry import BoxObstacles
from timbertwin.design.obstacles import StepObstacles
from timbertwin.design.reciprocal import ReciprocalStructure
from timbertwin.design.steps import PickChecks, feed_pick, first_failure, pick_motion
from timbertwin.design.truss_pose import BASE_CLEARANCE_M, stud_gaps
from timbertwin.errors import DesignError
from timbertwin.spatial import FloatArray, Pose, quat_wxyz_from_axis_angle

#: The paper cell's stock feed in its robot's base frame [m] (x along the edge, y into
#: the table): 0.7 m to the side, 0.45 m outwards, 0.03 m up; and mirrored.
FEED_IN_BASE_M = ((-0.7, -0.45, 0.03), (0.7, -0.45, 0.03))

#: Turns of a base (with its feed) from facing its table [deg], tried in this order
#: when no feed of the facing base is clear of the studs.
FEED_YAWS_DEG = (0.0, 45.0, -45.0)

#: Least plan distance between the base or feed of one placed robot and the base or
#: feed of another [m]: two UR10e (bases 0.19 m across) with their shelves do not stand
#: in each other's place. Not a collision model (robots are not checked against each
#: other; each robot's links are checked against the tables, blocks and built studs).
ROBOT_SPACING_M = 0.6

#: Candidates checked by the motion check per round, best screened first.
PROPOSE_TRIES = 3

#: Height of the riser every proposed base stands on, above the table [m]. On the
#: table's level the UR10e's shoulder housing (its underside 0.11 m above the base, the
#: link model) sweeps through studs built near its base (slab tops up to 0.16 m above
#: the table, kept 20 mm clear). Chosen on the 50-stud design, the one reported
#: (BENCHMARKS.md, "The proposed bases on risers"): not an out-of-sample value.
PROPOSE_RISER_M = 0.10


class MemoMotion(ArmMotion):
    """A motion check that keeps every answer (keyed by the exact poses asked and, for a
    check with a link model, the exact obstacles).

    The search asks for each candidate robot and step; the plan's assignment then asks
    the placed robots again, with the same poses and obstacles, and gets the kept
    answers. A ``follow`` without a link model (not an
    :class:`~timbertwin.design.cell.ArmMotion`) is asked with the poses only, and its
    answers are kept by the poses only."""

    def __init__(self, follow: MotionCheck) -> None:
        super().__init__(self._ask)
        self._follow = follow
        self._links = isinstance(follow, ArmMotion)
        self._memo: dict[bytes, tuple[int, str]] = {}
        self.calls = 0

    def _ask(self, poses: Sequence[Pose], obstacles: BoxObstacles) -> tuple[int, str]:
        key = b"".join(p.position.tobytes() + p.quat_wxyz.tobytes() for p in poses)
        if self._links:
            key += b"|" + obstacles.key()
        hit = self._memo.get(key)
        if hit is None:
            self.calls += 1
            f = self._follow
            hit = f.follow_among(poses, obstacles) if isinstance(f, ArmMotion) else f(poses)
            self._memo[key] = hit
        return hit


@dataclass(frozen=True, eq=False)
class CellProposal:
    """The proposed cell and how it was found.

    Attributes:
        cell: the given cell's tables, heights and extras with the proposed robots.
        motion: the motion check with the search's answers kept (for the assignment).
        unreached: indices of the steps (in plan order) that no candidate reaches, beside
            the tables or on them.
        where: per robot, a sentence saying where it stands.
        info: counts of the search (recorded in the plan's ``design["cell_proposal"]``).
    """

    cell: ExecutionCellSpec
    motion: MemoMotion
    unreached: tuple[int, ...]
    where: tuple[str, ...]
    info: dict[str, Any] = field(default_factory=dict)


def propose_cell(
    cell: ExecutionCellSpec,
    structure: ReciprocalStructure,
    T_world_truss: Pose,
    motions: list[list[tuple[str, Pose]]],
    T_stud_tcp: Pose,
    follow: MotionCheck,
    *,
    model: str = "UR10e",
    obstacles: StepObstacles | None = None,
) -> CellProposal:
    """Robots for ``cell``'s tables so that the steps' motions are followed (module doc).

    Args:
        cell: the cell whose tables, table and support heights and extras are kept
            (its robots are not used).
        structure: the structure (its studs are the obstacles the bases keep clear of).
        T_world_truss: where the truss lies.
        motions: per step in plan order, the labelled world poses a robot follows
            (:func:`~timbertwin.design.steps.step_motions`).
        T_stud_tcp: the grasp (for the pick at a feed).
        follow: the motion check of one robot of ``model`` (base frame), e.g. the UR10e's.
        model: the robots' model name.
        obstacles: the steps' obstacles in the world
            (:func:`~timbertwin.design.obstacles.step_obstacles`, in the order of
            ``motions``): with a link-model ``follow`` a candidate's arm must keep clear
            of step k's obstacles through step k and through its pick before it; None:
            no obstacles.

    Raises:
        DesignError: the cell has no tables, or no candidate base follows any step.
    """
    tables = np.array(cell.tables_m, dtype=float).reshape(-1, 4)
    if len(tables) == 0:
        raise DesignError("proposing robots needs the cell's tables (tables_m is empty)")
    memo = MemoMotion(follow)
    K = len(motions)
    of_step = [None if obstacles is None else obstacles.of_step(k) for k in range(K)]
    cand = edge_candidates(tables)
    T_truss_world = T_world_truss.inverse()

    def gaps(xy: FloatArray) -> FloatArray:
        p = np.column_stack([xy, np.zeros(len(xy))])
        return stud_gaps(T_truss_world.transform_points(p)[:, :2], structure)

    n_all = len(cand.xy)
    # the pick, in the base frame, is the same for every base with the same feed
    pick_ok = [
        first_failure(memo, pick_motion(feed_pick(Pose(f), T_stud_tcp), 0.15), Pose()) is None
        for f in FEED_IN_BASE_M
    ]
    options = [(dy, j) for dy in FEED_YAWS_DEG for j, f in enumerate(FEED_IN_BASE_M) if pick_ok[j]]

    def admit(c: Candidates) -> tuple[FloatArray, npt.NDArray[np.int_], FloatArray, FloatArray]:
        """Per candidate: its yaw, feed (-1: none clear: not a candidate), feed position and
        screening slack per step (M, K)."""
        m = len(c.xy)
        clear = gaps(c.xy) >= BASE_CLEARANCE_M
        yaw = c.yaw_rad.copy()
        feed_of = np.full(m, -1)
        feed_xy = np.zeros((m, 2))
        for dy, j in options:
            todo = np.nonzero((feed_of < 0) & clear)[0]
            y = c.yaw_rad[todo] + math.radians(dy)
            f = c.xy[todo] + np.einsum("mij,j->mi", rot(y), np.array(FEED_IN_BASE_M[j][:2]))
            ok = gaps(f) >= BASE_CLEARANCE_M
            feed_of[todo[ok]], yaw[todo[ok]], feed_xy[todo[ok]] = j, y[ok], f[ok]
        slack = np.full((m, K), -np.inf)
        if K and (feed_of >= 0).any():
            slack[feed_of >= 0] = screen_slack(c.xy[feed_of >= 0], motions)
        return yaw, feed_of, feed_xy, slack

    yaw, feed_of, feed_xy, slack = admit(cand)
    alive = feed_of >= 0
    n_clear = int(alive.sum())
    n_screened = int((slack >= 0.0).any(axis=0).sum())
    M = n_all
    known = np.zeros((M, K), dtype=np.int8)  # 1 follows, -1 does not, 0 not asked
    specs: dict[int, RobotSpec] = {}
    picks: dict[int, PickChecks] = {}
    z = cell.table_height_m + PROPOSE_RISER_M

    def spec(c: int) -> RobotSpec:
        if c not in specs:
            q = quat_wxyz_from_axis_angle(np.array([0.0, 0.0, 1.0]), float(yaw[c]))
            T_world_base = Pose((float(cand.xy[c, 0]), float(cand.xy[c, 1]), z), q)
            feed = T_world_base @ Pose(FEED_IN_BASE_M[int(feed_of[c])])
            feed = Pose(np.round(feed.position, 6), feed.quat_wxyz)  # readable in the file
            specs[c] = RobotSpec(f"candidate_{c}", T_world_base, feed, model)
        return specs[c]

    def cover(c: int, open_c: BoolArray, need: int) -> list[int]:
        """The open steps candidate c follows, marginal ones first; stops once fewer
        than ``need`` can be found."""
        steps = np.nonzero(open_c)[0]
        steps = steps[np.argsort(slack[c, steps], kind="stable")]
        s = spec(c)
        T_base_world = s.T_world_base.inverse()
        if c not in picks:
            picks[c] = PickChecks(memo, feed_pick(s.T_world_feed, T_stud_tcp), T_base_world)
        found: list[int] = []
        for j, k in enumerate(steps):
            if known[c, k] == 0:
                ok = first_failure(memo, motions[k], T_base_world, of_step[k]) is None
                # and the pick before step k, among its obstacles
                ok = ok and picks[c].clear(int(k), of_step[k])
                known[c, k] = 1 if ok else -1
            if known[c, k] > 0:
                found.append(int(k))
            elif len(found) + len(steps) - j - 1 < need:
                break
        return found

    def spaced(xy: FloatArray, fxy: FloatArray) -> BoolArray:
        """(M,) True where a base and its feed stand ROBOT_SPACING_M from every placed
        robot's base and feed."""
        ok = np.ones(len(xy), dtype=bool)
        for c, _ in chosen:
            for p in (cand.xy[c], feed_xy[c]):
                ok &= np.linalg.norm(xy - p, axis=1) >= ROBOT_SPACING_M
                ok &= np.linalg.norm(fxy - p, axis=1) >= ROBOT_SPACING_M
        return ok

    uncovered = np.ones(K, dtype=bool)
    chosen: list[tuple[int, list[int]]] = []
    checked: set[int] = set()
    n_on_tables = -1  # candidates on the tables: -1 until the fallback adds them
    while uncovered.any():
        open_ = slack >= 0.0
        open_ &= uncovered[None] & (known >= 0) & alive[:, None]
        count = open_.sum(axis=1)
        if M == 0 or count.max() == 0:
            if n_on_tables >= 0:
                break
            # the candidates beside the tables follow no more: those on the tables, clear
            # of the studs, for the steps left (module doc, step 4)
            more = table_candidates(tables, T_world_truss.position[:2])
            y2, f2, fxy2, s2 = admit(more)
            a2 = (f2 >= 0) & spaced(more.xy, fxy2)
            n_on_tables = int((f2 >= 0).sum())
            cand = Candidates(
                np.concatenate([cand.xy, more.xy]),
                np.concatenate([cand.yaw_rad, more.yaw_rad]),
                cand.edge + more.edge,
                np.concatenate([cand.offset_m, more.offset_m]),
            )
            yaw, feed_of = np.concatenate([yaw, y2]), np.concatenate([feed_of, f2])
            feed_xy, slack = np.concatenate([feed_xy, fxy2]), np.concatenate([slack, s2])
            alive = np.concatenate([alive, a2])
            known = np.concatenate([known, np.zeros((len(more.xy), K), dtype=np.int8)])
            M = len(cand.xy)
            continue
        total = np.where(open_, slack, 0.0).sum(axis=1)
        order = np.lexsort((np.arange(M), -total, -count))
        best, best_cov = -1, list[int]()
        for c in order[:PROPOSE_TRIES]:
            if count[c] <= len(best_cov):
                break
            checked.add(int(c))
            cov = cover(int(c), open_[c], len(best_cov) + 1)
            if len(cov) > len(best_cov):
                best, best_cov = int(c), cov
        if best < 0:
            continue  # the tried candidates follow none of their open steps: now known
        chosen.append((best, best_cov))
        uncovered[best_cov] = False
        alive &= spaced(cand.xy, feed_xy)
    robots = []
    where = []
    name_of = model.lower().replace("-", "_")
    for n, (c, cov) in enumerate(chosen, start=1):
        s = spec(c)
        robots.append(RobotSpec(f"{name_of}_{n}", s.T_world_base, s.T_world_feed, model))
        d = float(cand.offset_m[c])
        if c >= n_all:
            side = f"on {cand.edge[c]} (where no stud lies)"
            xy_truss = T_truss_world.transform_points(np.append(cand.xy[c], 0.0)[None])
            if inside_outline(xy_truss[0, :2], structure):
                side += (
                    ", inside the truss's outline: ringed by studs once they are built, "
                    "it leaves the cell upwards"
                )
        else:
            side = "clamped to" if d <= PROPOSE_OFFSETS_M[0] + 1e-9 else "on a stand beside"
            side += f" the table edge {cand.edge[c]} ({d:.2f} m outside it)"
        where.append(
            f"{robots[-1].name} at ({cand.xy[c, 0]:.2f}, {cand.xy[c, 1]:.2f}) m, yaw "
            f"{math.degrees(math.remainder(float(yaw[c]), 2.0 * math.pi)):.0f} deg, {side}, "
            f"on a {PROPOSE_RISER_M:.2f} m riser, "
            f"feed at ({feed_xy[c, 0]:.2f}, {feed_xy[c, 1]:.2f}) m; "
            f"{len(cov)} steps first covered"
        )
    if not robots:
        raise DesignError(
            f"no robot base proposed: of {n_all} candidate bases along the table edges, "
            f"{n_clear} stand {BASE_CLEARANCE_M} m clear of the studs with a feed, and none "
            f"(nor any of {max(n_on_tables, 0)} on the tables) follows the motion of any "
            "step (are the tables under the truss?)"
        )
    new_cell = ExecutionCellSpec(
        robots=tuple(robots),
        tables_m=cell.tables_m,
        table_height_m=cell.table_height_m,
        support_height_m=cell.support_height_m,
        extras=dict(cell.extras),
    )
    unreached = tuple(int(k) for k in np.nonzero(uncovered)[0])
    net = structure.net
    sup = T_world_truss.transform_points(
        np.column_stack([net.nodes_m[net.supports], np.zeros(len(net.supports))])
    )[:, :2]
    on = inside_any(sup, tables)
    off_tables = [f"support {net.labels[k]}" for j, k in enumerate(net.supports) if not on[j]]
    info: dict[str, Any] = {
        "method": "greedy set cover over candidate base poses",
        "robots": len(robots),
        "candidates": int(n_all),
        "candidates_clear": n_clear,
        "candidates_checked": len(checked),
        "screened_steps": n_screened,
        "motion_checks": memo.calls,
        "supports_off_tables": off_tables,
    }
    if n_on_tables >= 0:
        info["candidates_on_tables"] = n_on_tables
    return CellProposal(new_cell, memo, unreached, tuple(where), info)
