"""Convex pieces as MuJoCo geoms: boxes stay boxes, convex hulls become mesh assets.

A MuJoCo mesh collides as its convex hull, so a concave part must arrive here already
split into convex pieces (``timbertwin.design.geometry``). The XML returned is meant to
be pasted into a model: the assets into ``<asset>``, the geoms into a ``<body>`` (or the
``<worldbody>``) whose frame is the part frame of the pieces.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from timbertwin.design.geometry import Box, ConvexPiece
from timbertwin.errors import ConfigurationError

# Contact parameters that held a 0.5 mm clearance on this machine (docs/joint.md).
DEFAULT_SOLREF = (0.004, 1.0)
DEFAULT_SOLIMP = (0.95, 0.99, 0.0005, 0.5, 2.0)
DEFAULT_FRICTION = (0.4, 0.005, 0.0001)
PINE_DENSITY_KG_M3 = 500.0


def _fmt(values: Sequence[float] | np.ndarray) -> str:
    return " ".join(f"{float(v):.9g}" for v in np.ravel(values))


def geoms_xml(
    pieces: Sequence[ConvexPiece],
    *,
    prefix: str,
    rgba: Sequence[float] = (0.8, 0.65, 0.45, 1.0),
    friction: Sequence[float] = DEFAULT_FRICTION,
    solref: Sequence[float] = DEFAULT_SOLREF,
    solimp: Sequence[float] = DEFAULT_SOLIMP,
    contype: int = 1,
    conaffinity: int = 1,
    margin: float = 0.0,
    density_kg_m3: float = PINE_DENSITY_KG_M3,
    group: int = 0,
) -> tuple[str, str]:
    """MuJoCo XML for a union of convex pieces.

    Args:
        pieces: the convex pieces, in the frame of the body that will hold the geoms [m].
        prefix: prefix of every asset and geom name (unique per part in a model); geom
            names are ``prefix + piece.name`` (or ``prefix + "piece<k>"``).
        rgba: colour (4,).
        friction: MuJoCo friction (1 to 3 values: sliding, torsional, rolling).
        solref, solimp: contact softness (docs/joint.md: ``0.004 1`` and
            ``0.95 0.99 0.0005 0.5 2`` for a 0.5 mm clearance).
        contype, conaffinity: collision bit masks.
        margin: contact margin [m]; keep it below the clearance (0 recommended).
        density_kg_m3: density used by MuJoCo for the body's mass and inertia.
        group: visualisation group.

    Returns:
        ``(asset_xml, body_xml)``: mesh assets (one per convex hull) and geoms.
    """
    if not prefix or any(c in prefix for c in "<>\"'& "):
        raise ConfigurationError(
            f"geoms_xml: prefix must be a plain non-empty name, got {prefix!r}"
        )
    if len(rgba) != 4 or not 1 <= len(friction) <= 3:
        raise ConfigurationError("geoms_xml: rgba needs 4 values and friction 1 to 3 values")
    if margin < 0.0:
        raise ConfigurationError(f"geoms_xml: margin must be >= 0, got {margin}")
    common = (
        f'rgba="{_fmt(rgba)}" friction="{_fmt(friction)}" solref="{_fmt(solref)}" '
        f'solimp="{_fmt(solimp)}" contype="{contype}" conaffinity="{conaffinity}" '
        f'margin="{margin:.9g}" density="{density_kg_m3:.9g}" group="{group}"'
    )
    assets: list[str] = []
    geoms: list[str] = []
    seen: set[str] = set()
    for k, piece in enumerate(pieces):
        name = prefix + (piece.name or f"piece{k}")
        if name in seen:
            name = f"{name}_{k}"
        seen.add(name)
        if isinstance(piece, Box):
            geoms.append(
                f'<geom name="{name}" type="box" size="{_fmt(piece.half_extents_m)}" '
                f'pos="{_fmt(piece.pose.position)}" quat="{_fmt(piece.pose.quat_wxyz)}" '
                f"{common}/>"
            )
        else:
            assets.append(f'<mesh name="{name}" vertex="{_fmt(piece.vertices())}"/>')
            geoms.append(f'<geom name="{name}" type="mesh" mesh="{name}" {common}/>')
    return "\n".join(assets), "\n".join(geoms)


def piece_xml(piece: ConvexPiece, name: str, attrs: str) -> tuple[str, str]:
    """``(geom element, asset element or "")`` for one piece named ``name``.

    ``attrs`` (contact and visual attributes) is appended to the geom verbatim. A box
    becomes a ``box`` geom; a convex hull a mesh asset ``name + "_mesh"`` and its geom.
    """
    if isinstance(piece, Box):
        geom = (
            f'<geom name="{name}" type="box" size="{_fmt(piece.half_extents_m)}" '
            f'pos="{_fmt(piece.pose.position)}" quat="{_fmt(piece.pose.quat_wxyz)}" {attrs}/>'
        )
        return geom, ""
    mesh = f"{name}_mesh"
    asset = f'<mesh name="{mesh}" vertex="{_fmt(piece.vertices())}"/>'
    return f'<geom name="{name}" type="mesh" mesh="{mesh}" {attrs}/>', asset
