"""The extraction probe: an active check of the interlock that a real UR can make.

After the insertion, with the part still in the gripper, the tool moves slowly along the
joint's extraction direction (the nominal joint normal, out of the joint) from its last
commanded pose, watching the measured wrench (zeroed with the part held in free space, so
a part hanging free in the gripper reads about zero): a part that is interlocked is
stopped by the receiving stud after the joint's play, and the force holding the tool
back rises above ``margin_n``; a part that is not locked follows the tool and the force
stays near zero. The tool then comes back, and on past its start until the part presses
into its seat as it did when the probe began (a part lifted to the top of its play and
released there drops and rolls on the neck). The force is read absolutely, not against
its value when the probe starts: a part pressed down into a jam reads a large negative
force there, which relaxes as the tool lifts and must not count as being held. On a UR
this is a ``moveL`` with a force stop (or ``forceMode``); here it is ``servo_cartesian``
at the control rate with :meth:`Robot.get_wrench_ext`, nothing the real robot lacks.

The constants of :class:`ProbeConfig` are tuned (docs/twin.md, "Tuning protocol"): the
tuning seeds and what was measured are in BENCHMARKS.md, "Verdict".
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from timbertwin.errors import ConfigurationError, RobotError
from timbertwin.robot.base import Robot
from timbertwin.spatial import FloatArray, Pose

__all__ = ["ProbeConfig", "ProbeResult", "extraction_probe"]


@dataclass(frozen=True, kw_only=True)
class ProbeConfig:
    """How far, how fast and against what force the probe pulls.

    Attributes:
        travel_m: the longest pull [m]; more than the joint's play (twice the clearance)
            plus the contact's compliance, less than what would unseat a stud.
        speed_m_s: pull speed [m/s]; slow enough that the force, rising against a
            locked part, is read and the probe stops before the protective stop.
        margin_n: the force holding the tool back along the probe (above the zeroed
            reading of the part held free) at which the part counts as blocked [N].
    """

    travel_m: float = 0.003
    speed_m_s: float = 0.005
    margin_n: float = 15.0

    def __post_init__(self) -> None:
        for k in ("travel_m", "speed_m_s", "margin_n"):
            v = getattr(self, k)
            if not (math.isfinite(v) and v > 0):
                raise ConfigurationError(f"ProbeConfig.{k} must be > 0, got {v}")

    def to_dict(self) -> dict[str, float]:
        return {k: float(getattr(self, k)) for k in self.__dataclass_fields__}


@dataclass(frozen=True)
class ProbeResult:
    """What the probe measured.

    Attributes:
        blocked: the force limit was reached within ``travel_m`` (the part is held).
        travel_m: how far the tool had moved when it stopped [m].
        peak_force_n: the largest force holding the tool back along the probe [N].
        limit_n: the force limit used (``margin_n``) [N].
        start_force_n: that force when the probe began (negative: the part pressed in).
        error: why the probe could not run ("" if it ran).
    """

    blocked: bool
    travel_m: float
    peak_force_n: float
    limit_n: float
    start_force_n: float = 0.0
    error: str = ""

    def to_dict(self) -> dict[str, Any]:
        return {
            "blocked": self.blocked,
            "travel_mm": self.travel_m * 1e3,
            "peak_force_n": self.peak_force_n,
            "limit_n": self.limit_n,
            "start_force_n": self.start_force_n,
            "error": self.error,
        }


def extraction_probe(
    robot: Robot,
    start: Pose,
    direction_world: FloatArray,
    *,
    config: ProbeConfig | None = None,
) -> ProbeResult:
    """Pull the held part along ``direction_world`` from ``start`` and come back.

    Args:
        robot: a connected robot in position control, the part in its gripper.
        start: the commanded ``T_world_tcp`` the probe starts from (and returns to).
        direction_world: unit extraction direction (3,) in the world frame.
        config: the probe's constants.

    Never raises for a robot error during the probe: it is returned in ``error`` (and
    ``blocked`` is False: nothing is known).
    """
    cfg = config or ProbeConfig()
    n = np.asarray(direction_world, dtype=np.float64)
    if n.shape != (3,) or not np.all(np.isfinite(n)) or np.linalg.norm(n) < 1e-9:
        raise ConfigurationError("direction_world must be a finite non-zero 3-vector")
    n = n / np.linalg.norm(n)
    dt = float(robot.control_period_s)
    limit = cfg.margin_n
    steps = max(1, math.ceil(cfg.travel_m / (cfg.speed_m_s * dt)))
    f0 = float(-np.asarray(robot.get_wrench_ext())[:3] @ n)
    peak, travel, blocked, k = f0, 0.0, False, 0
    try:
        for k in range(1, steps + 1):
            travel = cfg.travel_m * k / steps
            robot.servo_cartesian(Pose(start.position + travel * n, start.quat_wxyz))
            # the environment holding the part back pulls the tool against n
            f = float(-np.asarray(robot.get_wrench_ext())[:3] @ n)
            peak = max(peak, f)
            if f > limit:
                blocked = True
                break
        for j in range(k - 1, -1, -1):  # back to the start at the same speed
            robot.servo_cartesian(
                Pose(start.position + (cfg.travel_m * j / steps) * n, start.quat_wxyz)
            )
        # re-seat: on past the start until the part presses as it did when the probe
        # began (a lifted part would otherwise be released from the top of its play)
        end = start
        for j in range(1, steps + 1):
            end = Pose(start.position - (cfg.travel_m * j / steps) * n, start.quat_wxyz)
            robot.servo_cartesian(end)
            if float(-np.asarray(robot.get_wrench_ext())[:3] @ n) <= f0:
                break
        for _ in range(round(0.05 / dt)):
            robot.servo_cartesian(end)
    except RobotError as e:
        return ProbeResult(False, travel, peak, limit, f0, error=str(e))
    return ProbeResult(blocked, travel, peak, limit, f0)
