"""``timbertwin design``: a Michell truss of timber studs, its joints and assembly plan.

Generates the net (``hencky``: two pins on a wall; ``spiral``: a circular support),
its reciprocal stud structure, the cross-lap joints, a collision-checked assembly
plan for the paper's two-UR10e cell (reachability by the UR10e inverse kinematics),
and writes to the output folder: ``plan.json`` (schema in docs/design.md),
``fabrication.csv``, ``meshes/S??.stl`` + ``meshes/assembly.stl``, ``truss.png`` and
``truss.svg``. Prints a summary (``--json``: one JSON object).
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from timbertwin.cli._common import output_dir, print_json
from timbertwin.design.cell import (
    ArmMotion,
    ExecutionCellSpec,
    ReachCheck,
    cell_from_json,
    cell_to_json,
    paper_cell,
)
from timbertwin.design.geometry import BoxObstacles
from timbertwin.design.joint import CrossLapJoint
from timbertwin.design.michell import MichellNet, fan_angle_for_span, hencky_net, spiral_net
from timbertwin.design.planner import PlannedDesign, PlanOptions, plan_design
from timbertwin.design.ranges import RANGES, range_text
from timbertwin.design.reciprocal import ReciprocalStructure, reciprocal_structure
from timbertwin.design.structure import stress_check
from timbertwin.design.truss_pose import BASE_CLEARANCE_M
from timbertwin.errors import ConfigurationError, DesignError, UnreachableError
from timbertwin.spatial import Pose

#: Per layout: size (depth / support radius) [m], fan angle [deg], subdivisions, stud
#: offset [mm]. The Hencky default (18 studs, 2.8 m × 1.9 m) is the largest Hencky truss
#: whose every step both UR10e of the paper cell reach (docs/design.md, "Cell").
_DEFAULTS: dict[str, dict[str, float]] = {
    "hencky": {"size": 1.8, "fan_angle_deg": 35.0, "subdivisions": 2, "offset_mm": 65.0},
    "spiral": {"size": 0.8, "fan_angle_deg": 75.0, "subdivisions": 3, "offset_mm": 55.0},
}


RANGES_OFFSET = RANGES["hencky"][2]["offset_mm"].text()
RANGES_OVERHANG = RANGES["hencky"][2]["overhang_mm"].text()


def _rng(layout: str, key: str) -> str:
    return range_text(layout, key)


def add_parser(sub: Any) -> argparse.ArgumentParser:
    p: argparse.ArgumentParser = sub.add_parser(
        "design",
        help="generate a Michell truss, its joints and assembly plan",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--layout",
        choices=("hencky", "spiral"),
        default="hencky",
        help="hencky: two pins on a wall; spiral: circular support (default hencky)",
    )
    p.add_argument(
        "--depth",
        type=float,
        default=None,
        help=f"pin spacing [m] (hencky; default 1.8; range {_rng('hencky', 'size')})",
    )
    p.add_argument(
        "--support-radius",
        type=float,
        default=None,
        help=f"support circle radius [m] (spiral; default 0.8; range {_rng('spiral', 'size')})",
    )
    p.add_argument(
        "--fan-angle",
        type=float,
        default=None,
        help="fan angle [deg] (default 35 hencky, 75 spiral; range "
        f"{_rng('hencky', 'fan_angle_deg')} hencky, {_rng('spiral', 'fan_angle_deg')} spiral)",
    )
    p.add_argument(
        "--span",
        type=float,
        default=None,
        help="span [m]: solve the fan angle for it (overrides --fan-angle; the spans of "
        "the fan angles' ranges)",
    )
    p.add_argument(
        "--subdivisions",
        type=int,
        default=None,
        help="chords per net line n (default 2 hencky, 3 spiral; documented ranges for "
        "n = 1, 2 hencky and n = 2 spiral: the default spiral is valid but not fully "
        "reachable)",
    )
    p.add_argument("--load-kn", type=float, default=1.0, help="tip load [kN], downwards")
    p.add_argument("--strength", default="C24", help="timber strength class (C16 C24 C30 GL24h)")
    p.add_argument(
        "--interlock-grasp",
        choices=("centre", "crossing"),
        default=PlanOptions.interlock_grasp,
        help="grasp interlocking studs over their interlocking crossing, where the skill "
        "was taught to hold them, so that the reach checked is the skill's as it runs "
        "(default), or at their centre like the other studs (the reach then checked is "
        "not that of the insertion the twin runs)",
    )
    p.add_argument(
        "--offset-mm",
        type=float,
        default=None,
        help="sideways stud offset [mm] (default 65 hencky, 55 spiral; range "
        f"{RANGES_OFFSET}; the layout tries others if it conflicts)",
    )
    p.add_argument(
        "--overhang-mm",
        type=float,
        default=150.0,
        help="stud overhang past a free node [mm] (default 150; range "
        f"{RANGES_OVERHANG}; extended or trimmed where a notch or a neighbour "
        "needs it)",
    )
    p.add_argument(
        "--no-resolve",
        action="store_true",
        help="take offset and overhang as given: refuse at the first layout conflict",
    )
    p.add_argument(
        "--cell",
        type=Path,
        default=None,
        help="execution cell as JSON (robots, tables, supports, tool offset; docs/design.md); "
        "default the paper's two-UR10e, three-table cell",
    )
    p.add_argument("--clearance-mm", type=float, default=0.5, help="joint clearance [mm]")
    p.add_argument(
        "--tool-offset-m",
        type=float,
        default=0.20,
        help="TCP along the flange z axis [m] (default 0.20)",
    )
    p.add_argument(
        "--support-height-mm",
        type=float,
        default=100.0,
        help="support blocks under the slab [mm]: the tilted approach of an interlocking "
        "stud must pass above the table top (default 100)",
    )
    p.add_argument(
        "--place",
        choices=("default", "auto"),
        default="default",
        help="where the truss lies: default centred on the tables; auto: the planner "
        "searches its position and yaw on the tables so that every step is reachable, "
        "prints it and records it in plan.json's design section",
    )
    p.add_argument(
        "--propose-cell",
        action="store_true",
        help="the planner proposes the robots: keeps the cell's tables and supports (the "
        "paper's or --cell FILE's) and the truss centred on them, and places as many UR10e "
        "as needed on or beside the tables' edges (a greedy set cover over candidate base "
        "poses, each 0.15 m clear of the studs, every step's motion checked by the UR10e "
        "IK); writes the cell to OUT/cell.json (for --cell) and prints where each robot "
        "stands and which steps, if any, no robot reaches",
    )
    p.add_argument("--no-robots", action="store_true", help="skip the reachability check")
    p.add_argument("--no-meshes", action="store_true", help="do not write STL meshes")
    p.add_argument(
        "--compas-timber",
        action="store_true",
        help="also write timber_model.json, a compas_timber TimberModel (beams, cross-lap "
        "joints, our joint kinds as attributes; needs the 'compas' extra)",
    )
    p.add_argument("--no-drawing", action="store_true", help="do not draw the truss")
    p.add_argument("--out", type=Path, default=Path("timbertwin_out/design"), help="output folder")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    return p


def ur10e_reach(tool_offset_m: float = 0.20) -> ReachCheck:
    """``reach(T_base_tcp)`` by the UR10e closed-form IK (joint limits included), with
    the TCP ``tool_offset_m`` along the flange z axis."""
    from timbertwin.robot.ur10e import inverse_kinematics

    T_tcp_flange = Pose((0.0, 0.0, -tool_offset_m))

    def reach(T_base_tcp: Pose) -> bool:
        try:
            inverse_kinematics(T_base_tcp @ T_tcp_flange)
        except UnreachableError:
            return False
        return True

    return reach


#: Joint-limit margin of the motion check [rad]: every joint stays this far inside its
#: limit, and the elbow this far from straight (the arm's reach singularity). Chosen a
#: priori (not tuned): 5°, about what a real cell keeps for tracking and deflection.
JOINT_MARGIN_RAD = math.radians(5.0)

#: Largest joint change between consecutive poses of one motion [rad] (a branch change,
#: a wrist flip, is far larger). Chosen a priori (not tuned).
MAX_JOINT_STEP_RAD = math.radians(30.0)


#: Motions whose IK branches one UR10e motion check keeps (then it starts afresh).
_KEPT_BRANCHES = 4096


def ur10e_motion(
    tool_offset_m: float = 0.20,
    margin_rad: float = JOINT_MARGIN_RAD,
    max_step_rad: float = MAX_JOINT_STEP_RAD,
    *,
    link_clearance_m: float | None = None,
) -> ArmMotion:
    """``follow(T_base_tcp_seq) -> (k, why)`` by the UR10e closed-form IK: the TCP
    (``tool_offset_m`` along the flange z axis) through the poses in order on one IK
    branch, every joint ``margin_rad`` inside its limit and the elbow ``margin_rad`` from
    straight, no joint moving more than ``max_step_rad`` between consecutive poses. Each
    IK solution of the first pose is tried as the start (nearest the home pose first).

    As an :class:`~timbertwin.design.cell.ArmMotion`, asked with a step's obstacles
    (boxes in the base frame), a branch also has to keep every sphere of the arm and tool
    (:func:`timbertwin.robot.ur10e_links.ur10e_link_spheres`) ``link_clearance_m``
    (default :data:`~timbertwin.robot.link_clearance.LINK_CLEARANCE_M`) from every obstacle
    at every pose; a branch that does not is left for the next start, like one that
    leaves the joint limits, and ``why`` names the link and the obstacle.
    """
    from timbertwin.robot.link_clearance import (
        LINK_CLEARANCE_M,
        ArmPoses,
        first_link_hit,
        samples_clear,
    )
    from timbertwin.robot.ur10e import (
        HOME_JOINTS_RAD,
        JOINT_LIMITS_RAD,
        inverse_kinematics_all,
        inverse_kinematics_nearest,
    )
    from timbertwin.robot.ur10e_links import ur10e_link_spheres

    T_tcp_flange = Pose((0.0, 0.0, -tool_offset_m))
    lo, hi = JOINT_LIMITS_RAD[:, 0] + margin_rad, JOINT_LIMITS_RAD[:, 1] - margin_rad
    spheres = ur10e_link_spheres()
    clearance_m = LINK_CLEARANCE_M if link_clearance_m is None else float(link_clearance_m)
    no_ik = f"no IK solution {math.degrees(margin_rad):.0f} deg inside the joint limits"

    def solutions(T: Pose, q_near: np.ndarray) -> np.ndarray:
        q = inverse_kinematics_all(T @ T_tcp_flange, q_near)
        ok = np.all((q >= lo) & (q <= hi), axis=1) & (
            np.abs(np.sin(q[:, 2])) >= math.sin(margin_rad)
        )
        return np.asarray(q[ok])

    sin_margin = math.sin(margin_rad)

    def branch(poses: Sequence[Pose], q: np.ndarray) -> tuple[list[np.ndarray], str]:
        """The joints of the poses followed from start ``q``, and why it stopped: at each
        pose the solution nearest the previous joints (as ``solutions(...)[0]``)."""
        qs = [q]
        while len(qs) < len(poses):
            nxt = inverse_kinematics_nearest(
                poses[len(qs)] @ T_tcp_flange, q, lo, hi, min_abs_sin_elbow=sin_margin
            )
            if nxt is None:
                return qs, no_ik
            jump = np.abs(nxt - q)
            if float(jump.max()) > max_step_rad:
                j = int(np.argmax(jump))
                return qs, (
                    f"joint {j + 1} would move {math.degrees(float(jump[j])):.0f} deg from "
                    f"the previous pose (a branch change)"
                )
            q = nxt
            qs.append(q)
        return qs, ""

    # per motion asked (by the poses' bytes), its IK starts and the branches followed
    # from them so far, each posed once (IK and forward kinematics: the same among any
    # obstacles): a motion asked again among other obstacles redoes only the link check,
    # and a branch is followed only when every earlier start has failed, as without it
    kept: dict[bytes, tuple[ArmPoses, list[tuple[ArmPoses, str] | None]]] = {}

    def follow_among(poses: Sequence[Pose], obstacles: BoxObstacles) -> tuple[int, str]:
        if not poses:
            return -1, ""
        key = b"".join(p.position.tobytes() + p.quat_wxyz.tobytes() for p in poses)
        if key not in kept:
            if len(kept) >= _KEPT_BRANCHES:
                kept.clear()
            starts = solutions(poses[0], HOME_JOINTS_RAD)
            kept[key] = (ArmPoses.of(spheres, starts), [None] * len(starts))
        at_start, followed = kept[key]
        if len(followed) == 0:
            return 0, no_ik
        best, why = -1, ""
        # the starts whose arm is too close already at the first pose are not followed
        clear0 = samples_clear(spheres, at_start, obstacles, clearance_m)
        for i, q0 in enumerate(at_start.q):
            if not clear0[i]:
                if best < 0:
                    hit0 = first_link_hit(spheres, q0, obstacles, clearance_m)
                    best, why = 0, hit0.why() if hit0 is not None else ""
                continue
            if followed[i] is None:
                qs_list, reason = branch(poses, q0)
                followed[i] = (ArmPoses.of(spheres, np.array(qs_list)), reason)
            entry = followed[i]
            assert entry is not None
            arm, reason = entry
            k = len(arm.q)
            hit = first_link_hit(spheres, arm, obstacles, clearance_m)
            if hit is not None:
                k, reason = hit.sample, hit.why()
            if k == len(poses):
                return -1, ""
            if k > best:
                best, why = k, reason
        return best, why

    return ArmMotion(follow_among)


def _cell(args: argparse.Namespace) -> ExecutionCellSpec:
    """The paper cell on ``--support-height-mm`` blocks, or the ``--cell`` file (with its
    own support height and, if it names one, tool offset)."""
    if args.cell is None:
        return paper_cell(support_height_m=args.support_height_mm / 1000.0)
    path = Path(args.cell)
    try:
        text = path.read_text()
    except OSError as e:
        raise ConfigurationError(f"--cell {path}: cannot read it ({e.strerror})") from e
    return cell_from_json(text, source=f"--cell {path}")


def _structure_or_nearest(
    args: argparse.Namespace,
    net: MichellNet,
    load: tuple[float, float],
    offset_mm: float,
    size: float,
    gamma: float,
    n: int,
) -> ReciprocalStructure:
    """The reciprocal structure; if refused, the message names the nearest fan angle or
    subdivisions (same size, offset, overhang) whose layout works."""

    def structure(net: MichellNet) -> ReciprocalStructure:
        return reciprocal_structure(
            net,
            tip_force_n=load,
            offset_m=offset_mm / 1000.0,
            overhang_m=args.overhang_mm / 1000.0,
            resolve=not getattr(args, "no_resolve", False),
        )

    try:
        return structure(net)
    except DesignError as e:
        make = hencky_net if args.layout == "hencky" else spiral_net
        tries = [(gamma + math.radians(dg), n) for dg in (5, -5, 10, -10)]
        tries += [(gamma, n + dn) for dn in (-1, 1) if n + dn >= 1]
        for g, k in tries:
            if not 0 < g <= math.pi / 2:
                continue
            try:
                structure(make(size, g, k))
            except DesignError:
                continue
            raise DesignError(
                f"{e}; nearest that works: --fan-angle {math.degrees(g):.1f} --subdivisions {k}"
            ) from e
        raise


def build(args: argparse.Namespace) -> PlannedDesign:
    """Net, structure and plan from the command's arguments."""
    d = _DEFAULTS[args.layout]
    size = args.depth if args.layout == "hencky" else args.support_radius
    size = float(size if size is not None else d["size"])
    n = int(args.subdivisions if args.subdivisions is not None else d["subdivisions"])
    if args.span is not None:
        gamma = fan_angle_for_span(args.layout, float(args.span), size, n)
    else:
        gamma = math.radians(args.fan_angle if args.fan_angle is not None else d["fan_angle_deg"])
    net = hencky_net(size, gamma, n) if args.layout == "hencky" else spiral_net(size, gamma, n)
    if not args.load_kn > 0:
        raise ConfigurationError(f"--load-kn must be > 0, got {args.load_kn}")
    load = (0.0, -1000.0 * float(args.load_kn))
    offset_mm = float(args.offset_mm if args.offset_mm is not None else d["offset_mm"])
    structure = _structure_or_nearest(args, net, load, offset_mm, size, gamma, n)
    joint = CrossLapJoint(clearance_m=args.clearance_mm / 1000.0)
    if not math.isfinite(args.support_height_mm) or args.support_height_mm < 0:
        raise ConfigurationError(f"--support-height-mm must be >= 0, got {args.support_height_mm}")
    propose = bool(getattr(args, "propose_cell", False))
    if propose and args.no_robots:
        raise ConfigurationError(
            "--propose-cell places robots where the UR10e reach check says they reach the "
            "steps: it cannot be used with --no-robots"
        )
    if propose and getattr(args, "place", "default") != "default":
        raise ConfigurationError(
            "--propose-cell places the robots around the truss centred on the tables; "
            "--place auto moves the truss for the cell's own robots: give one of them"
        )
    cell = _cell(args)
    tool_offset_m = float(cell.extras.get("tool_offset_m", args.tool_offset_m))
    reach = None if args.no_robots else ur10e_reach(tool_offset_m)
    motion = None if args.no_robots else ur10e_motion(tool_offset_m)
    design = {
        "layout": args.layout,
        "size_m": size,
        "fan_angle_rad": gamma,
        "subdivisions": n,
        "tip_force_n": list(load),
        "strength": args.strength,
        "interlock_grasp": getattr(args, "interlock_grasp", PlanOptions.interlock_grasp),
        "offset_m": offset_mm / 1000.0,
        "overhang_m": args.overhang_mm / 1000.0,
        "clearance_m": args.clearance_mm / 1000.0,
        "tool_offset_m": tool_offset_m,
        "support_height_m": cell.support_height_m,
        "layout_adjustments": list(structure.adjustments),
    }
    return plan_design(
        structure,
        joint,
        cell=cell,
        reach=reach,
        motion=motion,
        options=PlanOptions(
            strength=args.strength,
            interlock_grasp=getattr(args, "interlock_grasp", PlanOptions.interlock_grasp),
        ),
        design=design,
        place=getattr(args, "place", "default"),
        propose_robots=propose,
    )


def summarize(pd: PlannedDesign, strength: str) -> dict[str, Any]:
    """The summary numbers of a planned design (SI units in the keys)."""
    st = pd.structure
    chords = st.net.member_lengths()[[s.member for s in st.studs]]
    sc = stress_check(
        np.array([s.force_n for s in st.studs]),
        chords,
        width_m=st.width_m,
        height_m=st.height_m,
        strength=strength,
    )
    plan = pd.plan
    per_robot: dict[str, int] = {}
    for s in plan.steps:
        key = s.robot or "unreachable"
        per_robot[key] = per_robot.get(key, 0) + 1
    return {
        "layout": st.net.kind,
        "span_m": round(st.net.span_m, 4),
        "studs": len(st.studs),
        "joints": len(st.crossings),
        "interlocking_joints": sum(1 for j in pd.placements if j.kind == "interlocking"),
        "layered_joints": sum(1 for j in pd.placements if j.kind == "layered"),
        "total_length_m": round(st.total_length_m, 4),
        "total_volume_m3": round(st.total_volume_m3, 6),
        "stud_length_range_m": [
            round(min(s.length_m for s in st.studs), 4),
            round(max(s.length_m for s in st.studs), 4),
        ],
        "max_stress_ratio": round(sc.max_ratio, 4),
        "failing_studs": [st.studs[i].name for i in sc.failing],
        "strength_class": strength,
        "steps_insert_skill": sum(1 for s in plan.steps if s.mode == "insert_skill"),
        "steps_place": sum(1 for s in plan.steps if s.mode == "place"),
        "steps_per_robot": per_robot,
        "unreachable_steps": [s.stud for s in plan.unreachable_steps],
        "unreachable_reasons": {s.stud: s.unreachable for s in plan.unreachable_steps},
        "support_height_m": plan.cell.support_height_m,
        "table_clearance_m": round(float(pd.extras.get("table_clearance_m", math.nan)), 4),
        "precedence_edges": len(plan.precedence),
        "layout_adjustments": list(st.adjustments),
        "placement": plan.design.get("placement"),
        "checks": plan.checks,
    } | _proposal_summary(pd)


def _proposal_summary(pd: PlannedDesign) -> dict[str, Any]:
    """``{"cell_proposal": ...}`` for a design planned with ``--propose-cell``, else {}."""
    prop = pd.extras.get("cell_proposal")
    if prop is None:
        return {}
    steps: dict[str, list[str]] = {r.name: [] for r in prop.cell.robots}
    for s in pd.plan.steps:
        if s.robot is not None:
            steps[s.robot].append(s.stud)
    robots = [
        {
            "name": r.name,
            "x_m": round(float(r.T_world_base.position[0]), 4),
            "y_m": round(float(r.T_world_base.position[1]), 4),
            "where": w,
            "steps": steps[r.name],
        }
        for r, w in zip(prop.cell.robots, prop.where, strict=True)
    ]
    return {"cell_proposal": dict(pd.plan.design["cell_proposal"]) | {"robots": robots}}


def run(args: argparse.Namespace) -> int:
    from timbertwin.design.drawing import draw_truss
    from timbertwin.design.fabrication import write_fabrication_table, write_meshes

    out: Path = output_dir(args.out)  # before the work: a bad --out fails at once
    t0 = time.perf_counter()
    pd = build(args)
    (out / "plan.json").write_text(pd.plan.to_json())
    write_fabrication_table(out / "fabrication.csv", pd)
    summary = summarize(pd, args.strength)
    summary["screws_out_of_reach"] = _screws_out_of_reach(pd.plan)
    if "cell_proposal" in summary:
        tool = float(pd.plan.design["tool_offset_m"])
        (out / "cell.json").write_text(cell_to_json(pd.plan.cell, tool))
        summary["cell_proposal"]["file"] = str(out / "cell.json")
    if not args.no_meshes:
        m = write_meshes(out / "meshes", pd)
        summary["meshes_watertight"] = m["watertight"]
        summary["net_volume_m3"] = round(m["volume_m3"], 6)
    if not args.no_drawing:
        draw_truss(pd, [out / "truss.png", out / "truss.svg"])
    if getattr(args, "compas_timber", False):
        from timbertwin.design.compas_timber_export import write_timber_model

        summary["compas_timber"] = str(write_timber_model(out / "timber_model.json", pd.plan))
    summary["out"] = str(out)
    summary["time_s"] = round(time.perf_counter() - t0, 3)
    if args.json:
        print_json(summary)
        return 0
    print(f"{summary['layout']} Michell truss, span {summary['span_m']:.2f} m -> {out}")
    print(
        f"  studs {summary['studs']} ({summary['stud_length_range_m'][0]:.2f}-"
        f"{summary['stud_length_range_m'][1]:.2f} m), joints {summary['joints']} "
        f"({summary['interlocking_joints']} interlocking, {summary['layered_joints']} layered)"
    )
    print(f"  timber {summary['total_length_m']:.2f} m, {summary['total_volume_m3']:.4f} m3")
    print(
        f"  max stress ratio {summary['max_stress_ratio']:.3f} ({args.strength}); failing: "
        f"{', '.join(summary['failing_studs']) or 'none'}"
    )
    print(
        f"  steps: {summary['steps_insert_skill']} insert skill, {summary['steps_place']} "
        f"place; per robot {summary['steps_per_robot']}"
    )
    print(
        f"  slab on {1000 * summary['support_height_m']:.0f} mm supports; moving studs stay "
        f"{1000 * summary['table_clearance_m']:.0f} mm or more above the table"
    )
    for note in summary["layout_adjustments"]:
        print(f"  layout: {note}")
    pl = summary["placement"]
    if pl and pl["feasible"]:
        print(
            f"  placed by the planner: truss centre at ({pl['x_m']:.2f}, {pl['y_m']:.2f}) m in "
            f"the world frame, yaw {pl['yaw_deg']:.0f} deg ({pl['screened']} placements "
            f"screened, {pl['feasible']} keep the supports on the tables and the robot bases "
            f"clear, {pl['checked']} checked by the UR10e IK)"
        )
    elif pl:
        print(
            f"  placement: none of {pl['screened']} placements keeps the supports on the "
            f"tables and the robot bases {BASE_CLEARANCE_M} m clear of the studs; the "
            "default (centred) is kept"
        )
    if "cell_proposal" in summary:
        _print_proposal(summary["cell_proposal"])
    n_bad = len(summary["unreachable_steps"])
    if n_bad:
        print(f"  UNREACHABLE: {n_bad} of {summary['studs']} steps")
        for step in pd.plan.unreachable_steps:
            print(f"    {step.label}: {step.unreachable}")
    else:
        print(f"  every step reachable ({', '.join(sorted(summary['steps_per_robot']))})")
    far = summary["screws_out_of_reach"]
    if far:
        names = ", ".join(f"step {f['step'] + 1} ({f['stud']}) {f['screw']}" for f in far)
        print(
            f"  warning: {len(far)} screw(s) no robot's screwdriver reaches: {names}; the "
            "twin leaves them to the human"
        )
    print(f"  done in {summary['time_s']:.2f} s")
    return 0


def _screws_out_of_reach(plan: Any) -> list[dict[str, Any]]:
    """The plan's screws no robot's screwdriver reaches at the design
    (:func:`~timbertwin.twin.sim.screwing.screws_out_of_reach`)."""
    from timbertwin.design.table_check import plan_support_blocks
    from timbertwin.twin.sim.screwing import screws_out_of_reach

    blocks = plan_support_blocks(plan) if any(s.supports for s in plan.studs) else {}
    return screws_out_of_reach(plan, blocks)


def _print_proposal(cp: dict[str, Any]) -> None:
    """The proposed cell: how many robots, where, and what no robot reaches."""
    robots = cp["robots"]
    n_on = cp.get("candidates_on_tables")
    on_tables = "" if n_on is None else f", then {n_on} on the tables for the steps left"
    where = "on or beside the tables' edges" + ("" if n_on is None else ", or on a table")
    print(
        f"  cell proposed by the planner: {len(robots)} UR10e {where} "
        f"({cp['candidates']} candidate bases, {cp['candidates_clear']} clear of the studs "
        f"with a feed{on_tables}; {cp['candidates_checked']} checked by the UR10e motion "
        f"check) -> {cp['file']}"
    )
    for r in robots:
        print(f"    {r['where']}; assigned {len(r['steps'])}: {', '.join(r['steps'])}")
    if cp["unreached_steps"]:
        print(
            f"  no candidate base reaches {len(cp['unreached_steps'])} steps: "
            f"{', '.join(cp['unreached_steps'])}"
        )
    if cp["supports_off_tables"]:
        print(
            f"  note: {', '.join(cp['supports_off_tables'])} of the truss centred on the "
            "tables lie off them (the proposal keeps the tables and the placement)"
        )
