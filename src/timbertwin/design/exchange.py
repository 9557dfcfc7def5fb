"""The assembly plan as JSON, as functions: schema ``timbertwin.assembly_plan``, version 1.

The schema lives with the values it writes (:class:`~timbertwin.design.plan.AssemblyPlan`
and its records, every pose a COMPAS / Rhino frame, :mod:`timbertwin.design.frames`);
these are the entry points for code that reads or writes plan files. Units: metres,
radians, newtons; documented field by field in ``docs/design.md``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from timbertwin.design.frames import frame_dict as frame_dict
from timbertwin.design.frames import frame_from_dict as frame_from_dict
from timbertwin.design.plan import SCHEMA as SCHEMA
from timbertwin.design.plan import SCHEMA_VERSION as SCHEMA_VERSION
from timbertwin.design.plan import AssemblyPlan


def plan_to_dict(plan: AssemblyPlan) -> dict[str, Any]:
    """The plan as plain JSON-able data."""
    return plan.to_dict()


def plan_to_json(plan: AssemblyPlan, *, indent: int | None = 1) -> str:
    """The plan as JSON text."""
    return plan.to_json(indent=indent)


def plan_from_dict(d: Mapping[str, Any]) -> AssemblyPlan:
    """Read plan data; refuses another schema or a newer version."""
    return AssemblyPlan.from_dict(d)


def plan_from_json(text: str) -> AssemblyPlan:
    """Read a plan from JSON text."""
    return AssemblyPlan.from_json(text)
