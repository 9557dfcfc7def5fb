"""Exact (de)serialisation of a :class:`~timbertwin.dmp.CartesianDMP` to a plain dict / JSON.

Floats are kept as Python floats (JSON writes them with ``repr``, which round-trips
every float64), arrays as nested lists. Nothing is renormalised on the way back.
"""

from __future__ import annotations

import json
from typing import TYPE_CHECKING, Any

import numpy as np

from timbertwin.errors import SkillError

if TYPE_CHECKING:
    from timbertwin.dmp.cartesian import CartesianDMP

FORMAT = "timbertwin.dmp.CartesianDMP"
VERSION = 1

#: The array fields of a CartesianDMP instance (beyond the learned components).
ARRAY_FIELDS = (
    "start_position",
    "start_quat_wxyz",
    "goal_position",
    "goal_quat_wxyz",
    "rotation_position",
    "rotation_orientation",
)
_SHAPES = {
    "basis_centers": (-1,),
    "basis_widths": (-1,),
    "weights_position": (-1, 3),
    "weights_orientation": (-1, 3),
    "train_start_position": (3,),
    "train_goal_position": (3,),
    "train_start_quat_wxyz": (4,),
    "train_goal_quat_wxyz": (4,),
    "start_position": (3,),
    "start_quat_wxyz": (4,),
    "goal_position": (3,),
    "goal_quat_wxyz": (4,),
    "rotation_position": (3, 3),
    "rotation_orientation": (3, 3),
}
_SCALARS = ("tau", "alpha_s", "alpha_p", "beta_p", "alpha_q", "beta_q")


def to_dict(dmp: CartesianDMP) -> dict[str, Any]:
    """Plain dict of a skill: format tag, version, gains, basis, weights, poses, rotations."""
    pos, ori = dmp.position, dmp.orientation
    return {
        "format": FORMAT,
        "version": VERSION,
        "tau": float(pos.tau),
        "alpha_s": float(pos.canonical.alpha_s),
        "alpha_p": float(pos.alpha),
        "beta_p": float(pos.beta),
        "alpha_q": float(ori.alpha),
        "beta_q": float(ori.beta),
        "basis_centers": pos.rbf.centers.tolist(),
        "basis_widths": pos.rbf.widths.tolist(),
        "weights_position": pos.weights.tolist(),
        "weights_orientation": ori.weights.tolist(),
        "train_start_position": pos.start.tolist(),
        "train_goal_position": pos.goal.tolist(),
        "train_start_quat_wxyz": ori.start.tolist(),
        "train_goal_quat_wxyz": ori.goal.tolist(),
        **{name: getattr(dmp, name).tolist() for name in ARRAY_FIELDS},
    }


def _array(d: dict[str, Any], key: str) -> np.ndarray[Any, np.dtype[np.float64]]:
    try:
        a = np.asarray(d[key], dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise SkillError(f"skill dict: {key!r} must be a list of numbers: {e}") from e
    want = _SHAPES[key]
    if a.ndim != len(want) or any(w not in (-1, s) for w, s in zip(want, a.shape, strict=True)):
        shape = (
            "("
            + ", ".join("K" if w == -1 else str(w) for w in want)
            + ("," if len(want) == 1 else "")
            + ")"
        )
        raise SkillError(f"skill dict: {key!r} must have shape {shape}, got {a.shape}")
    return a


def from_dict(cls: type[CartesianDMP], d: dict[str, Any]) -> CartesianDMP:
    """Rebuild a skill from :func:`to_dict`'s output.

    Raises:
        SkillError: not a dict, wrong format tag or version, a missing key, a wrong
            shape, or values the DMP classes refuse.
    """
    from timbertwin.dmp.canonical import CanonicalSystem, RadialBasis
    from timbertwin.dmp.position import PositionDMP
    from timbertwin.dmp.quaternion import QuaternionDMP
    from timbertwin.errors import TimbertwinError

    if not isinstance(d, dict):
        raise SkillError(f"a skill must be a dict, got {type(d).__name__}")
    if d.get("format") != FORMAT:
        raise SkillError(f"skill dict: 'format' must be {FORMAT!r}, got {d.get('format')!r}")
    if d.get("version") != VERSION:
        raise SkillError(
            f"skill dict: 'version' {d.get('version')!r} is not supported (only {VERSION})"
        )
    missing = [k for k in (*_SCALARS, *_SHAPES) if k not in d]
    if missing:
        raise SkillError(f"skill dict: missing keys {missing}")
    try:
        sc = {k: float(d[k]) for k in _SCALARS}
    except (TypeError, ValueError) as e:
        raise SkillError(f"skill dict: {_SCALARS} must be numbers: {e}") from e
    arr = {k: _array(d, k) for k in _SHAPES}
    try:
        canonical = CanonicalSystem(sc["alpha_s"])
        basis = RadialBasis(arr["basis_centers"], arr["basis_widths"])
        pos = PositionDMP(
            arr["weights_position"],
            arr["train_start_position"],
            arr["train_goal_position"],
            sc["tau"],
            sc["alpha_p"],
            sc["beta_p"],
            canonical,
            basis,
        )
        ori = QuaternionDMP(
            arr["weights_orientation"],
            arr["train_start_quat_wxyz"],
            arr["train_goal_quat_wxyz"],
            sc["tau"],
            sc["alpha_q"],
            sc["beta_q"],
            canonical,
            basis,
        )
        return cls(pos, ori, *(arr[name] for name in ARRAY_FIELDS))
    except SkillError:
        raise
    except TimbertwinError as e:
        raise SkillError(f"skill dict: invalid values: {e}") from e


def to_json(dmp: CartesianDMP) -> str:
    """:func:`to_dict` as a JSON string."""
    return json.dumps(to_dict(dmp))


def from_json(cls: type[CartesianDMP], s: str) -> CartesianDMP:
    """Inverse of :func:`to_json`. Raises :class:`SkillError` on invalid JSON."""
    try:
        d = json.loads(s)
    except (json.JSONDecodeError, TypeError) as e:
        raise SkillError(f"skill JSON cannot be parsed: {e}") from e
    return from_dict(cls, d)
