"""Demonstration (eqs. 1-2): construction, validation and every validation error."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from timbertwin.demo import MIN_SAMPLES, DemoMetadata, Demonstration, SampleError
from timbertwin.errors import DemonstrationError
from timbertwin.spatial import UNIT_NORM_TOLERANCE, Pose, quat_angle, random_quat_wxyz

FINITE = st.floats(-10.0, 10.0, allow_nan=False, allow_infinity=False)


@st.composite
def demo_arrays(draw: st.DrawFn, max_samples: int = 25) -> dict[str, np.ndarray]:
    """Valid raw arrays: increasing t, any positions, unit quaternions with random signs."""
    n = draw(st.integers(MIN_SAMPLES, max_samples))
    dt = draw(hnp.arrays(np.float64, n - 1, elements=st.floats(1e-4, 1.0)))
    t0 = draw(st.floats(-100.0, 100.0))
    t = t0 + np.concatenate([[0.0], np.cumsum(dt)])
    assume(np.all(np.diff(t) > 0))
    position = draw(hnp.arrays(np.float64, (n, 3), elements=FINITE))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    q = random_quat_wxyz(rng, (n,))
    q *= rng.choice([-1.0, 1.0], size=(n, 1))
    joints = draw(st.none() | hnp.arrays(np.float64, (n, 6), elements=FINITE))
    wrench = draw(st.none() | hnp.arrays(np.float64, (n, 6), elements=FINITE))
    return {"t": t, "position": position, "quat_wxyz": q, "joints": joints, "wrench": wrench}


def _demo(n: int = 5) -> Demonstration:
    rng = np.random.default_rng(0)
    return Demonstration(
        t=np.linspace(0.0, 1.0, n),
        position=rng.normal(size=(n, 3)),
        quat_wxyz=random_quat_wxyz(rng, (n,)),
    )


def _arrays(n: int = 5) -> dict[str, np.ndarray]:
    d = _demo(n)
    return {"t": d.t.copy(), "position": d.position.copy(), "quat_wxyz": d.quat_wxyz.copy()}


# --- properties of valid demonstrations --------------------------------------------


@settings(max_examples=60, deadline=None)
@given(demo_arrays())
def test_valid_arrays_are_accepted_copied_readonly_and_continuous(a: dict) -> None:
    d = Demonstration(**a)
    assert d.n_samples == a["t"].shape[0]
    assert d.duration_s == pytest.approx(a["t"][-1] - a["t"][0])
    for name in ("t", "position", "quat_wxyz", "joints", "wrench"):
        arr = getattr(d, name)
        if a[name] is None:
            assert arr is None
            continue
        assert arr.dtype == np.float64
        assert not arr.flags.writeable
        assert not np.shares_memory(arr, a[name])
    np.testing.assert_array_equal(d.t, a["t"])
    np.testing.assert_array_equal(d.position, a["position"])
    # Same rotations (up to sign), unit norm, no sign flips between samples.
    np.testing.assert_allclose(quat_angle(d.quat_wxyz, a["quat_wxyz"]), 0.0, atol=1e-7)
    np.testing.assert_allclose(np.linalg.norm(d.quat_wxyz, axis=1), 1.0, atol=1e-15)
    assert np.all(np.sum(d.quat_wxyz[1:] * d.quat_wxyz[:-1], axis=1) >= 0.0)
    # The first sample keeps its sign.
    np.testing.assert_array_equal(d.quat_wxyz[0], a["quat_wxyz"][0])


@settings(max_examples=60, deadline=None)
@given(demo_arrays())
def test_validation_is_idempotent_bit_for_bit(a: dict) -> None:
    d = Demonstration(**a)
    e = Demonstration(d.t, d.position, d.quat_wxyz, d.joints, d.wrench, d.metadata)
    for name in ("t", "position", "quat_wxyz"):
        np.testing.assert_array_equal(getattr(e, name), getattr(d, name))


@settings(max_examples=60, deadline=None)
@given(demo_arrays(), st.floats(-0.9, 0.9))
def test_quaternions_within_tolerance_are_renormalised(a: dict, frac: float) -> None:
    scale = 1.0 + frac * UNIT_NORM_TOLERANCE
    q = a["quat_wxyz"] * scale
    d = Demonstration(a["t"], a["position"], q)
    np.testing.assert_allclose(np.linalg.norm(d.quat_wxyz, axis=1), 1.0, atol=1e-15)
    np.testing.assert_allclose(quat_angle(d.quat_wxyz, a["quat_wxyz"]), 0.0, atol=1e-7)


@settings(max_examples=60, deadline=None)
@given(demo_arrays(), st.data(), st.floats(1.5, 100.0), st.booleans())
def test_quaternions_beyond_tolerance_are_refused_with_sample(
    a: dict, data: st.DataObject, factor: float, shrink: bool
) -> None:
    n = a["t"].shape[0]
    i = data.draw(st.integers(0, n - 1))
    q = a["quat_wxyz"].copy()
    off = factor * UNIT_NORM_TOLERANCE
    q[i] *= 1.0 - off if shrink and off < 1 else 1.0 + off
    with pytest.raises(SampleError, match=rf"quat_wxyz sample {i} \(t = .* s\) has norm") as e:
        Demonstration(a["t"], a["position"], q)
    assert e.value.sample_index == i
    assert e.value.array == "quat_wxyz"


@settings(max_examples=60, deadline=None)
@given(demo_arrays(), st.data())
def test_non_increasing_time_is_refused_naming_the_sample(a: dict, data: st.DataObject) -> None:
    n = a["t"].shape[0]
    i = data.draw(st.integers(1, n - 1))
    t = a["t"].copy()
    t[i] = t[i - 1] - data.draw(st.floats(0.0, 1.0))
    first_bad = int(np.argmax(np.diff(t) <= 0)) + 1
    with pytest.raises(SampleError, match=rf"t must be strictly increasing; t\[{first_bad}\]"):
        Demonstration(t, a["position"], a["quat_wxyz"])


@settings(max_examples=60, deadline=None)
@given(
    demo_arrays(),
    st.data(),
    st.sampled_from(["position", "quat_wxyz", "joints", "wrench"]),
    st.sampled_from([np.nan, np.inf, -np.inf]),
)
def test_non_finite_values_are_refused_naming_array_sample_component(
    a: dict, data: st.DataObject, name: str, bad: float
) -> None:
    n = a["t"].shape[0]
    width = {"position": 3, "quat_wxyz": 4, "joints": 6, "wrench": 6}[name]
    arr = a[name].copy() if a[name] is not None else np.zeros((n, width))
    i = data.draw(st.integers(0, n - 1))
    k = data.draw(st.integers(0, width - 1))
    arr[i, k] = bad
    a = {**a, name: arr}
    with pytest.raises(SampleError, match=rf"{name} must be finite; .* at sample {i}, comp") as e:
        Demonstration(**a)
    assert (e.value.sample_index, e.value.column) == (i, k)


# --- every validation error message ---------------------------------------------------


def test_non_finite_time() -> None:
    a = _arrays()
    a["t"][2] = np.nan
    with pytest.raises(DemonstrationError, match=r"t must be finite; got nan at sample 2$"):
        Demonstration(**a)


def test_too_few_samples() -> None:
    a = {k: v[:2] for k, v in _arrays().items()}
    with pytest.raises(DemonstrationError, match=r"at least 3 samples, got 2"):
        Demonstration(**a)


@pytest.mark.parametrize(
    ("name", "shape", "want"),
    [
        ("t", (5, 1), r"\(T,\)"),
        ("position", (5, 2), r"\(T, 3\)"),
        ("position", (5,), r"\(T, 3\)"),
        ("quat_wxyz", (5, 3), r"\(T, 4\)"),
        ("joints", (5, 7), r"\(T, 6\)"),
        ("wrench", (5, 3), r"\(T, 6\)"),
    ],
)
def test_wrong_shapes(name: str, shape: tuple[int, ...], want: str) -> None:
    a: dict = _arrays()
    a[name] = np.ones(shape)
    got = rf"got shape \({shape[0]},{' ' + str(shape[1]) if len(shape) > 1 else ''}\)"
    with pytest.raises(DemonstrationError, match=rf"{name} must have shape {want}, {got}"):
        Demonstration(**a)


@pytest.mark.parametrize("name", ["position", "quat_wxyz", "joints", "wrench"])
def test_mismatched_lengths(name: str) -> None:
    a: dict = _arrays()
    width = {"position": 3, "quat_wxyz": 4, "joints": 6, "wrench": 6}[name]
    a[name] = np.tile([1.0, 0, 0, 0, 0, 0][:width], (4, 1))
    with pytest.raises(DemonstrationError, match=rf"{name} has 4 samples but t has 5"):
        Demonstration(**a)


def test_not_numbers() -> None:
    a: dict = _arrays()
    a["position"] = [["a", "b", "c"]] * 5
    with pytest.raises(DemonstrationError, match="position must be an array of numbers"):
        Demonstration(**a)


def test_zero_quaternion_is_refused() -> None:
    a = _arrays()
    a["quat_wxyz"][3] = 0.0
    with pytest.raises(DemonstrationError, match=r"quat_wxyz sample 3 \(t = 0.75 s\) has norm 0;"):
        Demonstration(**a)


def test_bad_metadata_type() -> None:
    with pytest.raises(DemonstrationError, match="metadata must be a DemoMetadata, got dict"):
        Demonstration(**_arrays(), metadata={"source": "x"})  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"source": ""}, r"DemoMetadata.source must be a non-empty single line"),
        ({"robot": "UR10e\nUR5"}, r"DemoMetadata.robot must be a non-empty single line"),
        ({"frame": " world"}, r"DemoMetadata.frame must be a non-empty single line"),
        ({"frame": 3}, r"DemoMetadata.frame must be a str, got int"),
        ({"extra": [1, 2]}, r"DemoMetadata.extra must be a mapping, got list"),
        ({"extra": {"a b": 1}}, r"DemoMetadata.extra key 'a b' is not allowed"),
        ({"extra": {"x": float("nan")}}, r"DemoMetadata.extra must be JSON-able"),
        ({"extra": {"x": object()}}, r"DemoMetadata.extra must be JSON-able"),
    ],
)
def test_metadata_errors(kwargs: dict, match: str) -> None:
    with pytest.raises(DemonstrationError, match=match):
        DemoMetadata(**kwargs)


def test_metadata_extra_is_a_readonly_deep_copy() -> None:
    inner = {"list": [1, 2], "tuple": (3, 4)}
    m = DemoMetadata(extra=inner)
    inner["list"].append(99)
    assert m.extra["list"] == [1, 2]
    assert m.extra["tuple"] == [3, 4]  # as in JSON
    with pytest.raises(TypeError):
        m.extra["new"] = 1  # type: ignore[index]
    assert DemoMetadata.from_dict(m.to_dict()) == m
    assert hash(DemoMetadata.from_dict(m.to_dict())) == hash(m)
    assert m != DemoMetadata(extra={"list": [1, 2]})
    json.dumps(m.to_dict())


def test_metadata_from_dict_errors() -> None:
    with pytest.raises(DemonstrationError, match=r"unknown metadata keys \['operator'\]"):
        DemoMetadata.from_dict({"operator": "anna"})
    with pytest.raises(DemonstrationError, match="metadata must be a dict, got list"):
        DemoMetadata.from_dict([])  # type: ignore[arg-type]


# --- views and derived values -----------------------------------------------------------


def test_start_goal_pose_and_pose_at() -> None:
    d = _demo()
    assert isinstance(d.start_pose, Pose)
    np.testing.assert_array_equal(d.start_pose.position, d.position[0])
    np.testing.assert_array_equal(d.goal_pose.position, d.position[-1])
    np.testing.assert_array_equal(d.goal_pose.quat_wxyz, d.quat_wxyz[-1])
    np.testing.assert_array_equal(d.pose_at(-2).position, d.position[-2])
    with pytest.raises(DemonstrationError, match="sample index 5 is out of range for 5 samples"):
        d.pose_at(5)


def test_with_wrench_joints_metadata() -> None:
    d = _demo()
    w = np.arange(30.0).reshape(5, 6)
    e = d.with_wrench(w).with_joints(-w).with_metadata(DemoMetadata(robot="UR10e"))
    np.testing.assert_array_equal(e.wrench, w)
    np.testing.assert_array_equal(e.joints, -w)
    assert e.metadata.robot == "UR10e"
    assert d.wrench is None and d.joints is None
    np.testing.assert_array_equal(e.position, d.position)
    with pytest.raises(DemonstrationError, match=r"wrench has 4 samples but t has 5"):
        d.with_wrench(w[:4])


def test_frozen() -> None:
    d = _demo()
    with pytest.raises(AttributeError):
        d.t = np.zeros(5)  # type: ignore[misc]
    with pytest.raises(ValueError, match="read-only"):
        d.position[0, 0] = 1.0


def test_sign_flips_are_removed() -> None:
    rng = np.random.default_rng(3)
    n = 50
    # A smooth rotation about z, with random sign flips.
    ang = np.linspace(0.0, 2.0, n)
    q = np.stack([np.cos(ang / 2), 0 * ang, 0 * ang, np.sin(ang / 2)], axis=1)
    flipped = q * rng.choice([-1.0, 1.0], size=(n, 1))
    flipped[0] = q[0]
    d = Demonstration(np.arange(n) * 0.01, np.zeros((n, 3)), flipped)
    np.testing.assert_allclose(d.quat_wxyz, q, atol=1e-15)


def test_repr() -> None:
    assert repr(_demo()).startswith("Demonstration(n_samples=5, duration_s=1, joints=no")
