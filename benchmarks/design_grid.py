"""Benchmark: how much of ``timbertwin design``'s documented parameter space works.

Sweeps the ranges of :data:`timbertwin.design.ranges.RANGES` (the ones ``--help`` and
docs/design.md state) and builds each point exactly as the command does
(:func:`timbertwin.cli.design.build`: net, studs, joints, plan, UR10e reach in the
default cell). Per point: valid (a plan), fully reachable (every step has a robot),
refused (a ``TimbertwinError``: its message's first clause is tallied) or a traceback
(any other exception: must be 0). Prints a table, or one JSON object with ``--json``.

Grids (per layout; subdivisions take every integer of their range in both):

* ``tuning`` — per layout and subdivisions n, the ends and the middle of each range:
  size × fan angle × offset at 3 levels, overhang at its default, plus the spans of
  size × fan angle passed as ``--span`` (default offset). The designer's constants are
  chosen on this grid (and the ranges on the tuning scan, docs/design.md).
* ``reporting`` — the same parameters at the quarter points (half a tuning step from
  the tuning levels), plus ``--random`` points drawn uniformly over every range
  (overhang included, a quarter of them as spans; ``--seed``): the share reported in
  BENCHMARKS.md.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import statistics
import time
import traceback
from collections import Counter
from typing import Any

import numpy as np

from timbertwin.design.ranges import RANGES, ParamRange


def _levels(r: ParamRange, grid: str) -> list[float]:
    if grid == "tuning":
        return [r.lo, 0.5 * (r.lo + r.hi), r.hi]
    return [r.lo + 0.25 * (r.hi - r.lo), r.lo + 0.75 * (r.hi - r.lo)]


def grid_points(grid: str, n_random: int, seed: int) -> list[dict[str, Any]]:
    """The design points of a grid: dicts of the command's arguments (flag units)."""
    from timbertwin.design.michell import hencky_net, spiral_net

    def span(layout: str, size: float, fan: float, n: int) -> float:
        make = hencky_net if layout == "hencky" else spiral_net
        return round(make(size, math.radians(fan), n).span_m, 3)

    pts: list[dict[str, Any]] = []
    for layout, per_n in RANGES.items():
        for n, rg in per_n.items():
            for size, fan, off in itertools.product(
                _levels(rg["size"], grid),
                _levels(rg["fan_angle_deg"], grid),
                _levels(rg["offset_mm"], grid),
            ):
                pts.append(
                    {"layout": layout, "size": size, "fan_angle": fan, "subdivisions": n}
                    | {"offset_mm": off}
                )
            # the span path: the spans of the same fan angles, solved back
            for size, fan in itertools.product(
                _levels(rg["size"], grid), _levels(rg["fan_angle_deg"], grid)
            ):
                s = span(layout, size, fan, n)
                pts.append({"layout": layout, "size": size, "span": s, "subdivisions": n})
    if grid == "reporting" and n_random > 0:
        rng = np.random.default_rng(seed)
        blocks = [(layout, n, rg) for layout, per_n in RANGES.items() for n, rg in per_n.items()]
        for _ in range(n_random):
            layout, n, rg = blocks[int(rng.integers(len(blocks)))]
            p: dict[str, Any] = {"layout": layout, "subdivisions": n}
            p["size"] = float(rng.uniform(rg["size"].lo, rg["size"].hi))
            p["offset_mm"] = float(rng.uniform(rg["offset_mm"].lo, rg["offset_mm"].hi))
            p["overhang_mm"] = float(rng.uniform(rg["overhang_mm"].lo, rg["overhang_mm"].hi))
            fan = float(rng.uniform(rg["fan_angle_deg"].lo, rg["fan_angle_deg"].hi))
            if rng.random() < 0.25:
                p["span"] = span(layout, p["size"], fan, n)
            else:
                p["fan_angle"] = fan
            pts.append(p)
    return pts


def _argv(p: dict[str, Any], place: str = "default") -> list[str]:
    argv = ["design", "--layout", p["layout"]]
    if place != "default":
        argv += ["--place", place]
    argv += ["--depth" if p["layout"] == "hencky" else "--support-radius", f"{p['size']:.6g}"]
    argv += ["--subdivisions", str(p["subdivisions"])]
    for key, flag in (
        ("fan_angle", "--fan-angle"),
        ("span", "--span"),
        ("offset_mm", "--offset-mm"),
        ("overhang_mm", "--overhang-mm"),
    ):
        if key in p:
            argv += [flag, f"{p[key]:.6g}"]
    return argv


def evaluate(
    p: dict[str, Any], parser: argparse.ArgumentParser, place: str = "default"
) -> dict[str, Any]:
    """Build one point as ``timbertwin design`` does; its outcome and time [s]."""
    from timbertwin.cli.design import build
    from timbertwin.errors import TimbertwinError

    args = parser.parse_args(_argv(p, place))
    t0 = time.perf_counter()
    out: dict[str, Any] = {"point": p, "argv": " ".join(_argv(p, place))}
    try:
        pd = build(args)
    except TimbertwinError as e:
        out.update(outcome="refused", reason=str(e))
    except Exception:  # the benchmark counts them: the goal is none
        out.update(outcome="traceback", reason=traceback.format_exc())
    else:
        bad = pd.plan.unreachable_steps
        out.update(outcome="reachable" if not bad else "unreachable", unreachable=len(bad))
        out["studs"] = len(pd.structure.studs)
    out["time_s"] = time.perf_counter() - t0
    return out


def _reason_key(msg: str) -> str:
    import re

    key = re.sub(r"S\d\d|J\d\d|-?\d+\.\d+|\d+", "#", msg.split(":")[0])
    return key[:90]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--grid", choices=("tuning", "reporting"), default="reporting")
    ap.add_argument("--random", type=int, default=60, help="random points (reporting grid)")
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--layout", choices=tuple(RANGES), default=None, help="only this layout")
    ap.add_argument("--show", action="store_true", help="print every point that fails")
    ap.add_argument(
        "--place", choices=("default", "auto"), default="default", help="timbertwin design --place"
    )
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()

    from timbertwin.cli import build_parser

    parser = build_parser()
    pts = grid_points(args.grid, args.random, args.seed)
    if args.layout:
        pts = [p for p in pts if p["layout"] == args.layout]
    results = [evaluate(p, parser, args.place) for p in pts]
    rows: dict[str, dict[str, Any]] = {}
    for name in [*RANGES, "all"]:
        rs = [r for r in results if name in ("all", r["point"]["layout"])]
        if not rs:
            continue
        c = Counter(r["outcome"] for r in rs)
        n = len(rs)
        rows[name] = {
            "points": n,
            "valid_share": round((c["reachable"] + c["unreachable"]) / n, 4),
            "fully_reachable_share": round(c["reachable"] / n, 4),
            "refused_share": round(c["refused"] / n, 4),
            "tracebacks": c["traceback"],
            "median_time_s": round(statistics.median(r["time_s"] for r in rs), 3),
            "max_time_s": round(max(r["time_s"] for r in rs), 3),
        }
    reasons = Counter(_reason_key(r["reason"]) for r in results if r["outcome"] == "refused")
    summary = {
        "grid": args.grid,
        "random": args.random if args.grid == "reporting" else 0,
        "seed": args.seed,
        "place": args.place,
        "rows": rows,
        "refusals": dict(reasons.most_common(8)),
    }
    if args.json:
        summary["failures"] = [
            {"argv": r["argv"], "outcome": r["outcome"], "reason": r.get("reason", "")[:300]}
            for r in results
            if r["outcome"] != "reachable"
        ]
        print(json.dumps(summary))
        return
    print(f"grid {args.grid} (random {summary['random']}, seed {args.seed})")
    print(
        f"{'layout':8} {'points':>6} {'valid':>7} {'reach':>7} {'refused':>8} "
        f"{'tracebk':>7} {'median s':>8} {'max s':>6}"
    )
    for name, r in rows.items():
        print(
            f"{name:8} {r['points']:6d} {100 * r['valid_share']:6.1f}% "
            f"{100 * r['fully_reachable_share']:6.1f}% {100 * r['refused_share']:7.1f}% "
            f"{r['tracebacks']:7d} {r['median_time_s']:8.3f} {r['max_time_s']:6.2f}"
        )
    print("refusals:")
    for k, v in reasons.most_common(8):
        print(f"  {v:4d}  {k}")
    if args.show:
        for r in results:
            if r["outcome"] != "reachable":
                print(f"{r['outcome']:11} {r['argv']}\n    {r.get('reason', '')[:400]}")


if __name__ == "__main__":
    main()
