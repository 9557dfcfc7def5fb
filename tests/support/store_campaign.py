"""A fake campaign written straight to a store (for the crash and resume tests).

A deterministic stand-in for the simulated executions; a subprocess runs it too.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from timbertwin.store import Store

SEED = 1234
N_RUNS = 10
ARMS = ("adaptive", "open_loop")
CAMPAIGN = "fake-campaign"


def fake_execution(seed: int, index: int, arm: str) -> dict[str, Any]:
    """A deterministic stand-in for one simulated execution.

    Each (index, arm) draws from its own generator seeded by (seed, index, arm), so a
    resumed campaign produces exactly what an uninterrupted one would.
    """
    rng = np.random.default_rng([seed, index, ARMS.index(arm)])
    error_m = abs(rng.normal(0.0, 0.002 if arm == "adaptive" else 0.004))
    wrench = rng.normal(0.0, 5.0, size=(200, 6))
    peak_force_n = float(np.max(np.linalg.norm(wrench[:, :3], axis=1)))
    return {
        "request": {"goal_position": rng.uniform(-0.3, 0.3, size=3), "index": index},
        "verdict": {"success": bool(error_m < 0.003)},
        "ground_truth": {"misplacement_m": rng.normal(0.0, 0.001, size=3)},
        "metrics": {"final_error_m": error_m, "peak_force_n": peak_force_n},
        "timeseries": {"t": np.arange(200) * 0.002, "wrench_ext": wrench},
    }


def run_fake_campaign(
    store: Store,
    *,
    name: str = CAMPAIGN,
    seed: int = SEED,
    progress: Callable[[int, str], None] | None = None,
) -> int:
    """Run (or resume) the fake campaign: skip what is stored, store the rest."""
    found = store.find_campaign(name)
    if found is None:
        campaign_id = store.create_campaign(
            name, {"arms": list(ARMS)}, seed=seed, n_planned=N_RUNS * len(ARMS)
        )
    else:
        campaign_id = found.id
        store.add_event("resume", f"resuming {name}", campaign_id=campaign_id)
    done = store.completed_executions(campaign_id)
    for index in range(N_RUNS):
        for arm in ARMS:
            if (index, arm) in done:
                continue
            result = fake_execution(seed, index, arm)
            execution_id = store.add_execution(campaign_id, index, arm, **result)
            store.add_event("executed", f"{index} {arm}", execution_id=execution_id)
            if progress is not None:
                progress(index, arm)
    summary = store.campaign_summary(campaign_id)
    store.finish_campaign(campaign_id, {"n_success_by_arm": summary.n_success_by_arm})
    return campaign_id
