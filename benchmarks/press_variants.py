"""Benchmark: how the press before the release changes the campaign (adaptive arm only).

Runs the adaptive arm of the benchmark campaign (same poses and disturbances as
``benchmarks/campaign.py`` for the same seed and profile) once per variant of
:class:`~timbertwin.experiments.sim_executor.SimExecutionSettings` and prints, per
variant: studs placed (ground truth after release), false accepts (their run indices),
false rejects, and the largest turn about the neck axis after the gripper opened
(among studs seated while held). Nothing is stored.

    python benchmarks/press_variants.py [--n 100] [--seed 0] [--profile paper]
        [--skill skill.json] [--variant '{"press_dither_n": 0, "press_s": 0.4}' ...]

Without ``--variant`` it compares the press without the dither (0.4 s, as measured
first) with the default press (1.5 s with the decaying dither).
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path
from typing import Any

DEFAULT_VARIANTS = ('{"press_dither_n": 0, "press_s": 0.4}', "{}")


def _one(args: tuple[Any, Any]) -> tuple[int, bool, dict[str, Any]]:
    from timbertwin.experiments.sim_executor import run_sim_execution

    settings, spec = args
    out = run_sim_execution(settings, spec)
    return spec.index, bool(out.verdict["accepted"]), out.ground_truth


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--n", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--profile", default="paper")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--skill", type=Path, default=None, help="reuse a skill file (skip teaching)")
    ap.add_argument("--variant", action="append", default=None, help="settings overrides (JSON)")
    args = ap.parse_args()

    from timbertwin.cli import main as cli
    from timbertwin.cli.campaign import default_workspace
    from timbertwin.experiments.campaign import CampaignConfig, plan_campaign
    from timbertwin.experiments.sim_executor import SimExecutionSettings, reachable_filter
    from timbertwin.twin.skill import load_skill
    from timbertwin.twin.skill_services import thresholds_for

    skill_path = args.skill
    if skill_path is None:  # the same teaching and learning as benchmarks/campaign.py
        tmp = Path(tempfile.mkdtemp(prefix="tt-bench-press-"))
        cli(["teach", "--out", str(tmp / "demo.csv"), "--seed", str(args.seed), "--json"])
        cli(["learn", str(tmp / "demo.csv"), "--out", str(tmp / "skill.json"), "--json"])
        skill_path = tmp / "skill.json"
    skill = load_skill(skill_path)
    config = CampaignConfig(
        name="press-variants",
        n=args.n,
        profile=args.profile,
        seed=args.seed,
        arms=("adaptive",),
        workspace=default_workspace(skill, 0.1),
        workers=args.workers,
    )
    specs = plan_campaign(config, pose_ok=reachable_filter(skill))
    print(f"{args.n} poses, profile {args.profile}, seed {args.seed}, adaptive arm\n")
    print(
        "| variant | placed | false accepts | false rejects "
        "| max roll after release [°] | wall [s] |"
    )
    print("| --- | --- | --- | --- | --- | --- |")
    for text in args.variant or DEFAULT_VARIANTS:
        overrides = json.loads(text)
        settings = SimExecutionSettings(
            skill=skill.to_dict(), thresholds=thresholds_for(skill).to_dict(), **overrides
        )
        t0 = time.perf_counter()
        with ProcessPoolExecutor(args.workers, mp_context=get_context("spawn")) as pool:
            res = list(pool.map(_one, [(settings, s) for s in specs]))
        wall = time.perf_counter() - t0
        placed = sum(bool(g["placed"]) for _, _, g in res)
        fa = [i for i, a, g in res if a and not g["placed"]]
        fr = sum(1 for _, a, g in res if not a and g["placed"])
        rolls = [abs(g["roll_after_release_deg"]) for _, _, g in res if g["seated_while_held"]]
        roll = f"{max(rolls):.2f}" if rolls else "-"
        label = text if text != "{}" else "default"
        print(
            f"| `{label}` | {placed}/{len(res)} | {len(fa)} {fa if fa else ''} | {fr} "
            f"| {roll} | {wall:.0f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
