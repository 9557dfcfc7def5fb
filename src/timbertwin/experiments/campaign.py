"""Randomized campaigns: N executions of a skill over the workspace (paper section 6).

A campaign is planned entirely from its seed: the joint poses (over the reachable
table area, yaw over the full circle, a share tilted in all six axes like the paper's
executions 1 and 4) and, per execution, one draw of the disturbance profile. Every
execution is run in each *arm* of the ablation (``adaptive``: the skill with the PI
force coupling; ``position``: the same skill in pure position control) with the same
pose and the same disturbances, so that the arms are paired.

Executions run in worker processes; the parent writes each one to the store as soon
as it finishes (one transaction each), so a crash or Ctrl-C loses nothing already
finished, and running the same campaign again resumes where it stopped.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing as mp
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from timbertwin.errors import ConfigurationError
from timbertwin.spatial import Pose, quat_mul, quat_wxyz_from_axis_angle
from timbertwin.twin.resume import check_resumable
from timbertwin.twin.sim.profiles import Disturbance, get_profile

#: The arms of the ablation (``timbertwin.experiments.sim_executor.ARM_SETUPS`` says what
#: each runs); a campaign runs a subset, by default :data:`DEFAULT_ARMS`.
ARMS = ("adaptive", "position", "coupling", "adaptive_paper")
DEFAULT_ARMS = ("adaptive", "position")

#: The tuning protocol (docs/twin.md, "Tuning protocol"): every tuned constant of the
#: execution and the verdict was chosen on campaigns at these seeds only; reported numbers
#: (BENCHMARKS.md, "Verdict") come from :data:`REPORTING_SEEDS`, never used to choose
#: anything. Seed 0 is the demo's default, on which the earlier constants were chosen.
TUNING_SEEDS = (0, 100, 101)
REPORTING_SEEDS = (301, 302, 303, 304, 305)
#: Reporting seeds that have been *seen*: run once on the verdict before the vision
#: localization (:mod:`timbertwin.twin.localization`), whose one stress false accept (a
#: stud turned on release) is why the localization was added. They chose nothing, but
#: the verdict's design now knows them, so its numbers come from the fresh
#: :data:`REPORTING_SEEDS`; these are kept for the record (BENCHMARKS.md, "Verdict").
SEEN_REPORTING_SEEDS = (201, 202, 203, 204, 205)

#: What identifies a campaign when it is resumed (the number of workers may change).
RESUME_KEYS = ("n", "profile", "seed", "arms", "workspace", "executor_sha256")


@dataclass(frozen=True, kw_only=True)
class Workspace:
    """Where joints are placed: an annulus of the table around the robot base.

    Attributes:
        radius_min_m, radius_max_m: distance of the joint centre from the base axis [m].
        angle_min_rad, angle_max_rad: bearing of the joint centre about the base [rad].
        z_m: height of the joint frame above the table-top reference [m].
        tilted_share: fraction of executions tilted in all six axes.
        tilt_max_rad: largest roll / pitch of a tilted joint [rad].
        tilted_dz_m: largest extra height of a tilted joint [m].
    """

    radius_min_m: float = 0.55
    radius_max_m: float = 0.95
    angle_min_rad: float = float(np.deg2rad(-150.0))
    angle_max_rad: float = float(np.deg2rad(-30.0))
    z_m: float = 0.0
    tilted_share: float = 0.1
    tilt_max_rad: float = float(np.deg2rad(15.0))
    tilted_dz_m: float = 0.10

    def __post_init__(self) -> None:
        if not 0 < self.radius_min_m < self.radius_max_m:
            raise ConfigurationError("workspace needs 0 < radius_min_m < radius_max_m")
        if not self.angle_min_rad < self.angle_max_rad:
            raise ConfigurationError("workspace needs angle_min_rad < angle_max_rad")
        if not 0.0 <= self.tilted_share <= 1.0:
            raise ConfigurationError(f"tilted_share must be in [0, 1], got {self.tilted_share}")

    def to_dict(self) -> dict[str, float]:
        return {k: float(getattr(self, k)) for k in self.__dataclass_fields__}

    def draw(self, rng: np.random.Generator) -> tuple[Pose, bool]:
        """One joint pose ``T_world_joint`` and whether it is tilted."""
        # uniform over the annulus area
        r = np.sqrt(rng.uniform(self.radius_min_m**2, self.radius_max_m**2))
        a = rng.uniform(self.angle_min_rad, self.angle_max_rad)
        yaw = rng.uniform(0.0, 2 * np.pi)
        tilted = bool(rng.uniform() < self.tilted_share)
        q = quat_wxyz_from_axis_angle([0, 0, 1], yaw)
        z = self.z_m
        if tilted:
            roll, pitch = rng.uniform(-self.tilt_max_rad, self.tilt_max_rad, 2)
            q = quat_mul(
                quat_mul(
                    quat_wxyz_from_axis_angle([1, 0, 0], roll),
                    quat_wxyz_from_axis_angle([0, 1, 0], pitch),
                ),
                q,
            )
            z += rng.uniform(0.0, self.tilted_dz_m)
        return Pose([r * np.cos(a), r * np.sin(a), z], q), tilted


@dataclass(frozen=True, kw_only=True)
class CampaignConfig:
    """A campaign: ``n`` executions under ``profile`` in each arm, planned from ``seed``."""

    name: str
    n: int = 100
    profile: str = "paper"
    seed: int = 0
    arms: tuple[str, ...] = DEFAULT_ARMS
    workspace: Workspace = field(default_factory=Workspace)
    workers: int = 2
    #: SHA-256 of what each execution runs (for the simulated cell: the skill and the
    #: execution settings), part of the resume key; "" when not known.
    executor_sha256: str = ""

    def __post_init__(self) -> None:
        if not self.name:
            raise ConfigurationError("a campaign needs a name")
        if self.n < 1:
            raise ConfigurationError(f"a campaign needs n >= 1 executions, got {self.n}")
        get_profile(self.profile)
        bad = [a for a in self.arms if a not in ARMS]
        if bad or not self.arms:
            raise ConfigurationError(f"arms must be a non-empty subset of {ARMS}, got {self.arms}")
        if self.workers < 1:
            raise ConfigurationError(f"workers must be >= 1, got {self.workers}")

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "n": self.n,
            "profile": self.profile,
            "seed": self.seed,
            "arms": list(self.arms),
            "workspace": self.workspace.to_dict(),
            "workers": self.workers,
            "executor_sha256": self.executor_sha256,
        }


@dataclass(frozen=True, eq=False)
class ExecutionSpec:
    """Everything one execution needs, picklable for a worker process."""

    index: int
    arm: str
    T_world_joint: Pose
    tilted: bool
    disturbance: Disturbance
    seed: int

    def request_dict(self) -> dict[str, Any]:
        return {
            "index": self.index,
            "arm": self.arm,
            "T_world_joint": self.T_world_joint.to_dict(),
            "tilted": self.tilted,
            "disturbance": self.disturbance.to_dict(),
            "seed": self.seed,
        }


@dataclass(frozen=True)
class ExecutionOutcome:
    """What an executor returns for one spec; dicts are JSON-able."""

    verdict: dict[str, Any]
    ground_truth: dict[str, Any]
    metrics: dict[str, Any]
    timeseries: dict[str, np.ndarray] | None = None


Executor = Callable[[ExecutionSpec], ExecutionOutcome]
PoseFilter = Callable[[Pose], bool]


def plan_campaign(
    config: CampaignConfig, *, pose_ok: PoseFilter | None = None, max_draws: int = 100_000
) -> list[ExecutionSpec]:
    """All execution specs of a campaign, deterministic in ``config.seed``.

    Args:
        config: the campaign.
        pose_ok: optional filter (e.g. every pose of the re-posed skill reachable);
            rejected poses are redrawn from the same stream.
        max_draws: give up after this many pose draws.
    """
    profile = get_profile(config.profile)
    ss = np.random.SeedSequence(config.seed)
    pose_rng, dist_rng, seed_rng = (np.random.default_rng(s) for s in ss.spawn(3))
    specs: list[ExecutionSpec] = []
    draws = 0
    for i in range(config.n):
        while True:
            draws += 1
            if draws > max_draws:
                raise ConfigurationError(
                    f"could not draw {config.n} reachable joint poses in {max_draws} tries: "
                    "the workspace is mostly unreachable"
                )
            pose, tilted = config.workspace.draw(pose_rng)
            if pose_ok is None or pose_ok(pose):
                break
        dist = profile.draw(dist_rng)
        seed = int(seed_rng.integers(0, 2**31 - 1))
        specs.extend(ExecutionSpec(i, arm, pose, tilted, dist, seed) for arm in config.arms)
    return specs


class CampaignStore(Protocol):
    """The part of :class:`timbertwin.store.Store` a campaign uses."""

    def find_campaign(self, name: str) -> Any: ...

    def create_campaign(
        self, name: str, config: dict[str, Any], seed: int, n_planned: int
    ) -> int: ...

    def completed_executions(self, campaign_id: int) -> set[tuple[int, str]]: ...

    def add_execution(self, campaign_id: int, index: int, arm: str, **kw: Any) -> int: ...

    def add_event(
        self,
        kind: str,
        message: str,
        data: Mapping[str, Any] | None = None,
        campaign_id: int | None = None,
        execution_id: int | None = None,
        assembly_id: int | None = None,
    ) -> Any: ...


def _call(executor: Executor, spec: ExecutionSpec) -> tuple[ExecutionSpec, ExecutionOutcome]:
    return spec, executor(spec)


def run_campaign(
    config: CampaignConfig,
    store: Any,
    executor: Executor,
    *,
    specs: Iterable[ExecutionSpec] | None = None,
    progress: bool = True,
    on_result: Callable[[ExecutionSpec, ExecutionOutcome], None] | None = None,
) -> int:
    """Run (or resume) a campaign; returns the campaign id in the store.

    ``store`` is a :class:`timbertwin.store.Store` (or anything with the methods of
    :class:`CampaignStore`).

    Already stored executions are skipped. ``executor`` must be a picklable,
    module-level function when ``config.workers > 1`` (it runs in worker processes).
    """
    campaign_id = _open_campaign(config, store)
    done = store.completed_executions(campaign_id)
    todo = [
        s
        for s in (specs if specs is not None else plan_campaign(config))
        if (s.index, s.arm) not in done
    ]
    total = config.n * len(config.arms)
    store.add_event(
        "campaign",
        "resumed" if done else "started",
        {"done": len(done), "todo": len(todo), "total": total},
        campaign_id=campaign_id,
    )
    bar = _progress(total=total, initial=len(done), enabled=progress, desc=config.name)

    def record(spec: ExecutionSpec, out: ExecutionOutcome) -> None:
        _record_execution(store, campaign_id, spec, out)
        if on_result is not None:
            on_result(spec, out)
        bar.update(1)

    try:
        _run_specs(executor, todo, config.workers, record)
    finally:
        bar.close()
    return campaign_id


def _open_campaign(config: CampaignConfig, store: Any) -> int:
    """The id of campaign ``config.name``: created, or found and checked to be resumable."""
    existing = store.find_campaign(config.name)
    if existing is None:
        return int(
            store.create_campaign(
                config.name, config.to_dict(), seed=config.seed, n_planned=config.n
            )
        )
    check_resumable(
        "campaign",
        config.name,
        existing.config,
        config.to_dict(),
        keys=RESUME_KEYS,
        labels={"executor_sha256": "what each execution runs (the skill, the settings)"},
        proceed="choose another --name to start a new campaign",
    )
    return int(existing.id)


def _record_execution(
    store: Any, campaign_id: int, spec: ExecutionSpec, out: ExecutionOutcome
) -> None:
    """Store one execution; a false accept is also stored as an event."""
    store.add_execution(
        campaign_id,
        spec.index,
        spec.arm,
        request=spec.request_dict(),
        verdict=out.verdict,
        ground_truth=out.ground_truth,
        metrics=out.metrics,
        timeseries=out.timeseries,
    )
    if out.verdict.get("accepted") and not out.ground_truth.get("placed", True):
        store.add_event(
            "false_accept",
            f"FALSE ACCEPT: execution {spec.index} ({spec.arm}) judged placed but is not",
            {"index": spec.index, "arm": spec.arm},
            campaign_id=campaign_id,
        )


def _run_specs(
    executor: Executor,
    todo: list[ExecutionSpec],
    workers: int,
    record: Callable[[ExecutionSpec, ExecutionOutcome], None],
) -> None:
    """Execute ``todo`` in this process (one worker) or in ``workers`` spawned processes,
    recording each outcome as it arrives; the pending ones are cancelled on an error."""
    if workers == 1 or len(todo) <= 1:
        for spec in todo:
            record(spec, executor(spec))
        return
    ctx = mp.get_context("spawn")
    with cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        futures = [pool.submit(_call, executor, s) for s in todo]
        try:
            for fut in cf.as_completed(futures):
                spec, out = fut.result()
                record(spec, out)
        except BaseException:
            for f in futures:
                f.cancel()
            raise


class _NoBar:
    def update(self, n: int) -> None:
        pass

    def close(self) -> None:
        pass


def _progress(*, total: int, initial: int, enabled: bool, desc: str) -> Any:
    if not enabled:
        return _NoBar()
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - tqdm is in the cli extra
        return _NoBar()
    return tqdm(total=total, initial=initial, desc=desc, unit="exec", dynamic_ncols=True)
