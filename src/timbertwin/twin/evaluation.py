"""Evaluation of one skill execution (paper section 6.2): pose check and force check.

The twin knows only the nominal goal from the design. After an execution it compares
the final measured TCP pose with that goal, expressed in the joint frame (so that the
tolerance can be tight along the insertion direction and looser in the layer plane,
where the stud may legitimately end up displaced by a misplaced receiving stud), and
the peak measured wrench with a threshold derived from the demonstration replay's
average wrench (eq. 2). The verdict is one of :class:`Outcome`.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from timbertwin.errors import ConfigurationError
from timbertwin.spatial import FloatArray, Pose, quat_error


class Outcome(enum.StrEnum):
    """What the twin concludes about one execution."""

    SUCCESS = "success"
    POSE_ERROR = "pose_error"  # final pose too far from the goal (not seated)
    FORCE_EXCEEDED = "force_exceeded"  # wrench above the replay-derived threshold
    PROTECTIVE_STOP = "protective_stop"  # the controller stopped the arm
    NOT_LOCKED = "not_locked"  # the extraction probe was not held back
    MOVED_ON_RELEASE = "moved_on_release"  # localized after the release: no longer seated
    NOT_STARTED = "not_started"  # the robot could not start the skill (nothing was commanded)


@dataclass(frozen=True, kw_only=True)
class EvaluationThresholds:
    """Tolerances of the verdict.

    Attributes:
        in_plane_m: largest accepted final TCP error in the joint's layer plane (x, y) [m].
        depth_m: largest accepted error along the joint's normal (z, insertion depth) [m].
        yaw_rad: largest accepted rotation error about the joint normal [rad].
        tilt_rad: largest accepted rotation error about the in-plane axes [rad].
        force_n: largest accepted peak force magnitude [N].
        torque_nm: largest accepted peak torque magnitude [N·m].
    """

    in_plane_m: float = 0.004
    depth_m: float = 0.0015
    yaw_rad: float = float(np.deg2rad(2.0))
    tilt_rad: float = float(np.deg2rad(1.5))
    force_n: float = 60.0
    torque_nm: float = 6.0

    def __post_init__(self) -> None:
        for name in ("in_plane_m", "depth_m", "yaw_rad", "tilt_rad", "force_n", "torque_nm"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ConfigurationError(f"EvaluationThresholds.{name} must be > 0, got {v}")

    def to_dict(self) -> dict[str, float]:
        return {k: float(getattr(self, k)) for k in self.__dataclass_fields__}

    @classmethod
    def from_replay(
        cls,
        replay_wrench: ArrayLike,
        *,
        factor: float = 3.0,
        force_floor_n: float = 35.0,
        torque_floor_nm: float = 4.0,
        **tolerances: float,
    ) -> EvaluationThresholds:
        """Force and torque thresholds from the demonstration replay (eq. 2, section 6.2).

        ``threshold = max(factor * mean |F_replay|, floor)``: the paper defines the
        threshold "by the average force and torque of the demonstration replay"; the
        floor keeps a near-contact-free replay from giving a threshold below the
        sensor's noise (UR e-series: about ±5 N, ±0.2 N·m).

        The default floors (35 N / 4 N·m) were chosen on campaign data, between the
        placed adaptive studs' peaks and the lowest peak of a jammed position-control
        stud that would otherwise be accepted; with them the floors, not the replay
        average, decide, and one threshold serves both arms. The data and the
        alternatives tried: BENCHMARKS.md, "Campaign" (``python benchmarks/campaign.py``)
        and "Measured notes moved from docstrings".

        Args:
            replay_wrench: (T, 6) wrench_ext recorded while replaying the demonstration.
            factor: multiple of the average magnitude.
            force_floor_n: smallest force threshold [N].
            torque_floor_nm: smallest torque threshold [N·m].
            **tolerances: pose tolerances passed through (``in_plane_m=...``).
        """
        w = np.asarray(replay_wrench, dtype=np.float64)
        if w.ndim != 2 or w.shape[1] != 6 or w.shape[0] < 1:
            raise ConfigurationError(f"replay wrench must have shape (T, 6), got {w.shape}")
        if not np.all(np.isfinite(w)):
            raise ConfigurationError("replay wrench contains non-finite values")
        f_mean = float(np.mean(np.linalg.norm(w[:, :3], axis=1)))
        m_mean = float(np.mean(np.linalg.norm(w[:, 3:], axis=1)))
        return cls(
            force_n=max(factor * f_mean, force_floor_n),
            torque_nm=max(factor * m_mean, torque_floor_nm),
            **tolerances,
        )


@dataclass(frozen=True)
class Verdict:
    """The twin's judgement of one execution.

    Attributes:
        outcome: the first failed check, or SUCCESS.
        metrics: the numbers behind it (errors in mm and degrees, peaks in N and N·m).
        reasons: every failed check, human-readable.
    """

    outcome: Outcome
    metrics: dict[str, float] = field(default_factory=dict)
    reasons: tuple[str, ...] = ()

    @property
    def accepted(self) -> bool:
        return self.outcome is Outcome.SUCCESS

    def to_dict(self) -> dict[str, Any]:
        return {
            "outcome": self.outcome.value,
            "accepted": self.accepted,
            "metrics": dict(self.metrics),
            "reasons": list(self.reasons),
        }


def pose_error_in_joint(
    final_tcp: Pose, goal_tcp: Pose, T_world_joint: Pose
) -> tuple[FloatArray, FloatArray]:
    """Translation [m] and rotation-vector [rad] error of the final TCP, in the joint frame.

    Returns:
        ``(dp, dr)``: ``dp`` (3,) = R_joint^T (p_final - p_goal); ``dr`` (3,) = the
        rotation from goal to final, expressed in the joint frame.
    """
    R = T_world_joint.rotation_matrix
    dp = R.T @ (final_tcp.position - goal_tcp.position)
    dr_world = quat_error(final_tcp.quat_wxyz, goal_tcp.quat_wxyz)
    return np.asarray(dp, dtype=np.float64), np.asarray(R.T @ dr_world, dtype=np.float64)


def evaluate_execution(
    *,
    final_tcp: Pose,
    goal_tcp: Pose,
    T_world_joint: Pose,
    wrench_ext: ArrayLike,
    thresholds: EvaluationThresholds,
    protective_stop: bool = False,
) -> Verdict:
    """Pose check and force check of section 6.2.

    Args:
        final_tcp: measured ``T_world_tcp`` at the end of the execution.
        goal_tcp: nominal goal ``T_world_tcp`` from the design.
        T_world_joint: nominal joint frame (z = the layer normal).
        wrench_ext: (N, 6) measured wrench during the execution [N, N·m].
        thresholds: tolerances.
        protective_stop: the controller stopped during the execution.
    """
    w = np.asarray(wrench_ext, dtype=np.float64)
    if w.ndim != 2 or w.shape[1] != 6:
        raise ConfigurationError(f"wrench_ext must have shape (N, 6), got {w.shape}")
    dp, dr = pose_error_in_joint(final_tcp, goal_tcp, T_world_joint)
    peak_f = float(np.max(np.linalg.norm(w[:, :3], axis=1))) if len(w) else 0.0
    peak_m = float(np.max(np.linalg.norm(w[:, 3:], axis=1))) if len(w) else 0.0
    metrics = {
        "in_plane_error_mm": float(np.hypot(dp[0], dp[1]) * 1e3),
        "depth_error_mm": float(abs(dp[2]) * 1e3),
        "yaw_error_deg": float(np.rad2deg(abs(dr[2]))),
        "tilt_error_deg": float(np.rad2deg(np.hypot(dr[0], dr[1]))),
        # the components (signed): depth along the joint normal, the turn about the
        # joint's x (the neck axis of the cross-lap), the tilt about its y
        "depth_mm": float(dp[2] * 1e3),
        "turn_error_deg": float(np.rad2deg(dr[0])),
        "tilt_y_error_deg": float(np.rad2deg(dr[1])),
        "peak_force_n": peak_f,
        "peak_torque_nm": peak_m,
    }
    return judge_by_thresholds(metrics, thresholds, protective_stop=protective_stop)


def judge_by_thresholds(
    metrics: dict[str, float], thresholds: EvaluationThresholds, *, protective_stop: bool = False
) -> Verdict:
    """The decision of :func:`evaluate_execution` from its ``metrics`` alone (so stored
    executions can be judged again with other thresholds)."""
    peak_f, peak_m = metrics["peak_force_n"], metrics["peak_torque_nm"]
    reasons: list[str] = []
    first: Outcome | None = None
    if protective_stop:
        first = Outcome.PROTECTIVE_STOP
        reasons.append("protective stop during execution")
    force_bad = peak_f > thresholds.force_n or peak_m > thresholds.torque_nm
    if force_bad:
        first = first or Outcome.FORCE_EXCEEDED
        reasons.append(
            f"peak wrench {peak_f:.1f} N / {peak_m:.2f} N·m above threshold "
            f"{thresholds.force_n:.1f} N / {thresholds.torque_nm:.2f} N·m"
        )
    checks = [
        (metrics["in_plane_error_mm"], thresholds.in_plane_m * 1e3, "in-plane error", "mm"),
        (metrics["depth_error_mm"], thresholds.depth_m * 1e3, "depth error", "mm"),
        (metrics["yaw_error_deg"], float(np.rad2deg(thresholds.yaw_rad)), "yaw error", "°"),
        (metrics["tilt_error_deg"], float(np.rad2deg(thresholds.tilt_rad)), "tilt error", "°"),
    ]
    for value, limit, label, unit in checks:
        if value > limit:
            first = first or Outcome.POSE_ERROR
            reasons.append(f"{label} {value:.2f} {unit} above {limit:.2f} {unit}")
    return Verdict(first or Outcome.SUCCESS, dict(metrics), tuple(reasons))


#: The factor of the paper's force threshold on the replay's average (section 6.2 gives
#: no number): the noise of a UR e-series F/T sensor (about ±5 N) over the average.
PAPER_FORCE_FACTOR = 3.0


def paper_thresholds(
    replay_mean_force_n: float, replay_mean_torque_nm: float
) -> EvaluationThresholds:
    """The paper's evaluation as written (section 6.2): the threshold *from the replay's
    average* (``PAPER_FORCE_FACTOR`` times it, no floor), the default pose tolerances.

    The baseline verdict ``paper`` of a campaign; where it fails (the adaptive arm's
    contact forces are above three times the replay's average) is measured in
    BENCHMARKS.md, "Verdict".
    """
    for name, v in (("force", replay_mean_force_n), ("torque", replay_mean_torque_nm)):
        if not (np.isfinite(v) and v > 0):
            raise ConfigurationError(f"the replay's mean {name} must be > 0, got {v}")
    return EvaluationThresholds(
        force_n=PAPER_FORCE_FACTOR * float(replay_mean_force_n),
        torque_nm=PAPER_FORCE_FACTOR * float(replay_mean_torque_nm),
    )


@dataclass(frozen=True, kw_only=True)
class ProbeTolerances:
    """The pose checks of the probe verdict (:func:`evaluate_with_probe`), joint frame.

    Only what the TCP measures of the part's seat: the depth along the joint normal
    and the turn and tilt (the grasp offset and the receiving stud's misplacement are
    in the layer plane and about the normal, so the in-plane and yaw errors say little
    and are checked loosely). The earlier verdict's tolerances, kept, not re-chosen; checked
    on the tuning seeds 100 and 101 (docs/twin.md, "Tuning protocol").

    Attributes:
        depth_m: largest |depth error| along the joint normal [m].
        turn_rad: largest |turn error| about the joint's x axis (the neck) [rad].
        tilt_rad: largest |tilt error| about the joint's y axis [rad].
        in_plane_m: largest in-plane error [m].
        yaw_rad: largest yaw error about the normal [rad].
    """

    depth_m: float = 0.0015
    turn_rad: float = float(np.deg2rad(2.0))
    tilt_rad: float = float(np.deg2rad(1.5))
    in_plane_m: float = 0.004
    yaw_rad: float = float(np.deg2rad(2.0))

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ConfigurationError(f"ProbeTolerances.{name} must be > 0, got {v}")

    def to_dict(self) -> dict[str, float]:
        return {k: float(getattr(self, k)) for k in self.__dataclass_fields__}


def evaluate_with_probe(
    metrics: dict[str, float],
    probe: dict[str, Any] | None,
    tolerances: ProbeTolerances,
    *,
    protective_stop: bool = False,
) -> Verdict:
    """The twin's verdict: the seat by the TCP's pose and the interlock by the probe.

    Accept when the controller did not stop, the extraction probe was held back
    (``probe["blocked"]``, :func:`timbertwin.twin.probe.extraction_probe`), and the final
    pose's depth, turn, tilt, in-plane and yaw errors (``metrics`` of
    :func:`evaluate_execution`) are within ``tolerances``. No force threshold: a high
    contact force while inserting does not say the part is not placed; the probe says
    whether it is held. Works from stored numbers alone, so a campaign can be judged
    again with other tolerances without running it again.
    """
    reasons: list[str] = []
    first: Outcome | None = None
    if protective_stop:
        first = Outcome.PROTECTIVE_STOP
        reasons.append("protective stop during execution")
    if probe is None:
        first = first or Outcome.NOT_LOCKED
        reasons.append("no extraction probe")
    elif probe.get("error") or not probe.get("blocked"):
        first = first or Outcome.NOT_LOCKED
        peak, limit = float(probe.get("peak_force_n", 0.0)), float(probe.get("limit_n", 0.0))
        reasons.append(
            str(probe.get("error") or "")
            or f"the extraction probe was not held back (peak {peak:.1f} N of {limit:.1f} N)"
        )
    checks = [
        (abs(metrics["depth_mm"]), tolerances.depth_m * 1e3, "depth error", "mm"),
        (abs(metrics["turn_error_deg"]), float(np.rad2deg(tolerances.turn_rad)), "turn error", "°"),
        (
            abs(metrics["tilt_y_error_deg"]),
            float(np.rad2deg(tolerances.tilt_rad)),
            "tilt error",
            "°",
        ),
        (metrics["in_plane_error_mm"], tolerances.in_plane_m * 1e3, "in-plane error", "mm"),
        (metrics["yaw_error_deg"], float(np.rad2deg(tolerances.yaw_rad)), "yaw error", "°"),
    ]
    for value, limit, label, unit in checks:
        if value > limit:
            first = first or Outcome.POSE_ERROR
            reasons.append(f"{label} {value:.2f} {unit} above {limit:.2f} {unit}")
    out = {k: float(v) for k, v in metrics.items() if isinstance(v, int | float)}
    if probe is not None:
        out["probe_peak_force_n"] = float(probe.get("peak_force_n", float("nan")))
        out["probe_travel_mm"] = float(probe.get("travel_mm", float("nan")))
    return Verdict(first or Outcome.SUCCESS, out, tuple(reasons))


def with_localization(verdict: Verdict, check: Any) -> Verdict:
    """The verdict after the release: ``verdict`` (made before it), then the localization.

    ``check`` is a :class:`~timbertwin.twin.localization.LocalizationCheck` of the
    released stud (or its ``to_dict()``). A rejection before the release stands; an
    accepted stud whose measured turn or tilt left the guarded limits becomes
    :attr:`Outcome.MOVED_ON_RELEASE`.
    """
    c = check if isinstance(check, dict) else check.to_dict()
    dev = c.get("deviation", {})
    metrics = {
        **verdict.metrics,
        "localized_turn_deg": float(dev.get("turn_deg", float("nan"))),
        "localized_tilt_deg": float(
            np.hypot(dev.get("tilt_y_deg", float("nan")), dev.get("tilt_z_deg", float("nan")))
        ),
    }
    if not verdict.accepted or c.get("ok"):
        return Verdict(verdict.outcome, metrics, verdict.reasons)
    return Verdict(Outcome.MOVED_ON_RELEASE, metrics, tuple(c.get("reasons", ())))


@dataclass(frozen=True)
class GroundTruth:
    """What the physics knows: is the stud seated and locked (simulated cell only)."""

    seated: bool
    locked: bool
    position_error_m: float = float("nan")
    angle_error_rad: float = float("nan")

    @property
    def placed(self) -> bool:
        return self.seated and self.locked

    def to_dict(self) -> dict[str, Any]:
        return {
            "seated": self.seated,
            "locked": self.locked,
            "placed": self.placed,
            "position_error_mm": float(self.position_error_m * 1e3),
            "angle_error_deg": float(np.rad2deg(self.angle_error_rad)),
        }


def classify(verdict: Verdict, truth: GroundTruth | None) -> str:
    """``true_accept``, ``true_reject``, ``false_accept`` (the worst) or ``false_reject``.

    ``unknown`` when there is no ground truth (a real robot).
    """
    if truth is None:
        return "unknown"
    if verdict.accepted:
        return "true_accept" if truth.placed else "false_accept"
    return "false_reject" if truth.placed else "true_reject"
