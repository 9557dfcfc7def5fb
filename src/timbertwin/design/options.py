"""The planner's settings (SI units)."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class PlanOptions:
    """Planner settings (SI units).

    Attributes:
        path_samples: samples of the joint's insertion path that are collision-checked.
        drop_samples: samples of a straight drop.
        drop_height_m: a placed stud starts this far above its target [m].
        layered_clearance_m: play per side in a layered half-lap slot [m].
        max_skew_rad: a crossing interlocks only within this of 90°.
        tolerance_m: penetration below this does not count as a collision [m].
        reach_samples: samples of a step's path (start to target) in its reach check.
        retreat_m: after release the TCP retreats straight up this far [m] (checked).
        retreat_samples: samples of the retreat in the reach check.
        strength: timber strength class for the stress ratios.
        table_clearance_m: least height of a moving stud above the table top [m].
        interlock_grasp: where an interlocking stud is grasped: ``"crossing"`` (the
            default: over its interlocking joint's crossing, where the skill was taught
            to hold it, so the reach checked is that of the skill as it runs) or
            ``"centre"`` (its top face's centre, like every other stud; before
            2026-12-22 the default, whose reach check did not match the insertion the
            twin runs).
    """

    path_samples: int = 24
    drop_samples: int = 6
    drop_height_m: float = 0.10
    layered_clearance_m: float = 0.002
    max_skew_rad: float = math.radians(1.0)
    tolerance_m: float = 1e-4
    reach_samples: int = 12
    retreat_m: float = 0.10
    retreat_samples: int = 3
    strength: str = "C24"
    table_clearance_m: float = 0.01
    interlock_grasp: str = "crossing"

    def __post_init__(self) -> None:
        if self.interlock_grasp not in ("centre", "crossing"):
            from timbertwin.errors import ConfigurationError

            raise ConfigurationError(
                f"interlock_grasp must be 'centre' or 'crossing', got {self.interlock_grasp!r}"
            )
