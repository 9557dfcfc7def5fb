"""Benchmark: the paper's 100-execution campaign, both arms of the ablation, on this machine.

Teaches the joint (simulated operator), learns the skill, then runs N executions at
random poses with force adaptation and N in pure position control (paper profile),
in parallel over the workers, into a fresh SQLite database. Prints the wall time,
executions per second, ground-truth success with Wilson 95 % intervals, false
accepts, and the peak-force ratio adaptive / position (paired by pose).

    python benchmarks/campaign.py [--n 100] [--workers 2] [--profile paper] [--json]

Goals (issue 5): both arms of 100 executions in under 3 minutes on the 2-core machine;
adaptive success >= 93 % (aim 99 %); no false accept; peak force with adaptation
<= 70 % of the open-loop (position-control) execution at the same poses.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--n", type=int, default=100)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--profile", default="paper")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--skill", type=Path, default=None, help="reuse a skill file (skip teaching)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()

    from timbertwin.cli import main as cli

    tmp = Path(tempfile.mkdtemp(prefix="tt-bench-campaign-"))
    t0 = time.perf_counter()
    skill = args.skill
    if skill is None:
        cli(["teach", "--out", str(tmp / "demo.csv"), "--seed", str(args.seed), "--json"])
        cli(["learn", str(tmp / "demo.csv"), "--out", str(tmp / "skill.json"), "--json"])
        skill = tmp / "skill.json"
    t_teach = time.perf_counter() - t0

    from timbertwin.cli.campaign import run_campaign_cli

    t1 = time.perf_counter()
    s = run_campaign_cli(
        skill,
        db=f"sqlite:///{tmp / 'bench.db'}",
        n=args.n,
        profile=args.profile,
        seed=args.seed,
        workers=args.workers,
        progress=not args.json,
    )
    wall = time.perf_counter() - t1
    arms = s["arms"]
    ratio = s.get("peak_force_ratio_adaptive_over_position", {}).get("median", float("nan"))
    out = {
        "n_per_arm": args.n,
        "workers": args.workers,
        "profile": args.profile,
        "teach_and_learn_s": t_teach,
        "campaign_wall_s": wall,
        "executions_per_s": (args.n * len(arms)) / wall,
        "success_adaptive": arms.get("adaptive", {}).get("success_rate"),
        "success_adaptive_ci95": arms.get("adaptive", {}).get("success_ci95"),
        "success_position": arms.get("position", {}).get("success_rate"),
        "success_position_ci95": arms.get("position", {}).get("success_ci95"),
        "false_accepts_total": s["false_accepts_total"],
        "false_rejects_adaptive": arms.get("adaptive", {}).get("confusion", {}).get("false_reject"),
        "peak_force_n_median_adaptive": arms.get("adaptive", {}).get("peak_force_n_median"),
        "peak_force_n_median_position": arms.get("position", {}).get("peak_force_n_median"),
        "peak_force_ratio_adaptive_over_position_median": ratio,
        "failures_adaptive": arms.get("adaptive", {}).get("failures_by_cause"),
        "failures_position": arms.get("position", {}).get("failures_by_cause"),
    }
    if args.json:
        print(json.dumps(out))
        return
    print(f"\n{'quantity':48s} value")
    for k, v in out.items():
        if isinstance(v, float):
            v = f"{v:.3f}"
        print(f"{k:48s} {v}")


if __name__ == "__main__":
    main()
