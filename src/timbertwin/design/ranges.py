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


def _block(
    size: tuple[float, float], fan: tuple[float, float], size_flag: str
) -> dict[str, ParamRange]:
    return {
        "size": ParamRange(size_flag, *size, "m"),
        "fan_angle_deg": ParamRange("--fan-angle", *fan, "deg"),
        "offset_mm": ParamRange("--offset-mm", 45.0, 85.0, "mm"),
        "overhang_mm": ParamRange("--overhang-mm", 100.0, 200.0, "mm"),
    }


#: Per layout, per number of subdivisions ``n``, per parameter (``size`` = depth or
#: support radius [m], ``fan_angle_deg``, ``offset_mm``, ``overhang_mm``). The valid
#: and reachable designs form a diagonal band in (size, fan angle) that narrows with n
#: (short chords near the fans at small fan angles, long studs and a truss larger than
#: the cell at large ones): these rectangles lie inside it. They were chosen on the
#: tuning scan (docs/design.md, "Ranges"), not on the reporting grid.
RANGES: dict[str, dict[int, dict[str, ParamRange]]] = {
    "hencky": {
        1: _block((1.6, 2.0), (15.0, 30.0), "--depth"),
        2: _block((1.6, 2.0), (30.0, 35.0), "--depth"),
    },
    "spiral": {
        2: _block((0.5, 0.8), (60.0, 70.0), "--support-radius"),
    },
}


def range_text(layout: str, key: str) -> str:
    """``"n=1: 1.6-2 m; n=2: 1.6-2 m"``: a parameter's range per subdivisions."""
    return "; ".join(f"n={n}: {b[key].text()}" for n, b in RANGES[layout].items())
