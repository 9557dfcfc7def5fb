"""The documented parameter ranges of ``timbertwin design``, one table for all.

The command's ``--help``, docs/design.md and ``benchmarks/design_grid.py`` read these
ranges: inside them the designer is expected to give a valid design whose every step
the default cell reaches (the share is measured, not promised, by the benchmark).
Values are in the units of the command's flags (m, degrees, mm).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ParamRange:
    """One parameter's documented range ``[lo, hi]`` in the flag's unit."""

    flag: str
    lo: float
    hi: float
    unit: str

    def __post_init__(self) -> None:
        if not self.lo <= self.hi:
            raise ValueError(f"{self.flag}: lo {self.lo} > hi {self.hi}")

    def contains(self, value: float) -> bool:
        """Whether ``value`` lies in the range (ends included)."""
        return self.lo <= value <= self.hi

    def text(self) -> str:
        """``"1.2-2.0 m"``, for help texts and messages."""
        if self.unit == "":
            return f"{self.lo:g}-{self.hi:g}"
        return f"{self.lo:g}-{self.hi:g} {self.unit}"


#: Per layout, per parameter (keys: ``size`` = depth or support radius [m],
#: ``fan_angle_deg``, ``subdivisions``, ``offset_mm``, ``overhang_mm``, ``span_m``).
RANGES: dict[str, dict[str, ParamRange]] = {
    "hencky": {
        "size": ParamRange("--depth", 1.2, 2.0, "m"),
        "fan_angle_deg": ParamRange("--fan-angle", 20.0, 50.0, "deg"),
        "subdivisions": ParamRange("--subdivisions", 1, 3, ""),
        "offset_mm": ParamRange("--offset-mm", 45.0, 85.0, "mm"),
        "overhang_mm": ParamRange("--overhang-mm", 100.0, 200.0, "mm"),
        "span_m": ParamRange("--span", 1.6, 3.0, "m"),
    },
    "spiral": {
        "size": ParamRange("--support-radius", 0.5, 1.0, "m"),
        "fan_angle_deg": ParamRange("--fan-angle", 45.0, 90.0, "deg"),
        "subdivisions": ParamRange("--subdivisions", 2, 3, ""),
        "offset_mm": ParamRange("--offset-mm", 45.0, 85.0, "mm"),
        "overhang_mm": ParamRange("--overhang-mm", 100.0, 200.0, "mm"),
        "span_m": ParamRange("--span", 0.8, 2.0, "m"),
    },
}
