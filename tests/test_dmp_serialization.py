"""Serialisation of a learned skill to a plain dict / JSON and back, exactly."""

from __future__ import annotations

import json

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from timbertwin.dmp import CartesianDMP
from timbertwin.spatial import Pose, quat_wxyz_from_axis_angle, random_quat_wxyz

T_DEMO = np.linspace(0.0, 1.3, 400)


def skill(seed: int) -> CartesianDMP:
    rng = np.random.default_rng(seed)
    u = T_DEMO / T_DEMO[-1]
    s = 10 * u**3 - 15 * u**4 + 6 * u**5
    p = rng.normal(size=3) + s[:, None] * rng.normal(size=3)
    q = quat_wxyz_from_axis_angle(rng.normal(size=3), rng.uniform(0, 3) * s)
    return CartesianDMP.fit(
        T_DEMO, p, q, n_basis=int(rng.integers(2, 40)), alpha_s=rng.uniform(1, 6)
    )


def assert_identical(a: CartesianDMP, b: CartesianDMP) -> None:
    assert a.to_dict() == b.to_dict()
    ra, rb = a.rollout(dt=0.01), b.rollout(dt=0.01)
    assert np.array_equal(ra.position, rb.position)
    assert np.array_equal(ra.quat_wxyz, rb.quat_wxyz)


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 100_000))
def test_dict_and_json_round_trips_are_exact(seed: int) -> None:
    dmp = skill(seed)
    rng = np.random.default_rng(seed + 1)
    moved = dmp.modulated(Pose(rng.normal(size=3), random_quat_wxyz(rng)), method="paper")
    for d in (dmp, moved):
        back = CartesianDMP.from_dict(d.to_dict())
        assert_identical(d, back)
        s = d.to_json()
        again = CartesianDMP.from_json(s)
        assert_identical(d, again)
        assert again.to_json() == s


def test_dict_is_plain() -> None:
    d = skill(0).to_dict()

    def plain(x: object) -> bool:
        if isinstance(x, dict):
            return all(isinstance(k, str) and plain(v) for k, v in x.items())
        if isinstance(x, list):
            return all(plain(v) for v in x)
        return isinstance(x, str | int | float)

    assert plain(d)
    assert d["format"] == "timbertwin.dmp.CartesianDMP" and d["version"] == 1
    json.dumps(d, allow_nan=False)
