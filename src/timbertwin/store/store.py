"""The :class:`Store` and :func:`open_store`."""

from __future__ import annotations

import os

from sqlalchemy.engine import URL
from sqlalchemy.exc import SQLAlchemyError

from timbertwin.errors import StoreError
from timbertwin.store._artifacts import ArtifactsMixin
from timbertwin.store._assemblies import AssembliesMixin
from timbertwin.store._campaigns import CampaignsMixin
from timbertwin.store._engine import (
    create_store_engine,
    describe_cause,
    display_url,
    resolve_url,
)
from timbertwin.store.migrate import upgrade


class Store(ArtifactsMixin, CampaignsMixin, AssembliesMixin):
    """The digital twin's database: designs, demonstrations, skills, cells, campaigns,
    executions, assemblies and events.

    Open one with :func:`open_store`. Every method is one short transaction: when it
    returns, what it wrote is committed (a crash or Ctrl-C afterwards loses nothing);
    when it raises, nothing of it is written. Records returned are frozen values,
    independent of the database. Use it as a context manager or call :meth:`close`.

    One process should write (a campaign's parent process); any number may open the
    same SQLite file at once (WAL, busy timeout). After ``fork`` a child must open its
    own store; the inherited one drops its connections without closing the parent's.
    """

    def __enter__(self) -> Store:
        return self


def open_store(
    url: str | os.PathLike[str] | URL | None = None,
    *,
    durable: bool = True,
    busy_timeout_s: float = 30.0,
) -> Store:
    """Open (creating if needed) the store and migrate its schema to the newest revision.

    Args:
        url: an SQLAlchemy URL (``"sqlite:///runs.db"``, ``"postgresql+psycopg://..."``),
            a SQLite file path, ``":memory:"``, or ``None`` for the environment variable
            ``TIMBERTWIN_DB`` or, if unset, ``"sqlite:///timbertwin.db"``.
        durable: SQLite: fsync every commit (``synchronous=FULL``) so that commits
            survive a power cut; ``False`` still survives a killed process.
        busy_timeout_s: SQLite: how long [s] to wait for another connection's lock.

    Returns:
        The open :class:`Store`.

    Raises:
        StoreError: the URL is invalid or names an unknown dialect or a missing driver,
            the database cannot be opened (a directory, a file that is not a database,
            a server that refuses), or the schema cannot be migrated (e.g. it is newer
            than this timbertwin). The message gives the URL with its password masked
            and the cause.
    """
    resolved = resolve_url(url)
    shown = display_url(resolved)
    engine = create_store_engine(resolved, durable=durable, busy_timeout_s=busy_timeout_s)
    try:
        upgrade(engine, shown_url=shown)
    except StoreError:
        engine.dispose()
        raise
    except SQLAlchemyError as exc:  # pragma: no cover - upgrade maps these already
        engine.dispose()
        raise StoreError(f"cannot open the store {shown}: {describe_cause(exc)}") from exc
    return Store(engine, shown_url=shown)
