"""The screw service in the simulated cell: where a screw goes, and whether it can be
driven into the structure as it lies.

A step's screws are the plan's (``step.screws``): a layered crossing it closes (a joint's
name) or a support it rests on (``"support A"``). Each is driven vertically, from the
top of the stud, at

* a layered crossing: the crossing's point, carried with the stud as built;
* a support: the middle of the stretch of the stud's centre line that lies over the
  support block (the stud ends on the block's hub, so that stretch is its last few cm).

A screw is driven only if **both layers are under it** (:func:`layers_under`): its point
lies inside the other layer's outline (the partner stud as built, or the block), at least
:data:`EDGE_MARGIN_M` from its edges, and the stud lies in that layer's slot there: the
two layers' vertical offsets from the design at that point differ by at most
:data:`GAP_TOL_M` (15 mm, half the slot's depth: a stud resting on its other crossings
leaves a gap of a few mm at one, which the screw bridges; a stud on top of its partner
lies 30 mm high). Where a layer's height at the screw is not the physics' (the taught
stud inserted in its place does not reach there), the gap is reported, not judged. And
only if
**the screwdriver reaches its pose**: the twin checks the arm at the screwdriver's pose
(:func:`screwdriver_flange_poses`, the arm's link spheres against the cell as built,
:meth:`~timbertwin.twin.sim.assembly.SimAssemblyCell.screwdriver_reach`).

The screwdriver sits at 90° to the gripper (paper, section 4.2): its axis along the
flange's y, its tip :attr:`ScrewdriverSpec.reach_m` from the flange's axis. The paper
gives the angle, not the dimensions; 0.20 m (the gripper's TCP offset) and 0.10 m along
the flange's z are assumed, not measured. The tool's own shape (the gripper beam, the
screwdriver's body) is not part of the arm's model.

Where a screw is driven, its physics is a fixing weld at the stud's pose as it lies (a
place step's stud, and the plan's own interlocking stud, are welded before the gripper
opens; :mod:`timbertwin.twin.sim.place_step`). A stud whose screws cannot be driven is
let go unscrewed, and the ``screw`` service fails with the reason.

The edge distance (10 mm) and the screwdriver's dimensions were chosen a priori; the
gap (:data:`GAP_TOL_M`) on tuning seeds 1-6 (BENCHMARKS.md, "The screws driven into the
structure as it lies").
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from timbertwin.errors import DesignError
from timbertwin.spatial import Pose, quat_wxyz_from_axis_angle

__all__ = [
    "EDGE_MARGIN_M",
    "GAP_TOL_M",
    "ScrewCheck",
    "ScrewdriverSpec",
    "any_robot_reaches",
    "layers_under",
    "screw_site",
    "screwdriver_flange_poses",
    "screws_out_of_reach",
]

#: how close to the other layer's edge a screw may go [m]
EDGE_MARGIN_M = 0.010
#: how far apart the two layers may lie under a screw [m]: half the layered slot's 30 mm
#: depth, the line between a stud in its slot (resting on its other crossings, a gap of
#: a few mm the screw bridges) and one on top of its partner (30 mm high). Chosen on
#: tuning seeds 1-6 (the seat's 3 mm refused studs resting on their other crossings)
GAP_TOL_M = 0.015
#: the screwdriver's turns about the vertical the twin tries [rad]
_YAWS = tuple(math.radians(a) for a in range(0, 360, 45))


@dataclass(frozen=True)
class ScrewdriverSpec:
    """The screwdriver at 90° to the gripper: its axis along the flange's y, its tip
    ``reach_m`` from the flange's axis and ``height_m`` along the flange's z [m]
    (assumed; the paper gives only the angle)."""

    reach_m: float = 0.20
    height_m: float = 0.10

    @property
    def tip_in_flange(self) -> Pose:
        """``T_flange_tip``; the tip's z is the screw's axis (into the wood)."""
        q = quat_wxyz_from_axis_angle((1.0, 0.0, 0.0), -0.5 * math.pi)  # tip z = flange y
        return Pose((0.0, self.reach_m, self.height_m), q)


@dataclass(frozen=True)
class ScrewCheck:
    """One screw against the structure as it lies.

    Attributes:
        screw: the plan's name for it (a joint, or a support).
        other: the other layer (a stud's name, or the support's).
        T_world_screw: where it is driven, its z down into the stud.
        inside_m: how far inside the other layer's outline it is [m] (negative: outside).
        gap_m: the stud's height over the other layer there, from the design [m].
        reach: "" if the screwdriver reaches it, else why not ("not checked" before).
        unjudged: the layers whose height there is not the physics' (the taught stud
            inserted in a stud's place does not reach the screw): the gap is then
            reported, not judged.
        by_hand: the screwdriver does not reach it and the human drives it (collaboration
            mode: the paper's collaborative screwing).
        no_robot: no robot of the cell reaches it with its screwdriver (IK alone): no
            retry can drive it, so without the human it is left for the human (reported,
            not a failed step).
    """

    screw: str
    other: str
    T_world_screw: Pose
    inside_m: float
    gap_m: float
    reach: str = "not checked"
    unjudged: tuple[str, ...] | list[str] = ()
    by_hand: bool = False
    no_robot: bool = False

    @property
    def gap_judged(self) -> bool:
        return not self.unjudged

    @property
    def layers_ok(self) -> bool:
        gap_ok = not self.gap_judged or abs(self.gap_m) <= GAP_TOL_M
        return self.inside_m >= EDGE_MARGIN_M and gap_ok

    @property
    def ok(self) -> bool:
        """Driven (by the robot, or by hand)."""
        return self.layers_ok and (not self.reach or self.by_hand)

    @property
    def left_for_hand(self) -> bool:
        """Not driven because no robot reaches it, and no human was there."""
        return self.layers_ok and bool(self.reach) and self.no_robot and not self.by_hand

    def why(self) -> str:
        """What keeps the screw from being driven, or ""."""
        out = []
        if self.inside_m == -math.inf:
            out.append(f"{self.other} is not there to screw into")
        elif self.inside_m < EDGE_MARGIN_M:
            out.append(
                f"{1e3 * self.inside_m:.0f} mm inside {self.other}'s outline "
                f"(at least {1e3 * EDGE_MARGIN_M:.0f} mm needed)"
            )
        if abs(self.gap_m) > GAP_TOL_M and self.gap_judged:
            out.append(
                f"the stud lies {1e3 * self.gap_m:+.1f} mm from {self.other} there "
                f"(at most {1e3 * GAP_TOL_M:.0f} mm)"
            )
        if self.reach and not self.by_hand:
            who = " (no robot of the cell reaches it)" if self.no_robot else ""
            out.append(f"the screwdriver: {self.reach}{who}")
        return f"screw {self.screw}: " + "; ".join(out) if out else ""

    def to_dict(self) -> dict[str, Any]:
        return {
            "screw": self.screw,
            "other": self.other,
            "position_m": [float(v) for v in self.T_world_screw.position],
            "inside_mm": 1e3 * self.inside_m,
            "gap_mm": 1e3 * self.gap_m,
            "reach": self.reach,
            "gap_judged": self.gap_judged,
            "by_hand": self.by_hand,
            "no_robot": self.no_robot,
            "left_for_hand": self.left_for_hand,
            "unjudged": list(self.unjudged),
            "ok": self.ok,
        }


def _carry(T_true: Pose, T_design: Pose, p: np.ndarray) -> np.ndarray:
    """The design point ``p`` (3,) of a stud, where the stud as built puts it."""
    return np.asarray((T_true @ T_design.inverse()).transform_points(p[None])[0])


def _inside_2d(T_world_box: Pose, half: np.ndarray, p: np.ndarray) -> float:
    """How far [m] the point ``p`` lies inside the box's plan-view outline (its x, y)."""
    q = T_world_box.inverse().transform_points(p[None])[0]
    return float(min(half[0] - abs(q[0]), half[1] - abs(q[1])))


def _over_block(stud: Any, block: Any) -> np.ndarray | None:
    """The middle of the stretch of the stud's centre line (design) over the block, or
    None if none of it is."""
    T = stud.T_world_stud
    c, a = np.asarray(T.position), np.asarray(T.rotation_matrix[:, 0])
    ts = np.linspace(-0.5 * stud.length_m, 0.5 * stud.length_m, 241)
    pts = c[None] + ts[:, None] * a[None]
    q = block.pose.inverse().transform_points(pts)
    h = np.asarray(block.half_extents_m)
    over = (np.abs(q[:, 0]) <= h[0]) & (np.abs(q[:, 1]) <= h[1])
    if not over.any():
        return None
    t = 0.5 * (ts[over].min() + ts[over].max())
    return np.asarray(c + t * a)


def screw_site(plan: Any, stud: str, screw: str, blocks: Mapping[str, Any]) -> tuple[str, Any]:
    """The design point (3,) [m] on the stud's top of one of its screws, and the other
    layer: ``(name, point)``; the other layer is a stud's name or a support's.

    Raises:
        DesignError: the plan has no such stud, joint or support, or the stud does not
            pass over the support.
    """
    studs = {s.name: s for s in plan.studs}
    joints = {j.name: j for j in plan.joints}
    if stud not in studs:
        raise DesignError(f"the plan has no stud {stud!r} (screw {screw!r})")
    s = studs[stud]
    if screw in joints:
        j = joints[screw]
        other = str(j.receiving if str(j.inserted) == stud else j.inserted)
        p = np.array(j.T_world_joint.position, dtype=float)
    else:
        if screw not in blocks:
            raise DesignError(
                f"stud {stud}'s screw {screw!r} is neither a joint of the plan nor one of "
                f"its supports ({sorted(blocks)})"
            )
        p_over = _over_block(s, blocks[screw])
        if p_over is None:
            raise DesignError(f"stud {stud} does not pass over {screw}: no place to screw it")
        other, p = screw, p_over
    # on the stud's top face, over that point
    q = s.T_world_stud.inverse().transform_points(p[None])[0]
    q[2] = 0.5 * s.height_m
    return other, s.T_world_stud.transform_points(q[None])[0]


def layers_under(
    plan: Any,
    stud: str,
    screw: str,
    T_world_true: Pose,
    built_true: Mapping[str, Pose],
    blocks: Mapping[str, Any],
    *,
    site: tuple[str, Any] | None = None,
) -> ScrewCheck:
    """One screw of ``stud``, lying at ``T_world_true``, against the other layer as it
    lies (``built_true``: the built studs' true poses by name; ``blocks``: the plan's
    support blocks, :func:`~timbertwin.twin.sim.execution_cell.support_blocks_of`;
    ``site``: :func:`screw_site`'s answer, if already asked). A partner not built is no
    layer: ``inside_m`` is then -inf."""
    studs = {s.name: s for s in plan.studs}
    s = studs[stud]
    other, p = site if site is not None else screw_site(plan, stud, screw, blocks)
    p_true = _carry(T_world_true, s.T_world_stud, p)
    # the screw's z along the stud's -z (down, into the wood)
    R = np.asarray(T_world_true.rotation_matrix) @ np.diag([1.0, -1.0, -1.0])
    T_screw = Pose.from_rotation_matrix(p_true, R)
    dz_stud = float(p_true[2] - p[2])
    if other in blocks:
        b = blocks[other]
        inside = _inside_2d(b.pose, np.asarray(b.half_extents_m), p_true)
        dz_other = 0.0  # the block is fixed where it was designed
    elif other in built_true:
        o = studs[other]
        T_o = built_true[other]
        half = 0.5 * np.array([o.length_m, o.width_m, o.height_m])
        inside = _inside_2d(T_o, half, p_true)
        dz_other = float(_carry(T_o, o.T_world_stud, p)[2] - p[2])
    else:
        return ScrewCheck(screw, other, T_screw, -math.inf, math.nan)
    return ScrewCheck(screw, other, T_screw, inside, dz_stud - dz_other)


def screwdriver_flange_poses(
    T_world_screw: Pose, spec: ScrewdriverSpec | None = None
) -> list[Pose]:
    """The flange poses (world) that put the screwdriver's tip on the screw, its axis
    along the screw's, one per turn about that axis the twin tries (45° apart)."""
    spec = spec or ScrewdriverSpec()
    T_tip_flange = spec.tip_in_flange.inverse()
    return [
        T_world_screw
        @ Pose((0.0, 0.0, 0.0), quat_wxyz_from_axis_angle((0.0, 0.0, 1.0), y))
        @ T_tip_flange
        for y in _YAWS
    ]


def any_robot_reaches(T_world_screw: Pose, T_world_bases: Any) -> bool:
    """Whether a robot at one of ``T_world_bases`` has an IK solution that puts its
    screwdriver on the screw (any of the turns of :func:`screwdriver_flange_poses`; the
    arm's contacts are not checked)."""
    from timbertwin.robot.ur10e import inverse_kinematics_all

    flanges = screwdriver_flange_poses(T_world_screw)
    return any(
        len(inverse_kinematics_all(T_world_base.inverse() @ F))
        for T_world_base in T_world_bases
        for F in flanges
    )


def screws_out_of_reach(plan: Any, blocks: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The plan's screws, at the design, that no robot of its cell reaches with its
    screwdriver (:func:`any_robot_reaches`): ``{"step", "stud", "screw"}`` each, the
    step 0-based. ``blocks``: the plan's support blocks
    (:func:`~timbertwin.design.table_check.plan_support_blocks`)."""
    design = {s.name: s.T_world_stud for s in plan.studs}
    bases = [r.T_world_base for r in plan.cell.robots]
    out = []
    for step in plan.steps:
        for screw in step.screws:
            stud = str(step.stud)
            c = layers_under(plan, stud, str(screw), design[stud], design, blocks)
            if not any_robot_reaches(c.T_world_screw, bases):
                out.append({"step": int(step.index), "stud": str(step.stud), "screw": str(screw)})
    return out
