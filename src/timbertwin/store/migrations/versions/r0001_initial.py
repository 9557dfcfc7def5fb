"""Initial schema: designs, demonstrations, skills, cells, campaigns, executions,
assemblies, assembly steps and events.

Revision ID: 0001
Revises: (none)
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0001"
down_revision = None
branch_labels = None
depends_on = None


def _id() -> sa.Column[int]:
    return sa.Column("id", sa.Integer(), nullable=False)


def _created_at() -> sa.Column[object]:
    return sa.Column("created_at", sa.DateTime(timezone=True), nullable=False)


def upgrade() -> None:
    """Create every table of the store."""
    op.create_table(
        "designs",
        _id(),
        sa.Column("name", sa.String(200), nullable=False),
        sa.Column("plan", sa.JSON(), nullable=False),
        sa.Column("parameters", sa.JSON(), nullable=False),
        _created_at(),
        sa.PrimaryKeyConstraint("id", name="pk_designs"),
    )
    op.create_table(
        "demonstrations",
        _id(),
        sa.Column("name", sa.String(200), nullable=False),
        sa.Column("metadata", sa.JSON(), nullable=False),
        sa.Column("timeseries", sa.LargeBinary(), nullable=False),
        _created_at(),
        sa.PrimaryKeyConstraint("id", name="pk_demonstrations"),
    )
    op.create_table(
        "cells",
        _id(),
        sa.Column("name", sa.String(200), nullable=False),
        sa.Column("description", sa.JSON(), nullable=False),
        _created_at(),
        sa.PrimaryKeyConstraint("id", name="pk_cells"),
    )
    op.create_table(
        "skills",
        _id(),
        sa.Column("name", sa.String(200), nullable=False),
        sa.Column("skill", sa.JSON(), nullable=False),
        sa.Column("demonstration_id", sa.Integer(), nullable=True),
        _created_at(),
        sa.PrimaryKeyConstraint("id", name="pk_skills"),
        sa.ForeignKeyConstraint(
            ["demonstration_id"],
            ["demonstrations.id"],
            name="fk_skills_demonstration_id_demonstrations",
        ),
    )
    op.create_table(
        "campaigns",
        _id(),
        sa.Column("name", sa.String(200), nullable=False),
        sa.Column("config", sa.JSON(), nullable=False),
        sa.Column("seed", sa.BigInteger(), nullable=False),
        sa.Column("n_planned", sa.Integer(), nullable=False),
        sa.Column("status", sa.String(64), nullable=False),
        sa.Column("summary", sa.JSON(), nullable=True),
        sa.Column("cell_id", sa.Integer(), nullable=True),
        sa.Column("skill_id", sa.Integer(), nullable=True),
        _created_at(),
        sa.Column("finished_at", sa.DateTime(timezone=True), nullable=True),
        sa.PrimaryKeyConstraint("id", name="pk_campaigns"),
        sa.UniqueConstraint("name", name="uq_campaigns_name"),
        sa.ForeignKeyConstraint(["cell_id"], ["cells.id"], name="fk_campaigns_cell_id_cells"),
        sa.ForeignKeyConstraint(["skill_id"], ["skills.id"], name="fk_campaigns_skill_id_skills"),
    )
    op.create_table(
        "executions",
        _id(),
        sa.Column("campaign_id", sa.Integer(), nullable=False),
        sa.Column("run_index", sa.Integer(), nullable=False),
        sa.Column("arm", sa.String(64), nullable=False),
        sa.Column("request", sa.JSON(), nullable=False),
        sa.Column("verdict", sa.JSON(), nullable=False),
        sa.Column("ground_truth", sa.JSON(), nullable=False),
        sa.Column("metrics", sa.JSON(), nullable=False),
        sa.Column("timeseries", sa.LargeBinary(), nullable=True),
        _created_at(),
        sa.PrimaryKeyConstraint("id", name="pk_executions"),
        sa.UniqueConstraint(
            "campaign_id", "run_index", "arm", name="uq_executions_campaign_id_run_index_arm"
        ),
        sa.ForeignKeyConstraint(
            ["campaign_id"], ["campaigns.id"], name="fk_executions_campaign_id_campaigns"
        ),
    )
    op.create_table(
        "assemblies",
        _id(),
        sa.Column("design_id", sa.Integer(), nullable=False),
        sa.Column("name", sa.String(200), nullable=False),
        sa.Column("config", sa.JSON(), nullable=False),
        sa.Column("status", sa.String(64), nullable=False),
        sa.Column("summary", sa.JSON(), nullable=True),
        _created_at(),
        sa.Column("finished_at", sa.DateTime(timezone=True), nullable=True),
        sa.PrimaryKeyConstraint("id", name="pk_assemblies"),
        sa.UniqueConstraint("name", name="uq_assemblies_name"),
        sa.ForeignKeyConstraint(
            ["design_id"], ["designs.id"], name="fk_assemblies_design_id_designs"
        ),
    )
    op.create_table(
        "assembly_steps",
        _id(),
        sa.Column("assembly_id", sa.Integer(), nullable=False),
        sa.Column("step_index", sa.Integer(), nullable=False),
        sa.Column("status", sa.String(64), nullable=False),
        sa.Column("attempts", sa.Integer(), nullable=False),
        sa.Column("data", sa.JSON(), nullable=False),
        _created_at(),
        sa.PrimaryKeyConstraint("id", name="pk_assembly_steps"),
        sa.ForeignKeyConstraint(
            ["assembly_id"], ["assemblies.id"], name="fk_assembly_steps_assembly_id_assemblies"
        ),
    )
    op.create_index(
        "ix_assembly_steps_assembly_id_step_index",
        "assembly_steps",
        ["assembly_id", "step_index"],
    )
    op.create_table(
        "events",
        _id(),
        sa.Column("kind", sa.String(64), nullable=False),
        sa.Column("message", sa.Text(), nullable=False),
        sa.Column("data", sa.JSON(), nullable=False),
        sa.Column("campaign_id", sa.Integer(), nullable=True),
        sa.Column("execution_id", sa.Integer(), nullable=True),
        sa.Column("assembly_id", sa.Integer(), nullable=True),
        _created_at(),
        sa.PrimaryKeyConstraint("id", name="pk_events"),
        sa.ForeignKeyConstraint(
            ["campaign_id"], ["campaigns.id"], name="fk_events_campaign_id_campaigns"
        ),
        sa.ForeignKeyConstraint(
            ["execution_id"], ["executions.id"], name="fk_events_execution_id_executions"
        ),
        sa.ForeignKeyConstraint(
            ["assembly_id"], ["assemblies.id"], name="fk_events_assembly_id_assemblies"
        ),
    )
    op.create_index("ix_events_kind", "events", ["kind"])
    op.create_index("ix_events_campaign_id", "events", ["campaign_id"])
    op.create_index("ix_events_assembly_id", "events", ["assembly_id"])


def downgrade() -> None:
    """Drop every table of the store (children first)."""
    for table in (
        "events",
        "assembly_steps",
        "assemblies",
        "executions",
        "campaigns",
        "skills",
        "cells",
        "demonstrations",
        "designs",
    ):
        op.drop_table(table)
