"""Opening the store: URLs, the environment variable, clear errors, schema versions,
concurrent opens, and (if a server is given) PostgreSQL."""

from __future__ import annotations

import importlib.util
import os
import re
import shutil
import sqlite3
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("sqlalchemy")
pytest.importorskip("alembic")

from alembic.autogenerate import compare_metadata
from alembic.runtime.migration import MigrationContext
from sqlalchemy import inspect

from timbertwin.errors import StoreError
from timbertwin.store import DEFAULT_DB_ENV, DEFAULT_URL, head_revision, open_store
from timbertwin.store._engine import create_store_engine, resolve_url
from timbertwin.store.migrate import MIGRATIONS_DIR, current_revision, upgrade
from timbertwin.store.schema import Base


def test_fresh_database_is_at_head_and_matches_the_models(tmp_path: Path) -> None:
    db = tmp_path / "fresh.db"
    with open_store(db) as store:
        assert store.schema_version() == head_revision() == "0001"
        assert store.url == f"sqlite:///{db}"
        engine = store._engine
        assert engine is not None
        with engine.connect() as connection:
            diff = compare_metadata(MigrationContext.configure(connection), Base.metadata)
            assert connection.exec_driver_sql("PRAGMA foreign_keys").scalar() == 1
            assert connection.exec_driver_sql("PRAGMA journal_mode").scalar() == "wal"
            assert connection.exec_driver_sql("PRAGMA synchronous").scalar() == 2  # FULL
            assert connection.exec_driver_sql("PRAGMA busy_timeout").scalar() == 30000
        assert diff == []
    with open_store(db, durable=False, busy_timeout_s=1.5) as store:  # reopen: no migration
        assert store.schema_version() == "0001"
        with store._engine.connect() as connection:  # type: ignore[union-attr]
            assert connection.exec_driver_sql("PRAGMA synchronous").scalar() == 1  # NORMAL
            assert connection.exec_driver_sql("PRAGMA busy_timeout").scalar() == 1500


def test_url_forms(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    with open_store("sqlite:///url.db") as store:
        store.add_cell("c", {})
    with open_store("url.db") as store:  # a plain path is a SQLite file
        assert store.get_cell(1).name == "c"
    with open_store(Path("url.db")) as store:
        assert store.get_cell(1).name == "c"
    with open_store(":memory:") as store:
        assert store.url == "sqlite://"
        assert store.add_cell("m", {}) == 1
    assert {p.name for p in tmp_path.iterdir()} >= {"url.db"}


def test_environment_variable_and_default(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    target = tmp_path / "from_env.db"
    monkeypatch.setenv(DEFAULT_DB_ENV, f"sqlite:///{target}")
    with open_store() as store:
        assert store.url == f"sqlite:///{target}"
        store.add_design("d", {}, {})
    assert target.is_file()
    monkeypatch.setenv(DEFAULT_DB_ENV, str(tmp_path / "plain_path.db"))
    with open_store() as store:
        assert store.url.endswith("plain_path.db")
    monkeypatch.delenv(DEFAULT_DB_ENV)
    assert DEFAULT_URL == "sqlite:///timbertwin.db"
    with open_store() as store:
        assert store.url == DEFAULT_URL
    assert (tmp_path / "timbertwin.db").is_file()
    # An explicit argument wins over the environment.
    monkeypatch.setenv(DEFAULT_DB_ENV, str(tmp_path / "ignored.db"))
    with open_store(tmp_path / "explicit.db"):
        pass
    assert not (tmp_path / "ignored.db").exists()


def test_a_directory_is_refused(tmp_path: Path) -> None:
    with pytest.raises(StoreError, match=re.escape(f"{tmp_path} is a directory")):
        open_store(tmp_path)
    with pytest.raises(StoreError, match="is a directory"):
        open_store(f"sqlite:///{tmp_path}")


def test_a_missing_directory_is_refused(tmp_path: Path) -> None:
    with pytest.raises(StoreError, match=re.escape(f"directory {tmp_path / 'no'} does not exist")):
        open_store(tmp_path / "no" / "x.db")
    assert not (tmp_path / "no").exists()


def test_a_file_that_is_not_a_database_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "notes.txt"
    path.write_bytes(b"these are not the tables you are looking for\n" * 100)
    with pytest.raises(StoreError) as info:
        open_store(path)
    message = str(info.value)
    assert f"sqlite:///{path}" in message
    assert "not a SQLite database" in message
    assert path.read_bytes().startswith(b"these are not")  # untouched


def test_unknown_dialect_and_bad_urls_are_refused_with_the_password_masked() -> None:
    with pytest.raises(StoreError, match="unknown database dialect 'nosuchdb'") as info:
        open_store("nosuchdb://user:s3cret@host/db")
    assert "s3cret" not in str(info.value) and "***" in str(info.value)
    with pytest.raises(StoreError, match="cannot be parsed"):
        open_store("://nothing")
    with pytest.raises(StoreError, match="cannot be parsed") as info:
        open_store("postgresql://user:s3cret@host:port/db")
    assert "s3cret" not in str(info.value)
    with pytest.raises(StoreError, match="URL is empty"):
        open_store("  ")


@pytest.mark.skipif(
    importlib.util.find_spec("MySQLdb") is not None, reason="the MySQL driver is installed"
)
def test_a_missing_driver_is_reported() -> None:
    with pytest.raises(StoreError, match="driver is not installed") as info:
        open_store("mysql+mysqldb://user:s3cret@localhost/db")
    assert "s3cret" not in str(info.value) and "mysql+mysqldb://user:***@localhost/db" in str(
        info.value
    )


def test_an_unreachable_server_is_reported() -> None:
    drivers = [d for d in ("psycopg", "psycopg2") if importlib.util.find_spec(d) is not None]
    if not drivers:
        pytest.skip("no PostgreSQL driver installed")
    url = f"postgresql+{drivers[0]}://user:s3cret@127.0.0.1:1/db?connect_timeout=2"
    with pytest.raises(StoreError, match="cannot open the store") as info:
        open_store(url)
    assert "s3cret" not in str(info.value)


def test_closed_store_and_context_manager(tmp_path: Path) -> None:
    store = open_store(tmp_path / "c.db")
    assert "open" in repr(store)
    store.close()
    store.close()  # idempotent
    assert store.closed and "closed" in repr(store)
    with pytest.raises(StoreError, match="is closed"):
        store.schema_version()
    with pytest.raises(RuntimeError), open_store(tmp_path / "c.db") as inner:
        raise RuntimeError("boom")
    assert inner.closed


def copy_migrations_with_a_second_revision(tmp_path: Path) -> Path:
    """The shipped migrations plus a revision 0002 that adds a column to ``cells``."""
    location = tmp_path / "migrations"
    shutil.copytree(MIGRATIONS_DIR, location, ignore=shutil.ignore_patterns("__pycache__"))
    (location / "versions" / "r0002_cell_note.py").write_text(
        textwrap.dedent(
            '''
            """Add cells.note."""
            import sqlalchemy as sa
            from alembic import op

            revision = "0002"
            down_revision = "0001"
            branch_labels = None
            depends_on = None


            def upgrade() -> None:
                with op.batch_alter_table("cells") as batch:
                    batch.add_column(sa.Column("note", sa.Text(), nullable=True))


            def downgrade() -> None:
                with op.batch_alter_table("cells") as batch:
                    batch.drop_column("note")
            '''
        )
    )
    return location


def test_an_old_database_is_upgraded_and_a_newer_one_refused(tmp_path: Path) -> None:
    db = tmp_path / "old.db"
    location = copy_migrations_with_a_second_revision(tmp_path)
    engine = create_store_engine(resolve_url(db))
    try:
        assert current_revision(engine) is None
        assert upgrade(engine, "0001", script_location=location) == "0001"
        with open_store(db) as store:  # this timbertwin's head is 0001: nothing to do
            cell_id = store.add_cell("kept", {"x": 1})
        assert upgrade(engine, script_location=location) == "0002"
        assert "note" in {c["name"] for c in inspect(engine).get_columns("cells")}
        assert upgrade(engine, script_location=location) == "0002"  # idempotent
    finally:
        engine.dispose()
    connection = sqlite3.connect(db)
    try:
        assert connection.execute("SELECT name FROM cells WHERE id = ?", (cell_id,)).fetchall() == [
            ("kept",)
        ]
    finally:
        connection.close()
    with pytest.raises(StoreError, match=r"revision '0002'.*newer timbertwin"):
        open_store(db)


def test_an_unknown_revision_is_refused(tmp_path: Path) -> None:
    db = tmp_path / "future.db"
    open_store(db).close()
    connection = sqlite3.connect(db)
    connection.execute("UPDATE alembic_version SET version_num = '9999'")
    connection.commit()
    connection.close()
    with pytest.raises(StoreError, match=r"revision '9999'.*newest is '0001'"):
        open_store(db)


def test_concurrent_opens_of_a_fresh_file(tmp_path: Path) -> None:
    db = tmp_path / "shared.db"
    code = textwrap.dedent(
        """
        import sys
        from timbertwin.store import open_store
        with open_store(sys.argv[1]) as store:
            store.add_event("hello", sys.argv[2])
            print(store.schema_version())
        """
    )
    processes = [
        subprocess.Popen(
            [sys.executable, "-c", code, str(db), str(i)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for i in range(4)
    ]
    outputs = [p.communicate(timeout=120) for p in processes]
    for process, (out, err) in zip(processes, outputs, strict=True):
        assert process.returncode == 0, err
        assert out.strip() == "0001"
    with open_store(db) as store:
        assert sorted(e.message for e in store.events(kind="hello")) == ["0", "1", "2", "3"]


def test_readers_see_committed_writes_of_another_connection(tmp_path: Path) -> None:
    db = tmp_path / "two.db"
    with open_store(db) as writer, open_store(db) as reader:
        campaign_id = writer.create_campaign("c", {}, seed=0, n_planned=2)
        writer.add_execution(campaign_id, 0, "a", {}, {}, {}, {}, {"x": np.ones(3)})
        assert reader.completed_executions(campaign_id) == {(0, "a")}


@pytest.mark.skipif(not os.environ.get("TIMBERTWIN_TEST_PG_URL"), reason="no PostgreSQL server")
def test_postgresql_smoke() -> None:
    url = os.environ["TIMBERTWIN_TEST_PG_URL"]
    with open_store(url) as store:
        assert store.schema_version() == head_revision()
        name = f"pg-smoke-{os.getpid()}"
        campaign_id = store.create_campaign(name, {"nan": float("nan")}, seed=1, n_planned=1)
        ts = {"wrench_ext": np.random.default_rng(0).normal(size=(50, 6))}
        store.add_execution(campaign_id, 0, "a", {}, {"success": True}, {}, {"m": 1.5}, ts)
        [record] = store.executions(campaign_id)
        assert record.timeseries is not None
        assert np.array_equal(record.timeseries["wrench_ext"], ts["wrench_ext"])
        found = store.find_campaign(name)
        assert found is not None and np.isnan(found.config["nan"])


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs os.fork")
def test_a_forked_child_does_not_share_the_parents_connections(tmp_path: Path) -> None:
    with open_store(tmp_path / "fork.db") as store:
        store.add_event("parent", "before fork")  # a pooled connection now exists
        pid = os.fork()
        if pid == 0:  # the child: the inherited store opens fresh connections
            code = 1
            try:
                store.add_event("child", "from the child")
                code = 0
            finally:
                os._exit(code)
        _, status = os.waitpid(pid, 0)
        assert os.waitstatus_to_exitcode(status) == 0
        store.add_event("parent", "after fork")
        assert [e.kind for e in store.events()] == ["parent", "child", "parent"]
