"""Assemblies: the sequencer's run over a design's plan, resumable step by step.

Every :meth:`AssembliesMixin.record_step` is one transaction and adds a row (a
retried step keeps its history); a step's latest row decides whether it is complete.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

from sqlalchemy import func, select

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
from timbertwin.store.records import COMPLETED_STEP_STATUSES, AssemblyRecord, StepRecord
from timbertwin.store.schema import AssemblyRow, AssemblyStepRow, DesignRow, utcnow


def _assembly(row: AssemblyRow) -> AssemblyRecord:
    return AssemblyRecord(
        id=row.id,
        design_id=row.design_id,
        name=row.name,
        config=loaded(row.config),
        status=row.status,
        summary=None if row.summary is None else loaded(row.summary),
        created_at=aware(row.created_at),
        finished_at=maybe_aware(row.finished_at),
    )


def _step(row: AssemblyStepRow) -> StepRecord:
    return StepRecord(
        id=row.id,
        assembly_id=row.assembly_id,
        step_index=row.step_index,
        status=row.status,
        attempts=row.attempts,
        data=loaded(row.data),
        created_at=aware(row.created_at),
    )


class AssembliesMixin(StoreCore):
    """Assemblies and their steps."""

    def create_assembly(self, design_id: int, name: str, config: Mapping[str, Any]) -> int:
        """Start an assembly of a stored design (status ``"running"``).

        Raises:
            DuplicateRecordError: an assembly with this name exists (resume it instead:
                :meth:`find_assembly`, :meth:`completed_steps`).
            RecordNotFoundError: no design ``design_id``.
        """
        design_id = check_id(design_id, "design_id")
        name = check_name(name, "assembly name")
        row = AssemblyRow(
            design_id=design_id,
            name=name,
            config=json_dict(config, where="config"),
            status="running",
            summary=None,
        )
        duplicate = f"an assembly named {name!r} already exists in {self.url}"
        with self._session("create_assembly", write=True, duplicate=duplicate) as session:
            self._get(session, DesignRow, design_id, "design")
            if session.scalar(select(AssemblyRow.id).where(AssemblyRow.name == name)) is not None:
                raise DuplicateRecordError(duplicate)
            session.add(row)
            session.flush()
            return row.id

    def get_assembly(self, assembly_id: int) -> AssemblyRecord:
        """The assembly with this id."""
        assembly_id = check_id(assembly_id, "assembly_id")
        with self._session("get_assembly", write=False) as session:
            return _assembly(self._get(session, AssemblyRow, assembly_id, "assembly"))

    def find_assembly(self, name: str) -> AssemblyRecord | None:
        """The assembly with this name, or ``None``."""
        name = check_name(name, "assembly name")
        with self._session("find_assembly", write=False) as session:
            row = session.scalar(select(AssemblyRow).where(AssemblyRow.name == name))
            return None if row is None else _assembly(row)

    def finish_assembly(
        self, assembly_id: int, summary: Mapping[str, Any], *, status: str = "finished"
    ) -> None:
        """Mark an assembly finished (or another ``status``) and store its summary."""
        assembly_id = check_id(assembly_id, "assembly_id")
        status = check_label(status, "status")
        stored = json_dict(summary, where="summary")
        with self._session("finish_assembly", write=True) as session:
            row = self._get(session, AssemblyRow, assembly_id, "assembly")
            row.summary = stored
            row.status = status
            row.finished_at = utcnow()

    def reopen_assembly(self, assembly_id: int) -> None:
        """Mark a stopped or failed assembly ``"running"`` again, to resume it.

        Its summary (the last run's, with the failure if there was one) is kept until
        :meth:`finish_assembly` replaces it; the steps already recorded stay.
        """
        assembly_id = check_id(assembly_id, "assembly_id")
        with self._session("reopen_assembly", write=True) as session:
            row = self._get(session, AssemblyRow, assembly_id, "assembly")
            row.status = "running"
            row.finished_at = None

    def record_step(
        self,
        assembly_id: int,
        step_index: int,
        status: str,
        attempts: int,
        data: Mapping[str, Any] | None = None,
    ) -> int:
        """Record the outcome of one plan step (one transaction).

        Args:
            assembly_id: the assembly.
            step_index: the step's index in the plan (>= 0).
            status: ``"done"``, ``"assisted"``, ``"failed"``, ``"handed_over"``, ... (a
                label of at most 64 characters; see ``COMPLETED_STEP_STATUSES``).
            attempts: how many attempts the step took (>= 0).
            data: anything else (final error, peak wrench, ...).

        Returns:
            The id of the new step row.
        """
        assembly_id = check_id(assembly_id, "assembly_id")
        row = AssemblyStepRow(
            assembly_id=assembly_id,
            step_index=check_int(step_index, "step_index", minimum=0, maximum=2**31 - 1),
            status=check_label(status, "status"),
            attempts=check_int(attempts, "attempts", minimum=0, maximum=2**31 - 1),
            data=json_dict(data, where="data"),
        )
        with self._session("record_step", write=True) as session:
            self._get(session, AssemblyRow, assembly_id, "assembly")
            session.add(row)
            session.flush()
            return row.id

    def steps(self, assembly_id: int) -> list[StepRecord]:
        """Every recorded step row of an assembly, in the order they were recorded."""
        assembly_id = check_id(assembly_id, "assembly_id")
        query = (
            select(AssemblyStepRow)
            .where(AssemblyStepRow.assembly_id == assembly_id)
            .order_by(AssemblyStepRow.id)
        )
        with self._session("steps", write=False) as session:
            self._get(session, AssemblyRow, assembly_id, "assembly")
            return [_step(r) for r in session.scalars(query)]

    def completed_steps(
        self, assembly_id: int, *, statuses: Iterable[str] = COMPLETED_STEP_STATUSES
    ) -> set[int]:
        """The step indices whose latest recorded status is in ``statuses``
        (by default ``"done"``, ``"assisted"``, ``"handed_over"``); skip them to resume."""
        assembly_id = check_id(assembly_id, "assembly_id")
        wanted = {check_label(s, "status") for s in statuses}
        latest = (
            select(func.max(AssemblyStepRow.id))
            .where(AssemblyStepRow.assembly_id == assembly_id)
            .group_by(AssemblyStepRow.step_index)
        )
        query = select(AssemblyStepRow.step_index, AssemblyStepRow.status).where(
            AssemblyStepRow.id.in_(latest)
        )
        with self._session("completed_steps", write=False) as session:
            self._get(session, AssemblyRow, assembly_id, "assembly")
            return {index for index, status in session.execute(query) if status in wanted}
