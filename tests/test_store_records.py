"""Round trips of every record kind through the store, and the JSON / array encodings."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

pytest.importorskip("sqlalchemy")
pytest.importorskip("alembic")

from timbertwin.errors import ConfigurationError, StoreError
from timbertwin.store import (
    DuplicateRecordError,
    RecordNotFoundError,
    Store,
    from_jsonable,
    open_store,
    to_jsonable,
)


@pytest.fixture
def store(tmp_path: Path) -> Store:
    with open_store(tmp_path / "records.db", durable=False) as s:
        yield s


def same(a: Any, b: Any) -> bool:
    """Structural equality with NaN equal to NaN."""
    if isinstance(a, float) and isinstance(b, float):
        return (math.isnan(a) and math.isnan(b)) or a == b
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    return type(a) is type(b) and a == b


PAYLOAD = {
    "nan": math.nan,
    "inf": math.inf,
    "ninf": -math.inf,
    "nested": {"list": [1, 2.5, None, True, "s"], "empty": {}, "tuple": [0.1, 0.2]},
    "unicode": "Kreuzüberblattung ✓",
    "big": 2**62,
}


def arrays_equal(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> bool:
    """Same names in the same order, same dtypes and shapes, bit-identical values."""
    return list(a) == list(b) and all(
        a[k].dtype == b[k].dtype and a[k].shape == b[k].shape and a[k].tobytes() == b[k].tobytes()
        for k in a
    )


def test_design_round_trip(store: Store) -> None:
    plan = {"studs": [{"name": "s0", "position": np.array([0.1, 0.2, 0.3])}], **PAYLOAD}
    design_id = store.add_design("michell-3", plan, {"n_bars": np.int64(3), "depth_m": 0.04})
    record = store.get_design(design_id)
    assert record.id == design_id and record.name == "michell-3"
    assert same(record.plan, from_jsonable(to_jsonable(plan)))
    assert record.plan["studs"][0]["position"] == [0.1, 0.2, 0.3]
    assert record.parameters == {"n_bars": 3, "depth_m": 0.04}
    assert type(record.parameters["n_bars"]) is int
    assert record.created_at.tzinfo is not None
    assert [d.id for d in store.designs()] == [design_id]
    (listed,) = store.designs(plans=False)  # a listing: the plan is not read
    assert listed.plan == {} and listed.name == "michell-3"
    assert listed.parameters == record.parameters and listed.created_at == record.created_at


def test_demonstration_round_trip_is_lossless(store: Store) -> None:
    rng = np.random.default_rng(0)
    timeseries = {
        "t": np.arange(5000) * 0.002,
        "big": rng.normal(size=(5000, 20)),
        "f32": rng.normal(size=(7, 3)).astype(np.float32),
        "i64": np.arange(-3, 3, dtype=np.int64),
        "u8": np.array([0, 255], dtype=np.uint8),
        "flags": np.array([True, False]),
        "cplx": np.array([1 + 2j, np.nan - 1j]),
        "labels": np.array(["approach", "insert", "lock"]),
        "scalar": np.array(3.5),
        "empty": np.zeros((0, 6)),
        "special": np.array([np.nan, np.inf, -np.inf, -0.0, 5e-324]),
        "fortran": np.asfortranarray(rng.normal(size=(4, 5))),
        "file": np.ones(2),  # a name that np.savez would refuse as a keyword
    }
    meta = {"version": 1, "frame": "world", "dt_s": 0.002, **PAYLOAD}
    demo_id = store.add_demonstration("cross-lap", meta, timeseries)
    record = store.get_demonstration(demo_id)
    assert record.name == "cross-lap"
    assert same(record.metadata, meta)
    assert arrays_equal(record.timeseries, timeseries)
    assert np.signbit(record.timeseries["special"][3])


def test_demonstration_compressed(store: Store) -> None:
    ts = {"x": np.zeros((1000, 7))}
    record = store.get_demonstration(store.add_demonstration("z", {}, ts, compress=True))
    assert arrays_equal(record.timeseries, ts)


def test_skill_and_cell_round_trip(store: Store) -> None:
    demo_id = store.add_demonstration("d", {}, {"t": np.arange(3.0)})
    skill = {"n_basis": 50, "alpha_z": 48.0, "weights": np.eye(3), "goal_quat_wxyz": (1, 0, 0, 0)}
    skill_id = store.add_skill("insert", skill, demo_id)
    record = store.get_skill(skill_id)
    assert record.demonstration_id == demo_id
    assert record.skill == {
        "n_basis": 50,
        "alpha_z": 48.0,
        "weights": np.eye(3).tolist(),
        "goal_quat_wxyz": [1, 0, 0, 0],
    }
    assert store.get_skill(store.add_skill("free", {"a": 1})).demonstration_id is None
    cell_id = store.add_cell("sim", {"backend": "mujoco", "robot": "ur10e", "rate_hz": 500})
    assert store.get_cell(cell_id).description["rate_hz"] == 500


def test_campaign_and_executions_round_trip(store: Store) -> None:
    cell_id = store.add_cell("sim", {})
    campaign_id = store.create_campaign(
        "c1", {"arms": ["adaptive", "open_loop"]}, seed=2**40, n_planned=2, cell_id=cell_id
    )
    found = store.find_campaign("c1")
    assert found is not None and found.id == campaign_id and found.seed == 2**40
    assert found.status == "running" and found.summary is None and found.finished_at is None
    assert found.cell_id == cell_id and found.skill_id is None
    assert store.find_campaign("nope") is None
    with pytest.raises(DuplicateRecordError, match="'c1' already exists"):
        store.create_campaign("c1", {}, seed=0, n_planned=1)

    rng = np.random.default_rng(1)
    wrench = rng.normal(size=(300, 6))
    request = {"goal_position": np.array([0.5, 0.1, 0.2]), "clearance_mm": 0.5}
    verdict = {"success": True, "reason": None}
    ground_truth = {"misplacement_m": np.float32(0.001)}
    metrics = {"final_error_m": np.float64(1e-4), "peak_force_n": math.inf, "nan": math.nan}
    e1 = store.add_execution(
        campaign_id, 0, "adaptive", request, verdict, ground_truth, metrics, {"wrench_ext": wrench}
    )
    e2 = store.add_execution(campaign_id, 0, "open_loop", {}, {"success": False}, {}, {}, None)
    e3 = store.add_execution(campaign_id, 1, "adaptive", {}, {}, {}, {}, {})

    assert store.completed_executions(campaign_id) == {
        (0, "adaptive"),
        (0, "open_loop"),
        (1, "adaptive"),
    }
    records = store.executions(campaign_id)
    assert [(r.id, r.index, r.arm) for r in records] == [
        (e1, 0, "adaptive"),
        (e2, 0, "open_loop"),
        (e3, 1, "adaptive"),
    ]
    first = records[0]
    assert first.request == {"goal_position": [0.5, 0.1, 0.2], "clearance_mm": 0.5}
    assert first.verdict == verdict
    assert first.ground_truth["misplacement_m"] == float(np.float32(0.001))
    assert same(first.metrics, {"final_error_m": 1e-4, "peak_force_n": math.inf, "nan": math.nan})
    assert first.timeseries is not None and arrays_equal(first.timeseries, {"wrench_ext": wrench})
    assert records[1].timeseries is None and not records[1].has_timeseries
    assert records[2].timeseries == {}
    assert [r.id for r in store.executions(campaign_id, arm="open_loop")] == [e2]

    light = store.executions(campaign_id, with_timeseries=False)
    assert [r.verdict for r in light] == [r.verdict for r in records]
    assert light[1].timeseries is None
    with pytest.raises(StoreError, match="not loaded"):
        _ = light[0].timeseries
    loaded_ts = store.execution_timeseries(e1)
    assert loaded_ts is not None and arrays_equal(loaded_ts, {"wrench_ext": wrench})
    assert store.execution_timeseries(e2) is None

    summary = store.campaign_summary(campaign_id)
    assert summary.n_executions == 3 and summary.n_planned == 2
    assert summary.n_by_arm == {"adaptive": 2, "open_loop": 1}
    assert summary.n_success_by_arm == {"adaptive": 1, "open_loop": 0}
    assert summary.status == "running" and summary.summary is None

    store.finish_campaign(campaign_id, {"success_rate": {"adaptive": 0.5}, "nan": math.nan})
    finished = store.get_campaign(campaign_id)
    assert finished.status == "finished" and finished.finished_at is not None
    assert finished.finished_at >= finished.created_at
    assert same(finished.summary, {"success_rate": {"adaptive": 0.5}, "nan": math.nan})
    assert store.campaign_summary(campaign_id).status == "finished"
    assert [c.name for c in store.campaigns()] == ["c1"]


def test_events_round_trip_and_filters(store: Store) -> None:
    campaign_id = store.create_campaign("c", {}, seed=0, n_planned=1)
    execution_id = store.add_execution(campaign_id, 0, "a", {}, {}, {}, {})
    design_id = store.add_design("d", {}, {})
    assembly_id = store.create_assembly(design_id, "asm", {})
    ids = [
        store.add_event("start", "campaign started", campaign_id=campaign_id),
        store.add_event(
            "retry", "re-grasp", {"attempt": 2}, campaign_id=campaign_id, execution_id=execution_id
        ),
        store.add_event("handover", "step 3 to the human", assembly_id=assembly_id),
        store.add_event("note", ""),
    ]
    every = store.events()
    assert [e.id for e in every] == ids
    retry = every[1]
    assert (retry.kind, retry.message, retry.data) == ("retry", "re-grasp", {"attempt": 2})
    assert (retry.campaign_id, retry.execution_id, retry.assembly_id) == (
        campaign_id,
        execution_id,
        None,
    )
    assert every[0].data == {}
    assert [e.id for e in store.events(campaign_id=campaign_id)] == ids[:2]
    assert [e.id for e in store.events(kind="handover")] == [ids[2]]
    assert [e.id for e in store.events(assembly_id=assembly_id)] == [ids[2]]
    assert [e.id for e in store.events(execution_id=execution_id)] == [ids[1]]
    assert [e.id for e in store.events(after_id=ids[1])] == ids[2:]
    assert [e.id for e in store.events(limit=1)] == ids[:1]
    with pytest.raises(RecordNotFoundError, match="no campaign with id 99"):
        store.add_event("x", "y", campaign_id=99)


def test_assembly_and_steps_round_trip(store: Store) -> None:
    design_id = store.add_design("d", {"steps": 4}, {})
    assembly_id = store.create_assembly(design_id, "asm-1", {"collaboration": True})
    found = store.find_assembly("asm-1")
    assert found is not None and found.id == assembly_id and found.design_id == design_id
    assert found.config == {"collaboration": True} and found.status == "running"
    assert store.find_assembly("other") is None
    with pytest.raises(DuplicateRecordError):
        store.create_assembly(design_id, "asm-1", {})

    store.record_step(assembly_id, 0, "done", 1, {"final_error_m": 1e-4})
    store.record_step(assembly_id, 1, "failed", 3)
    store.record_step(assembly_id, 2, "handed_over", 3)
    store.record_step(assembly_id, 1, "done", 1)  # retried after a resume
    store.record_step(assembly_id, 3, "done", 1)
    store.record_step(assembly_id, 3, "failed", 1)  # the latest row decides
    store.record_step(assembly_id, 4, "assisted", 2)
    store.record_step(assembly_id, 5, "aborted", 1)  # unknown statuses are not complete
    steps = store.steps(assembly_id)
    assert [(s.step_index, s.status, s.attempts) for s in steps] == [
        (0, "done", 1),
        (1, "failed", 3),
        (2, "handed_over", 3),
        (1, "done", 1),
        (3, "done", 1),
        (3, "failed", 1),
        (4, "assisted", 2),
        (5, "aborted", 1),
    ]
    assert steps[0].data == {"final_error_m": 1e-4} and steps[1].data == {}
    assert store.completed_steps(assembly_id) == {0, 1, 2, 4}
    assert store.completed_steps(assembly_id, statuses={"done"}) == {0, 1}

    store.finish_assembly(assembly_id, {"n_done": 3}, status="aborted")
    record = store.get_assembly(assembly_id)
    assert record.status == "aborted" and record.summary == {"n_done": 3}
    assert record.finished_at is not None


def test_records_are_frozen_and_outlive_the_store(tmp_path: Path) -> None:
    with open_store(tmp_path / "x.db") as store:
        record = store.get_design(store.add_design("d", {"a": [1]}, {}))
        campaign_id = store.create_campaign("c", {}, seed=0, n_planned=1)
        store.add_execution(campaign_id, 0, "a", {}, {}, {}, {}, {"t": np.arange(2.0)})
        execution = store.executions(campaign_id)[0]
    assert store.closed
    with pytest.raises(dataclasses.FrozenInstanceError):
        record.name = "other"  # type: ignore[misc]
    assert record.plan == {"a": [1]}
    assert execution.timeseries is not None and execution.timeseries["t"].tolist() == [0.0, 1.0]
    with pytest.raises(StoreError, match="is closed"):
        store.get_design(record.id)


def test_missing_records_and_bad_arguments(store: Store) -> None:
    with pytest.raises(RecordNotFoundError, match="no design with id 7"):
        store.get_design(7)
    for getter in (store.get_demonstration, store.get_skill, store.get_cell, store.get_campaign):
        with pytest.raises(RecordNotFoundError):
            getter(1)
    with pytest.raises(RecordNotFoundError, match="no demonstration with id 5"):
        store.add_skill("s", {}, 5)
    with pytest.raises(RecordNotFoundError, match="no campaign with id 3"):
        store.add_execution(3, 0, "a", {}, {}, {}, {})
    with pytest.raises(RecordNotFoundError, match="no design"):
        store.create_assembly(4, "a", {})
    campaign_id = store.create_campaign("c", {}, seed=0, n_planned=1)
    cases: list[tuple[Any, str]] = [
        (lambda: store.add_design("", {}, {}), "non-empty str"),
        (lambda: store.add_design("x" * 201, {}, {}), "at most 200"),
        (lambda: store.add_design("d", [], {}), "plan must be a dict"),
        (lambda: store.add_design("d", {1: 2}, {}), "JSON keys must be str"),
        (lambda: store.add_design("d", {"p": object()}, {}), r"plan\['p'\]: cannot store"),
        (lambda: store.add_design("d", {"$float": "nan"}, {}), "reserved"),
        (lambda: store.add_execution(campaign_id, -1, "a", {}, {}, {}, {}), "index must be in"),
        (lambda: store.add_execution(campaign_id, True, "a", {}, {}, {}, {}), "must be an int"),
        (lambda: store.add_execution(campaign_id, 0, "", {}, {}, {}, {}), "arm"),
        (
            lambda: store.add_execution(campaign_id, 0, "a", {}, {}, {}, {}, {"x": [object()]}),
            "dtype object",
        ),
        (lambda: store.add_demonstration("d", {}, {"": np.ones(1)}), "array name"),
        (lambda: store.create_campaign("c2", {}, seed=-1, n_planned=1), "seed must be in"),
        (lambda: store.add_event("k", 3), "message must be a str"),  # type: ignore[arg-type]
    ]
    for call, message in cases:
        with pytest.raises(ConfigurationError, match=message):
            call()
    assert store.executions(campaign_id) == []
    assert store.designs() == []


def test_numpy_integer_arguments_are_accepted(store: Store) -> None:
    campaign_id = store.create_campaign("c", {}, seed=np.uint64(7), n_planned=np.int32(3))
    store.add_execution(np.int64(campaign_id), np.int16(2), "a", {}, {}, {}, {})
    assert store.completed_executions(campaign_id) == {(2, "a")}
    assert store.get_campaign(campaign_id).seed == 7


# --- the JSON encoding ---------------------------------------------------------------
json_scalars = (
    st.none()
    | st.booleans()
    | st.integers(min_value=-(2**62), max_value=2**62)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=8)
)
json_values = st.recursive(
    json_scalars,
    lambda children: (
        st.lists(children, max_size=4)
        | st.dictionaries(st.text(max_size=5).filter(lambda k: k != "$float"), children, max_size=4)
    ),
    max_leaves=20,
)


@given(value=json_values)
@settings(max_examples=200, deadline=None)
def test_to_jsonable_round_trips(value: Any) -> None:
    import json

    text = json.dumps(to_jsonable(value), allow_nan=False)  # standard JSON only
    assert same(from_jsonable(json.loads(text)), value)


@given(payload=st.dictionaries(st.text(max_size=5).filter(lambda k: k != "$float"), json_values))
@settings(max_examples=25, deadline=None)
def test_json_columns_round_trip_through_sqlite(payload: dict[str, Any]) -> None:
    with open_store(":memory:") as store:
        cell_id = store.add_cell("c", payload)
        assert same(store.get_cell(cell_id).description, payload)


def test_to_jsonable_numpy_types() -> None:
    value = {
        "f32": np.float32(0.5),
        "i8": np.int8(-3),
        "b": np.bool_(True),
        "s": np.str_("x"),
        "arr": np.array([[1, 2], [3, 4]], dtype=np.uint16),
        "zero_d": np.array(np.nan),
        "mask": np.array([True, False]),
    }
    assert to_jsonable(value) == {
        "f32": 0.5,
        "i8": -3,
        "b": True,
        "s": "x",
        "arr": [[1, 2], [3, 4]],
        "zero_d": {"$float": "nan"},
        "mask": [True, False],
    }
    assert type(to_jsonable(np.bool_(False))) is bool
    with pytest.raises(ConfigurationError, match=r"x\[1\]: cannot store a set"):
        to_jsonable([1, {2}], where="x")
    with pytest.raises(ConfigurationError, match="dtype <U1"):
        to_jsonable(np.array(["a"]))
