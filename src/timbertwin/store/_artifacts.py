"""Designs, demonstrations, skills and cells: what a campaign or an assembly refers to."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from numpy.typing import ArrayLike
from sqlalchemy import select

from timbertwin.store._core import StoreCore, aware, check_id, check_name, loaded
from timbertwin.store._json import json_dict
from timbertwin.store._timeseries import check_timeseries, decode_timeseries, encode_timeseries
from timbertwin.store.records import CellRecord, DemonstrationRecord, DesignRecord, SkillRecord
from timbertwin.store.schema import CellRow, DemonstrationRow, DesignRow, SkillRow


def _design(row: DesignRow) -> DesignRecord:
    return DesignRecord(
        id=row.id,
        name=row.name,
        plan=loaded(row.plan),
        parameters=loaded(row.parameters),
        created_at=aware(row.created_at),
    )


def _skill(row: SkillRow) -> SkillRecord:
    return SkillRecord(
        id=row.id,
        name=row.name,
        skill=loaded(row.skill),
        demonstration_id=row.demonstration_id,
        created_at=aware(row.created_at),
    )


def _cell(row: CellRow) -> CellRecord:
    return CellRecord(
        id=row.id,
        name=row.name,
        description=loaded(row.description),
        created_at=aware(row.created_at),
    )


class ArtifactsMixin(StoreCore):
    """Designs, demonstrations, skills and cells."""

    # --- designs -----------------------------------------------------------------
    def add_design(self, name: str, plan: Mapping[str, Any], parameters: Mapping[str, Any]) -> int:
        """Store a design: its assembly plan (a dict) and the parameters behind it.

        Returns:
            The new design's id.

        Raises:
            ConfigurationError: an empty name, or a value that JSON cannot hold.
            StoreError: the database refused the write.
        """
        row = DesignRow(
            name=check_name(name, "design name"),
            plan=json_dict(plan, where="plan"),
            parameters=json_dict(parameters, where="parameters"),
        )
        with self._session("add_design", write=True) as session:
            session.add(row)
            session.flush()
            return row.id

    def get_design(self, design_id: int) -> DesignRecord:
        """The design with this id; :class:`RecordNotFoundError` if there is none."""
        design_id = check_id(design_id, "design_id")
        with self._session("get_design", write=False) as session:
            return _design(self._get(session, DesignRow, design_id, "design"))

    def designs(self, *, plans: bool = True) -> list[DesignRecord]:
        """Every stored design, oldest first.

        ``plans=False`` is a listing: the plans are not read (a plan is ~0.2 MB of JSON
        to decode), each record's ``plan`` is ``{}``; read one with :meth:`get_design`.
        """
        with self._session("designs", write=False) as session:
            if plans:
                rows = session.scalars(select(DesignRow).order_by(DesignRow.id))
                return [_design(r) for r in rows]
            cols = (DesignRow.id, DesignRow.name, DesignRow.parameters, DesignRow.created_at)
            return [
                DesignRecord(id=i, name=n, plan={}, parameters=loaded(p), created_at=aware(created))
                for i, n, p, created in session.execute(select(*cols).order_by(DesignRow.id))
            ]

    # --- demonstrations ----------------------------------------------------------
    def add_demonstration(
        self,
        name: str,
        demo_dict: Mapping[str, Any],
        timeseries: Mapping[str, ArrayLike],
        *,
        compress: bool = False,
    ) -> int:
        """Store a demonstration: metadata as JSON and its arrays losslessly (``.npz``).

        Args:
            name: a label, e.g. ``"cross-lap-1"``.
            demo_dict: the metadata (``Demonstration.to_dict()`` without, or with, the
                arrays; arrays inside it come back as lists).
            timeseries: the recorded arrays by name, e.g. ``t`` ``(T,)`` [s],
                ``position`` ``(T, 3)`` [m], ``quat_wxyz`` ``(T, 4)``, ``joints`` ``(T, 6)``
                [rad], ``wrench_ext`` ``(T, 6)`` [N, N·m] (eqs. 1-2); dtype and shape kept.
            compress: deflate the arrays (smaller, slower; floats rarely shrink much).

        Returns:
            The new demonstration's id.
        """
        arrays = check_timeseries(timeseries, where="timeseries")
        row = DemonstrationRow(
            name=check_name(name, "demonstration name"),
            meta=json_dict(demo_dict, where="demo_dict"),
            timeseries=encode_timeseries(arrays, compress=compress),
        )
        with self._session("add_demonstration", write=True) as session:
            session.add(row)
            session.flush()
            return row.id

    def get_demonstration(self, demonstration_id: int) -> DemonstrationRecord:
        """The demonstration with this id, its arrays decoded."""
        demonstration_id = check_id(demonstration_id, "demonstration_id")
        with self._session("get_demonstration", write=False) as session:
            row = self._get(session, DemonstrationRow, demonstration_id, "demonstration")
            return DemonstrationRecord(
                id=row.id,
                name=row.name,
                metadata=loaded(row.meta),
                timeseries=decode_timeseries(
                    row.timeseries, where=f"demonstration {demonstration_id}"
                ),
                created_at=aware(row.created_at),
            )

    # --- skills ------------------------------------------------------------------
    def add_skill(
        self, name: str, skill: Mapping[str, Any], demonstration_id: int | None = None
    ) -> int:
        """Store a skill (``CartesianDMP.to_dict()``) learned from a stored demonstration.

        Raises:
            RecordNotFoundError: ``demonstration_id`` names no stored demonstration.
        """
        demo_id = (
            None if demonstration_id is None else check_id(demonstration_id, "demonstration_id")
        )
        row = SkillRow(
            name=check_name(name, "skill name"),
            skill=json_dict(skill, where="skill"),
            demonstration_id=demo_id,
        )
        with self._session("add_skill", write=True) as session:
            if demo_id is not None:
                self._get(session, DemonstrationRow, demo_id, "demonstration")
            session.add(row)
            session.flush()
            return row.id

    def get_skill(self, skill_id: int) -> SkillRecord:
        """The skill with this id."""
        skill_id = check_id(skill_id, "skill_id")
        with self._session("get_skill", write=False) as session:
            return _skill(self._get(session, SkillRow, skill_id, "skill"))

    # --- cells -------------------------------------------------------------------
    def add_cell(self, name: str, description: Mapping[str, Any]) -> int:
        """Store a robot cell's description (backend, robot, tool, sensor, scene)."""
        row = CellRow(
            name=check_name(name, "cell name"),
            description=json_dict(description, where="description"),
        )
        with self._session("add_cell", write=True) as session:
            session.add(row)
            session.flush()
            return row.id

    def get_cell(self, cell_id: int) -> CellRecord:
        """The cell with this id."""
        cell_id = check_id(cell_id, "cell_id")
        with self._session("get_cell", write=False) as session:
            return _cell(self._get(session, CellRow, cell_id, "cell"))
