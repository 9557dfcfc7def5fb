"""The shared hypothesis strategies (``support.strategies``) give what they promise."""

from __future__ import annotations

import numpy as np
from hypothesis import given

from support.strategies import rotvecs, unit_quats


@given(unit_quats, rotvecs)
def test_strategies_produce_valid_values(q: np.ndarray, r: np.ndarray) -> None:
    assert abs(np.linalg.norm(q) - 1.0) < 1e-15
    assert np.linalg.norm(r) < np.pi
