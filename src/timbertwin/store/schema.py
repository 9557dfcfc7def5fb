"""The database schema (SQLAlchemy 2 declarative models).

One table per record kind. Payloads are JSON columns (see :mod:`._json`), time series
are ``.npz`` blobs (see :mod:`._timeseries`). These models are the ORM view used
inside the store's sessions only; nothing outside :mod:`timbertwin.store` sees them.
The migration scripts in ``migrations/versions`` create the same schema explicitly;
a test checks that the two agree.
"""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any

from sqlalchemy import (
    JSON,
    BigInteger,
    DateTime,
    ForeignKey,
    Index,
    Integer,
    LargeBinary,
    MetaData,
    String,
    Text,
    UniqueConstraint,
)
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column

NAMING_CONVENTION = {
    "ix": "ix_%(column_0_label)s",
    "uq": "uq_%(table_name)s_%(column_0_N_name)s",
    "ck": "ck_%(table_name)s_%(constraint_name)s",
    "fk": "fk_%(table_name)s_%(column_0_name)s_%(referred_table_name)s",
    "pk": "pk_%(table_name)s",
}
"""Deterministic constraint names, so that later migrations can refer to them."""

NAME_LENGTH = 200
"""Longest name of a design, demonstration, skill, cell, campaign or assembly."""
LABEL_LENGTH = 64
"""Longest arm, event kind or status label."""


def utcnow() -> datetime:
    """The current time, timezone-aware, in UTC."""
    return datetime.now(UTC)


class Base(DeclarativeBase):
    """Declarative base with the naming convention and the JSON type for dicts."""

    metadata = MetaData(naming_convention=NAMING_CONVENTION)
    type_annotation_map = {dict[str, Any]: JSON}  # noqa: RUF012


class DesignRow(Base):
    """A truss design: its assembly plan and the parameters that produced it."""

    __tablename__ = "designs"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(NAME_LENGTH))
    plan: Mapped[dict[str, Any]]
    parameters: Mapped[dict[str, Any]]
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)


class DemonstrationRow(Base):
    """A kinesthetic demonstration: metadata and its recorded time series (eqs. 1-2)."""

    __tablename__ = "demonstrations"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(NAME_LENGTH))
    meta: Mapped[dict[str, Any]] = mapped_column("metadata", JSON)
    timeseries: Mapped[bytes] = mapped_column(LargeBinary)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)


class SkillRow(Base):
    """A learned skill (a serialised Cartesian DMP, eqs. 3-8) and its demonstration."""

    __tablename__ = "skills"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(NAME_LENGTH))
    skill: Mapped[dict[str, Any]]
    demonstration_id: Mapped[int | None] = mapped_column(ForeignKey("demonstrations.id"))
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)


class CellRow(Base):
    """A robot cell (simulated or real): its description."""

    __tablename__ = "cells"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(NAME_LENGTH))
    description: Mapped[dict[str, Any]]
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)


class CampaignRow(Base):
    """A randomized evaluation campaign; its name is unique so that it can be resumed."""

    __tablename__ = "campaigns"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(NAME_LENGTH), unique=True)
    config: Mapped[dict[str, Any]]
    seed: Mapped[int] = mapped_column(BigInteger)
    n_planned: Mapped[int] = mapped_column(Integer)
    status: Mapped[str] = mapped_column(String(LABEL_LENGTH))
    summary: Mapped[dict[str, Any] | None]
    cell_id: Mapped[int | None] = mapped_column(ForeignKey("cells.id"))
    skill_id: Mapped[int | None] = mapped_column(ForeignKey("skills.id"))
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    finished_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True))


class ExecutionRow(Base):
    """One execution of a campaign: (campaign, index, arm) is unique."""

    __tablename__ = "executions"
    __table_args__ = (UniqueConstraint("campaign_id", "run_index", "arm"),)
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    campaign_id: Mapped[int] = mapped_column(ForeignKey("campaigns.id"))
    run_index: Mapped[int] = mapped_column(Integer)
    arm: Mapped[str] = mapped_column(String(LABEL_LENGTH))
    request: Mapped[dict[str, Any]]
    verdict: Mapped[dict[str, Any]]
    ground_truth: Mapped[dict[str, Any]]
    metrics: Mapped[dict[str, Any]]
    timeseries: Mapped[bytes | None] = mapped_column(LargeBinary)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)


class AssemblyRow(Base):
    """A run of the sequencer over a design's plan; its name is unique (resumable)."""

    __tablename__ = "assemblies"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    design_id: Mapped[int] = mapped_column(ForeignKey("designs.id"))
    name: Mapped[str] = mapped_column(String(NAME_LENGTH), unique=True)
    config: Mapped[dict[str, Any]]
    status: Mapped[str] = mapped_column(String(LABEL_LENGTH))
    summary: Mapped[dict[str, Any] | None]
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    finished_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True))


class AssemblyStepRow(Base):
    """One recorded outcome of one plan step; a retried step has several rows."""

    __tablename__ = "assembly_steps"
    __table_args__ = (
        Index("ix_assembly_steps_assembly_id_step_index", "assembly_id", "step_index"),
    )
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    assembly_id: Mapped[int] = mapped_column(ForeignKey("assemblies.id"))
    step_index: Mapped[int] = mapped_column(Integer)
    status: Mapped[str] = mapped_column(String(LABEL_LENGTH))
    attempts: Mapped[int] = mapped_column(Integer)
    data: Mapped[dict[str, Any]]
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)


class EventRow(Base):
    """A log event, optionally attached to a campaign, an execution or an assembly."""

    __tablename__ = "events"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    kind: Mapped[str] = mapped_column(String(LABEL_LENGTH), index=True)
    message: Mapped[str] = mapped_column(Text)
    data: Mapped[dict[str, Any]]
    campaign_id: Mapped[int | None] = mapped_column(ForeignKey("campaigns.id"), index=True)
    execution_id: Mapped[int | None] = mapped_column(ForeignKey("executions.id"))
    assembly_id: Mapped[int | None] = mapped_column(ForeignKey("assemblies.id"), index=True)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
