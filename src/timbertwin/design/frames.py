"""A pose as a COMPAS / Rhino frame: ``{"origin", "x_axis", "y_axis", "quat_wxyz"}``.

Origin, x and y axis are what COMPAS (``Frame(point, xaxis, yaxis)``) and Rhino
(``Plane(origin, xAxis, yAxis)``) take directly; ``quat_wxyz`` (Hamilton, scalar first)
is the same rotation, which the reader uses so that a pose reads back exactly (Python's
float repr is exact in JSON). A frame without ``quat_wxyz`` is read from its axes
(Gram-Schmidt, x kept). Every pose in ``plan.json`` and in a cell file is such a frame.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from timbertwin.errors import DesignError
from timbertwin.spatial import Pose


def frame_dict(T: Pose) -> dict[str, list[float]]:
    """A pose as a COMPAS / Rhino frame (plus its exact quaternion)."""
    o, x, y = T.as_frame()
    return {
        "origin": o.tolist(),
        "x_axis": x.tolist(),
        "y_axis": y.tolist(),
        "quat_wxyz": T.quat_wxyz.tolist(),
    }


def frame_from_dict(d: Mapping[str, Any]) -> Pose:
    """Inverse of :func:`frame_dict`; axes only (no ``quat_wxyz``) are accepted too."""
    try:
        if "quat_wxyz" in d:
            return Pose(d["origin"], d["quat_wxyz"])
        return Pose.from_frame(d["origin"], d["x_axis"], d["y_axis"])
    except (KeyError, TypeError) as e:
        raise DesignError(f"a frame needs origin, x_axis and y_axis (3 floats each): {e}") from e
