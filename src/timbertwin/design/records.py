"""The plan's records: a stud, a placed joint and an assembly step, with their JSON.

Each record converts to and from its entry in ``plan.json`` (schema
``timbertwin.assembly_plan``, :mod:`timbertwin.design.plan`); poses are COMPAS / Rhino
frames (:mod:`timbertwin.design.frames`). Steps are numbered from 1 where a person
reads them (:func:`step_label`), 0-based in code and files.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

from timbertwin.design.frames import frame_dict, frame_from_dict
from timbertwin.errors import DesignError
from timbertwin.spatial import Pose

StepMode = Literal["insert_skill", "place"]

#: The operations a step may name, in execution order; the twin maps them onto its
#: services (pick/release: gripper; approach: move_ptp; insert_skill: the CDMP skill
#: re-posed to the joint frame; place: move_linear; screw: screwdriver).
OPERATIONS = ("pick", "approach", "insert_skill", "place", "release", "screw")

_STEP_POSES = (
    "T_world_stud_target",
    "T_stud_tcp",
    "T_world_tcp_target",
    "T_world_tcp_pick",
    "T_world_tcp_approach",
)


def step_number(index: int) -> int:
    """The number a person reads for the step at 0-based ``index``: steps count from 1.

    Code, ``plan.json`` and the store keep 0-based indices; every drawing, message,
    report and flag a person reads numbers steps from 1, converted here only.
    """
    return index + 1


def step_label(index: int, stud: str | None = None) -> str:
    """``"step 3 (stud S05)"``: the step at 0-based ``index`` as a person reads it."""
    return f"step {step_number(index)}" + (f" (stud {stud})" if stud else "")


@dataclass(frozen=True, eq=False)
class StudRecord:
    """A stud as the twin and the fabrication see it.

    Attributes:
        name: ``"S07"``.
        family: ``"alpha"`` or ``"beta"`` (net family).
        length_m, width_m, height_m: dimensions [m].
        T_world_stud: target pose of the stud frame (centre, x along, z up).
        force_n: axial force under the design load [N], tension positive.
        stress_ratio: utilisation under the design load.
        supports: names of the supports the stud is screwed to.
    """

    name: str
    family: str
    length_m: float
    width_m: float
    height_m: float
    T_world_stud: Pose
    force_n: float
    stress_ratio: float
    supports: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """The stud as ``plan.json``'s ``studs[]`` entry."""
        return {
            "name": self.name,
            "family": self.family,
            "length_m": self.length_m,
            "width_m": self.width_m,
            "height_m": self.height_m,
            "T_world_stud": frame_dict(self.T_world_stud),
            "force_n": self.force_n,
            "stress_ratio": self.stress_ratio,
            "supports": list(self.supports),
        }

    @classmethod
    def from_dict(cls, s: Mapping[str, Any]) -> StudRecord:
        """Inverse of :meth:`to_dict`."""
        return cls(
            name=s["name"],
            family=s["family"],
            length_m=float(s["length_m"]),
            width_m=float(s["width_m"]),
            height_m=float(s["height_m"]),
            T_world_stud=frame_from_dict(s["T_world_stud"]),
            force_n=float(s["force_n"]),
            stress_ratio=float(s["stress_ratio"]),
            supports=tuple(s.get("supports", ())),
        )


@dataclass(frozen=True, eq=False)
class JointRecord:
    """A placed cross-lap joint: ``kind`` interlocking or layered, R and I by name."""

    name: str
    kind: str
    receiving: str
    inserted: str
    T_world_joint: Pose
    angle_rad: float

    def to_dict(self) -> dict[str, Any]:
        """The joint as ``plan.json``'s ``joints[]`` entry."""
        return {
            "name": self.name,
            "kind": self.kind,
            "receiving": self.receiving,
            "inserted": self.inserted,
            "T_world_joint": frame_dict(self.T_world_joint),
            "angle_rad": self.angle_rad,
        }

    @classmethod
    def from_dict(cls, j: Mapping[str, Any]) -> JointRecord:
        """Inverse of :meth:`to_dict`."""
        return cls(
            name=j["name"],
            kind=j["kind"],
            receiving=j["receiving"],
            inserted=j["inserted"],
            T_world_joint=frame_from_dict(j["T_world_joint"]),
            angle_rad=float(j["angle_rad"]),
        )


@dataclass(frozen=True, eq=False)
class AssemblyStep:
    """One stud put in place.

    Attributes:
        index: position in the execution order (0-based; people read
            :attr:`label`, numbered from 1).
        stud: stud name.
        robot: the robot that reaches every pose of the step, or None (unreachable).
        mode: ``"insert_skill"`` (interlocks at ``primary_joint``) or ``"place"``
            (straight down into layered joints, onto the table or a support).
        receiving: names of the studs it is inserted into (all already in place).
        joints: the joints it closes (names); ``primary_joint`` among them or None.
        T_world_stud_target: the stud's target pose.
        T_stud_tcp: the grasp: TCP in the stud frame (tool z into the top face).
        T_world_tcp_target: TCP at the target.
        T_world_tcp_pick: TCP at the stock feed.
        T_world_tcp_approach: TCP at the start of the insertion path.
        T_world_tcp_path: TCP along the insertion path (approach ... target).
        T_world_joints: frames of the joints it closes, same order as ``joints``.
        screws: what is screwed after insertion (layered joints, support hubs).
        services: the operations, in order (see :data:`OPERATIONS`).
        unreachable: why no robot could do the step ("" if one could).
    """

    index: int
    stud: str
    robot: str | None
    mode: StepMode
    receiving: tuple[str, ...]
    joints: tuple[str, ...]
    primary_joint: str | None
    T_world_stud_target: Pose
    T_stud_tcp: Pose
    T_world_tcp_target: Pose
    T_world_tcp_pick: Pose
    T_world_tcp_approach: Pose
    T_world_tcp_path: tuple[Pose, ...]
    T_world_joints: tuple[Pose, ...]
    screws: tuple[str, ...]
    services: tuple[str, ...]
    unreachable: str = ""

    def __post_init__(self) -> None:
        bad = [s for s in self.services if s not in OPERATIONS]
        if bad:
            raise DesignError(f"{self.label}: unknown operations {bad}; known: {OPERATIONS}")
        if self.primary_joint is not None and self.primary_joint not in self.joints:
            raise DesignError(f"{self.label}: primary joint must be one of its joints")

    @property
    def label(self) -> str:
        """``"step 3 (stud S05)"``: numbered from 1, with the stud (:func:`step_label`)."""
        return step_label(self.index, self.stud)

    def to_dict(self) -> dict[str, Any]:
        """The step as ``plan.json``'s ``steps[]`` entry."""
        d: dict[str, Any] = {
            "index": self.index,
            "stud": self.stud,
            "robot": self.robot,
            "mode": self.mode,
            "receiving": list(self.receiving),
            "joints": list(self.joints),
            "primary_joint": self.primary_joint,
            "screws": list(self.screws),
            "services": list(self.services),
            "unreachable": self.unreachable,
        }
        for k in _STEP_POSES:
            d[k] = frame_dict(getattr(self, k))
        d["T_world_tcp_path"] = [frame_dict(T) for T in self.T_world_tcp_path]
        d["T_world_joints"] = [frame_dict(T) for T in self.T_world_joints]
        return d

    @classmethod
    def from_dict(cls, s: Mapping[str, Any]) -> AssemblyStep:
        """Inverse of :meth:`to_dict`."""
        return cls(
            index=int(s["index"]),
            stud=s["stud"],
            robot=s["robot"],
            mode=s["mode"],
            receiving=tuple(s["receiving"]),
            joints=tuple(s["joints"]),
            primary_joint=s["primary_joint"],
            screws=tuple(s["screws"]),
            services=tuple(s["services"]),
            unreachable=s.get("unreachable", ""),
            T_world_tcp_path=tuple(frame_from_dict(f) for f in s["T_world_tcp_path"]),
            T_world_joints=tuple(frame_from_dict(f) for f in s["T_world_joints"]),
            **{k: frame_from_dict(s[k]) for k in _STEP_POSES},
        )
