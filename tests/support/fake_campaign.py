"""A fast, deterministic stand-in for the simulated execution (for campaign plumbing tests)."""

import time

import numpy as np

from timbertwin.experiments.campaign import ExecutionOutcome, ExecutionSpec


def fake_executor(spec: ExecutionSpec) -> ExecutionOutcome:
    rng = np.random.default_rng(spec.seed)
    u = rng.uniform()
    placed = u < (0.95 if spec.arm == "adaptive" else 0.6)
    peak = float(rng.uniform(5, 20) * (1.0 if spec.arm == "adaptive" else 2.0))
    return ExecutionOutcome(
        verdict={"outcome": "success" if placed else "force_exceeded", "accepted": placed},
        ground_truth={"seated": placed, "locked": placed, "placed": placed},
        metrics={"peak_force_n": peak, "peak_torque_nm": peak / 10},
        timeseries={"t": np.linspace(0, 1, 11), "wrench_ext": np.zeros((11, 6))},
    )


def slow_fake_executor(spec: ExecutionSpec) -> ExecutionOutcome:
    time.sleep(0.05)
    return fake_executor(spec)
