"""Benchmark: a 50-stud Michell truss with meshes, collision-checked plan and drawing.

The former default of ``timbertwin design`` (Hencky net on two wall pins, depth 2.2 m,
fan angle 50°, 4 subdivisions: 50 studs, 81 joints; ``timbertwin design --depth 2.2
--fan-angle 50 --subdivisions 4 --offset-mm 55``), in the paper cell (slab on 100 mm
supports, table plane and support blocks checked), timed phase by phase over
``--repeat`` runs; medians are reported. Reachability is the command's: each step's
motion (path samples, retreat) on one UR10e IK branch with a 5° joint margin, unless
``--no-robots``. ``--place auto`` (the default here) lets the planner search where the
truss lies (``timbertwin design --place auto``); ``--place default`` centres it.

Goals (issue 11): every step reachable in the paper cell with the truss placed by the
planner, structure + plan under 2 s. Both are reported (``goal_*``), met or not.
Prints a table, or one JSON object with ``--json``.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import tempfile
import time
from pathlib import Path
from typing import Literal


def run_once(out: Path, robots: bool, place: str) -> dict[str, float]:
    """One run; phase times [s], the number of unreachable steps, feasible placements."""
    from timbertwin.cli.design import ur10e_motion
    from timbertwin.design.drawing import draw_truss
    from timbertwin.design.fabrication import write_fabrication_table, write_meshes
    from timbertwin.design.michell import hencky_net
    from timbertwin.design.planner import plan_design
    from timbertwin.design.reciprocal import reciprocal_structure

    t = [time.perf_counter()]
    rs = reciprocal_structure(hencky_net(2.2, math.radians(50), 4))
    t.append(time.perf_counter())
    where: Literal["default", "auto"] = "auto" if place == "auto" else "default"
    pd = plan_design(rs, motion=ur10e_motion() if robots else None, place=where)
    t.append(time.perf_counter())
    (out / "plan.json").write_text(pd.plan.to_json())
    write_fabrication_table(out / "fabrication.csv", pd)
    m = write_meshes(out / "meshes", pd)
    t.append(time.perf_counter())
    draw_truss(pd, [out / "truss.png", out / "truss.svg"])
    t.append(time.perf_counter())
    assert len(rs.studs) == 50 and m["watertight"]
    return {
        "structure_s": t[1] - t[0],
        "plan_s": t[2] - t[1],
        "meshes_json_table_s": t[3] - t[2],
        "drawing_s": t[4] - t[3],
        "total_s": t[4] - t[0],
        "design_plan_s": t[2] - t[0],
        "unreachable_steps": float(len(pd.plan.unreachable_steps)),
        "feasible_placements": float(pd.plan.design.get("placement", {}).get("feasible", -1)),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--no-robots", action="store_true", help="skip the UR10e reach check")
    ap.add_argument("--place", choices=("default", "auto"), default="auto")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    t0 = time.perf_counter()
    import matplotlib  # noqa: F401  (import cost reported separately)

    import timbertwin.design.planner  # noqa: F401

    import_s = time.perf_counter() - t0
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.repeat):
            runs.append(run_once(Path(tmp), not args.no_robots, args.place))
    unreachable = int(runs[0].pop("unreachable_steps"))
    feasible = int(runs[0].pop("feasible_placements"))
    for r in runs[1:]:
        r.pop("unreachable_steps")
        r.pop("feasible_placements")
    med = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
    result = {
        "studs": 50,
        "repeat": args.repeat,
        "robots": not args.no_robots,
        "import_s": round(import_s, 3),
        **{f"median_{k}": round(v, 3) for k, v in med.items()},
        "min_total_s": round(min(r["total_s"] for r in runs), 3),
        "place": args.place,
        "unreachable_steps": unreachable,
        "feasible_placements": feasible if args.place == "auto" else None,
        "goal_fully_reachable": unreachable == 0 and not args.no_robots,
        "goal_design_plan_under_2_s": med["design_plan_s"] < 2.0,
    }
    if args.json:
        print(json.dumps(result))
        return
    print(f"50-stud design, {args.repeat} runs, robots={'UR10e IK' if result['robots'] else 'off'}")
    print(f"{'phase':<24}{'median [s]':>12}")
    for k, v in med.items():
        print(f"{k:<24}{v:>12.3f}")
    print(f"{'(imports, once)':<24}{import_s:>12.3f}")
    print(f"unreachable steps in the paper cell (place {args.place}): {unreachable} of 50")
    if args.place == "auto":
        print(f"placements keeping supports on the tables and bases clear: {feasible}")
    print(
        f"goals: fully reachable {'met' if result['goal_fully_reachable'] else 'NOT met'}, "
        f"design + plan < 2 s {'met' if result['goal_design_plan_under_2_s'] else 'NOT met'}"
    )


if __name__ == "__main__":
    main()
