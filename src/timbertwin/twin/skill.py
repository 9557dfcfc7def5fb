"""A learned insertion skill as the twin stores and ships it.

A :class:`Skill` is the Cartesian DMP learned from one demonstration (eqs. 3–8)
together with what it was taught on: the joint's parameters, the joint frame during
teaching (the skill's goal is the TCP pose at the joint's final configuration), and
the average wrench of the demonstration replay (eq. 2), from which the evaluation's
force threshold is derived (section 6.2).

File format (JSON, ``format = "timbertwin-skill"``, ``version = 1``)::

    {"format": "timbertwin-skill", "version": 1, "name": ..., "dmp": {...CartesianDMP.to_dict()},
     "joint": {...joint parameters}, "T_world_joint_taught": {"position", "quat_wxyz"},
     "replay_mean_force_n": float, "replay_mean_torque_nm": float, "metadata": {...}}
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from timbertwin.dmp import CartesianDMP
from timbertwin.errors import ConfigurationError, SkillError
from timbertwin.spatial import FloatArray, Pose

if TYPE_CHECKING:
    from timbertwin.design.joint import CrossLapJoint

SKILL_FORMAT = "timbertwin-skill"
SKILL_VERSION = 1

#: joint parameters that decide whether a skill fits a joint (geometry of the path);
#: clearance, friction and stud lengths may differ.
JOINT_GEOMETRY_KEYS = ("width_m", "height_m", "lock_angle_rad", "approach_angle_rad")


@dataclass(frozen=True, eq=False)
class Skill:
    """A learned insertion skill and the context it was taught in."""

    dmp: CartesianDMP
    joint: dict[str, Any]
    T_world_joint_taught: Pose
    replay_mean_force_n: float = float("nan")
    replay_mean_torque_nm: float = float("nan")
    name: str = "insertion"
    metadata: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {
            "format": SKILL_FORMAT,
            "version": SKILL_VERSION,
            "name": self.name,
            "dmp": self.dmp.to_dict(),
            "joint": dict(self.joint),
            "T_world_joint_taught": self.T_world_joint_taught.to_dict(),
            "replay_mean_force_n": _num(self.replay_mean_force_n),
            "replay_mean_torque_nm": _num(self.replay_mean_torque_nm),
            "metadata": dict(self.metadata),
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any], *, source: str = "skill") -> Skill:
        if not isinstance(d, dict) or d.get("format") != SKILL_FORMAT:
            raise SkillError(f"{source}: not a timbertwin skill (expected format {SKILL_FORMAT!r})")
        if d.get("version") != SKILL_VERSION:
            raise SkillError(
                f"{source}: skill file version {d.get('version')!r} is not supported "
                f"(this timbertwin reads version {SKILL_VERSION})"
            )
        try:
            return cls(
                dmp=CartesianDMP.from_dict(d["dmp"]),
                joint=dict(d["joint"]),
                T_world_joint_taught=Pose.from_dict(d["T_world_joint_taught"]),
                replay_mean_force_n=_unnum(d.get("replay_mean_force_n")),
                replay_mean_torque_nm=_unnum(d.get("replay_mean_torque_nm")),
                name=str(d.get("name", "insertion")),
                metadata=dict(d.get("metadata", {})),
            )
        except KeyError as e:
            raise SkillError(f"{source}: skill file lacks the key {e}") from None
        except ConfigurationError as e:
            raise SkillError(f"{source}: {e}") from e

    def fits(self, joint_params: dict[str, Any], *, rel_tol: float = 1e-6) -> tuple[bool, str]:
        """Whether this skill was taught on a joint of the same geometry as ``joint_params``."""
        for k in JOINT_GEOMETRY_KEYS:
            a, b = self.joint.get(k), joint_params.get(k)
            if a is None or b is None:
                continue
            if not math.isclose(float(a), float(b), rel_tol=rel_tol, abs_tol=1e-9):
                return False, f"{k}: the skill was taught with {a}, the joint has {b}"
        return True, ""


def _num(x: float) -> float | None:
    return None if not math.isfinite(x) else float(x)


def _unnum(x: Any) -> float:
    return float("nan") if x is None else float(x)


def save_skill(skill: Skill, path: str | os.PathLike[str]) -> Path:
    """Write ``skill`` as JSON atomically (a temp file in the same folder, then rename)."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps(skill.to_dict(), indent=1, allow_nan=False)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", dir=p.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, p)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return p


def load_skill(path: str | os.PathLike[str]) -> Skill:
    """Read a skill file; errors name the file and the problem."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SkillError(f"{p}: no such skill file (make one with `timbertwin learn`)") from None
    except OSError as e:
        raise SkillError(f"{p}: cannot read: {e.strerror}") from None
    try:
        d = json.loads(text)
    except json.JSONDecodeError as e:
        raise SkillError(
            f"{p}: not valid JSON (line {e.lineno}, column {e.colno}: {e.msg})"
        ) from None
    return Skill.from_dict(d, source=str(p))


def joint_params(joint: Any) -> dict[str, Any]:
    """The constructor parameters of a :class:`~timbertwin.design.joint.CrossLapJoint`."""
    import dataclasses

    return {f.name: getattr(joint, f.name) for f in dataclasses.fields(joint) if f.init}


def joint_of(skill: Skill) -> Any:
    """The :class:`~timbertwin.design.joint.CrossLapJoint` the skill was taught on."""
    from timbertwin.design.joint import CrossLapJoint

    try:
        return CrossLapJoint(**skill.joint)
    except TypeError as e:
        raise SkillError(f"the skill's joint parameters are not a CrossLapJoint's: {e}") from None


def tcp_path_for_joint(
    joint: CrossLapJoint, T_world_joint: Pose, n: int = 400
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The ideal TCP path of the joint: ``T_world_joint @ path(u) @ T_inserted_tcp``.

    Returns:
        ``(position (n, 3) [m], quat_wxyz (n, 4), phase (n,) ints of JointPhase)``,
        world frame.
    """
    path = joint.insertion_path(n)
    T_tcp = joint.T_inserted_tcp
    pos = np.empty((n, 3))
    quat = np.empty((n, 4))
    for i, T in enumerate(path.poses):
        P = T_world_joint @ T @ T_tcp
        pos[i], quat[i] = P.position, P.quat_wxyz
    return pos, quat, np.asarray(path.phase)


def tcp_goal_for_joint(joint: CrossLapJoint, T_world_joint: Pose) -> Pose:
    """``T_world_tcp`` at the final pose.

    ``T_world_joint @ T_joint_inserted_final @ T_inserted_tcp``.
    """
    return T_world_joint @ joint.T_joint_inserted_final @ joint.T_inserted_tcp


def tcp_start_for_joint(joint: CrossLapJoint, T_world_joint: Pose) -> Pose:
    """``T_world_tcp`` at the start of the insertion path (clear of the joint)."""
    return T_world_joint @ joint.insertion_path(8).poses[0] @ joint.T_inserted_tcp
