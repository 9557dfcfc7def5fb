"""Benchmark: a 50-stud Michell truss with meshes, collision-checked plan and drawing.

The former default of ``timbertwin design`` (Hencky net on two wall pins, depth 2.2 m,
fan angle 50°, 4 subdivisions: 50 studs, 81 joints; ``timbertwin design --depth 2.2
--fan-angle 50 --subdivisions 4 --offset-mm 55``), in the paper cell (slab on 100 mm
supports, table plane and support blocks checked), timed phase by phase over
``--repeat`` runs; medians are reported. Reachability is the command's: each step's
motion (path samples, retreat) and pick on one UR10e IK branch with a 5° joint margin,
the arm's and tool's link spheres 20 mm clear of the step's tables, support blocks and
built studs, unless ``--no-robots``. ``--place auto`` (the default here) lets the
planner search where the truss lies (``timbertwin design --place auto``); ``--place
default`` centres it. ``--propose-cell`` plans in the cell the planner proposes instead
(``timbertwin design --propose-cell``: the paper's tables and supports, the truss
centred, as many UR10e as needed on or beside the table edges); the proposal is part of
the plan's time.

Goals (issue 11): every step reachable in the paper cell with the truss placed by the
planner, or in a cell the planner proposes; structure + plan under 2 s. Both are
reported (``goal_*``), met or not. Wall and CPU times (``time.process_time``, this
process) are both reported: on a loaded machine the CPU time is the fairer one.
Prints a table, or one JSON object with ``--json``.

``--held-out``: the cell proposal's one tuned constant, ``PROPOSE_RISER_M`` (0.10 m),
was chosen on the design above, so its reachability there is not out of sample. The
held-out designs, declared here before they were first run (2026-12-22) and used to
choose nothing, are the Hencky nets with 4 subdivisions at depth 2.0 and 2.4 m and fan
angle 45 and 55° (offset 55 mm, the design's other defaults): each is designed and
planned in the cell the planner proposes (``--propose-cell``), and the table gives
whether it is a valid design (else the designer's reason), its studs, robots and
unreached steps. Only one of those four is a valid design (the others are refused: two
self-intersect, one has a stud longer than the gripper takes), so a second set was
declared the same day, after the first set's run and before its own, nearer the valid
band through the reported design: depth 2.0, 2.1, 2.3 m at 50°, 2.1 m at 55° and 2.2 m
at 55° (``HELD_OUT_2``). Three of its five left 1-2 steps unreached, and both sets
were then used to look for the cause: from then on they are tuning designs. A third
set, ``HELD_OUT_3``, was declared before any change made on them and is run only to
report (``--held-out-sets 3``): depth 2.05, 2.15, 2.25 and 2.35 m at 52.5° and 2.2 m at
47.5°. ``--held-out`` runs the sets of ``--held-out-sets`` (default 1,2).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import tempfile
import time
from pathlib import Path
from typing import Literal

#: the held-out designs of ``--held-out``: (depth [m], fan angle [deg]), 4 subdivisions
HELD_OUT = ((2.0, 45.0), (2.0, 55.0), (2.4, 45.0), (2.4, 55.0))
#: the second held-out set (declared after the first's run, before its own)
HELD_OUT_2 = ((2.0, 50.0), (2.1, 50.0), (2.3, 50.0), (2.1, 55.0), (2.2, 55.0))
#: the third, declared before any change made on the first two; run only to report
HELD_OUT_3 = ((2.05, 52.5), (2.15, 52.5), (2.25, 52.5), (2.35, 52.5), (2.2, 47.5))
HELD_OUT_SETS = {1: HELD_OUT, 2: HELD_OUT_2, 3: HELD_OUT_3}


def run_once(
    out: Path,
    robots: bool,
    place: str,
    propose: bool = False,
    net: tuple[float, float, int] = (2.2, 50.0, 4),
) -> dict[str, float]:
    """One run of the Hencky net ``net`` (depth [m], fan angle [deg], subdivisions);
    phase times [s] (wall, and CPU for design + plan), the number of studs, unreachable
    steps, feasible placements and robots in the cell."""
    from timbertwin.cli.design import ur10e_motion
    from timbertwin.design.drawing import draw_truss
    from timbertwin.design.fabrication import write_fabrication_table, write_meshes
    from timbertwin.design.michell import hencky_net
    from timbertwin.design.planner import plan_design
    from timbertwin.design.reciprocal import reciprocal_structure

    t = [time.perf_counter()]
    cpu0 = time.process_time()
    rs = reciprocal_structure(hencky_net(net[0], math.radians(net[1]), net[2]))
    t.append(time.perf_counter())
    where: Literal["default", "auto"] = "auto" if place == "auto" else "default"
    motion = ur10e_motion() if robots else None
    pd = plan_design(rs, motion=motion, place=where, propose_robots=propose)
    t.append(time.perf_counter())
    cpu = time.process_time() - cpu0
    (out / "plan.json").write_text(pd.plan.to_json())
    write_fabrication_table(out / "fabrication.csv", pd)
    m = write_meshes(out / "meshes", pd)
    t.append(time.perf_counter())
    draw_truss(pd, [out / "truss.png", out / "truss.svg"])
    t.append(time.perf_counter())
    assert m["watertight"]
    return {
        "structure_s": t[1] - t[0],
        "plan_s": t[2] - t[1],
        "meshes_json_table_s": t[3] - t[2],
        "drawing_s": t[4] - t[3],
        "total_s": t[4] - t[0],
        "design_plan_s": t[2] - t[0],
        "design_plan_cpu_s": cpu,
        "studs": float(len(rs.studs)),
        "unreachable_steps": float(len(pd.plan.unreachable_steps)),
        "feasible_placements": float(pd.plan.design.get("placement", {}).get("feasible", -1)),
        "robots": float(len(pd.plan.cell.robots)),
    }


def held_out(repeat: int, as_json: bool, sets: list[int]) -> None:
    """Each held-out design in the proposed cell: valid or why not, studs, robots,
    unreached steps, design + plan median [s]."""
    from timbertwin.errors import DesignError

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for held_set, (depth, fan) in [(k, d) for k in sets for d in HELD_OUT_SETS[k]]:
            row: dict[str, object] = {
                "set": held_set,
                "depth_m": depth,
                "fan_angle_deg": fan,
                "subdivisions": 4,
            }
            try:
                runs = [
                    run_once(Path(tmp), True, "default", True, (depth, fan, 4))
                    for _ in range(repeat)
                ]
            except DesignError as e:
                row.update(valid=False, reason=str(e))
            else:
                row.update(
                    valid=True,
                    studs=int(runs[0]["studs"]),
                    robots_in_cell=int(runs[0]["robots"]),
                    unreachable_steps=int(runs[0]["unreachable_steps"]),
                    median_design_plan_s=round(
                        statistics.median(r["design_plan_s"] for r in runs), 3
                    ),
                )
            rows.append(row)
            if not as_json:
                print(row, flush=True)
    valid = [r for r in rows if r["valid"]]
    summary = {
        "held_out": rows,
        "valid": len(valid),
        "fully_reachable": sum(r["unreachable_steps"] == 0 for r in valid),
        "designs": len(rows),
    }
    if as_json:
        print(json.dumps(summary))
    else:
        print(
            f"held-out designs valid {summary['valid']} of {len(rows)}, fully reachable in "
            f"the proposed cell {summary['fully_reachable']} of {summary['valid']}"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--no-robots", action="store_true", help="skip the UR10e reach check")
    ap.add_argument("--place", choices=("default", "auto"), default=None, help="default auto")
    ap.add_argument(
        "--propose-cell", action="store_true", help="plan in the cell the planner proposes"
    )
    ap.add_argument(
        "--held-out",
        action="store_true",
        help="the held-out designs (HELD_OUT), each in the cell the planner proposes",
    )
    ap.add_argument(
        "--held-out-sets",
        default="1,2",
        help="which held-out sets --held-out runs (1, 2: tuning by now; 3: to report)",
    )
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    if args.held_out:
        sets = [int(v) for v in args.held_out_sets.split(",")]
        if not set(sets) <= set(HELD_OUT_SETS):
            ap.error(f"--held-out-sets: the sets are {sorted(HELD_OUT_SETS)}")
        held_out(args.repeat, args.json, sets)
        return
    if args.propose_cell and (args.no_robots or args.place == "auto"):
        ap.error("--propose-cell needs the reach check and the centred truss (--place default)")
    if args.place is None:
        args.place = "default" if args.propose_cell else "auto"
    t0 = time.perf_counter()
    import matplotlib  # noqa: F401  (import cost reported separately)

    import timbertwin.design.planner  # noqa: F401

    import_s = time.perf_counter() - t0
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.repeat):
            runs.append(run_once(Path(tmp), not args.no_robots, args.place, args.propose_cell))
    counts = [
        tuple(r.pop(k) for k in ("unreachable_steps", "feasible_placements", "robots", "studs"))
        for r in runs
    ]
    if len(set(counts)) != 1:
        raise SystemExit(f"runs differ in their counts (not deterministic): {counts}")
    unreachable, feasible, n_robots, _ = (int(v) for v in counts[0])
    med = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
    result = {
        "studs": 50,
        "repeat": args.repeat,
        "robots": not args.no_robots,
        "import_s": round(import_s, 3),
        **{f"median_{k}": round(v, 3) for k, v in med.items()},
        "min_total_s": round(min(r["total_s"] for r in runs), 3),
        "place": args.place,
        "cell": "proposed" if args.propose_cell else "paper",
        "robots_in_cell": n_robots,
        "unreachable_steps": unreachable,
        "feasible_placements": feasible if args.place == "auto" else None,
        "goal_fully_reachable": unreachable == 0 and not args.no_robots,
        "goal_design_plan_under_2_s": med["design_plan_s"] < 2.0,
        "goal_design_plan_cpu_under_2_s": med["design_plan_cpu_s"] < 2.0,
    }
    if args.json:
        print(json.dumps(result))
        return
    print(f"50-stud design, {args.repeat} runs, robots={'UR10e IK' if result['robots'] else 'off'}")
    print(f"{'phase':<24}{'median [s]':>12}")
    for k, v in med.items():
        print(f"{k:<24}{v:>12.3f}")
    print(f"{'(imports, once)':<24}{import_s:>12.3f}")
    where = "the proposed cell" if args.propose_cell else "the paper cell"
    print(f"unreachable steps in {where} (place {args.place}): {unreachable} of 50")
    print(f"robots in the cell: {n_robots}")
    if args.place == "auto":
        print(f"placements keeping supports on the tables and bases clear: {feasible}")
    print(
        f"goals: fully reachable {'met' if result['goal_fully_reachable'] else 'NOT met'}, "
        f"design + plan < 2 s {'met' if result['goal_design_plan_under_2_s'] else 'NOT met'} "
        f"(wall), {'met' if result['goal_design_plan_cpu_under_2_s'] else 'NOT met'} (CPU); "
        f"load average {', '.join(f'{v:.1f}' for v in os.getloadavg())} (other jobs slow both)"
    )


if __name__ == "__main__":
    main()
