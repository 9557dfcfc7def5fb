"""`timbertwin serve`'s HTTP API, in process: every endpoint, its errors, the token rules."""

from __future__ import annotations

import json
import time

import pytest

pytest.importorskip("fastapi", reason="needs the server extra: pip install -e '.[server]'")
pytest.importorskip("httpx", reason="the API tests need httpx (the test extra)")
pytest.importorskip("sqlalchemy", reason="needs the store extra")

from fastapi.testclient import TestClient

from support.server import design_and_skill, fail_first_insertions
from timbertwin.errors import ConfigurationError
from timbertwin.server import ServerConfig, create_app

TOKEN = "s3cret-token-for-tests"


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    return design_and_skill(tmp_path_factory.mktemp("server"))


@pytest.fixture
def client(tmp_path):
    with TestClient(create_app(ServerConfig(db=f"sqlite:///{tmp_path / 'tw.db'}"))) as c:
        yield c


def _post_plan_and_skill(c, files, headers=None):
    plan, skill = files
    d = c.post("/api/plans", content=plan.read_bytes(), headers=headers)
    s = c.post("/api/skills", content=skill.read_bytes(), headers=headers)
    assert d.status_code == 201 and s.status_code == 201, (d.text, s.text)
    return d.json()["design_id"], s.json()["skill_id"]


def _wait(c, until, timeout_s=120.0):
    t_end = time.time() + timeout_s
    while time.time() < t_end:
        st = c.get("/api/assembly").json()
        if until(st):
            return st
        time.sleep(0.05)
    raise AssertionError(f"timed out; last state {st}")


def _ended(st):
    return st["status"] in ("finished", "failed", "stopped", "aborted", "error")


def test_health_answers_200_when_ready(client):
    r = client.get("/api/health")
    assert r.status_code == 200
    assert r.json()["status"] == "ok" and r.json()["services"] == 8


def test_every_registered_service_is_an_endpoint_with_its_typed_schema(client):
    api = client.get("/openapi.json").json()
    names = {s["name"] for s in client.get("/api/services").json()}
    assert names == {
        "move_ptp",
        "move_linear",
        "gripper",
        "screw",
        "insert_skill",
        "back_out",
        "teach",
        "learn",
    }
    for name in names:
        op = api["paths"][f"/api/services/{name}"]["post"]
        ref = op["requestBody"]["content"]["application/json"]["schema"]["$ref"]
        assert ref.split("/")[-1] in api["components"]["schemas"]
    insert = api["components"]["schemas"]["InsertSkillRequestBody"]
    assert {"skill_id", "T_world_joint", "adaptation"} <= set(insert["properties"])
    # the probe and the modulation (a choice of two) cross the wire too
    assert {"probe", "probe_tolerances", "modulation"} <= set(insert["properties"])
    assert "paper" in json.dumps(insert["properties"]["modulation"])
    assert insert["required"] == ["skill_id", "T_world_joint"]
    assert "PoseModel" in api["components"]["schemas"]


def test_motion_services_are_off_unless_allowed(client):
    r = client.post("/api/services/move_ptp", json={"joints": [0, -1.57, 0, -1.57, 0, 0]})
    assert r.status_code == 403 and "--allow-motion" in r.json()["detail"]
    enabled = {s["name"]: s["enabled"] for s in client.get("/api/services").json()}
    assert enabled["learn"] and not enabled["move_ptp"]


def test_an_unknown_service_and_a_bad_request_are_4xx_with_a_message(client):
    r = client.post("/api/services/fly", json={})
    assert r.status_code == 404 and "move_ptp" in r.json()["detail"]
    r = client.post("/api/services/learn", json={"joint": {}})  # demonstration_id missing
    assert r.status_code == 422 and "demonstration_id" in r.json()["detail"]
    r = client.post(
        "/api/services/learn", content=b"{not json", headers={"content-type": "application/json"}
    )
    assert r.status_code == 422
    bad_pose = {"demonstration_id": 1, "joint": {}, "T_world_joint": {"position": [0, 0]}}
    r = client.post("/api/services/learn", json=bad_pose)
    assert r.status_code == 422 and "position" in r.json()["detail"]


def test_learn_of_a_missing_demonstration_is_404(client):
    body = {
        "demonstration_id": 7,
        "joint": {},
        "T_world_joint": {"position": [0, 0, 0], "quat_wxyz": [1, 0, 0, 0]},
    }
    r = client.post("/api/services/learn", json=body)
    assert r.status_code == 404 and "demonstration" in r.json()["detail"]


def test_a_plan_is_validated_stored_and_read_back(client, files):
    plan = json.loads(files[0].read_text())
    r = client.post("/api/plans?name=truss", json=plan)
    assert r.status_code == 201 and r.json()["steps"] == len(plan["steps"])
    did = r.json()["design_id"]
    assert client.get("/api/designs").json()[0]["name"] == "truss"
    assert client.get(f"/api/designs/{did}").json()["plan"]["steps"] == plan["steps"]


@pytest.mark.parametrize(
    ("body", "status", "words"),
    [
        (b"{", 400, "not valid JSON"),
        (b"[1, 2]", 422, "JSON object"),
        (b'{"schema": "other"}', 422, "not an assembly plan"),
        (b'{"schema": "timbertwin.assembly_plan", "version": 1}', 422, "plan"),
    ],
)
def test_a_bad_plan_is_refused_saying_why(client, body, status, words):
    r = client.post("/api/plans", content=body)
    assert r.status_code == status and words in r.json()["detail"]
    assert client.get("/api/health").status_code == 200  # the twin keeps running


def test_a_body_over_the_limit_is_413(tmp_path):
    app = create_app(ServerConfig(db=f"sqlite:///{tmp_path / 'x.db'}", max_body_bytes=2048))
    with TestClient(app) as c:
        r = c.post("/api/plans", content=b" " * 5000)
        assert r.status_code == 413 and "2048" in r.json()["detail"]


def test_missing_records_are_404(client):
    for path in (
        "/api/designs/5",
        "/api/skills/5",
        "/api/demonstrations/5",
        "/api/campaigns/5",
        "/api/campaigns/5/executions",
        "/api/executions/5/timeseries",
        "/api/assemblies/5",
        "/api/assemblies/5/as_built",
        "/api/assembly",
        "/api/campaign_runs/x",
    ):
        r = client.get(path)
        assert r.status_code == 404, path
        assert r.json()["detail"], path


def test_a_bad_skill_is_refused(client):
    r = client.post("/api/skills", json={"format": "nope"})
    assert r.status_code == 422


def test_another_address_needs_a_token():
    with pytest.raises(ConfigurationError, match="token"):
        ServerConfig(host="0.0.0.0")
    assert ServerConfig(host="0.0.0.0", token=TOKEN).token == TOKEN


def test_with_a_token_every_state_change_needs_it_and_reads_do_not(tmp_path, files):
    cfg = ServerConfig(db=f"sqlite:///{tmp_path / 't.db'}", token=TOKEN)
    with TestClient(create_app(cfg)) as c:
        assert c.get("/api/health").json()["token_required"]
        r = c.post("/api/plans", content=files[0].read_bytes())
        assert r.status_code == 401 and "token" in r.json()["detail"]
        bad = {"Authorization": "Bearer wrong-token-x"}
        assert c.post("/api/plans", content=files[0].read_bytes(), headers=bad).status_code == 401
        good = {"Authorization": f"Bearer {TOKEN}"}
        _post_plan_and_skill(c, files, headers=good)
        assert c.get("/api/designs").status_code == 200
        for path in ("/api/assembly/abort", "/api/workbench/reset", "/api/services/learn"):
            assert c.post(path, json={}).status_code == 401, path


def test_the_stream_sends_json_frames(client):
    with client.stream("GET", "/api/stream?hz=60") as r:
        assert r.headers["content-type"].startswith("text/event-stream")
        lines = []
        for line in r.iter_lines():
            if line.startswith("data: "):
                lines.append(json.loads(line[6:]))
            if len(lines) == 3:
                break
    assert [f["frame"] for f in lines] == sorted(f["frame"] for f in lines)
    assert {"seq", "t_wall", "robots", "assembly"} <= set(lines[0])


@pytest.mark.sim
def test_an_assembly_runs_and_its_records_and_as_built_are_read(client, files):
    did, sid = _post_plan_and_skill(client, files)
    r = client.post("/api/assembly", json={"design_id": did, "skill_id": sid, "steps": 3})
    assert r.status_code == 202
    st = _wait(client, _ended)
    assert st["status"] == "finished", st
    assert [s["state"] for s in st["steps"].values()] == ["done"] * 3
    aid = st["assembly_id"]
    rec = client.get(f"/api/assemblies/{aid}").json()
    assert [s["step_index"] for s in rec["steps"]] == [0, 1, 2]
    built = client.get(f"/api/assemblies/{aid}/as_built").json()
    assert built["schema"] == "timbertwin.assembly_plan"
    states = [s["as_built"]["status"] for s in built["studs"]]
    assert states.count("done") == 3 and states.count("pending") == len(states) - 3
    # the three place steps ran in physics (the default, as in timbertwin assemble)
    done = [s["as_built"] for s in built["studs"] if s["as_built"]["status"] == "done"]
    assert [b["source"] for b in done] == ["physics"] * 3
    assert all(b["truth"]["placed"] for b in done)
    scene = client.get("/api/assembly/scene").json()
    assert len(scene["studs"]) == len(built["studs"])
    # a second start while none runs is fine; a mismatched resume is a 409
    r = client.post(
        "/api/assembly",
        json={"design_id": did, "skill_id": sid, "steps": 3, "seed": 5, "name": st["name"]},
    )
    assert r.status_code == 202
    st = _wait(client, _ended)
    assert st["status"] == "error" and "seed" in st["error"]


@pytest.mark.sim
def test_collaboration_is_answered_over_the_api_and_the_assembly_resumes(
    client, files, monkeypatch
):
    calls = fail_first_insertions(monkeypatch, n_failures=1)
    did, sid = _post_plan_and_skill(client, files)
    body = {"design_id": did, "skill_id": sid, "steps": 4, "max_retries": 0}
    assert client.post("/api/assembly", json=body).status_code == 202
    st = _wait(client, lambda s: s["prompt"] is not None or _ended(s))
    assert st["status"] == "awaiting_operator", st
    assert st["prompt"]["label"].startswith("step 4") and "pose error" in st["prompt"]["reason"]
    assert client.post("/api/assembly/answer", json={"confirm": True}).status_code == 200
    st = _wait(client, _ended)
    assert st["status"] == "finished", st
    assert st["steps"]["3"]["state"] == "assisted" and len(calls) == 2
    r = client.post("/api/assembly/answer", json={"confirm": True})
    assert r.status_code == 409  # nothing is waiting any more


@pytest.mark.sim
def test_pause_resume_and_abort(client, files, monkeypatch):
    fail_first_insertions(monkeypatch, n_failures=0, delay_s=30.0)
    did, sid = _post_plan_and_skill(client, files)
    body = {"design_id": did, "skill_id": sid, "steps": 5}
    assert client.post("/api/assembly", json=body).status_code == 202
    assert client.post("/api/assembly/pause").json()["status"] in ("paused", "starting")
    time.sleep(0.5)
    st = client.get("/api/assembly").json()
    assert (
        st["status"] == "paused"
        and len([s for s in st["steps"].values() if s["state"] == "done"]) <= 1
    )
    assert client.post("/api/assembly", json=body).status_code == 422  # one at a time
    assert client.post("/api/assembly/resume").json()["status"] == "running"
    _wait(client, lambda s: (s["current"] or {}).get("service") == "insert_skill")
    assert client.post("/api/assembly/abort").status_code == 200
    st = _wait(client, _ended, timeout_s=30)
    assert st["status"] == "aborted", st
    rec = client.get(f"/api/assemblies/{st['assembly_id']}").json()
    assert rec["status"] == "failed" and rec["summary"]["failure"]["kind"] == "aborted"
    assert client.post("/api/assembly/pause").status_code == 422  # nothing runs


@pytest.mark.sim
def test_a_campaign_is_started_and_its_progress_and_records_read(client, files):
    # the synthetic skill cannot start at the campaign's pose: the execution is recorded
    # as failed with the reason (a skill that cannot start is a failed execution, not the
    # end of the run), and the campaign's record and its executions are read back
    _, sid = _post_plan_and_skill(client, files)
    body = {"skill_id": sid, "name": "c1", "n": 1, "arms": ["position"], "workers": 1}
    r = client.post("/api/campaigns", json=body)
    assert r.status_code == 202 and r.json()["total"] == 1
    t_end = time.time() + 120
    while client.get("/api/campaign_runs/c1").json()["status"] == "running":
        assert time.time() < t_end
        time.sleep(0.2)
    run = client.get("/api/campaign_runs/c1").json()
    assert run["status"] == "finished", run
    c = client.get("/api/campaigns").json()[0]
    assert c["name"] == "c1"
    assert client.get(f"/api/campaigns/{c['id']}").json()["run"]["status"] == "finished"
    (e,) = client.get(f"/api/campaigns/{c['id']}/executions").json()
    assert e["verdict"]["outcome"] == "setup_error" and not e["ground_truth"]["placed"]
    assert "cannot start" in e["verdict"]["reasons"][0], e["verdict"]
    assert client.post("/api/campaigns", json={**body, "skill_id": 99}).status_code == 404


@pytest.mark.sim
def test_an_assembly_in_its_worker_process_is_paused_streamed_and_aborted(client, files):
    # the default worker mode: the run is in a process of its own; its controls are
    # answered by it, its state is what it published (no service replaced here)
    did, sid = _post_plan_and_skill(client, files)
    body = {"design_id": did, "skill_id": sid, "steps": 4}
    assert client.post("/api/assembly", json=body).status_code == 202
    assert client.post("/api/assembly/pause").json()["status"] == "paused"
    st = _wait(client, lambda s: s["assembly_id"] is not None or _ended(s))
    assert st["status"] == "paused", st
    assert {s["state"] for s in st["steps"].values()} == {"pending"}
    with client.stream("GET", "/api/stream") as r:
        for line in r.iter_lines():
            if line.startswith("data: "):
                frame = json.loads(line[6:])
                break
    assert frame["assembly"]["status"] == "paused" and frame["robots"]
    assert client.post("/api/assembly/answer", json={"confirm": True}).status_code == 409
    assert client.post("/api/assembly", json=body).status_code == 422  # one at a time
    assert client.post("/api/assembly/abort").status_code == 200
    st = _wait(client, _ended)
    assert st["status"] == "aborted", st
    rec = client.get(f"/api/assemblies/{st['assembly_id']}").json()
    assert rec["status"] == "failed" and rec["summary"]["failure"]["kind"] == "aborted"
    assert client.post("/api/assembly/pause").status_code == 422  # nothing runs


def test_design_listing_is_cached_and_a_post_lists_at_once(client, files):
    """The listing is read from the store once per max age; a posted plan clears it."""
    cache = client.app.state.design_listing
    assert client.get("/api/designs").json() == []
    reads = cache.reads
    for _ in range(5):
        assert client.get("/api/designs").json() == []
    assert cache.reads == reads  # served from the cache
    r = client.post("/api/plans?name=listed", content=files[0].read_bytes())
    assert r.status_code == 201
    assert [d["name"] for d in client.get("/api/designs").json()] == ["listed"]
    cache.max_age_s = 0.0  # a store written by another process: read again each time
    n = cache.reads
    client.get("/api/designs")
    assert cache.reads == n + 1
