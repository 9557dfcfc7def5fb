"""Demonstration files (CSV, NPZ) and dicts: exact round trips, every file error, atomicity."""

from __future__ import annotations

import json
import os
import re
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from timbertwin.demo import (
    DemoMetadata,
    Demonstration,
    load_demonstration,
    minimum_jerk_demo,
    save_demonstration,
)
from timbertwin.demo import files as demo_files
from timbertwin.errors import DemonstrationError, DemonstrationFileError
from timbertwin.spatial import random_quat_wxyz

FINITE = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)


@st.composite
def demo_arrays(draw: st.DrawFn, max_samples: int = 12) -> dict[str, object]:
    """Valid raw arrays with awkward floats (subnormal-ish, large, negative zero)."""
    n = draw(st.integers(3, max_samples))
    dt = draw(hnp.arrays(np.float64, n - 1, elements=st.floats(1e-6, 10.0)))
    t = draw(st.floats(-1e3, 1e3)) + np.concatenate([[0.0], np.cumsum(dt)])
    assume(np.all(np.diff(t) > 0))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    return {
        "t": t,
        "position": draw(hnp.arrays(np.float64, (n, 3), elements=FINITE)),
        "quat_wxyz": random_quat_wxyz(rng, (n,)) * rng.choice([-1.0, 1.0], size=(n, 1)),
        "joints": draw(st.none() | hnp.arrays(np.float64, (n, 6), elements=FINITE)),
        "wrench": draw(st.none() | hnp.arrays(np.float64, (n, 6), elements=FINITE)),
    }


META = DemoMetadata(
    source="simulated-operator",
    robot="UR10e",
    frame="world",
    extra={"operator": "anna", "joint_id": 12, "clearance_m": 5e-4, "ok": True, "tags": [1, "a"]},
)


def _full_demo() -> Demonstration:
    d = minimum_jerk_demo(n_samples=50)
    rng = np.random.default_rng(4)
    return (
        d.with_joints(rng.normal(size=(50, 6)))
        .with_wrench(rng.normal(size=(50, 6)) * 10)
        .with_metadata(META)
    )


def _assert_same(a: Demonstration, b: Demonstration) -> None:
    for name in ("t", "position", "quat_wxyz", "joints", "wrench"):
        x, y = getattr(a, name), getattr(b, name)
        if x is None:
            assert y is None, name
        else:
            np.testing.assert_array_equal(x, y, err_msg=name)
    assert a.metadata == b.metadata


# --- round trips ---------------------------------------------------------------------


@pytest.mark.parametrize("suffix", [".csv", ".npz", ".CSV"])
def test_file_round_trip_full(tmp_path: Path, suffix: str) -> None:
    d = _full_demo()
    path = tmp_path / f"demo{suffix}"
    assert save_demonstration(d, path) == path
    _assert_same(load_demonstration(path), d)
    _assert_same(load_demonstration(str(path)), d)


@settings(
    max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(demo_arrays(), st.sampled_from([".csv", ".npz"]))
def test_file_and_dict_round_trips_are_exact(tmp_path: Path, a: dict, suffix: str) -> None:
    d = Demonstration(**a, metadata=META)
    path = tmp_path / f"x{suffix}"
    save_demonstration(d, path)
    _assert_same(load_demonstration(path), d)
    via_json = json.loads(json.dumps(d.to_dict()))
    _assert_same(Demonstration.from_dict(via_json), d)


def test_csv_layout_is_as_documented(tmp_path: Path) -> None:
    path = save_demonstration(_full_demo(), tmp_path / "d.csv")
    lines = path.read_text(encoding="utf-8").splitlines()
    assert lines[:4] == [
        "# format: timbertwin-demonstration 1",
        "# source: simulated-operator",
        "# robot: UR10e",
        "# frame: world",
    ]
    assert '# extra.operator: "anna"' in lines
    header = lines[9]
    assert header == (
        "t_s,x_m,y_m,z_m,qw,qx,qy,qz,j1_rad,j2_rad,j3_rad,j4_rad,j5_rad,j6_rad,"
        "fx_n,fy_n,fz_n,mx_nm,my_nm,mz_nm"
    )
    assert len(lines) == 10 + 50
    assert lines[10].split(",")[0] == "0.0"


def test_csv_without_optional_columns_in_any_order(tmp_path: Path) -> None:
    path = tmp_path / "hand.csv"
    path.write_text(
        "\n# source: hand-written\n"
        "qw,qx,qy,qz,t_s,x_m,y_m,z_m\n"
        "1,0,0,0, 0.0,0,0,0\n\n"
        "1,0,0,0,0.1,0.1,0,0\n"
        "0.9999,0,0,0,0.2,0.2,0,0\n",
        encoding="utf-8",
    )
    d = load_demonstration(path)
    np.testing.assert_array_equal(d.t, [0.0, 0.1, 0.2])
    np.testing.assert_array_equal(d.position[:, 0], [0.0, 0.1, 0.2])
    np.testing.assert_allclose(d.quat_wxyz[2], [1, 0, 0, 0])  # renormalised
    assert d.joints is None and d.wrench is None
    assert d.metadata == DemoMetadata(source="hand-written")


def test_dict_is_plain_json() -> None:
    d = _full_demo()
    text = json.dumps(d.to_dict(), allow_nan=False)
    back = json.loads(text)
    assert back["format"] == "timbertwin-demonstration" and back["version"] == 1
    assert back["joints"] is not None
    e = minimum_jerk_demo(n_samples=5).to_dict()
    assert e["joints"] is None and e["wrench"] is None


# --- atomic save ---------------------------------------------------------------------


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_save_failure_leaves_old_file_and_no_temp(
    tmp_path: Path, suffix: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / f"d{suffix}"
    old = minimum_jerk_demo(n_samples=5)
    save_demonstration(old, path)
    before = path.read_bytes()

    def broken_fsync(fd: int) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(demo_files.os, "fsync", broken_fsync)
    with pytest.raises(DemonstrationFileError, match=rf"d{suffix}: cannot write: .*No space left"):
        save_demonstration(_full_demo(), path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == [path.name]


def test_save_replaces_existing_file(tmp_path: Path) -> None:
    path = tmp_path / "d.npz"
    save_demonstration(minimum_jerk_demo(n_samples=5), path)
    save_demonstration(_full_demo(), path)
    _assert_same(load_demonstration(path), _full_demo())
    assert [p.name for p in tmp_path.iterdir()] == ["d.npz"]


def test_save_errors(tmp_path: Path) -> None:
    d = minimum_jerk_demo(n_samples=5)
    with pytest.raises(DemonstrationFileError, match=r"d.json: unsupported file suffix '.json'"):
        save_demonstration(d, tmp_path / "d.json")
    with pytest.raises(DemonstrationFileError, match=r"directory .*nowhere does not exist"):
        save_demonstration(d, tmp_path / "nowhere" / "d.csv")
    with pytest.raises(DemonstrationError, match=r"save_demonstration needs a Demonstration"):
        save_demonstration({"t": []}, tmp_path / "d.csv")  # type: ignore[arg-type]


# --- every CSV error ---------------------------------------------------------------------

HEADER = "t_s,x_m,y_m,z_m,qw,qx,qy,qz"
ROWS = ["0.0,0,0,0,1,0,0,0", "0.1,0,0,0,1,0,0,0", "0.2,0,0,0,1,0,0,0"]


def _csv(tmp_path: Path, *lines: str) -> Path:
    path = tmp_path / "bad.csv"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _raises(path: Path, pattern: str) -> DemonstrationFileError:
    with pytest.raises(DemonstrationFileError) as e:
        load_demonstration(path)
    msg = str(e.value)
    assert msg.startswith(f"{path}: "), msg
    assert re.search(pattern, msg), msg
    return e.value


@pytest.mark.parametrize(
    ("lines", "pattern"),
    [
        # metadata block
        (("# nonsense", HEADER, *ROWS), r"line 1: metadata lines must read '# key: value'"),
        (("# format: other 2", HEADER, *ROWS), r"line 1: format 'other 2' is not supported"),
        (("# colour: red", HEADER, *ROWS), r"line 1: unknown metadata key 'colour'; allowed"),
        (("# robot: a", "# robot: b", HEADER, *ROWS), r"line 2: metadata key 'robot' repeated"),
        (("# extra.n: {oops", HEADER, *ROWS), r"line 1: value of 'extra.n' is not JSON"),
        (("# extra.a b: 1", HEADER, *ROWS), r"DemoMetadata.extra key 'a b' is not allowed"),
        (("# robot: ", HEADER, *ROWS), r"DemoMetadata.robot must be a non-empty single line"),
        ((HEADER, ROWS[0], "# late", *ROWS[1:]), r"line 3: '#' line after the header row"),
        # header
        (("# robot: x",), r"no header row; expected e.g. 't_s,x_m"),
        (("t,x_m,y_m,z_m,qw,qx,qy,qz", *ROWS), r"line 1, column 1: unknown column 't' \(did you"),
        (("t_s,X_M,y_m,z_m,qw,qx,qy,qz", *ROWS), r"column 2: unknown column 'X_M' \(did you mean"),
        ((HEADER + ",speed", *ROWS), r"line 1, column 9: unknown column 'speed'; allowed: t_s"),
        ((HEADER + ",x_m", *ROWS), r"column 9: column 'x_m' repeated \(first at column 2\)"),
        (("t_s,x_m,y_m,qw,qx,qy,qz", *ROWS), r"line 1: header lacks column\(s\) z_m; 'position'"),
        ((HEADER + ",j1_rad,j2_rad", *ROWS), r"lacks column\(s\) j3_rad, .* j6_rad; .* or none"),
        # data rows
        ((HEADER, ROWS[0], "0.1,0,0,1,0,0,0", ROWS[2]), r"line 3: expected 8 values .* got 7"),
        ((HEADER, ROWS[0], "0.1,0,abc,0,1,0,0,0"), r"line 3, column 3 \(y_m\): cannot read 'abc'"),
        ((HEADER, ROWS[0], "0.1,0,0,nan,1,0,0,0"), r"line 3, column 4 \(z_m\): value 'nan' is not"),
        ((HEADER, ROWS[0], "inf,0,0,0,1,0,0,0"), r"line 3, column 1 \(t_s\): value 'inf' is not"),
        # validation, mapped to line and column
        ((HEADER, ROWS[0]), r"a demonstration needs at least 3 samples, got 1"),
        ((HEADER, ROWS[1], ROWS[0], ROWS[2]), r"line 3, column 1 \(t_s\): t must be strictly inc"),
        (
            ("# a: ", "", HEADER, *ROWS[:2], "0.2,0,0,0,1.2,0,0,0"),
            r"unknown metadata key 'a'",
        ),
        (
            (HEADER, *ROWS[:2], "0.2,0,0,0,1.2,0,0,0"),
            r"line 4, column 5 \(qw\): quat_wxyz sample 2 \(t = 0.2 s\) has norm 1.2",
        ),
    ],
)
def test_csv_errors_name_file_line_column(
    tmp_path: Path, lines: tuple[str, ...], pattern: str
) -> None:
    _raises(_csv(tmp_path, *lines), pattern)


def test_csv_not_utf8(tmp_path: Path) -> None:
    path = tmp_path / "bad.csv"
    path.write_bytes(b"\xff\xfe" + HEADER.encode())
    _raises(path, r"cannot read as UTF-8 text")


def test_missing_file_and_bad_suffix(tmp_path: Path) -> None:
    _raises(tmp_path / "nothing.csv", r"no such file")
    with pytest.raises(DemonstrationFileError, match=r"d.txt: unsupported file suffix '.txt'"):
        load_demonstration(tmp_path / "d.txt")


def test_csv_errors_quoted_in_the_docs_are_real(tmp_path: Path) -> None:
    """Messages quoted in docs/demonstration_format.md, reproduced on a file like its example."""
    d = _full_demo().with_metadata(DemoMetadata("kinesthetic", "UR10e", "world", {"a": 1, "b": 2}))
    path = save_demonstration(d, tmp_path / "joint_A.csv")
    lines = path.read_text(encoding="utf-8").splitlines()
    assert lines[6].startswith("t_s,")  # header on line 7, sample i on line 8 + i
    doc = (Path(__file__).parents[1] / "docs" / "demonstration_format.md").read_text("utf-8")

    def message(edit: Callable[[list[str]], None]) -> str:
        changed = list(lines)
        edit(changed)
        path.write_text("\n".join(changed) + "\n", encoding="utf-8")
        with pytest.raises(DemonstrationFileError) as e:
            load_demonstration(path)
        text = str(e.value)
        assert text.startswith(f"{path}: ")
        return text[len(f"{path}: ") :]

    def drop_value(ls: list[str]) -> None:
        ls[8] = ls[8].rsplit(",", 1)[0]

    def bad_number(ls: list[str]) -> None:
        f = ls[13].split(",")
        f[2] = "abc"
        ls[13] = ",".join(f)

    for edit in (drop_value, bad_number):
        msg = message(edit)
        assert f"joint_A.csv: {msg}" in doc, msg


# --- every NPZ error ---------------------------------------------------------------------


def _npz(tmp_path: Path, **changes: object) -> Path:
    d = _full_demo()
    arrays = demo_files._npz_arrays(d)
    arrays.update(changes)
    arrays = {k: v for k, v in arrays.items() if v is not None}
    path = tmp_path / "bad.npz"
    with open(path, "wb") as f:
        np.savez(f, **arrays)
    return path


def test_npz_errors(tmp_path: Path) -> None:
    p = tmp_path / "garbage.npz"
    p.write_bytes(b"not a zip file")
    _raises(p, r"not a readable NPZ file")
    _raises(_npz(tmp_path, speed=np.zeros(3)), r"unknown array\(s\) \['speed'\]; allowed")
    _raises(_npz(tmp_path, position=None), r"missing array\(s\) \['position'\]")
    _raises(_npz(tmp_path, format=np.array("timbertwin-demonstration 9")), r"array 'format' is")
    _raises(_npz(tmp_path, metadata=np.array("{oops")), r"array 'metadata': Expecting")
    _raises(_npz(tmp_path, metadata=np.array('{"colour": 1}')), r"array 'metadata': unknown meta")
    _raises(_npz(tmp_path, t=np.array(["a", "b"])), r"array 't' has dtype <U1; numbers are req")
    _raises(_npz(tmp_path, position=np.zeros((50, 2))), r"position must have shape \(T, 3\)")
    _raises(_npz(tmp_path, wrench=np.zeros((49, 6))), r"wrench has 49 samples but t has 50")
    q = _full_demo().quat_wxyz.copy()
    q[7] *= 2.0
    _raises(_npz(tmp_path, quat_wxyz=q), r"array 'quat_wxyz', sample 7: quat_wxyz sample 7")
    j = np.zeros((50, 6))
    j[3, 4] = np.nan
    _raises(_npz(tmp_path, joints=j), r"array 'joints', sample 3: joints must be finite")
    # Object arrays are never unpickled.
    obj = np.empty(50, dtype=object)
    obj[:] = 0.0
    _raises(_npz(tmp_path, t=obj), r"not a readable NPZ file: .*pickle")


def test_dict_errors() -> None:
    d = minimum_jerk_demo(n_samples=5).to_dict()
    with pytest.raises(DemonstrationError, match=r"dict format is 'x', expected"):
        Demonstration.from_dict({**d, "format": "x"})
    with pytest.raises(DemonstrationError, match=r"dict version 2 is not supported"):
        Demonstration.from_dict({**d, "version": 2})
    with pytest.raises(DemonstrationError, match=r"needs keys t, position, quat_wxyz; missing"):
        Demonstration.from_dict({k: v for k, v in d.items() if k != "t"})
    with pytest.raises(DemonstrationError, match=r"a demonstration dict must be a dict, got list"):
        Demonstration.from_dict([])  # type: ignore[arg-type]


def test_no_temp_files_after_many_saves(tmp_path: Path) -> None:
    d = minimum_jerk_demo(n_samples=5)
    for i in range(5):
        save_demonstration(d, tmp_path / f"d{i}.csv")
    assert not [n for n in os.listdir(tmp_path) if n.endswith(".tmp")]
