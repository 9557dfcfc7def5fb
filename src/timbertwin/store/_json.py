"""Lossless conversion of record payloads to and from JSON-safe values.

The store keeps requests, verdicts, metrics, plans, skills and configurations in JSON
columns (SQLAlchemy's ``JSON``: TEXT on SQLite, ``json`` on PostgreSQL). Standard JSON
has no NaN or infinity and no numpy types, so :func:`to_jsonable` converts

* numpy scalars to Python ``bool`` / ``int`` / ``float``,
* numpy arrays and tuples to (nested) lists,
* non-finite floats to the marker ``{"$float": "nan" | "inf" | "-inf"}``,

and :func:`from_jsonable` turns the markers back into floats. Arrays come back as
lists (store arrays that must keep dtype and shape as time series instead). Dict keys
must be strings: JSON would turn an ``int`` key into a string silently, so it is
refused rather than changed.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from timbertwin.errors import ConfigurationError

FLOAT_MARKER = "$float"
"""The reserved key of the marker that stands for a non-finite float."""

_NONFINITE = {"nan": math.nan, "inf": math.inf, "-inf": -math.inf}


def _float(x: float) -> float | dict[str, str]:
    if math.isnan(x):
        return {FLOAT_MARKER: "nan"}
    if math.isinf(x):
        return {FLOAT_MARKER: "inf" if x > 0 else "-inf"}
    return x


def to_jsonable(value: Any, *, where: str = "value") -> Any:
    """Convert ``value`` to plain JSON types, losslessly for everything it accepts.

    Args:
        value: ``None``, ``bool``, ``int``, ``float``, ``str``, numpy scalars, numpy
            arrays (numeric or bool), lists, tuples and dicts with ``str`` keys, nested.
        where: the name of ``value`` used in error messages (e.g. ``"metrics"``).

    Returns:
        The same data made of ``dict``, ``list``, ``str``, ``int``, ``float``, ``bool``
        and ``None`` only; non-finite floats become ``{"$float": ...}`` markers.

    Raises:
        ConfigurationError: a value of another type, a non-``str`` dict key, or a dict
            using the reserved key ``"$float"``; the message gives the path to it.
    """
    if value is None or isinstance(value, str | bool):
        return value
    if isinstance(value, int):
        return int(value)
    if isinstance(value, float):
        return _float(float(value))
    if isinstance(value, np.generic):
        if isinstance(value, np.bool_):
            return bool(value)
        if isinstance(value, np.integer):
            return int(value)
        if isinstance(value, np.floating):
            return _float(float(value))
        if isinstance(value, np.str_):
            return str(value)
        raise ConfigurationError(
            f"{where}: cannot store numpy {value.dtype} as JSON; "
            "allowed are bool, int, float and str scalars"
        )
    if isinstance(value, np.ndarray):
        if value.dtype.kind not in "biuf":
            raise ConfigurationError(
                f"{where}: cannot store an array of dtype {value.dtype} as JSON; "
                "allowed are bool, int and float arrays (store others as time series)"
            )
        if value.ndim == 0:
            return to_jsonable(value[()], where=where)
        return [to_jsonable(v, where=f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, list | tuple):
        return [to_jsonable(v, where=f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, Mapping):
        out: dict[str, Any] = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise ConfigurationError(
                    f"{where}: dict key {k!r} is a {type(k).__name__}; JSON keys must be str"
                )
            if k == FLOAT_MARKER:
                raise ConfigurationError(
                    f"{where}: the key {FLOAT_MARKER!r} is reserved for non-finite floats"
                )
            out[k] = to_jsonable(v, where=f"{where}[{k!r}]")
        return out
    raise ConfigurationError(
        f"{where}: cannot store a {type(value).__name__} as JSON; allowed are None, bool, "
        "int, float, str, numpy scalars and arrays, lists, tuples and dicts with str keys"
    )


def from_jsonable(value: Any) -> Any:
    """Invert :func:`to_jsonable`: ``{"$float": ...}`` markers become ``nan`` / ``±inf``.

    Args:
        value: data as read back from a JSON column.

    Returns:
        The same data with non-finite floats restored (arrays stay lists).
    """
    if isinstance(value, dict):
        if len(value) == 1 and FLOAT_MARKER in value:
            token = value[FLOAT_MARKER]
            if token in _NONFINITE:
                return _NONFINITE[token]
        return {k: from_jsonable(v) for k, v in value.items()}
    if isinstance(value, list):
        return [from_jsonable(v) for v in value]
    return value


def json_dict(value: Mapping[str, Any] | None, *, where: str) -> dict[str, Any]:
    """Check that ``value`` is a mapping (``None`` means empty) and convert it for storage.

    Raises:
        ConfigurationError: ``value`` is not a mapping, or :func:`to_jsonable` refuses it.
    """
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise ConfigurationError(f"{where} must be a dict, got {type(value).__name__}")
    result: dict[str, Any] = to_jsonable(value, where=where)
    return result
