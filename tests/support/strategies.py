"""Hypothesis strategies shared by the spatial property tests."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

_UNIT = st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False)


def _normalised(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


#: Any unit quaternion, including both signs, the identity, -identity, half turns
#: (w = 0) and near-identity rotations.
unit_quats = st.one_of(
    hnp.arrays(np.float64, 4, elements=_UNIT)
    .filter(lambda v: np.linalg.norm(v) > 1e-3)
    .map(_normalised),
    st.sampled_from(
        [
            np.array([1.0, 0.0, 0.0, 0.0]),
            np.array([-1.0, 0.0, 0.0, 0.0]),
            np.array([0.0, 1.0, 0.0, 0.0]),
            np.array([0.0, 0.0, 0.0, -1.0]),
            _normalised(np.array([0.0, 1.0, 1.0, 1.0])),
            _normalised(np.array([1.0, 1e-9, 0.0, 0.0])),
        ]
    ),
)

#: Unit 3-vectors.
unit_vectors = (
    hnp.arrays(np.float64, 3, elements=_UNIT)
    .filter(lambda v: np.linalg.norm(v) > 1e-3)
    .map(_normalised)
)

#: Rotation vectors [rad] with norm in [0, pi), dense near 0, pi/2 and pi.
rotvecs = st.builds(
    lambda axis, angle: axis * angle,
    unit_vectors,
    st.one_of(
        st.floats(0.0, np.pi - 1e-6),
        st.floats(0.0, 1e-6),
        st.floats(np.pi / 2 - 1e-6, np.pi / 2 + 1e-6),
        st.floats(np.pi - 1e-3, np.pi - 1e-6),
        st.just(0.0),
    ),
)

#: Positions [m] in a robot cell.
positions = hnp.arrays(np.float64, 3, elements=st.floats(-5.0, 5.0))


def same_rotation(q1: np.ndarray, q2: np.ndarray, atol: float = 1e-12) -> bool:
    """True when q1 and q2 are equal or opposite (the same rotation)."""
    return bool(np.allclose(q1, q2, atol=atol) or np.allclose(q1, -q2, atol=atol))
