"""The store's connection handling: sessions, transactions, errors, validation helpers."""

from __future__ import annotations

import os
import weakref
from collections.abc import Iterator
from contextlib import contextmanager
from datetime import UTC, datetime
from types import TracebackType
from typing import Any, TypeVar

from sqlalchemy import Engine
from sqlalchemy.exc import IntegrityError, SQLAlchemyError
from sqlalchemy.orm import Session

from timbertwin.errors import ConfigurationError, StoreError
from timbertwin.store._engine import WRITE_OPTION, describe_cause
from timbertwin.store._json import from_jsonable
from timbertwin.store.migrate import current_revision
from timbertwin.store.schema import LABEL_LENGTH, NAME_LENGTH, Base

RowT = TypeVar("RowT", bound=Base)


class RecordNotFoundError(StoreError, LookupError):
    """No record of that kind with that id (or name) is stored."""


class DuplicateRecordError(StoreError):
    """A record with the same unique key is already stored (e.g. an execution's
    ``(campaign, index, arm)``, or a campaign's name)."""


def aware(value: datetime) -> datetime:
    """``value`` as a timezone-aware UTC time (SQLite returns naive UTC times)."""
    return value.replace(tzinfo=UTC) if value.tzinfo is None else value.astimezone(UTC)


def maybe_aware(value: datetime | None) -> datetime | None:
    """:func:`aware`, passing ``None`` through."""
    return None if value is None else aware(value)


def loaded(value: Any) -> dict[str, Any]:
    """A JSON column read back as a dict (see :func:`~timbertwin.store._json.from_jsonable`)."""
    result = from_jsonable(value)
    assert isinstance(result, dict), f"JSON column holds a {type(result).__name__}, not a dict"
    return result


def check_name(value: object, where: str, *, max_length: int = NAME_LENGTH) -> str:
    """A non-empty ``str`` of at most ``max_length`` characters, else ConfigurationError."""
    if not isinstance(value, str) or not value.strip():
        raise ConfigurationError(f"{where} must be a non-empty str, got {value!r}")
    if len(value) > max_length:
        raise ConfigurationError(
            f"{where} is {len(value)} characters long; at most {max_length} are allowed"
        )
    return value


def check_label(value: object, where: str) -> str:
    """An arm, status or event kind: a non-empty str of at most 64 characters."""
    return check_name(value, where, max_length=LABEL_LENGTH)


def check_int(value: object, where: str, *, minimum: int, maximum: int = 2**63 - 1) -> int:
    """An ``int`` (numpy integers accepted, bool refused) in ``[minimum, maximum]``."""
    if isinstance(value, bool) or not hasattr(value, "__index__"):
        raise ConfigurationError(f"{where} must be an int, got {value!r}")
    number = int(value.__index__())
    if not minimum <= number <= maximum:
        raise ConfigurationError(f"{where} must be in [{minimum}, {maximum}], got {number}")
    return number


def check_id(value: object, where: str) -> int:
    """A record id: an int >= 1."""
    return check_int(value, where, minimum=1)


def _dispose_in_child(ref: weakref.ReferenceType[StoreCore]) -> None:
    store = ref()
    if store is not None and store._engine is not None:
        store._engine.dispose(close=False)


class StoreCore:
    """Owns the engine; every public method runs in its own short transaction."""

    def __init__(self, engine: Engine, *, shown_url: str) -> None:
        """Wrap an engine whose schema is already at head (use :func:`open_store`)."""
        self._engine: Engine | None = engine
        self._shown_url = shown_url
        # A forked child (a campaign worker) must not reuse the parent's connections.
        ref = weakref.ref(self)
        os.register_at_fork(after_in_child=lambda: _dispose_in_child(ref))

    @property
    def url(self) -> str:
        """The database URL, password masked."""
        return self._shown_url

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` was called."""
        return self._engine is None

    def close(self) -> None:
        """Close every pooled connection; the store cannot be used afterwards."""
        if self._engine is not None:
            self._engine.dispose()
            self._engine = None

    def __enter__(self) -> StoreCore:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "closed" if self.closed else "open"
        return f"{type(self).__name__}({self._shown_url!r}, {state})"

    def _require_engine(self) -> Engine:
        if self._engine is None:
            raise StoreError(f"the store {self._shown_url} is closed")
        return self._engine

    def schema_version(self) -> str:
        """The schema revision of the database (the migration head, e.g. ``"0001"``)."""
        engine = self._require_engine()
        try:
            revision = current_revision(engine)
        except SQLAlchemyError as exc:
            raise StoreError(
                f"cannot read the schema version of {self._shown_url}: {describe_cause(exc)}"
            ) from exc
        if revision is None:
            raise StoreError(f"the store {self._shown_url} has no schema")
        return revision

    @contextmanager
    def _session(
        self, what: str, *, write: bool, duplicate: str | None = None
    ) -> Iterator[Session]:
        """One transaction: committed when the block ends, rolled back on any exception.

        Args:
            what: the operation, for error messages (``"add_execution"``).
            write: whether the block writes (SQLite: ``BEGIN IMMEDIATE``).
            duplicate: the message of the :class:`DuplicateRecordError` raised if a
                unique constraint refuses the write.
        """
        engine = self._require_engine()
        try:
            with engine.connect() as connection:
                if write:
                    connection.execution_options(**{WRITE_OPTION: True})
                with Session(bind=connection, expire_on_commit=False) as session, session.begin():
                    yield session
        except IntegrityError as exc:
            if duplicate is not None:
                raise DuplicateRecordError(duplicate) from exc
            raise StoreError(
                f"{what}: refused by the store {self._shown_url}: {describe_cause(exc)}"
            ) from exc
        except SQLAlchemyError as exc:
            raise StoreError(
                f"{what}: failed on the store {self._shown_url}: {describe_cause(exc)}"
            ) from exc

    def _get(self, session: Session, row_type: type[RowT], record_id: int, kind: str) -> RowT:
        row = session.get(row_type, record_id)
        if row is None:
            raise RecordNotFoundError(f"no {kind} with id {record_id} in {self._shown_url}")
        return row
