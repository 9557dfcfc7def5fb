"""Campaigns, their executions and the event log.

Each :meth:`CampaignsMixin.add_execution` is one transaction, and
``(campaign, index, arm)`` is unique: a campaign that was killed resumes by skipping
:meth:`CampaignsMixin.completed_executions`, and cannot count an execution twice.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from numpy.typing import ArrayLike
from sqlalchemy import select
from sqlalchemy.orm import defer

from timbertwin.errors import ConfigurationError
from timbertwin.store._core import (
    DuplicateRecordError,
    StoreCore,
    aware,
    check_id,
    check_int,
    check_label,
    check_name,
    loaded,
    maybe_aware,
)
from timbertwin.store._json import json_dict
from timbertwin.store._timeseries import check_timeseries, decode_timeseries, encode_timeseries
from timbertwin.store.records import CampaignRecord, CampaignSummary, EventRecord, ExecutionRecord
from timbertwin.store.schema import (
    AssemblyRow,
    CampaignRow,
    CellRow,
    EventRow,
    ExecutionRow,
    SkillRow,
    utcnow,
)

RUNNING = "running"
FINISHED = "finished"


def _campaign(row: CampaignRow) -> CampaignRecord:
    return CampaignRecord(
        id=row.id,
        name=row.name,
        config=loaded(row.config),
        seed=row.seed,
        n_planned=row.n_planned,
        status=row.status,
        summary=None if row.summary is None else loaded(row.summary),
        cell_id=row.cell_id,
        skill_id=row.skill_id,
        created_at=aware(row.created_at),
        finished_at=maybe_aware(row.finished_at),
    )


def _execution(row: ExecutionRow, has_timeseries: bool, blob: bytes | None) -> ExecutionRecord:
    return ExecutionRecord(
        id=row.id,
        campaign_id=row.campaign_id,
        index=row.run_index,
        arm=row.arm,
        request=loaded(row.request),
        verdict=loaded(row.verdict),
        ground_truth=loaded(row.ground_truth),
        metrics=loaded(row.metrics),
        created_at=aware(row.created_at),
        has_timeseries=has_timeseries,
        timeseries_loaded=blob is not None or not has_timeseries,
        timeseries_blob=blob,
    )


def _event(row: EventRow) -> EventRecord:
    return EventRecord(
        id=row.id,
        kind=row.kind,
        message=row.message,
        data=loaded(row.data),
        campaign_id=row.campaign_id,
        execution_id=row.execution_id,
        assembly_id=row.assembly_id,
        created_at=aware(row.created_at),
    )


class CampaignsMixin(StoreCore):
    """Campaigns, executions and events."""

    # --- campaigns ---------------------------------------------------------------
    def create_campaign(
        self,
        name: str,
        config: Mapping[str, Any],
        seed: int,
        n_planned: int,
        *,
        cell_id: int | None = None,
        skill_id: int | None = None,
    ) -> int:
        """Create a campaign (status ``"running"``).

        Args:
            name: unique; :meth:`find_campaign` finds it again to resume it.
            config: everything that defines the campaign (arms, disturbances, ...).
            seed: the campaign's random seed, an int in ``[0, 2**63)``.
            n_planned: the number of planned runs (>= 0).
            cell_id: the cell it runs in, if stored.
            skill_id: the skill it executes, if stored.

        Returns:
            The campaign's id.

        Raises:
            DuplicateRecordError: a campaign with this name exists.
            RecordNotFoundError: ``cell_id`` or ``skill_id`` names nothing stored.
        """
        name = check_name(name, "campaign name")
        row = CampaignRow(
            name=name,
            config=json_dict(config, where="config"),
            seed=check_int(seed, "seed", minimum=0),
            n_planned=check_int(n_planned, "n_planned", minimum=0, maximum=2**31 - 1),
            status=RUNNING,
            summary=None,
            cell_id=None if cell_id is None else check_id(cell_id, "cell_id"),
            skill_id=None if skill_id is None else check_id(skill_id, "skill_id"),
        )
        duplicate = f"a campaign named {name!r} already exists in {self.url}"
        with self._session("create_campaign", write=True, duplicate=duplicate) as session:
            if session.scalar(select(CampaignRow.id).where(CampaignRow.name == name)) is not None:
                raise DuplicateRecordError(duplicate)
            if row.cell_id is not None:
                self._get(session, CellRow, row.cell_id, "cell")
            if row.skill_id is not None:
                self._get(session, SkillRow, row.skill_id, "skill")
            session.add(row)
            session.flush()
            return row.id

    def get_campaign(self, campaign_id: int) -> CampaignRecord:
        """The campaign with this id."""
        campaign_id = check_id(campaign_id, "campaign_id")
        with self._session("get_campaign", write=False) as session:
            return _campaign(self._get(session, CampaignRow, campaign_id, "campaign"))

    def find_campaign(self, name: str) -> CampaignRecord | None:
        """The campaign with this name, or ``None``."""
        name = check_name(name, "campaign name")
        with self._session("find_campaign", write=False) as session:
            row = session.scalar(select(CampaignRow).where(CampaignRow.name == name))
            return None if row is None else _campaign(row)

    def campaigns(self) -> list[CampaignRecord]:
        """Every stored campaign, oldest first."""
        with self._session("campaigns", write=False) as session:
            rows = session.scalars(select(CampaignRow).order_by(CampaignRow.id))
            return [_campaign(r) for r in rows]

    def finish_campaign(
        self, campaign_id: int, summary: Mapping[str, Any], *, status: str = FINISHED
    ) -> None:
        """Mark a campaign finished (or another ``status``, e.g. ``"aborted"``) and store
        its summary; finishing again replaces both."""
        campaign_id = check_id(campaign_id, "campaign_id")
        status = check_label(status, "status")
        stored = json_dict(summary, where="summary")
        with self._session("finish_campaign", write=True) as session:
            row = self._get(session, CampaignRow, campaign_id, "campaign")
            row.summary = stored
            row.status = status
            row.finished_at = utcnow()

    def campaign_summary(self, campaign_id: int) -> CampaignSummary:
        """Totals computed from the stored executions (counts per arm, successes)."""
        campaign_id = check_id(campaign_id, "campaign_id")
        with self._session("campaign_summary", write=False) as session:
            row = self._get(session, CampaignRow, campaign_id, "campaign")
            n_by_arm: dict[str, int] = {}
            n_success: dict[str, int] = {}
            query = select(ExecutionRow.arm, ExecutionRow.verdict).where(
                ExecutionRow.campaign_id == campaign_id
            )
            for arm, verdict in session.execute(query.order_by(ExecutionRow.arm)):
                n_by_arm[arm] = n_by_arm.get(arm, 0) + 1
                success = isinstance(verdict, dict) and verdict.get("success") is True
                n_success[arm] = n_success.get(arm, 0) + int(success)
            return CampaignSummary(
                campaign_id=row.id,
                name=row.name,
                status=row.status,
                n_planned=row.n_planned,
                n_executions=sum(n_by_arm.values()),
                n_by_arm=n_by_arm,
                n_success_by_arm=n_success,
                summary=None if row.summary is None else loaded(row.summary),
            )

    # --- executions --------------------------------------------------------------
    def add_execution(
        self,
        campaign_id: int,
        index: int,
        arm: str,
        request: Mapping[str, Any],
        verdict: Mapping[str, Any],
        ground_truth: Mapping[str, Any],
        metrics: Mapping[str, Any],
        timeseries: Mapping[str, ArrayLike] | None = None,
        *,
        compress: bool = False,
    ) -> int:
        """Store one finished execution, all of it or nothing (one transaction).

        Args:
            campaign_id: the campaign it belongs to.
            index: the run's index in the campaign (>= 0).
            arm: the compared variant, e.g. ``"adaptive"`` or ``"open_loop"``.
            request: what was asked (target pose, disturbances, ...).
            verdict: the evaluation's verdict; ``"success": True`` counts as a success
                in :meth:`campaign_summary`.
            ground_truth: what the simulator knows and the evaluation must not use.
            metrics: numbers (final error [m, rad], peak force [N], duration [s], ...).
            timeseries: the recorded arrays by name (``t`` ``(T,)`` [s], ...), or ``None``.
            compress: deflate the arrays.

        Returns:
            The execution's id.

        Raises:
            DuplicateRecordError: ``(campaign_id, index, arm)`` is already stored.
            RecordNotFoundError: no campaign ``campaign_id``.
            ConfigurationError: a value that cannot be stored (nothing is written).
        """
        campaign_id = check_id(campaign_id, "campaign_id")
        index = check_int(index, "index", minimum=0, maximum=2**31 - 1)
        arm = check_label(arm, "arm")
        blob = None
        if timeseries is not None:
            blob = encode_timeseries(
                check_timeseries(timeseries, where="timeseries"), compress=compress
            )
        row = ExecutionRow(
            campaign_id=campaign_id,
            run_index=index,
            arm=arm,
            request=json_dict(request, where="request"),
            verdict=json_dict(verdict, where="verdict"),
            ground_truth=json_dict(ground_truth, where="ground_truth"),
            metrics=json_dict(metrics, where="metrics"),
            timeseries=blob,
        )
        duplicate = (
            f"campaign {campaign_id} already has an execution with index {index} "
            f"and arm {arm!r} in {self.url}"
        )
        with self._session("add_execution", write=True, duplicate=duplicate) as session:
            self._get(session, CampaignRow, campaign_id, "campaign")
            exists = select(ExecutionRow.id).where(
                ExecutionRow.campaign_id == campaign_id,
                ExecutionRow.run_index == index,
                ExecutionRow.arm == arm,
            )
            if session.scalar(exists) is not None:
                raise DuplicateRecordError(duplicate)
            session.add(row)
            session.flush()
            return row.id

    def completed_executions(self, campaign_id: int) -> set[tuple[int, str]]:
        """The ``(index, arm)`` pairs already stored for a campaign (skip them to resume)."""
        campaign_id = check_id(campaign_id, "campaign_id")
        with self._session("completed_executions", write=False) as session:
            self._get(session, CampaignRow, campaign_id, "campaign")
            query = select(ExecutionRow.run_index, ExecutionRow.arm).where(
                ExecutionRow.campaign_id == campaign_id
            )
            return {(index, arm) for index, arm in session.execute(query)}

    def executions(
        self, campaign_id: int, arm: str | None = None, *, with_timeseries: bool = True
    ) -> list[ExecutionRecord]:
        """A campaign's executions ordered by ``(index, arm)``, optionally of one arm.

        With ``with_timeseries=False`` the arrays are not read (faster for big
        campaigns); ``record.timeseries`` then raises, see :meth:`execution_timeseries`.
        """
        campaign_id = check_id(campaign_id, "campaign_id")
        query = select(ExecutionRow, ExecutionRow.timeseries.is_not(None)).where(
            ExecutionRow.campaign_id == campaign_id
        )
        if arm is not None:
            query = query.where(ExecutionRow.arm == check_label(arm, "arm"))
        if not with_timeseries:
            query = query.options(defer(ExecutionRow.timeseries, raiseload=True))
        query = query.order_by(ExecutionRow.run_index, ExecutionRow.arm)
        with self._session("executions", write=False) as session:
            self._get(session, CampaignRow, campaign_id, "campaign")
            return [
                _execution(row, bool(has), row.timeseries if with_timeseries else None)
                for row, has in session.execute(query)
            ]

    def execution_timeseries(self, execution_id: int) -> dict[str, Any] | None:
        """The arrays of one execution by name, or ``None`` if it has none."""
        execution_id = check_id(execution_id, "execution_id")
        with self._session("execution_timeseries", write=False) as session:
            row = self._get(session, ExecutionRow, execution_id, "execution")
            if row.timeseries is None:
                return None
            return decode_timeseries(row.timeseries, where=f"execution {execution_id}")

    # --- events ------------------------------------------------------------------
    def add_event(
        self,
        kind: str,
        message: str,
        data: Mapping[str, Any] | None = None,
        campaign_id: int | None = None,
        execution_id: int | None = None,
        assembly_id: int | None = None,
    ) -> int:
        """Log an event (``kind`` e.g. ``"retry"``, ``"handover"``, ``"protective_stop"``)."""
        if not isinstance(message, str):
            raise ConfigurationError(f"event message must be a str, got {message!r}")
        row = EventRow(
            kind=check_label(kind, "event kind"),
            message=message,
            data=json_dict(data, where="data"),
            campaign_id=None if campaign_id is None else check_id(campaign_id, "campaign_id"),
            execution_id=None if execution_id is None else check_id(execution_id, "execution_id"),
            assembly_id=None if assembly_id is None else check_id(assembly_id, "assembly_id"),
        )
        with self._session("add_event", write=True) as session:
            for ref, row_type, what in (
                (row.campaign_id, CampaignRow, "campaign"),
                (row.execution_id, ExecutionRow, "execution"),
                (row.assembly_id, AssemblyRow, "assembly"),
            ):
                if ref is not None:
                    self._get(session, row_type, ref, what)
            session.add(row)
            session.flush()
            return row.id

    def events(
        self,
        *,
        kind: str | None = None,
        campaign_id: int | None = None,
        execution_id: int | None = None,
        assembly_id: int | None = None,
        after_id: int | None = None,
        limit: int | None = None,
    ) -> list[EventRecord]:
        """Events in the order they were logged, filtered by every given keyword.

        Args:
            after_id: only events with a larger id (to follow a log).
            limit: at most this many (the oldest matching ones).
        """
        query = select(EventRow)
        if kind is not None:
            query = query.where(EventRow.kind == check_label(kind, "event kind"))
        if campaign_id is not None:
            query = query.where(EventRow.campaign_id == check_id(campaign_id, "campaign_id"))
        if execution_id is not None:
            query = query.where(EventRow.execution_id == check_id(execution_id, "execution_id"))
        if assembly_id is not None:
            query = query.where(EventRow.assembly_id == check_id(assembly_id, "assembly_id"))
        if after_id is not None:
            query = query.where(EventRow.id > check_int(after_id, "after_id", minimum=0))
        query = query.order_by(EventRow.id)
        if limit is not None:
            query = query.limit(check_int(limit, "limit", minimum=0))
        with self._session("events", write=False) as session:
            return [_event(r) for r in session.scalars(query)]
