"""Frozen records returned by the store: plain values, detached from any session.

JSON payloads come back as the dicts and lists that were stored (non-finite floats
restored, arrays as lists); time series come back as dicts of numpy arrays with the
dtype and shape they were stored with.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from datetime import datetime
from typing import Any

from timbertwin.errors import StoreError
from timbertwin.store._timeseries import Timeseries, decode_timeseries

COMPLETED_STEP_STATUSES = frozenset({"done", "assisted", "handed_over"})
"""Step statuses that :meth:`Store.completed_steps` counts as completed by default: the
stud is in place, inserted by the robot (``"done"``), with the human's help in
collaboration mode (``"assisted"``), or handed over to the human (``"handed_over"``).
Any other status (``"failed"``, ...) means the step is run again on resume."""


def _check_id(name: str, value: int | None, *, optional: bool = False) -> None:
    if value is None and optional:
        return
    assert isinstance(value, int) and value >= 1, f"{name} must be a positive int, got {value!r}"


@dataclass(frozen=True)
class DesignRecord:
    """A stored design: ``plan`` (the assembly plan) and the ``parameters`` behind it."""

    id: int
    name: str
    plan: dict[str, Any]
    parameters: dict[str, Any]
    created_at: datetime

    def __post_init__(self) -> None:
        _check_id("id", self.id)


@dataclass(frozen=True)
class DemonstrationRecord:
    """A stored demonstration: ``metadata`` and ``timeseries`` (e.g. ``t`` ``(T,)`` [s],
    ``position`` ``(T, 3)`` [m], ``quat_wxyz`` ``(T, 4)``, ``wrench_ext`` ``(T, 6)``)."""

    id: int
    name: str
    metadata: dict[str, Any]
    timeseries: Timeseries = field(repr=False)
    created_at: datetime

    def __post_init__(self) -> None:
        _check_id("id", self.id)


@dataclass(frozen=True)
class SkillRecord:
    """A stored skill: a serialised Cartesian DMP (``CartesianDMP.to_dict()``)."""

    id: int
    name: str
    skill: dict[str, Any]
    demonstration_id: int | None
    created_at: datetime

    def __post_init__(self) -> None:
        _check_id("id", self.id)
        _check_id("demonstration_id", self.demonstration_id, optional=True)


@dataclass(frozen=True)
class CellRecord:
    """A stored robot cell description."""

    id: int
    name: str
    description: dict[str, Any]
    created_at: datetime

    def __post_init__(self) -> None:
        _check_id("id", self.id)


@dataclass(frozen=True)
class CampaignRecord:
    """A stored campaign; ``status`` is ``"running"`` until finished."""

    id: int
    name: str
    config: dict[str, Any]
    seed: int
    n_planned: int
    status: str
    summary: dict[str, Any] | None
    cell_id: int | None
    skill_id: int | None
    created_at: datetime
    finished_at: datetime | None

    def __post_init__(self) -> None:
        _check_id("id", self.id)


@dataclass(frozen=True)
class ExecutionRecord:
    """One stored execution of a campaign.

    ``timeseries`` is decoded on first access. Records listed with
    ``with_timeseries=False`` did not read it; accessing it then raises
    :class:`~timbertwin.errors.StoreError` (use ``Store.execution_timeseries(id)``).
    """

    id: int
    campaign_id: int
    index: int
    arm: str
    request: dict[str, Any]
    verdict: dict[str, Any]
    ground_truth: dict[str, Any]
    metrics: dict[str, Any]
    created_at: datetime
    has_timeseries: bool
    timeseries_loaded: bool = field(default=True, repr=False)
    timeseries_blob: bytes | None = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        _check_id("id", self.id)
        assert not (self.timeseries_loaded and self.has_timeseries and not self.timeseries_blob)

    @functools.cached_property
    def timeseries(self) -> Timeseries | None:
        """The execution's arrays by name, or ``None`` if it was stored without any."""
        if not self.has_timeseries:
            return None
        if not self.timeseries_loaded or self.timeseries_blob is None:
            raise StoreError(
                f"execution {self.id}: time series not loaded (listed with "
                "with_timeseries=False); use Store.execution_timeseries(id)"
            )
        return decode_timeseries(self.timeseries_blob, where=f"execution {self.id}")


@dataclass(frozen=True)
class EventRecord:
    """A stored event (log entry) and what it is attached to."""

    id: int
    kind: str
    message: str
    data: dict[str, Any]
    campaign_id: int | None
    execution_id: int | None
    assembly_id: int | None
    created_at: datetime

    def __post_init__(self) -> None:
        _check_id("id", self.id)


@dataclass(frozen=True)
class AssemblyRecord:
    """A stored assembly run of a design's plan; ``status`` is ``"running"`` until finished."""

    id: int
    design_id: int
    name: str
    config: dict[str, Any]
    status: str
    summary: dict[str, Any] | None
    created_at: datetime
    finished_at: datetime | None

    def __post_init__(self) -> None:
        _check_id("id", self.id)
        _check_id("design_id", self.design_id)


@dataclass(frozen=True)
class StepRecord:
    """One recorded outcome of a plan step (a retried step has several)."""

    id: int
    assembly_id: int
    step_index: int
    status: str
    attempts: int
    data: dict[str, Any]
    created_at: datetime

    def __post_init__(self) -> None:
        _check_id("id", self.id)


@dataclass(frozen=True)
class CampaignSummary:
    """Totals of a campaign computed from its stored executions.

    ``n_success_by_arm`` counts executions whose verdict has ``"success": True``.
    ``summary`` is what :meth:`Store.finish_campaign` stored (``None`` while running).
    """

    campaign_id: int
    name: str
    status: str
    n_planned: int
    n_executions: int
    n_by_arm: dict[str, int]
    n_success_by_arm: dict[str, int]
    summary: dict[str, Any] | None
