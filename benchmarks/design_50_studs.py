"""Benchmark: a 50-stud Michell truss with meshes, collision-checked plan and drawing.

The former default of ``timbertwin design`` (Hencky net on two wall pins, depth 2.2 m,
fan angle 50°, 4 subdivisions: 50 studs, 81 joints; ``timbertwin design --depth 2.2
--fan-angle 50 --subdivisions 4 --offset-mm 55``), in the paper cell (slab on 100 mm
supports, table plane checked), timed phase by phase over ``--repeat`` runs; medians
are reported. Reachability uses the UR10e inverse kinematics unless ``--no-robots``
(this truss is larger than the two robots reach: the unreachable steps are counted).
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


def run_once(out: Path, robots: bool) -> dict[str, float]:
    """One run; phase times [s] and the number of unreachable steps."""
    from timbertwin.cli.design import ur10e_reach
    from timbertwin.design.drawing import draw_truss
    from timbertwin.design.fabrication import write_fabrication_table, write_meshes
    from timbertwin.design.michell import hencky_net
    from timbertwin.design.planner import plan_design
    from timbertwin.design.reciprocal import reciprocal_structure

    t = [time.perf_counter()]
    rs = reciprocal_structure(hencky_net(2.2, math.radians(50), 4))
    t.append(time.perf_counter())
    pd = plan_design(rs, reach=ur10e_reach() if robots else None)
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
        "unreachable_steps": float(len(pd.plan.unreachable_steps)),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--no-robots", action="store_true", help="skip the UR10e reach check")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    t0 = time.perf_counter()
    import matplotlib  # noqa: F401  (import cost reported separately)

    import timbertwin.design.planner  # noqa: F401

    import_s = time.perf_counter() - t0
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.repeat):
            runs.append(run_once(Path(tmp), not args.no_robots))
    unreachable = int(runs[0].pop("unreachable_steps"))
    for r in runs[1:]:
        r.pop("unreachable_steps")
    med = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
    result = {
        "studs": 50,
        "repeat": args.repeat,
        "robots": not args.no_robots,
        "import_s": round(import_s, 3),
        **{f"median_{k}": round(v, 3) for k, v in med.items()},
        "min_total_s": round(min(r["total_s"] for r in runs), 3),
        "unreachable_steps": unreachable,
    }
    if args.json:
        print(json.dumps(result))
        return
    print(f"50-stud design, {args.repeat} runs, robots={'UR10e IK' if result['robots'] else 'off'}")
    print(f"{'phase':<24}{'median [s]':>12}")
    for k, v in med.items():
        print(f"{k:<24}{v:>12.3f}")
    print(f"{'(imports, once)':<24}{import_s:>12.3f}")
    print(f"unreachable steps in the paper cell: {unreachable} of 50")


if __name__ == "__main__":
    main()
