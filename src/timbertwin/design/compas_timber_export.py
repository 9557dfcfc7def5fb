"""Export to ``compas_timber``: the plan as a ``TimberModel`` (an optional dependency).

Each stud is a ``Beam`` (its frame at the start of its centreline, x along it, width
along y, height along z, metres, as ``compas_timber`` defines it); each cross-lap is an
``XLapJoint`` between its two studs, the nearest ``compas_timber`` joint type to both
ours. What ``compas_timber`` has no field for is kept in attributes: per beam
``attributes["timbertwin"]`` (stud name, family, assembly step from 1, force, stress
ratio, supports, units) and its ``joints``: per joint its name, ``kind``
(interlocking/layered), the stud's ``role`` (receiving/inserted), the partner stud, the
joint frame as a COMPAS frame and the crossing angle (an interlocking joint is the
insert-and-turn cross-lap of ``docs/joint.md``, not a plain half-lap). ``plan.json`` stays the
reference format. Install with ``pip install 'timbertwin[compas]'``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from timbertwin.design.frames import frame_dict
from timbertwin.design.plan import AssemblyPlan
from timbertwin.design.records import step_number
from timbertwin.errors import DesignError


def _compas_timber() -> tuple[Any, Any, Any, Any]:
    try:
        import compas
        from compas.geometry import Frame
        from compas_timber.connections import XLapJoint
        from compas_timber.elements import Beam
        from compas_timber.model import TimberModel
    except ImportError as e:  # pragma: no cover - depends on the installation
        raise DesignError(
            "the compas_timber export needs compas_timber: pip install 'timbertwin[compas]'"
        ) from e
    return compas, Frame, (Beam, TimberModel), XLapJoint


def timber_model(plan: AssemblyPlan) -> Any:
    """The plan's studs and joints as a ``compas_timber.model.TimberModel`` (world frame, m)."""
    _, Frame, (Beam, TimberModel), XLapJoint = _compas_timber()
    model = TimberModel()
    beams = {}
    for s in plan.studs:
        o, x, y = s.T_world_stud.as_frame()
        start = o - 0.5 * s.length_m * x
        beam = Beam(
            Frame(start.tolist(), x.tolist(), y.tolist()), s.length_m, s.width_m, s.height_m
        )
        beam.name = s.name
        beam.attributes["timbertwin"] = {
            "stud": s.name,
            "family": s.family,
            "step": step_number(plan.step_of(s.name).index),
            "force_n": s.force_n,
            "stress_ratio": s.stress_ratio,
            "supports": list(s.supports),
            "units": {"length": "m", "angle": "rad", "force": "N"},
            "joints": [],
        }
        model.add_element(beam)
        beams[s.name] = beam
    for j in plan.joints:
        XLapJoint.create(model, beams[j.receiving], beams[j.inserted])
        for role, stud, partner in (
            ("receiving", j.receiving, j.inserted),
            ("inserted", j.inserted, j.receiving),
        ):
            beams[stud].attributes["timbertwin"]["joints"].append(
                {
                    "name": j.name,
                    "kind": j.kind,
                    "role": role,
                    "partner": partner,
                    "T_world_joint": frame_dict(j.T_world_joint),
                    "angle_rad": j.angle_rad,
                }
            )
    return model


def write_timber_model(path: str | Path, plan: AssemblyPlan) -> Path:
    """The ``TimberModel`` as COMPAS JSON (``compas.json_load`` reads it back)."""
    compas, *_ = _compas_timber()
    p = Path(path)
    compas.json_dump(timber_model(plan), str(p))
    return p
