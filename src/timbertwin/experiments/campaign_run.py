"""One stored campaign of a skill in the simulated cell: the one path.

``timbertwin campaign``, ``timbertwin demo`` and ``timbertwin serve`` run a campaign with
:func:`run_stored_campaign`: plan the poses, run (or resume) the executions in the
store, summarise, and optionally write the report.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any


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


def paper_verdict_thresholds(skill: Any) -> dict[str, float] | None:
    """The paper verdict's thresholds from the skill's replay average (None: no replay)."""
    import math

    from timbertwin.twin.evaluation import paper_thresholds

    f, m = skill.replay_mean_force_n, skill.replay_mean_torque_nm
    if not (math.isfinite(f) and math.isfinite(m) and f > 0 and m > 0):
        return None
    return paper_thresholds(f, m).to_dict()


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


def run_stored_campaign(
    skill: Any,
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
    on_result: Callable[[Any, Any], None] | None = None,
) -> dict[str, Any]:
    """Run (or resume) a campaign of ``skill`` and summarise it; returns the summary.

    ``on_result(spec, outcome)`` is called in this process as each execution is stored.
    """
    from timbertwin.experiments.campaign import CampaignConfig, plan_campaign, run_campaign
    from timbertwin.experiments.sim_executor import (
        SimExecutionSettings,
        make_sim_executor,
        reachable_filter,
    )
    from timbertwin.experiments.summary import summarize
    from timbertwin.store import open_store
    from timbertwin.twin.resume import sha256_of_json
    from timbertwin.twin.skill_services import thresholds_for

    name = name or f"{skill.name}-{profile}-n{n}-seed{seed}"
    settings = SimExecutionSettings(
        skill=skill.to_dict(),
        thresholds=thresholds_for(skill).to_dict(),
        paper_thresholds=paper_verdict_thresholds(skill),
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
            config,
            store,
            make_sim_executor(settings),
            specs=specs,
            progress=progress,
            on_result=on_result,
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
