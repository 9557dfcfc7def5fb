"""The assembly plan as JSON: schema ``timbertwin.assembly_plan``, version 1.

Every pose is written as a frame ``{"origin", "x_axis", "y_axis", "quat_wxyz"}``:
origin, x and y axis are what COMPAS (``Frame(point, xaxis, yaxis)``) and Rhino
(``Plane(origin, xAxis, yAxis)``) take directly; ``quat_wxyz`` (Hamilton, scalar
first) is the same rotation, which the reader uses so that a plan reads back
exactly (Python's float repr is exact in JSON). A frame without ``quat_wxyz`` is
read from its axes (Gram-Schmidt, x kept). Units: metres, radians, newtons. The
schema is documented field by field in ``docs/design.md``.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

from timbertwin.design.cell import ExecutionCellSpec
from timbertwin.design.plan import AssemblyPlan, AssemblyStep, JointRecord, StudRecord
from timbertwin.errors import DesignError
from timbertwin.spatial import Pose

SCHEMA = "timbertwin.assembly_plan"
SCHEMA_VERSION = 1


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


def _stud(s: StudRecord) -> dict[str, Any]:
    return {
        "name": s.name,
        "family": s.family,
        "length_m": s.length_m,
        "width_m": s.width_m,
        "height_m": s.height_m,
        "T_world_stud": frame_dict(s.T_world_stud),
        "force_n": s.force_n,
        "stress_ratio": s.stress_ratio,
        "supports": list(s.supports),
    }


def _joint(j: JointRecord) -> dict[str, Any]:
    return {
        "name": j.name,
        "kind": j.kind,
        "receiving": j.receiving,
        "inserted": j.inserted,
        "T_world_joint": frame_dict(j.T_world_joint),
        "angle_rad": j.angle_rad,
    }


_STEP_POSES = (
    "T_world_stud_target",
    "T_stud_tcp",
    "T_world_tcp_target",
    "T_world_tcp_pick",
    "T_world_tcp_approach",
)


def _step(s: AssemblyStep) -> dict[str, Any]:
    d: dict[str, Any] = {
        "index": s.index,
        "stud": s.stud,
        "robot": s.robot,
        "mode": s.mode,
        "receiving": list(s.receiving),
        "joints": list(s.joints),
        "primary_joint": s.primary_joint,
        "screws": list(s.screws),
        "services": list(s.services),
        "unreachable": s.unreachable,
    }
    for k in _STEP_POSES:
        d[k] = frame_dict(getattr(s, k))
    d["T_world_tcp_path"] = [frame_dict(T) for T in s.T_world_tcp_path]
    d["T_world_joints"] = [frame_dict(T) for T in s.T_world_joints]
    return d


def plan_to_dict(plan: AssemblyPlan) -> dict[str, Any]:
    """The plan as plain JSON-able data."""
    return {
        "schema": SCHEMA,
        "version": SCHEMA_VERSION,
        "units": {"length": "m", "angle": "rad", "force": "N"},
        "T_world_truss": frame_dict(plan.T_world_truss),
        "design": plan.design,
        "cell": plan.cell.to_dict(),
        "studs": [_stud(s) for s in plan.studs],
        "joints": [_joint(j) for j in plan.joints],
        "precedence": [list(e) for e in plan.precedence],
        "order": list(plan.order),
        "steps": [_step(s) for s in plan.steps],
        "checks": plan.checks,
    }


def plan_to_json(plan: AssemblyPlan, *, indent: int | None = 1) -> str:
    """The plan as JSON text."""
    return json.dumps(plan_to_dict(plan), indent=indent)


def plan_from_dict(d: Mapping[str, Any]) -> AssemblyPlan:
    """Read plan data; refuses another schema or a newer version."""
    if d.get("schema") != SCHEMA:
        raise DesignError(f"not an assembly plan: schema {d.get('schema')!r}, expected {SCHEMA!r}")
    v = d.get("version")
    if not isinstance(v, int) or v < 1 or v > SCHEMA_VERSION:
        raise DesignError(f"assembly plan version {v!r} is not supported (1..{SCHEMA_VERSION})")
    try:
        studs = tuple(
            StudRecord(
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
            for s in d["studs"]
        )
        joints = tuple(
            JointRecord(
                name=j["name"],
                kind=j["kind"],
                receiving=j["receiving"],
                inserted=j["inserted"],
                T_world_joint=frame_from_dict(j["T_world_joint"]),
                angle_rad=float(j["angle_rad"]),
            )
            for j in d["joints"]
        )
        steps = tuple(
            AssemblyStep(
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
            for s in d["steps"]
        )
        return AssemblyPlan(
            studs=studs,
            joints=joints,
            steps=steps,
            precedence=tuple((str(a), str(b)) for a, b in d["precedence"]),
            order=tuple(d["order"]),
            cell=ExecutionCellSpec.from_dict(d["cell"]),
            T_world_truss=frame_from_dict(d["T_world_truss"]),
            design=dict(d.get("design", {})),
            checks={str(k): int(v) for k, v in d.get("checks", {}).items()},
        )
    except (KeyError, TypeError, ValueError) as e:
        raise DesignError(f"assembly plan is malformed: {type(e).__name__}: {e}") from e


def plan_from_json(text: str) -> AssemblyPlan:
    """Read a plan from JSON text."""
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        raise DesignError(f"assembly plan is not valid JSON: {e}") from e
    if not isinstance(data, dict):
        raise DesignError("assembly plan JSON must be an object")
    return plan_from_dict(data)
