"""Database URLs and engines: defaults, SQLite settings, readable connection errors.

SQLite (the default) is configured on every new connection:

* ``PRAGMA foreign_keys = ON`` — references are checked;
* ``PRAGMA busy_timeout`` — a connection that finds the file locked waits instead of
  failing at once, so that several processes can open the same store;
* ``PRAGMA journal_mode = WAL`` — readers never block the writer and the writer never
  blocks readers; a killed process leaves a consistent database (SQLite recovers the
  write-ahead log on the next open);
* ``PRAGMA synchronous = FULL`` (``durable=True``) or ``NORMAL`` — with ``FULL`` a
  committed transaction survives even a power cut, with ``NORMAL`` "only" a crash of the
  process;
* the ``sqlite3`` driver's legacy transaction handling is switched off and SQLAlchemy
  emits ``BEGIN`` itself (the recipe of the SQLAlchemy SQLite documentation), so that
  DDL is transactional; writing sessions use ``BEGIN IMMEDIATE``, which takes the write
  lock up front and so cannot dead-lock against another writer.
"""

from __future__ import annotations

import functools
import json
import os
import re
import sqlite3
from pathlib import Path
from typing import Any

from sqlalchemy import Connection, Engine, create_engine, event
from sqlalchemy.engine import URL, make_url
from sqlalchemy.exc import ArgumentError, NoSuchModuleError
from sqlalchemy.pool import ConnectionPoolEntry, StaticPool

from timbertwin.errors import StoreError

DEFAULT_DB_ENV = "TIMBERTWIN_DB"
"""Environment variable holding the store's URL (or a SQLite file path)."""
DEFAULT_URL = "sqlite:///timbertwin.db"
"""The store used when neither an argument nor :data:`DEFAULT_DB_ENV` names one."""
WRITE_OPTION = "timbertwin_write"
"""Connection execution option: the transaction will write (SQLite: BEGIN IMMEDIATE)."""


def resolve_url(url: str | os.PathLike[str] | URL | None) -> URL:
    """Turn the ``url`` argument of :func:`~timbertwin.store.open_store` into a URL.

    Args:
        url: an SQLAlchemy URL (``"sqlite:///runs.db"``,
            ``"postgresql+psycopg://user:pw@host/db"``), a file path (taken as a SQLite
            file), ``":memory:"``, or ``None`` for ``$TIMBERTWIN_DB`` or, if that is
            unset or empty, :data:`DEFAULT_URL`.

    Raises:
        StoreError: the string is not a valid URL.
    """
    if url is None:
        url = os.environ.get(DEFAULT_DB_ENV) or DEFAULT_URL
    if isinstance(url, URL):
        return url
    if isinstance(url, os.PathLike) or "://" not in url:
        text = os.fspath(url)
        if not text.strip():
            raise StoreError("store URL is empty; give an SQLAlchemy URL or a SQLite file path")
        if text == ":memory:":
            return make_url("sqlite://")
        return URL.create("sqlite", database=text)
    try:
        return make_url(url)
    except (ArgumentError, ValueError) as exc:
        shown = re.sub(r"(://[^:/@]*:)[^@]*@", r"\1***@", url)
        raise StoreError(
            f"store URL {shown!r} cannot be parsed ({exc}); expected an SQLAlchemy URL such as "
            "'sqlite:///timbertwin.db' or 'postgresql+psycopg://user@host/db', or a file path"
        ) from exc


def display_url(url: URL) -> str:
    """The URL as a string with any password replaced by ``***`` (SQLite paths unescaped)."""
    if url.get_backend_name() == "sqlite":
        return f"{url.drivername}:///{url.database}" if url.database else f"{url.drivername}://"
    return url.render_as_string(hide_password=True)


def sqlite_file(url: URL) -> Path | None:
    """The file of a SQLite URL, or ``None`` for other back-ends and in-memory databases."""
    if url.get_backend_name() != "sqlite":
        return None
    database = url.database or ""
    if database in ("", ":memory:") or database.startswith("file:"):
        return None
    return Path(database)


def _check_sqlite_path(path: Path, shown: str) -> None:
    if path.is_dir():
        raise StoreError(f"cannot open the store {shown}: {path} is a directory, not a file")
    parent = path.absolute().parent
    if not parent.is_dir():
        raise StoreError(
            f"cannot open the store {shown}: directory {parent} does not exist (create it first)"
        )


def _on_sqlite_connect(
    dbapi_connection: sqlite3.Connection,
    _record: ConnectionPoolEntry,
    *,
    busy_timeout_ms: int,
    synchronous: str,
    wal: bool,
) -> None:
    dbapi_connection.isolation_level = None  # SQLAlchemy emits BEGIN (see _on_sqlite_begin)
    cursor = dbapi_connection.cursor()
    try:
        cursor.execute(f"PRAGMA busy_timeout = {busy_timeout_ms:d}")
        cursor.execute("PRAGMA foreign_keys = ON")
        if wal:
            cursor.execute("PRAGMA journal_mode = WAL")
        cursor.execute(f"PRAGMA synchronous = {synchronous}")
    finally:
        cursor.close()


def _on_sqlite_begin(connection: Connection) -> None:
    write = connection.get_execution_options().get(WRITE_OPTION, False)
    connection.exec_driver_sql("BEGIN IMMEDIATE" if write else "BEGIN")


def create_store_engine(url: URL, *, durable: bool = True, busy_timeout_s: float = 30.0) -> Engine:
    """Create the engine for ``url`` with the settings described in the module docstring.

    Args:
        url: the resolved URL (see :func:`resolve_url`).
        durable: SQLite only: ``synchronous = FULL`` if true, else ``NORMAL``.
        busy_timeout_s: SQLite only: how long [s] to wait for a lock held by another
            connection before failing.

    Raises:
        StoreError: unknown dialect, missing driver, a SQLite path that is a directory
            or lies in a missing directory.
    """
    shown = display_url(url)
    if busy_timeout_s < 0:
        raise StoreError(f"busy_timeout_s must be >= 0 s, got {busy_timeout_s}")
    kwargs: dict[str, Any] = {
        "json_serializer": functools.partial(json.dumps, allow_nan=False, separators=(",", ":")),
    }
    is_sqlite = url.get_backend_name() == "sqlite"
    path = sqlite_file(url) if is_sqlite else None
    if is_sqlite:
        if path is not None:
            _check_sqlite_path(path, shown)
        else:  # one shared connection, so that an in-memory database is one database
            kwargs["poolclass"] = StaticPool
            kwargs["connect_args"] = {"check_same_thread": False}
    try:
        engine = create_engine(url, **kwargs)
    except NoSuchModuleError as exc:
        raise StoreError(
            f"cannot open the store {shown}: unknown database dialect "
            f"{url.drivername!r}; use e.g. 'sqlite:///file.db' or 'postgresql+psycopg://...'"
        ) from exc
    except ImportError as exc:
        raise StoreError(
            f"cannot open the store {shown}: the database driver is not installed ({exc})"
        ) from exc
    except ArgumentError as exc:
        raise StoreError(f"cannot open the store {shown}: {exc}") from exc
    if is_sqlite:
        event.listen(
            engine,
            "connect",
            functools.partial(
                _on_sqlite_connect,
                busy_timeout_ms=round(busy_timeout_s * 1000),
                synchronous="FULL" if durable else "NORMAL",
                wal=path is not None,
            ),
        )
        event.listen(engine, "begin", _on_sqlite_begin)
    return engine


def describe_cause(exc: BaseException) -> str:
    """A one-line reason for a database exception (the driver's message, if any)."""
    cause = getattr(exc, "orig", None) or exc
    text = str(cause).strip().splitlines()
    reason = text[0] if text else type(cause).__name__
    if "file is not a database" in reason:
        reason += " (the path names a file that is not a SQLite database)"
    elif "unable to open database file" in reason:
        reason += " (check that the path is a writable file in an existing directory)"
    return reason
