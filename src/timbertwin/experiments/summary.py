"""Campaign totals: success with a Wilson interval, verdicts against ground truth, peaks."""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from timbertwin.experiments.stats import wilson_interval


class ExecutionLike(Protocol):
    """What a summary reads of a stored execution (read-only)."""

    @property
    def index(self) -> int: ...

    @property
    def arm(self) -> str: ...

    @property
    def request(self) -> dict[str, Any]: ...

    @property
    def verdict(self) -> dict[str, Any]: ...

    @property
    def ground_truth(self) -> dict[str, Any]: ...

    @property
    def metrics(self) -> dict[str, Any]: ...


def _classify(verdict: dict[str, Any], truth: dict[str, Any]) -> str:
    accepted = bool(verdict.get("accepted"))
    placed = bool(truth.get("placed"))
    if accepted:
        return "true_accept" if placed else "false_accept"
    return "false_reject" if placed else "true_reject"


@dataclass(frozen=True)
class ArmSummary:
    """Totals of one arm of the ablation."""

    arm: str
    n: int
    placed: int  # ground truth: seated and locked
    accepted: int  # the twin's verdict
    success_rate: float
    success_ci95: tuple[float, float]
    confusion: dict[str, int]
    failures_by_cause: dict[str, int]
    peak_force_n_median: float
    peak_force_n_max: float
    peak_torque_nm_median: float
    peak_torque_nm_max: float

    @property
    def false_accepts(self) -> int:
        return self.confusion.get("false_accept", 0)

    def to_dict(self) -> dict[str, Any]:
        return {
            "arm": self.arm,
            "n": self.n,
            "placed": self.placed,
            "accepted": self.accepted,
            "success_rate": self.success_rate,
            "success_ci95": list(self.success_ci95),
            "confusion": dict(self.confusion),
            "false_accepts": self.false_accepts,
            "failures_by_cause": dict(self.failures_by_cause),
            "peak_force_n_median": self.peak_force_n_median,
            "peak_force_n_max": self.peak_force_n_max,
            "peak_torque_nm_median": self.peak_torque_nm_median,
            "peak_torque_nm_max": self.peak_torque_nm_max,
        }


def summarize_arm(arm: str, executions: Sequence[ExecutionLike]) -> ArmSummary:
    """Totals over the executions of one arm (ground truth decides success)."""
    n = len(executions)
    placed = sum(bool(e.ground_truth.get("placed")) for e in executions)
    accepted = sum(bool(e.verdict.get("accepted")) for e in executions)
    confusion = Counter(_classify(e.verdict, e.ground_truth) for e in executions)
    causes = Counter(
        str(e.ground_truth.get("cause") or e.verdict.get("outcome") or "unknown")
        for e in executions
        if not e.ground_truth.get("placed")
    )
    pf = np.array([float(e.metrics.get("peak_force_n", np.nan)) for e in executions])
    pm = np.array([float(e.metrics.get("peak_torque_nm", np.nan)) for e in executions])
    lo, hi = wilson_interval(placed, n) if n else (float("nan"), float("nan"))

    def stat(a: np.ndarray, fn: Any) -> float:
        a = a[np.isfinite(a)]
        return float(fn(a)) if a.size else float("nan")

    return ArmSummary(
        arm=arm,
        n=n,
        placed=placed,
        accepted=accepted,
        success_rate=placed / n if n else float("nan"),
        success_ci95=(lo, hi),
        confusion={
            k: confusion.get(k, 0)
            for k in ("true_accept", "true_reject", "false_accept", "false_reject")
        },
        failures_by_cause=dict(sorted(causes.items())),
        peak_force_n_median=stat(pf, np.median),
        peak_force_n_max=stat(pf, np.max),
        peak_torque_nm_median=stat(pm, np.median),
        peak_torque_nm_max=stat(pm, np.max),
    )


def summarize(executions: Iterable[ExecutionLike]) -> dict[str, Any]:
    """Per-arm totals, and the paired peak-force ratio adaptive / position."""
    by_arm: dict[str, list[ExecutionLike]] = {}
    for e in executions:
        by_arm.setdefault(e.arm, []).append(e)
    out: dict[str, Any] = {
        "arms": {a: summarize_arm(a, ex).to_dict() for a, ex in sorted(by_arm.items())}
    }
    if "adaptive" in by_arm and "position" in by_arm:
        pos = {e.index: float(e.metrics.get("peak_force_n", np.nan)) for e in by_arm["position"]}
        ratios = [
            float(e.metrics.get("peak_force_n", np.nan)) / pos[e.index]
            for e in by_arm["adaptive"]
            if e.index in pos and pos[e.index] > 0
        ]
        r = np.array([x for x in ratios if np.isfinite(x)])
        out["peak_force_ratio_adaptive_over_position"] = {
            "median": float(np.median(r)) if r.size else float("nan"),
            "mean": float(np.mean(r)) if r.size else float("nan"),
            "n_pairs": int(r.size),
        }
    out["false_accepts_total"] = sum(a["false_accepts"] for a in out["arms"].values())
    return out
