"""A campaign resumes only the same run: what each execution runs is part of its key."""

from __future__ import annotations

import numpy as np
import pytest

from timbertwin.errors import StoreError
from timbertwin.experiments.campaign import (
    CampaignConfig,
    ExecutionOutcome,
    ExecutionSpec,
    run_campaign,
)

store_mod = pytest.importorskip("timbertwin.store", reason="the store needs the 'store' extra")


def _placed(spec: ExecutionSpec) -> ExecutionOutcome:
    return ExecutionOutcome(
        verdict={"outcome": "success", "accepted": True},
        ground_truth={"seated": True, "locked": True, "placed": True},
        metrics={"peak_force_n": 1.0, "peak_torque_nm": 0.1},
        timeseries={"t": np.linspace(0.0, 1.0, 3), "wrench_ext": np.zeros((3, 6))},
    )


def _run(store, **kw) -> int:
    cfg = CampaignConfig(name="c", n=2, seed=1, **{"workers": 1, **kw})
    return run_campaign(cfg, store, _placed, progress=False)


def test_another_skill_under_the_same_name_is_refused_naming_it(tmp_path):
    store = store_mod.open_store(f"sqlite:///{tmp_path / 'c.db'}")
    _run(store, executor_sha256="a" * 64)
    with pytest.raises(StoreError) as e:
        _run(store, executor_sha256="b" * 64)
    assert "what each execution runs" in str(e.value)
    assert "--name" in str(e.value)


def test_the_same_run_resumes_with_another_number_of_workers(tmp_path):
    store = store_mod.open_store(f"sqlite:///{tmp_path / 'c.db'}")
    first = _run(store, executor_sha256="a" * 64)
    assert _run(store, executor_sha256="a" * 64, workers=2) == first
    assert len(store.executions(first)) == 4
