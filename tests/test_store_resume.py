"""Transactions, crashes and resume: a killed campaign loses nothing finished, holds
nothing half-written, and resumes to the same totals as an uninterrupted run."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import textwrap
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("sqlalchemy", reason="the store extra (sqlalchemy) is not installed")
pytest.importorskip("alembic", reason="the store extra (alembic) is not installed")

from sqlalchemy import event
from sqlalchemy.orm import Session

from support.store_campaign import ARMS, CAMPAIGN, N_RUNS, SEED, fake_execution, run_fake_campaign
from timbertwin.store import DuplicateRecordError, Store, open_store
from timbertwin.store.schema import ExecutionRow


def totals(store: Store, campaign_id: int) -> dict[str, Any]:
    """Everything a report would compute from the stored executions."""
    records = store.executions(campaign_id)
    per_arm: dict[str, Any] = {}
    for arm in ARMS:
        mine = [r for r in records if r.arm == arm]
        per_arm[arm] = {
            "n": len(mine),
            "n_success": sum(r.verdict["success"] for r in mine),
            "sum_error_m": sum(r.metrics["final_error_m"] for r in mine),
            "sum_peak_force_n": sum(r.metrics["peak_force_n"] for r in mine),
        }
    return {
        "per_arm": per_arm,
        "executions": [(r.index, r.arm, r.request, r.verdict, r.metrics) for r in records],
        "wrench_sum": float(sum(r.timeseries["wrench_ext"].sum() for r in records)),  # type: ignore[index]
        "summary": store.campaign_summary(campaign_id).n_success_by_arm,
    }


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """Totals of an uninterrupted run with the same seed."""
    with open_store(tmp_path_factory.mktemp("ref") / "ref.db", durable=False) as store:
        campaign_id = run_fake_campaign(store)
        result = totals(store, campaign_id)
    assert result["per_arm"]["adaptive"]["n"] == N_RUNS
    assert 0 < result["per_arm"]["adaptive"]["n_success"] < N_RUNS  # a non-trivial campaign
    return result


@pytest.fixture
def fail_on_execution_flush() -> Iterator[Callable[[BaseException, int], None]]:
    """Arm a hook that raises inside the transaction of the n-th add_execution,
    after its row has been sent to the database (flushed) but before the commit."""
    listeners: list[Callable[..., None]] = []

    def arm(exc: BaseException, nth: int = 1) -> None:
        count = [0]

        def after_flush(session: Session, _context: object) -> None:
            if any(isinstance(obj, ExecutionRow) for obj in session.new):
                count[0] += 1
                if count[0] == nth:
                    raise exc

        event.listen(Session, "after_flush", after_flush)
        listeners.append(after_flush)

    yield arm
    for listener in listeners:
        event.remove(Session, "after_flush", listener)


def child_script(tmp_path: Path) -> Path:
    """A script that runs the fake campaign; it SIGKILLs itself inside the transaction
    of the n-th execution if asked (argv[2] > 0), and prints a line per execution."""
    script = tmp_path / "campaign_child.py"
    script.write_text(
        textwrap.dedent(
            """
            import os, signal, sys, time
            from sqlalchemy import event
            from sqlalchemy.orm import Session
            from timbertwin.store import open_store
            from timbertwin.store.schema import ExecutionRow
            from support.store_campaign import run_fake_campaign

            url, kill_at, delay_s = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
            count = 0

            def after_flush(session, context):
                global count
                if any(isinstance(obj, ExecutionRow) for obj in session.new):
                    count += 1
                    if count == kill_at:
                        os.kill(os.getpid(), signal.SIGKILL)

            event.listen(Session, "after_flush", after_flush)

            def progress(index, arm):
                print(index, arm, flush=True)
                time.sleep(delay_s)

            with open_store(url) as store:
                run_fake_campaign(store, progress=progress)
            print("finished", flush=True)
            """
        )
    )
    return script


def check_only_complete_executions(db: Path, reference: dict[str, Any]) -> int:
    """The database is intact and every stored execution equals the reference's."""
    connection = sqlite3.connect(db)
    try:
        assert connection.execute("PRAGMA integrity_check").fetchall() == [("ok",)]
    finally:
        connection.close()
    expected = {(index, arm): rest for index, arm, *rest in reference["executions"]}
    with open_store(db) as store:
        campaign = store.find_campaign(CAMPAIGN)
        assert campaign is not None and campaign.status == "running"
        records = store.executions(campaign.id)
        for record in records:
            assert [record.request, record.verdict, record.metrics] == expected[
                (record.index, record.arm)
            ]
            ts = fake_execution(SEED, record.index, record.arm)["timeseries"]
            assert record.timeseries is not None
            assert np.array_equal(record.timeseries["wrench_ext"], ts["wrench_ext"])
        return len(records)


def test_exception_inside_add_execution_writes_nothing(
    tmp_path: Path, fail_on_execution_flush: Callable[[BaseException, int], None]
) -> None:
    with open_store(tmp_path / "tx.db") as store:
        campaign_id = store.create_campaign("c", {}, seed=0, n_planned=3)
        store.add_execution(campaign_id, 0, "a", {}, {}, {}, {"m": 1.0}, {"t": np.arange(3.0)})
        fail_on_execution_flush(RuntimeError("simulated failure"), 1)
        with pytest.raises(RuntimeError, match="simulated failure"):
            store.add_execution(campaign_id, 1, "a", {}, {}, {}, {}, {"t": np.arange(3.0)})
        assert store.completed_executions(campaign_id) == {(0, "a")}
        # The store is still usable, and the same execution can now be stored.
        store.add_execution(campaign_id, 1, "a", {}, {}, {}, {}, {"t": np.arange(3.0)})
        assert store.completed_executions(campaign_id) == {(0, "a"), (1, "a")}


def test_ctrl_c_inside_add_execution_writes_nothing(
    tmp_path: Path,
    fail_on_execution_flush: Callable[[BaseException, int], None],
    reference: dict[str, Any],
) -> None:
    db = tmp_path / "ctrl_c.db"
    fail_on_execution_flush(KeyboardInterrupt(), 7)
    with open_store(db) as store, pytest.raises(KeyboardInterrupt):
        run_fake_campaign(store)
    assert check_only_complete_executions(db, reference) == 6
    with open_store(db) as store:
        campaign_id = run_fake_campaign(store)
        assert totals(store, campaign_id) == reference


def test_duplicate_execution_is_refused_and_changes_nothing(tmp_path: Path) -> None:
    with open_store(tmp_path / "dup.db") as store:
        campaign_id = store.create_campaign("c", {}, seed=0, n_planned=1)
        store.add_execution(campaign_id, 0, "a", {}, {"success": True}, {}, {"m": 1.0})
        with pytest.raises(DuplicateRecordError, match="index 0 and arm 'a'"):
            store.add_execution(campaign_id, 0, "a", {}, {"success": False}, {}, {"m": 2.0})
        [record] = store.executions(campaign_id)
        assert record.metrics == {"m": 1.0} and record.verdict == {"success": True}
        store.add_execution(campaign_id, 0, "b", {}, {}, {}, {})  # another arm is fine


def test_process_killed_inside_a_transaction_resumes_to_the_same_totals(
    tmp_path: Path, reference: dict[str, Any], subprocess_env: dict[str, str]
) -> None:
    db = tmp_path / "killed.db"
    kill_at = 9  # dies after flushing, before committing, its 9th execution
    child = subprocess.run(
        [sys.executable, str(child_script(tmp_path)), str(db), str(kill_at), "0"],
        env=subprocess_env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert child.returncode == -signal.SIGKILL, child.stderr
    assert len(child.stdout.splitlines()) == kill_at - 1
    assert check_only_complete_executions(db, reference) == kill_at - 1
    with open_store(db) as store:
        campaign_id = run_fake_campaign(store)
        assert totals(store, campaign_id) == reference
        assert len(store.events(kind="resume")) == 1


def test_process_killed_from_outside_resumes_to_the_same_totals(
    tmp_path: Path, reference: dict[str, Any], subprocess_env: dict[str, str]
) -> None:
    db = tmp_path / "sigkill.db"
    process = subprocess.Popen(
        [sys.executable, str(child_script(tmp_path)), str(db), "0", "0.02"],
        env=subprocess_env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert process.stdout is not None
        lines = [process.stdout.readline() for _ in range(5)]
        assert all(line.strip() for line in lines), process.stderr.read() if process.stderr else ""
        os.kill(process.pid, signal.SIGKILL)
        process.wait(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    assert process.returncode == -signal.SIGKILL
    n_stored = check_only_complete_executions(db, reference)
    assert 5 <= n_stored < N_RUNS * len(ARMS)
    with open_store(db) as store:
        campaign_id = run_fake_campaign(store)
        assert totals(store, campaign_id) == reference
        campaign = store.get_campaign(campaign_id)
        assert campaign.status == "finished" and campaign.summary is not None
