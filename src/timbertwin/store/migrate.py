"""Schema versioning with Alembic, run in code (no ``alembic.ini``).

The revisions live in ``timbertwin/store/migrations/versions`` and ship with the
package. :func:`upgrade` brings a database to a revision (``"head"`` by default);
:func:`~timbertwin.store.open_store` calls it on every open, which costs one query
when the database is already at head. On SQLite the upgrade runs inside one
``BEGIN IMMEDIATE`` transaction, so that processes opening a fresh file at the same
time serialise: the first creates the schema, the others find it at head.

To add a revision: write ``migrations/versions/rNNNN_<what>.py`` with
``revision = "NNNN"`` and ``down_revision`` the previous one, edit
:mod:`timbertwin.store.schema` to match, and let the schema test compare both.
"""

from __future__ import annotations

from pathlib import Path

from alembic import command
from alembic.config import Config
from alembic.runtime.migration import MigrationContext
from alembic.script import ScriptDirectory
from sqlalchemy import Engine
from sqlalchemy.exc import SQLAlchemyError

from timbertwin.errors import StoreError
from timbertwin.store._engine import WRITE_OPTION, describe_cause

MIGRATIONS_DIR = Path(__file__).resolve().parent / "migrations"
"""The Alembic script directory shipped with the package."""


def _config(script_location: Path) -> Config:
    config = Config()
    config.set_main_option("script_location", str(script_location))
    config.set_main_option("path_separator", "os")
    return config


def _script(script_location: Path) -> ScriptDirectory:
    return ScriptDirectory.from_config(_config(script_location))


def head_revision(script_location: Path = MIGRATIONS_DIR) -> str:
    """The newest revision known to this version of timbertwin (e.g. ``"0001"``)."""
    head = _script(script_location).get_current_head()
    assert head is not None, f"no migration revisions in {script_location}"
    return head


def current_revision(engine: Engine) -> str | None:
    """The revision the database is at, or ``None`` if it has no schema yet."""
    with engine.connect() as connection:
        revision = MigrationContext.configure(connection).get_current_revision()
        connection.rollback()
    return revision


def upgrade(
    engine: Engine,
    revision: str = "head",
    *,
    script_location: Path = MIGRATIONS_DIR,
    shown_url: str = "",
) -> str:
    """Migrate the database to ``revision`` and return the revision it is then at.

    Args:
        engine: the store's engine.
        revision: target revision id, or ``"head"``.
        script_location: the Alembic script directory (tests pass a copy with an extra
            revision).
        shown_url: the URL (password masked) used in error messages.

    Raises:
        StoreError: the database is at a revision this script directory does not know
            (written by a newer timbertwin), or a migration failed; the message names the
            URL, both revisions and the cause.
    """
    script = _script(script_location)
    target = script.get_current_head() if revision == "head" else revision
    try:
        current = current_revision(engine)
    except SQLAlchemyError as exc:
        raise StoreError(f"cannot open the store {shown_url}: {describe_cause(exc)}") from exc
    assert target is not None, f"no migration revisions in {script_location}"
    if current == target:
        return target
    known = {rev.revision for rev in script.walk_revisions()}
    if current is not None and current not in known:
        raise StoreError(
            f"the store {shown_url} has schema revision {current!r}, which this version of "
            f"timbertwin does not know (its newest is {script.get_current_head()!r}); "
            "the database was written by a newer timbertwin: upgrade timbertwin to open it"
        )
    config = _config(script_location)
    try:
        with engine.connect() as connection:
            connection.execution_options(**{WRITE_OPTION: True})
            config.attributes["connection"] = connection
            command.upgrade(config, revision)
            connection.commit()
    except SQLAlchemyError as exc:
        # Another process may have migrated at the same moment (PostgreSQL DDL races).
        try:
            now = current_revision(engine)
        except SQLAlchemyError:
            now = None
        if now == target:
            return target
        raise StoreError(
            f"cannot migrate the store {shown_url} from schema revision {current!r} "
            f"to {target!r}: {describe_cause(exc)}"
        ) from exc
    now = current_revision(engine)
    assert now == target, f"upgrade ended at {now!r}, expected {target!r}"
    return target
