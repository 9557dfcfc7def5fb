"""Campaign planning, resume after a kill, reproducibility, summaries (fake executor)."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from support.fake_campaign import fake_executor
from timbertwin.errors import ConfigurationError, StoreError
from timbertwin.experiments.campaign import CampaignConfig, Workspace, plan_campaign, run_campaign
from timbertwin.experiments.summary import summarize

store_mod = pytest.importorskip(
    "timbertwin.store", reason="the store extra (sqlalchemy, alembic) is not installed"
)


def test_plan_is_reproducible_and_paired():
    cfg = CampaignConfig(name="c", n=20, seed=3)
    a, b = plan_campaign(cfg), plan_campaign(cfg)
    assert [s.request_dict() for s in a] == [s.request_dict() for s in b]
    assert len(a) == 40
    for s_adapt, s_pos in zip(a[::2], a[1::2], strict=True):
        assert (s_adapt.arm, s_pos.arm) == ("adaptive", "position")
        assert s_adapt.request_dict()["T_world_joint"] == s_pos.request_dict()["T_world_joint"]
        assert s_adapt.disturbance.to_dict() == s_pos.disturbance.to_dict()
    other = plan_campaign(CampaignConfig(name="c", n=20, seed=4))
    assert other[0].request_dict() != a[0].request_dict()


def test_poses_cover_the_workspace_and_a_share_is_tilted():
    ws = Workspace(tilted_share=0.2)
    specs = plan_campaign(CampaignConfig(name="c", n=300, seed=0, arms=("adaptive",), workspace=ws))
    p = np.array([s.T_world_joint.position for s in specs])
    r = np.hypot(p[:, 0], p[:, 1])
    assert r.min() >= ws.radius_min_m and r.max() <= ws.radius_max_m
    tilted = np.array([s.tilted for s in specs])
    assert 0.12 < tilted.mean() < 0.28
    z_axes = np.array([s.T_world_joint.rotation_matrix[:, 2] for s in specs])
    assert np.allclose(z_axes[~tilted], [0, 0, 1])
    assert np.all(z_axes[tilted][:, 2] < 1.0)
    # yaw over the full circle
    yaw = np.array([np.arctan2(*s.T_world_joint.rotation_matrix[1::-1, 0]) for s in specs])
    assert np.histogram(yaw, bins=8, range=(-np.pi, np.pi))[0].min() > 10


def test_pose_filter_redraws_and_gives_up_clearly():
    cfg = CampaignConfig(name="c", n=10, seed=0)
    specs = plan_campaign(cfg, pose_ok=lambda T: T.position[0] > 0)
    assert all(s.T_world_joint.position[0] > 0 for s in specs)
    with pytest.raises(ConfigurationError, match="mostly unreachable"):
        plan_campaign(cfg, pose_ok=lambda T: False, max_draws=50)


def test_config_errors():
    with pytest.raises(ConfigurationError, match="n >= 1"):
        CampaignConfig(name="c", n=0)
    with pytest.raises(ConfigurationError, match="unknown disturbance profile"):
        CampaignConfig(name="c", profile="nope")
    with pytest.raises(ConfigurationError, match="arms"):
        CampaignConfig(name="c", arms=("force",))


def _totals(store, cid):
    ex = store.executions(cid)
    s = summarize(ex)
    return len(ex), {a: (v["placed"], v["n"]) for a, v in s["arms"].items()}


def test_campaign_runs_in_parallel_stores_everything_and_is_idempotent(tmp_path):
    store = store_mod.open_store(f"sqlite:///{tmp_path / 'c.db'}")
    cfg = CampaignConfig(name="par", n=6, seed=1, workers=2)
    cid = run_campaign(cfg, store, fake_executor, progress=False)
    n, totals = _totals(store, cid)
    assert n == 12
    again = run_campaign(cfg, store, fake_executor, progress=False)  # nothing left to do
    assert again == cid and _totals(store, cid) == (n, totals)
    serial = store_mod.open_store(f"sqlite:///{tmp_path / 's.db'}")
    cid2 = run_campaign(
        CampaignConfig(name="par", n=6, seed=1, workers=1), serial, fake_executor, progress=False
    )
    assert _totals(serial, cid2)[1] == totals  # same seed, same totals, whatever the workers


def test_changed_configuration_under_the_same_name_is_refused(tmp_path):
    store = store_mod.open_store(f"sqlite:///{tmp_path / 'c.db'}")
    run_campaign(
        CampaignConfig(name="x", n=2, seed=1, workers=1), store, fake_executor, progress=False
    )
    with pytest.raises(StoreError, match="different configuration"):
        run_campaign(
            CampaignConfig(name="x", n=2, seed=2, workers=1), store, fake_executor, progress=False
        )


SCRIPT = """
from support.fake_campaign import slow_fake_executor
from timbertwin.experiments.campaign import CampaignConfig, run_campaign
from timbertwin.store import open_store
store = open_store({url!r})
cfg = CampaignConfig(name="k", n=40, seed=5, workers=1)
run_campaign(cfg, store, slow_fake_executor, progress=False)
"""


def test_a_campaign_killed_midway_resumes_to_the_same_totals(tmp_path, subprocess_env):
    url = f"sqlite:///{tmp_path / 'k.db'}"
    proc = subprocess.Popen([sys.executable, "-c", SCRIPT.format(url=url)], env=subprocess_env)
    try:
        store = None
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            time.sleep(0.2)
            if (tmp_path / "k.db").exists():
                try:
                    store = store_mod.open_store(url)
                    c = store.find_campaign("k")
                    if c is not None and len(store.completed_executions(c.id)) >= 10:
                        break
                except StoreError:
                    pass
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    store = store_mod.open_store(url)
    cid = store.find_campaign("k").id
    partial = len(store.completed_executions(cid))
    assert 10 <= partial < 80
    run_campaign(
        CampaignConfig(name="k", n=40, seed=5, workers=1), store, fake_executor, progress=False
    )
    reference = store_mod.open_store(f"sqlite:///{tmp_path / 'ref.db'}")
    rid = run_campaign(
        CampaignConfig(name="k", n=40, seed=5, workers=1), reference, fake_executor, progress=False
    )
    assert _totals(store, cid) == _totals(reference, rid)
    assert _totals(store, cid)[0] == 80
