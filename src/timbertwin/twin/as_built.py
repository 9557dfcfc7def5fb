"""The structure as built, written in the plan's own JSON schema.

The design's plan (schema ``timbertwin.assembly_plan``) comes back with, for each stud,
``as_built``: the step that placed it and its status (``pending``, ``done``,
``assisted``, ``failed``), and, once the stud is in the structure:

* ``T_world_stud``: where the cell's vision localization measured it (what the twin
  knows, and what the later steps were aimed at), with its deviation from the design
  frame (``deviation_mm``, ``deviation_deg``);
* ``T_world_stud_true``: where it really lies, the simulation's account (a real cell
  has no such number), with ``true_deviation_mm``, ``true_deviation_deg``;
* ``source``: ``physics`` (an interlocking step, the released stud at rest) or
  ``drawn`` (a place step, checked kinematically: the design pose with one draw of the
  profile's placement error);
* ``localization`` (the twin's check of a released stud) and ``truth`` (the physics'
  seated / locked / placed).

The plan's ``T_world_stud`` stays the design frame, so a design tool reads back what it
wrote, the as-built frames beside it. The records are those stored with each step
(``StepResult.record["as_built"]``, :class:`~timbertwin.twin.sim.assembly.BuiltStud`).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping, Sequence
from typing import Any

from timbertwin.design.frames import frame_dict, frame_from_dict

AS_BUILT_VERSION = 1


def _record(step_data: Mapping[str, Any]) -> dict[str, Any] | None:
    rec = step_data.get("record") if isinstance(step_data, Mapping) else None
    built = rec.get("as_built") if isinstance(rec, Mapping) else None
    return dict(built) if isinstance(built, Mapping) else None


def built_records(steps: Sequence[Any]) -> list[dict[str, Any]]:
    """The as-built records of stored step records (``data``), in step order."""
    out = []
    for r in sorted(steps, key=lambda r: int(r.step_index)):
        b = _record(r.data)
        if b is not None:
            out.append(b)
    return out


def as_built_plan(plan: Mapping[str, Any], steps: Sequence[Any]) -> dict[str, Any]:
    """The plan data with each stud's ``as_built`` (see the module docstring).

    Args:
        plan: the plan's JSON data (``plan.json``, or the stored design's plan).
        steps: the assembly's stored step records (``step_index``, ``status``, ``data``).
    """
    out = copy.deepcopy(dict(plan))
    step_of = {s["stud"]: s for s in out.get("steps", [])}
    done = {int(r.step_index): r for r in steps}
    built = {b["stud"]: b for b in built_records(steps)}
    n_built = 0
    for stud in out.get("studs", []):
        step = step_of.get(stud["name"])
        entry: dict[str, Any] = {"step": None, "status": "pending", "measured": False}
        if step is not None:
            i = int(step["index"])
            entry["step"] = i
            rec = done.get(i)
            if rec is not None:
                entry["status"] = rec.status
        b = built.get(stud["name"])
        if b is not None:
            n_built += 1
            design = frame_from_dict(stud["T_world_stud"])
            measured = frame_from_dict(b["T_world_stud_measured"])
            true = frame_from_dict(b["T_world_stud_true"])
            d_m, d_rad = measured.distance(design)
            t_m, t_rad = true.distance(design)
            entry.update(
                measured=True,
                source=b["source"],
                T_world_stud=frame_dict(measured),
                deviation_mm=float(d_m * 1e3),
                deviation_deg=math.degrees(float(d_rad)),
                T_world_stud_true=frame_dict(true),
                true_deviation_mm=float(t_m * 1e3),
                true_deviation_deg=math.degrees(float(t_rad)),
                localization=b.get("localization", {}),
                truth=b.get("truth", {}),
            )
        stud["as_built"] = entry
    out["as_built"] = {
        "version": AS_BUILT_VERSION,
        "steps_recorded": len(done),
        "studs_built": n_built,
    }
    return out


def deviations(as_built: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Per built stud in step order: step, stud, source, measured and true deviation."""
    rows = []
    for stud in as_built.get("studs", []):
        a = stud.get("as_built", {})
        if a.get("measured"):
            rows.append(
                {
                    "step": int(a["step"]),
                    "stud": stud["name"],
                    "source": a["source"],
                    "deviation_mm": a["deviation_mm"],
                    "deviation_deg": a["deviation_deg"],
                    "true_deviation_mm": a["true_deviation_mm"],
                    "true_deviation_deg": a["true_deviation_deg"],
                    "placed": a.get("truth", {}).get("placed"),
                }
            )
    return sorted(rows, key=lambda r: r["step"])
