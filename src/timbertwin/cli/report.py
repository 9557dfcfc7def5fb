"""``timbertwin report``: figures and a self-contained HTML page for a stored campaign."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from timbertwin.cli._common import add_db_option, add_json_option, output_dir, print_json


def add_parser(sub: Any) -> argparse.ArgumentParser:
    p: argparse.ArgumentParser = sub.add_parser(
        "report", help="figures and an HTML page for a stored campaign", description=__doc__
    )
    p.add_argument("campaign", help="name of the campaign in the database")
    add_db_option(p)
    p.add_argument(
        "--out", type=Path, default=None, help="output folder (default: timbertwin_out/report-NAME)"
    )
    p.add_argument(
        "--demo",
        type=Path,
        default=None,
        help="the demonstration (CSV/NPZ) to draw beside the executions (Figs. 9, 10), when "
        "the campaign was stored without one",
    )
    add_json_option(p)
    return p


def run(args: argparse.Namespace) -> int:
    from timbertwin.experiments.report import report_campaign
    from timbertwin.store import open_store

    out = output_dir(args.out or Path("timbertwin_out") / f"report-{args.campaign}")
    with open_store(args.db) as store:
        demo_id = None
        if args.demo is not None:
            from timbertwin.demo import load_demonstration
            from timbertwin.experiments.campaign_run import store_demonstration

            demo_id = store_demonstration(store, args.demo.stem, load_demonstration(args.demo))
        summary, paths = report_campaign(store, args.campaign, out, demonstration_id=demo_id)
    if args.json:
        print_json({"summary": summary, "files": {k: str(v) for k, v in paths.items()}})
        return 0
    print_summary(summary)
    print(f"report: {paths['report']}")
    return 0


def print_summary(summary: dict[str, Any]) -> None:
    """A few lines a person reads: success per arm, false accepts, peaks."""
    for arm, s in summary["arms"].items():
        lo, hi = s["success_ci95"]
        print(
            f"{arm:9s} placed {s['placed']:3d}/{s['n']:<3d} = {100 * s['success_rate']:5.1f} % "
            f"[95 % CI {100 * lo:.1f}–{100 * hi:.1f}], accepted by the twin {s['accepted']}, "
            f"false accepts {s['false_accepts']}, false rejects {s['confusion']['false_reject']}, "
            f"peak |F| median {s['peak_force_n_median']:.1f} N (max {s['peak_force_n_max']:.1f} N)"
        )
        if s["failures_by_cause"]:
            causes = ", ".join(f"{k} {v}" for k, v in s["failures_by_cause"].items())
            print(f"{'':9s} failures by cause: {causes}")
        others = [
            f"{name} accepts {v['accepted']} (false accepts {v['false_accepts']}, "
            f"false rejects {v['confusion']['false_reject']})"
            for name, v in s.get("verdicts", {}).items()
            if name in ("paper", "floor")
        ]
        if others:
            print(f"{'':9s} other verdicts: {'; '.join(others)}")
    r = summary.get("peak_force_ratio_adaptive_over_position")
    if r:
        print(f"peak force adaptive / position (paired median): {r['median']:.2f}")
    if summary.get("false_accepts_total"):
        print(
            f"!!! FALSE ACCEPTS: {summary['false_accepts_total']} (a stud judged placed is not) !!!"
        )
