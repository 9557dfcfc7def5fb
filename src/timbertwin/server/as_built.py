"""The structure as built, written in the plan's own JSON schema.

The design's plan (schema ``timbertwin.assembly_plan``) comes back with, for each stud,
``as_built``: the step that placed it and its status (``pending``, ``done``,
``assisted``, ``failed``), ``T_world_stud`` as the twin measured it at the release (the
measured TCP pose times the plan's nominal grasp ``T_stud_tcp``: what a real cell
knows), its deviation from the design frame (mm, degrees), and, separately, the
simulation's ground truth after the release (``ground_truth``: seated, locked, the
deviation from the design relative to the receiving stud). A step checked only
kinematically (``place``) reports ``measured: false`` and the design frame. The plan's
``T_world_stud`` stays the design frame, so a design tool reads back what it wrote.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping, Sequence
from typing import Any

from timbertwin.design.exchange import frame_dict, frame_from_dict


def as_built_plan(
    plan: Mapping[str, Any], steps: Sequence[Any], events: Sequence[Any]
) -> dict[str, Any]:
    """The plan data with each stud's ``as_built`` (see the module docstring).

    Args:
        plan: the stored plan's JSON data.
        steps: the assembly's stored step records (``step_index``, ``status``, ``data``).
        events: its ``as_built`` events (``data``: ``index``, ``T_world_stud_measured``,
            ``ground_truth``).
    """
    out = copy.deepcopy(dict(plan))
    step_of = {s["stud"]: s for s in out.get("steps", [])}
    done = {int(r.step_index): r for r in steps}
    built = {int(e.data["index"]): e.data for e in events if "index" in e.data}
    for stud in out.get("studs", []):
        step = step_of.get(stud["name"])
        entry: dict[str, Any] = {"step": None, "status": "pending"}
        if step is not None:
            i = int(step["index"])
            entry["step"] = i
            rec = done.get(i)
            if rec is not None:
                entry["status"] = rec.status
                ev = built.get(i)
                design = frame_from_dict(stud["T_world_stud"])
                if ev is not None and "T_world_stud_measured" in ev:
                    measured = frame_from_dict(ev["T_world_stud_measured"])
                    d_m, d_rad = measured.distance(design)
                    entry.update(
                        measured=True,
                        T_world_stud=frame_dict(measured),
                        deviation_mm=float(d_m * 1e3),
                        deviation_deg=math.degrees(float(d_rad)),
                    )
                elif rec.status != "failed":
                    entry.update(measured=False, T_world_stud=frame_dict(design))
                if ev is not None and "ground_truth" in ev:
                    entry["ground_truth"] = ev["ground_truth"]
        stud["as_built"] = entry
    out["as_built"] = {"steps_recorded": len(done)}
    return out
