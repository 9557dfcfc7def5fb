"""Alembic environment: migrate the connection handed over by ``timbertwin.store.migrate``.

There is no ``alembic.ini``: :func:`timbertwin.store.migrate.upgrade` builds the
configuration in code and passes an open connection in ``config.attributes``.
"""

from __future__ import annotations

from alembic import context

from timbertwin.store.schema import Base

connection = context.config.attributes.get("connection")
if connection is None:
    raise RuntimeError(
        "timbertwin's migrations run through timbertwin.store.migrate.upgrade(), "
        "which passes a connection; the alembic command line is not configured"
    )
context.configure(
    connection=connection,
    target_metadata=Base.metadata,
    transactional_ddl=True,
    render_as_batch=True,
)
with context.begin_transaction():
    context.run_migrations()
