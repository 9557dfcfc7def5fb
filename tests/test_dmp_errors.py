"""One test per error message a user of timbertwin.dmp can meet."""

from __future__ import annotations

import json
from collections.abc import Callable

import numpy as np
import pytest

from timbertwin.dmp import (
    CanonicalSystem,
    CartesianDMP,
    DesiredWrench,
    ForceCoupling,
    PositionDMP,
    QuaternionDMP,
    RadialBasis,
)
from timbertwin.errors import ConfigurationError, DemonstrationError, SkillError
from timbertwin.spatial import Pose, quat_wxyz_from_axis_angle

T = np.linspace(0.0, 1.0, 50)
S = 10 * T**3 - 15 * T**4 + 6 * T**5
P = S[:, None] * np.array([0.1, 0.2, 0.3])
Q = quat_wxyz_from_axis_angle([0, 0, 1.0], S)
SKILL = CartesianDMP.fit(T, P, Q, n_basis=10)
GOOD = SKILL.to_dict()


def with_(**kw: object) -> dict:
    d = dict(GOOD)
    d.update(kw)
    return d


def without(key: str) -> dict:
    d = dict(GOOD)
    del d[key]
    return d


CASES: list[tuple[str, Callable[[], object], type[Exception], str]] = [
    # Demonstrations.
    (
        "t 2-D",
        lambda: PositionDMP.fit(np.ones((3, 2)), P),
        DemonstrationError,
        r"t must have shape \(T,\)",
    ),
    ("too few", lambda: PositionDMP.fit(T[:2], P[:2]), DemonstrationError, "at least 3 samples"),
    (
        "t nan",
        lambda: PositionDMP.fit(np.r_[T[:-1], np.nan], P),
        DemonstrationError,
        "t contains non-finite",
    ),
    ("t order", lambda: PositionDMP.fit(T[::-1], P), DemonstrationError, "strictly increasing"),
    (
        "y shape",
        lambda: PositionDMP.fit(T, P[:-1]),
        DemonstrationError,
        r"y must have shape \(T,\) or \(T, n\)",
    ),
    (
        "y nan",
        lambda: PositionDMP.fit(T, np.where(P > 0.1, np.nan, P)),
        DemonstrationError,
        "y contains non-finite",
    ),
    (
        "pos width",
        lambda: CartesianDMP.fit(T, P[:, :2], Q),
        DemonstrationError,
        r"position must have shape \(T, 3\)",
    ),
    (
        "quat width",
        lambda: CartesianDMP.fit(T, P, Q[:, :3]),
        DemonstrationError,
        r"quat_wxyz must have shape \(T, 4\)",
    ),
    (
        "quat norm",
        lambda: QuaternionDMP.fit(T, 2 * Q),
        DemonstrationError,
        "must be a unit quaternion",
    ),
    # Parameters.
    (
        "n_basis",
        lambda: PositionDMP.fit(T, P, n_basis=1),
        ConfigurationError,
        "n_basis must be an integer >= 2",
    ),
    (
        "alpha",
        lambda: PositionDMP.fit(T, P, alpha=0.0),
        ConfigurationError,
        "alpha must be a finite number > 0",
    ),
    (
        "alpha_s",
        lambda: CanonicalSystem(alpha_s=-1.0),
        ConfigurationError,
        "alpha_s must be a finite number > 0",
    ),
    (
        "reg",
        lambda: PositionDMP.fit(T, P, regularization=-1.0),
        ConfigurationError,
        "regularization must be a finite number >= 0",
    ),
    (
        "overlap",
        lambda: PositionDMP.fit(T, P, overlap=1.0),
        ConfigurationError,
        r"overlap must be in \(0, 1\)",
    ),
    ("basis", lambda: RadialBasis(np.ones(3), np.ones(2)), ConfigurationError, "same length >= 2"),
    ("widths", lambda: RadialBasis(np.ones(3), -np.ones(3)), ConfigurationError, "widths > 0"),
    (
        "weights",
        lambda: PositionDMP(np.ones(3), [0.0], [1.0], 1.0),
        ConfigurationError,
        r"weights must have shape \(K, n\)",
    ),
    (
        "qweights",
        lambda: QuaternionDMP(np.ones((3, 2)), Q[0], Q[-1], 1.0),
        ConfigurationError,
        r"weights must have shape \(K, 3\)",
    ),
    (
        "rows",
        lambda: PositionDMP(np.ones((3, 1)), [0.0], [1.0], 1.0, basis=SKILL.basis),
        ConfigurationError,
        "weights have 3 rows",
    ),
    (
        "start",
        lambda: PositionDMP(np.ones((3, 2)), [0.0], [1.0, 2.0], 1.0),
        ConfigurationError,
        r"start must have shape \(2,\)",
    ),
    (
        "dims",
        lambda: CartesianDMP(
            PositionDMP.fit(T, P[:, :2], n_basis=10),
            SKILL.orientation,
            P[0],
            Q[0],
            P[-1],
            Q[-1],
            np.eye(3),
            np.eye(3),
        ),
        ConfigurationError,
        "must have 3 dimensions",
    ),
    (
        "share",
        lambda: CartesianDMP(
            PositionDMP.fit(T, P, n_basis=11),
            SKILL.orientation,
            P[0],
            Q[0],
            P[-1],
            Q[-1],
            np.eye(3),
            np.eye(3),
        ),
        ConfigurationError,
        "must share tau, alpha_s and the basis",
    ),
    (
        "rotation",
        lambda: CartesianDMP(
            SKILL.position, SKILL.orientation, P[0], Q[0], P[-1], Q[-1], 2 * np.eye(3), np.eye(3)
        ),
        ConfigurationError,
        "rotation_position must be a 3x3 rotation",
    ),
    # Rollouts and steps.
    ("dt", lambda: SKILL.rollout(dt=0.0), ConfigurationError, "dt must be a finite number > 0"),
    ("tau", lambda: SKILL.rollout(tau=-2.0), ConfigurationError, "tau must be a finite number > 0"),
    (
        "step dt",
        lambda: SKILL.step(SKILL.initial_state(), 0.0),
        ConfigurationError,
        "dt must be > 0",
    ),
    (
        "coupling",
        lambda: SKILL.step(SKILL.initial_state(), 0.002, np.zeros(3)),
        ConfigurationError,
        r"coupling must have shape \(6,\)",
    ),
    (
        "set_goal",
        lambda: SKILL.initial_state().set_goal([0, 0], Q[0]),
        ConfigurationError,
        r"goal position must have shape \(3,\)",
    ),
    (
        "batch shape",
        lambda: SKILL.rollout_batch(np.zeros((2, 3)), np.zeros((3, 4))),
        ConfigurationError,
        r"goals_position must have shape \(B, 3\)",
    ),
    (
        "batch nan",
        lambda: SKILL.rollout_batch(np.full((1, 3), np.nan), Q[:1]),
        ConfigurationError,
        "goals_position must be finite",
    ),
    (
        "batch method",
        lambda: SKILL.rollout_batch(P[:1], Q[:1], method="affine"),
        ConfigurationError,
        "method must be one of",
    ),  # type: ignore[arg-type]
    # Modulation.
    (
        "method",
        lambda: SKILL.modulated(Pose(), method="affine"),
        ConfigurationError,
        "method must be one of",
    ),  # type: ignore[arg-type]
    (
        "rigid start",
        lambda: SKILL.modulated(Pose(), method="rigid", start=Pose()),
        ConfigurationError,
        "pass start only with method='paper'",
    ),
    ("goal type", lambda: SKILL.modulated(np.zeros(7)), ConfigurationError, "goal must be a Pose"),  # type: ignore[arg-type]
    # Serialisation.
    ("not dict", lambda: CartesianDMP.from_dict([]), SkillError, "a skill must be a dict"),  # type: ignore[arg-type]
    ("format", lambda: CartesianDMP.from_dict(with_(format="x")), SkillError, "'format' must be"),
    (
        "version",
        lambda: CartesianDMP.from_dict(with_(version=99)),
        SkillError,
        "'version' 99 is not supported",
    ),
    (
        "missing",
        lambda: CartesianDMP.from_dict(without("tau")),
        SkillError,
        r"missing keys \['tau'\]",
    ),
    ("scalar", lambda: CartesianDMP.from_dict(with_(tau="long")), SkillError, "must be numbers"),
    (
        "array",
        lambda: CartesianDMP.from_dict(with_(goal_position="here")),
        SkillError,
        "'goal_position' must be a list of numbers",
    ),
    (
        "shape",
        lambda: CartesianDMP.from_dict(with_(goal_position=[1.0, 2.0])),
        SkillError,
        r"'goal_position' must have shape \(3,\)",
    ),
    (
        "values",
        lambda: CartesianDMP.from_dict(with_(tau=-1.0)),
        SkillError,
        "invalid values: tau must be",
    ),
    ("json", lambda: CartesianDMP.from_json("{nope"), SkillError, "skill JSON cannot be parsed"),
    (
        "json type",
        lambda: CartesianDMP.from_json(json.dumps([1])),
        SkillError,
        "a skill must be a dict",
    ),
    # Force coupling.
    (
        "gain",
        lambda: ForceCoupling(kp_force=-1.0),
        ConfigurationError,
        "kp_force must be a finite number >= 0",
    ),
    (
        "cutoff",
        lambda: ForceCoupling(cutoff_hz=0.0),
        ConfigurationError,
        "cutoff_hz must be a finite number > 0",
    ),
    (
        "limit",
        lambda: ForceCoupling(max_force_term=-1.0),
        ConfigurationError,
        "max_force_term must be >= 0",
    ),
    (
        "desired type",
        lambda: ForceCoupling(desired=np.zeros((2, 6))),
        ConfigurationError,
        "desired must be a DesiredWrench",
    ),  # type: ignore[arg-type]
    (
        "wrench shape",
        lambda: ForceCoupling().update(np.zeros(3), 0.002),
        ConfigurationError,
        r"wrench_ext must have shape \(6,\)",
    ),
    (
        "wrench nan",
        lambda: ForceCoupling().update([np.nan] * 6, 0.002),
        ConfigurationError,
        "wrench_ext must be finite",
    ),
    (
        "update dt",
        lambda: ForceCoupling().update(np.zeros(6), -1.0),
        ConfigurationError,
        "dt must be > 0",
    ),
    (
        "profile shape",
        lambda: DesiredWrench([0.0, 1.0], np.zeros((2, 3))),
        ConfigurationError,
        r"needs t \(K,\) and wrench \(K, 6\)",
    ),
    (
        "profile order",
        lambda: DesiredWrench([1.0, 0.0], np.zeros((2, 6))),
        ConfigurationError,
        "t must be strictly increasing",
    ),
    (
        "profile nan",
        lambda: DesiredWrench([0.0, 1.0], np.full((2, 6), np.nan)),
        ConfigurationError,
        "must be finite",
    ),
]


@pytest.mark.parametrize(("name", "call", "error", "match"), CASES, ids=[c[0] for c in CASES])
def test_error_message(
    name: str, call: Callable[[], object], error: type[Exception], match: str
) -> None:
    with pytest.raises(error, match=match):
        call()
