"""The twin's values as JSON, and JSON back into them, at the HTTP boundary only.

A pose is ``{"position": [x, y, z], "quat_wxyz": [w, x, y, z]}`` (metres, Hamilton,
scalar first) as :meth:`~timbertwin.spatial.Pose.to_dict`; arrays are nested lists;
NaN and infinities become ``null`` (strict JSON).
"""

from __future__ import annotations

import dataclasses
import enum
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from timbertwin.spatial import Pose


def to_jsonable(obj: Any) -> Any:
    """Plain JSON data for a value of the twin (dataclasses, arrays, poses, enums)."""
    if obj is None or isinstance(obj, bool | str):
        return obj
    if isinstance(obj, int | np.integer):
        return int(obj)
    if isinstance(obj, float | np.floating):
        f = float(obj)
        return f if math.isfinite(f) else None
    if isinstance(obj, enum.Enum):
        return to_jsonable(obj.value)
    if isinstance(obj, Pose):
        return {"position": to_jsonable(obj.position), "quat_wxyz": to_jsonable(obj.quat_wxyz)}
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    to_dict = getattr(type(obj), "to_dict", None)
    if callable(to_dict):
        return to_jsonable(to_dict(obj))
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_jsonable(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, Mapping):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple | set | frozenset):
        return [to_jsonable(v) for v in obj]
    return str(obj)


def pose_from_json(d: Mapping[str, Any]) -> Pose:
    """Inverse of the pose's JSON form (validated by :class:`Pose`)."""
    return Pose(d["position"], d["quat_wxyz"])
