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
import dataclasses
import time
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
        "--arms", default="adaptive,position", help="comma-separated: adaptive, position"
    )
    p.add_argument("--tilted-share", type=float, default=0.1, help="share tilted in six axes")
    p.add_argument("--report", type=Path, default=None, help="also write the report here")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_json_option(p)
    return p


def default_workspace(skill: Any, tilted_share: float = 0.1) -> Any:
    """The table area of the default cell, at the height the skill was taught."""
    import numpy as np

    from timbertwin.experiments.campaign import Workspace

    return Workspace(
        radius_min_m=0.55,
        radius_max_m=0.95,
        angle_min_rad=float(np.deg2rad(115.0)),
        angle_max_rad=float(np.deg2rad(245.0)),
        z_m=float(skill.T_world_joint_taught.position[2]),
        tilted_share=tilted_share,
    )


def run_campaign_cli(
    skill_path: Path,
    *,
    db: str | None,
    name: str | None = None,
    n: int = 100,
    profile: str = "paper",
    seed: int = 0,
    workers: int = 2,
    arms: tuple[str, ...] = ("adaptive", "position"),
    tilted_share: float = 0.1,
    demo_path: Path | None = None,
    demonstration_id: int | None = None,
    report_dir: Path | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """Run (or resume) a campaign and summarise it; returns the summary."""
    from timbertwin.experiments.campaign import CampaignConfig, plan_campaign, run_campaign
    from timbertwin.experiments.sim_executor import (
        SimExecutionSettings,
        make_sim_executor,
        reachable_filter,
    )
    from timbertwin.experiments.summary import summarize
    from timbertwin.store import open_store
    from timbertwin.twin.resume import sha256_of_json
    from timbertwin.twin.skill import load_skill
    from timbertwin.twin.skill_services import thresholds_for

    skill = load_skill(skill_path)
    name = name or f"{skill.name}-{profile}-n{n}-seed{seed}"
    settings = SimExecutionSettings(
        skill=skill.to_dict(), thresholds=thresholds_for(skill).to_dict()
    )
    config = CampaignConfig(
        name=name,
        n=n,
        profile=profile,
        seed=seed,
        arms=arms,
        workspace=default_workspace(skill, tilted_share),
        workers=workers,
        executor_sha256=sha256_of_json(dataclasses.asdict(settings)),
    )
    t0 = time.perf_counter()
    specs = plan_campaign(config, pose_ok=reachable_filter(skill))
    with open_store(db) as store:
        if demonstration_id is None and demo_path is not None:
            from timbertwin.demo import load_demonstration

            demonstration_id = store_demonstration(
                store, demo_path.stem, load_demonstration(demo_path)
            )
        cid = run_campaign(
            config, store, make_sim_executor(settings), specs=specs, progress=progress
        )
        executions = store.executions(cid)
        summary = summarize(executions)
        summary["campaign"] = {"name": name, "id": cid, "config": config.to_dict()}
        summary["wall_time_s"] = time.perf_counter() - t0
        summary["database"] = store.url
        store.finish_campaign(cid, summary)
        if report_dir is not None:
            from timbertwin.experiments.report import report_campaign

            _, paths = report_campaign(store, name, report_dir, demonstration_id=demonstration_id)
            summary["report"] = str(paths["report"])
    return summary


def store_demonstration(store: Any, name: str, demo: Any) -> int:
    """Store a :class:`~timbertwin.demo.Demonstration` (metadata + arrays); returns its id."""
    arrays = {"t": demo.t, "position": demo.position, "quat_wxyz": demo.quat_wxyz}
    if demo.joints is not None:
        arrays["joints"] = demo.joints
    if demo.wrench is not None:
        arrays["wrench"] = demo.wrench
    m = demo.metadata
    meta = {"source": m.source, "robot": m.robot, "frame": m.frame, "extra": dict(m.extra)}
    return int(store.add_demonstration(name, meta, arrays))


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
