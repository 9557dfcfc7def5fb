"""``timbertwin campaign``: N randomized executions of a skill over the workspace.

The paper's experiment (section 6): the learned insertion executed at joint poses
drawn over the reachable table area (yaw over the full circle, a share tilted in all
six axes), under a disturbance profile (``paper``: misplacement, grasp offset,
clearance and friction variation, F/T noise and drift; ``stress``: every range
doubled). Each execution runs with force adaptation and, as the ablation, in pure
position control, in parallel over the cores. Every execution is stored as it
finishes; running the same ``--name`` again resumes.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from timbertwin.cli._common import add_db_option, add_json_option, output_dir, print_json
from timbertwin.errors import ConfigurationError


def add_parser(sub: Any) -> argparse.ArgumentParser:
    p: argparse.ArgumentParser = sub.add_parser(
        "campaign",
        help="randomized executions of a skill over the workspace",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--skill", type=Path, required=True, help="skill.json from `timbertwin learn`")
    p.add_argument(
        "--demo", type=Path, default=None, help="the demonstration (drawn in the report)"
    )
    add_db_option(p)
    p.add_argument(
        "--name", default=None, help="campaign name (resume key; default from the options)"
    )
    p.add_argument("-n", "--n", type=int, default=100, help="executions per arm")
    p.add_argument("--profile", default="paper", help="disturbance profile: paper, stress, none")
    p.add_argument("--seed", type=int, default=0, help="seed of poses and disturbances")
    p.add_argument("--workers", type=int, default=2, help="worker processes")
    p.add_argument(
        "--arms",
        default="adaptive,position",
        help="comma-separated arms of the ablation: adaptive (coupling + press + hand-over), "
        "position (position control), coupling (the coupling alone), adaptive_paper "
        "(adaptive with the paper's modulation, eqs. 9-15)",
    )
    p.add_argument("--tilted-share", type=float, default=0.1, help="share tilted in six axes")
    p.add_argument("--report", type=Path, default=None, help="also write the report here")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_json_option(p)
    return p


def default_workspace(skill: Any, tilted_share: float = 0.1) -> Any:
    """The table area of the default cell (``experiments.campaign_run.default_workspace``)."""
    from timbertwin.experiments.campaign_run import default_workspace as workspace

    return workspace(skill, tilted_share)


def run_campaign_cli(skill_path: Path, **kwargs: Any) -> dict[str, Any]:
    """Run (or resume) a campaign of the skill file and summarise it; returns the summary.

    The keyword arguments are those of
    :func:`timbertwin.experiments.campaign_run.run_stored_campaign` (the same path as
    ``timbertwin serve``).
    """
    from timbertwin.experiments.campaign_run import run_stored_campaign
    from timbertwin.twin.skill import load_skill

    return run_stored_campaign(load_skill(skill_path), **kwargs)


def store_demonstration(store: Any, name: str, demo: Any) -> int:
    """Store a :class:`~timbertwin.demo.Demonstration` (metadata + arrays); returns its id."""
    from timbertwin.experiments.campaign_run import store_demonstration as store_demo

    return store_demo(store, name, demo)


def run(args: argparse.Namespace) -> int:
    from timbertwin.cli.report import print_summary

    arms = tuple(a.strip() for a in args.arms.split(",") if a.strip())
    if args.n < 1:
        raise ConfigurationError(f"-n must be >= 1, got {args.n}")
    if args.report is not None:
        output_dir(args.report, "--report")
    summary = run_campaign_cli(
        args.skill,
        db=args.db,
        name=args.name,
        n=args.n,
        profile=args.profile,
        seed=args.seed,
        workers=args.workers,
        arms=arms,
        tilted_share=args.tilted_share,
        demo_path=args.demo,
        report_dir=args.report,
        progress=not (args.no_progress or args.json),
    )
    if args.json:
        print_json(summary)
        return 0
    print_summary(summary)
    print(
        f"campaign {summary['campaign']['name']} in {summary['database']} "
        f"({summary['wall_time_s']:.0f} s)"
    )
    if "report" in summary:
        print(f"report: {summary['report']}")
    return 0
