"""Positions as a person reads them: metres, with the frame they are expressed in.

Frames of the project (``docs/design.md``, "Frames and numbering"):

* ``world`` — the cell's frame, z up: the plan, its messages, ``assembly.stl``, the
  truss drawing. In the design's paper cell it is at a corner of the row of tables,
  z = 0 on the table top (``table_height_m`` > 0 puts it on the floor); in a
  campaign's one-robot cell it is that robot's base frame.
* ``truss`` — the truss's own frame (x along the span, y across it, z normal to the
  slab), placed in the world by ``T_world_truss``.
* ``<robot> base`` — a robot's base frame (the UR controller's frame), placed in the
  world by ``T_world_base``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from timbertwin.errors import ConfigurationError
from timbertwin.spatial.quaternion import FloatArray


def frame_phrase(frame: str) -> str:
    """``"world"`` -> ``"the world frame"``; ``"r1 base"`` -> ``"the r1 base frame"``."""
    name = frame.strip()
    if not name:
        raise ConfigurationError("a position's frame needs a name, e.g. 'world'")
    return f"the {name} frame"


def format_position(position: FloatArray | Sequence[float], frame: str, *, digits: int = 3) -> str:
    """``"(0.610, 0.370, 0.100) m in the world frame"``.

    Args:
        position: (2,) or (3,) coordinates [m].
        frame: the frame they are expressed in (``"world"``, ``"truss"``, ``"r1 base"``).
        digits: decimals shown (3: millimetres).
    """
    p = np.asarray(position, dtype=float).reshape(-1)
    if p.shape not in ((2,), (3,)):
        raise ConfigurationError(f"a position has 2 or 3 coordinates, got shape {p.shape}")
    coords = ", ".join(f"{v:.{digits}f}" for v in p)
    return f"({coords}) m in {frame_phrase(frame)}"


def axis_label(axis: str, frame: str) -> str:
    """A plot axis: ``axis_label("x", "world")`` -> ``"x in the world frame [m]"``."""
    return f"{axis} in {frame_phrase(frame)} [m]"
