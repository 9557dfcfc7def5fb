"""Column mappings: reading a CSV log whose columns are not named as in the native format.

A robot controller's log (an RTDE recording of a UR: ``timestamp``,
``actual_TCP_pose_0`` … ``_5`` with the orientation as an axis-angle rotation vector,
``actual_q_0`` … ``_5``, ``actual_TCP_force_0`` … ``_5``; or a ROS export with xyzw
quaternions) holds the same content as a demonstration file under other names. A
:class:`ColumnMap` says which source column holds which native column; the file is
then read by :func:`~timbertwin.demo.load_demonstration` (``columns=``), converted at
that boundary to the conventions of :class:`~timbertwin.demo.Demonstration`
(scalar-first quaternions; a rotation vector becomes ``quat_wxyz``). Units are not
converted: the mapped columns must already be in s, m, rad, N, N·m.

The mapping text (``timbertwin learn --columns``) is a comma-separated list of
``key=source`` items:

* one column per item: ``t``, ``x``, ``y``, ``z``, ``qw``, ``qx``, ``qy``, ``qz``,
  ``rx``, ``ry``, ``rz`` (rotation vector [rad]), ``j1`` … ``j6``, ``fx``, ``fy``,
  ``fz``, ``mx``, ``my``, ``mz`` (the native names with their unit, ``t_s``, ``x_m``,
  ``rx_rad``, …, are accepted too);
* a group of columns numbered from 0, the source a pattern with ``{i}``:
  ``position`` (3), ``quat`` (4, in the order ``quat_order``), ``rotvec`` (3),
  ``pose`` (6: position, then rotation vector, as UR's pose vector), ``joints`` (6),
  ``wrench`` (6).

Example (an RTDE log)::

    t=timestamp,pose=actual_TCP_pose_{i},joints=actual_q_{i},wrench=actual_TCP_force_{i}
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal

from timbertwin.errors import ConfigurationError

QuatOrder = Literal["wxyz", "xyzw"]
QUAT_ORDERS: tuple[QuatOrder, ...] = ("wxyz", "xyzw")

#: Native columns a mapping may fill, plus the rotation vector (converted to a quaternion).
MAPPABLE: tuple[str, ...] = (
    "t_s",
    "x_m",
    "y_m",
    "z_m",
    "qw",
    "qx",
    "qy",
    "qz",
    "rx_rad",
    "ry_rad",
    "rz_rad",
    *(f"j{i}_rad" for i in range(1, 7)),
    "fx_n",
    "fy_n",
    "fz_n",
    "mx_nm",
    "my_nm",
    "mz_nm",
)
ROTVEC_COLUMNS = ("rx_rad", "ry_rad", "rz_rad")
_ALIASES = {c.rsplit("_", 1)[0] if "_" in c else c: c for c in MAPPABLE}

_POSITION = ("x_m", "y_m", "z_m")
_GROUPS: dict[str, tuple[str, ...]] = {
    "position": _POSITION,
    "rotvec": ROTVEC_COLUMNS,
    "pose": (*_POSITION, *ROTVEC_COLUMNS),
    "joints": tuple(f"j{i}_rad" for i in range(1, 7)),
    "wrench": ("fx_n", "fy_n", "fz_n", "mx_nm", "my_nm", "mz_nm"),
}
_QUAT_BY_ORDER: dict[str, tuple[str, ...]] = {
    "wxyz": ("qw", "qx", "qy", "qz"),
    "xyzw": ("qx", "qy", "qz", "qw"),
}


@dataclass(frozen=True)
class ColumnMap:
    """Which source column holds each native column.

    Attributes:
        source_of: native column name (:data:`MAPPABLE`) -> the source file's column name.
            Needs ``t_s``, ``x_m``, ``y_m``, ``z_m`` and either the four quaternion
            columns or the three rotation-vector columns; joints and wrench all six or
            none. Source columns not named here are ignored.
        quat_order: the order of a ``quat={i}`` group's columns (recorded for messages).
    """

    source_of: Mapping[str, str] = field(default_factory=dict)
    quat_order: QuatOrder = "wxyz"

    def __post_init__(self) -> None:
        if self.quat_order not in QUAT_ORDERS:
            raise ConfigurationError(
                f"quaternion order must be one of {', '.join(QUAT_ORDERS)}, got {self.quat_order!r}"
            )
        unknown = [k for k in self.source_of if k not in MAPPABLE]
        if unknown:
            raise ConfigurationError(
                f"column mapping: unknown key(s) {', '.join(map(repr, unknown))}; "
                f"allowed: {', '.join(MAPPABLE)}"
            )
        sources = list(self.source_of.values())
        twice = sorted({s for s in sources if sources.count(s) > 1})
        if twice:
            raise ConfigurationError(
                f"column mapping: source column(s) {', '.join(map(repr, twice))} mapped twice"
            )
        have = set(self.source_of)
        for need in (("t_s",), _POSITION):
            missing = [c for c in need if c not in have]
            if missing:
                raise ConfigurationError(
                    f"column mapping: no source for {', '.join(missing)} "
                    "(e.g. t=timestamp, position=actual_TCP_pose_{i})"
                )
        quat = [c for c in _QUAT_BY_ORDER["wxyz"] if c in have]
        rotvec = [c for c in ROTVEC_COLUMNS if c in have]
        if quat and rotvec:
            raise ConfigurationError(
                "column mapping: give the orientation as a quaternion or as a rotation "
                "vector, not both"
            )
        if len(quat) not in (0, 4) or len(rotvec) not in (0, 3) or not (quat or rotvec):
            raise ConfigurationError(
                "column mapping: the orientation needs all of qw, qx, qy, qz (or quat={i}) "
                "or all of rx, ry, rz (or rotvec={i}, pose={i})"
            )
        for group in ("joints", "wrench"):
            n = sum(c in have for c in _GROUPS[group])
            if n not in (0, 6):
                raise ConfigurationError(
                    f"column mapping: '{group}' needs all six of {', '.join(_GROUPS[group])} "
                    "or none"
                )

    @property
    def rotvec(self) -> bool:
        """Whether the orientation is read as a rotation vector (axis-angle, UR)."""
        return "rx_rad" in self.source_of

    @classmethod
    def parse(cls, text: str, *, quat_order: QuatOrder = "wxyz") -> ColumnMap:
        """Read a mapping text (see the module docstring); errors name the item."""
        if quat_order not in QUAT_ORDERS:
            raise ConfigurationError(
                f"quaternion order must be one of {', '.join(QUAT_ORDERS)}, got {quat_order!r}"
            )
        source_of: dict[str, str] = {}
        quat_group = False
        for item in (s.strip() for s in text.split(",")):
            if not item:
                continue
            key, sep, source = (s.strip() for s in item.partition("="))
            if not sep or not key or not source:
                raise ConfigurationError(
                    f"column mapping: item {item!r} must read key=column "
                    "(e.g. t=timestamp, pose=actual_TCP_pose_{i})"
                )
            if key in _GROUPS or key == "quat":
                if "{i}" not in source:
                    raise ConfigurationError(
                        f"column mapping: group {key!r} needs a pattern with {{i}} "
                        f"(numbered from 0), e.g. {key}=actual_TCP_pose_{{i}}; got {source!r}"
                    )
                quat_group = quat_group or key == "quat"
                names = _QUAT_BY_ORDER[quat_order] if key == "quat" else _GROUPS[key]
                pairs = [(n, source.replace("{i}", str(i))) for i, n in enumerate(names)]
            else:
                native = key if key in MAPPABLE else _ALIASES.get(key)
                if native is None:
                    raise ConfigurationError(
                        f"column mapping: unknown key {key!r}; allowed: "
                        f"{', '.join(_ALIASES)} (or with units: t_s, x_m, ...) and the groups "
                        f"{', '.join((*_GROUPS, 'quat'))}"
                    )
                pairs = [(native, source)]
            for native, src in pairs:
                if native in source_of:
                    raise ConfigurationError(f"column mapping: {native} is given twice")
                source_of[native] = src
        if quat_order != "wxyz" and not quat_group:
            raise ConfigurationError(
                "the quaternion order applies to a quat={i} group of the column mapping; "
                "named columns (qw=..., qx=...) say their order themselves"
            )
        return cls(source_of, quat_order)
