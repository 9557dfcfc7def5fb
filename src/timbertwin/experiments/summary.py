"""Campaign totals: success with a Wilson interval, verdicts against ground truth, peaks.

Every stored execution carries the twin's own verdict (``verdict``) and, in
``metrics["verdicts"]``, every verdict it was judged by (``paper``: the paper's section
6.2 as written; ``floor``: the replay threshold with a 35 N floor; ``probe``: the twin's,
with the extraction probe). The summary counts each against the ground truth, per arm;
arms are compared paired (same poses, same disturbances) with the exact McNemar test.
Intervals: Wilson (``scipy.stats.binomtest``); for a count of zero, the one-sided
Clopper-Pearson upper bound.
"""

from __future__ import annotations

import itertools
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from timbertwin.experiments.stats import clopper_pearson_upper, paired_counts, proportion_ci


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
    verdicts: dict[str, dict[str, Any]]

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
            "false_accepts_upper95": clopper_pearson_upper(self.false_accepts, self.n)
            if self.n
            else float("nan"),
            "verdicts": {k: dict(v) for k, v in self.verdicts.items()},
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
    lo, hi = proportion_ci(placed, n) if n else (float("nan"), float("nan"))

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
        verdicts=_verdicts(executions),
    )


def _verdict_counts(pairs: Sequence[tuple[bool, bool]]) -> dict[str, Any]:
    """``(accepted, placed)`` pairs of one verdict: its confusion and rates."""
    n = len(pairs)
    c = Counter(
        ("true_accept" if p else "false_accept") if a else ("false_reject" if p else "true_reject")
        for a, p in pairs
    )
    placed = sum(p for _, p in pairs)
    accepted = sum(a for a, _ in pairs)
    conf = {k: c.get(k, 0) for k in ("true_accept", "true_reject", "false_accept", "false_reject")}
    return {
        "n": n,
        "accepted": accepted,
        "accept_rate": accepted / n if n else float("nan"),
        "accept_ci95": list(proportion_ci(accepted, n)) if n else [float("nan")] * 2,
        "confusion": conf,
        "false_accepts": conf["false_accept"],
        "false_accepts_upper95": clopper_pearson_upper(conf["false_accept"], n)
        if n
        else float("nan"),
        "false_reject_share_of_placed": conf["false_reject"] / placed if placed else float("nan"),
    }


def _verdicts(executions: Sequence[ExecutionLike]) -> dict[str, dict[str, Any]]:
    """Every verdict stored in ``metrics["verdicts"]``, counted against the ground truth
    (over the executions that have it); ``twin``: the stored verdict itself."""
    by_name: dict[str, list[tuple[bool, bool]]] = {"twin": []}
    for e in executions:
        placed = bool(e.ground_truth.get("placed"))
        by_name["twin"].append((bool(e.verdict.get("accepted")), placed))
        for name, v in (e.metrics.get("verdicts") or {}).items():
            by_name.setdefault(name, []).append((bool(v.get("accepted")), placed))
    return {k: _verdict_counts(v) for k, v in sorted(by_name.items())}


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
    out["paired"] = paired_comparisons(by_arm)
    out["by_tilt"] = by_tilt(by_arm)
    return out


#: The paired comparisons of the ablation: (arm, against).
COMPARISONS = (
    ("adaptive", "position"),
    ("coupling", "position"),
    ("adaptive", "coupling"),
    ("adaptive_paper", "adaptive"),
)


def paired_comparisons(by_arm: dict[str, list[ExecutionLike]]) -> dict[str, Any]:
    """Placed (ground truth) of two arms at the same indices: counts and exact McNemar p."""
    out: dict[str, Any] = {}
    for a, b in COMPARISONS:
        if a not in by_arm or b not in by_arm:
            continue
        pb = {e.index: bool(e.ground_truth.get("placed")) for e in by_arm[b]}
        pairs = [
            (bool(e.ground_truth.get("placed")), pb[e.index]) for e in by_arm[a] if e.index in pb
        ]
        if not pairs:
            continue
        res = paired_counts([x for x, _ in pairs], [y for _, y in pairs])
        out[f"{a}_vs_{b}"] = {"n_pairs": len(pairs), **res}
    return out


def tilt_deg(e: ExecutionLike) -> float:
    """The angle [deg] between the execution's joint normal and the world's vertical."""
    from timbertwin.spatial import Pose

    T = Pose.from_dict(e.request["T_world_joint"])
    return float(np.degrees(np.arccos(np.clip(T.rotation_matrix[2, 2], -1.0, 1.0))))


#: Edges of the tilt bins of :func:`by_tilt` [deg].
TILT_BINS_DEG = (0.0, 1e-6, 10.0, 15.0, 20.0, 90.0)


def by_tilt(by_arm: dict[str, list[ExecutionLike]]) -> dict[str, Any]:
    """Placed per arm in bins of the joint's tilt from the vertical."""
    out: dict[str, Any] = {}
    edges = TILT_BINS_DEG
    for arm, ex in sorted(by_arm.items()):
        rows = []
        for lo, hi in itertools.pairwise(edges):
            sel = [e for e in ex if e.request.get("T_world_joint") and lo <= tilt_deg(e) < hi]
            if not sel:
                continue
            k = sum(bool(e.ground_truth.get("placed")) for e in sel)
            rows.append({"tilt_deg": [lo, hi], "n": len(sel), "placed": k})
        out[arm] = rows
    return out
