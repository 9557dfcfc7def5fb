"""The twin's services over HTTP: JSON models generated from their request/response types.

Each service in the registry declares its request and response dataclasses in the
annotations of its ``__call__``; :func:`service_specs` reads them and builds a pydantic
model for each, field by field, so that the OpenAPI schema of ``POST
/api/services/{name}`` is the service's own type. At the boundary a :class:`Pose` is
``{"position", "quat_wxyz"}``, an array a list, a nested configuration dataclass an
object; values the twin keeps in the store go by id: a skill is ``skill_id``, a
demonstration ``demonstration_id`` (a ``learn`` response stores its skill and answers
with its id, a ``teach`` response its demonstration). ``back_out`` backs out the last
``insert_skill`` of the same workbench (its ``result`` is not sent over the wire).
"""

from __future__ import annotations

import dataclasses
import sys
import types
import typing
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, create_model

from timbertwin.errors import ConfigurationError
from timbertwin.server.jsonio import pose_from_json, to_jsonable
from timbertwin.spatial import Pose
from timbertwin.twin.services import ServiceRegistry, default_registry

#: services that move a robot: refused unless the server runs with ``--allow-motion``
MOTION_SERVICES = frozenset(
    {"move_ptp", "move_linear", "gripper", "screw", "insert_skill", "back_out", "regrasp", "teach"}
)


class PoseModel(BaseModel):
    """A pose: position [m] (3,), orientation as a unit quaternion, Hamilton, scalar first."""

    model_config = ConfigDict(extra="forbid")
    position: list[float] = Field(min_length=3, max_length=3)
    quat_wxyz: list[float] = Field(min_length=4, max_length=4)


class Resolver(typing.Protocol):
    """What a request needs from the store: the skill and demonstration behind an id."""

    def skill(self, skill_id: int) -> Any: ...

    def demonstration(self, demonstration_id: int) -> Any: ...

    def store_skill(self, skill: Any) -> int: ...

    def store_demonstration(self, demo: Any) -> int: ...


@dataclass(frozen=True)
class _Field:
    """One field at the boundary: its wire name, JSON type, and the conversion into the twin."""

    name: str  # the dataclass field
    wire: str  # the JSON key
    annotation: Any
    required: bool
    to_twin: Callable[[Any, Resolver], Any]


def _is_array(t: Any) -> bool:
    return t is np.ndarray or typing.get_origin(t) is np.ndarray


def _split_optional(t: Any) -> tuple[Any, bool]:
    if isinstance(t, types.UnionType) or typing.get_origin(t) is typing.Union:
        args = [a for a in typing.get_args(t) if a is not type(None)]
        if len(args) == 1 and len(typing.get_args(t)) == 2:
            return args[0], True
    return t, False


_MODELS: dict[type, type[BaseModel]] = {}


def _request_field(name: str, hint: Any, required: bool) -> _Field | None:
    """How one request field crosses the wire (None: it does not)."""
    from timbertwin.twin.execution import ExecutionResult
    from timbertwin.twin.skill import Skill

    t, optional = _split_optional(hint)

    def opt(a: Any) -> Any:
        return a | None if optional else a

    if t is ExecutionResult:
        return None
    if t is Skill:
        return _Field(name, "skill_id", opt(int), required, lambda v, r: r.skill(int(v)))
    if name == "demonstration":
        return _Field(name, "demonstration_id", int, required, lambda v, r: r.demonstration(int(v)))
    if t is Pose:
        return _Field(name, name, opt(PoseModel), required, lambda v, r: _maybe(pose_from_json, v))
    if _is_array(t):
        return _Field(
            name,
            name,
            opt(list[Any]),
            required,
            lambda v, r: None if v is None else np.asarray(v, dtype=np.float64),
        )
    if dataclasses.is_dataclass(t) and isinstance(t, type):
        model, convert = _dataclass_model(t)
        return _Field(name, name, opt(model), required, lambda v, r: _maybe(convert, v))
    origin = typing.get_origin(t)
    if origin in (dict, Mapping) or t in (dict, object):
        return _Field(name, name, opt(dict[str, Any]), required, lambda v, r: v)
    if t in (bool, int, float, str) or origin is typing.Literal:
        return _Field(name, name, opt(t), required, lambda v, r: v)
    if origin is tuple:
        return _Field(name, name, opt(t), required, lambda v, r: None if v is None else tuple(v))
    raise ConfigurationError(f"no JSON form for request field {name}: {hint!r}")


def _maybe(f: Callable[[Any], Any], v: Any) -> Any:
    return None if v is None else f(v)


def _dataclass_model(dc: type) -> tuple[type[BaseModel], Callable[[Mapping[str, Any]], Any]]:
    """A pydantic model of a configuration dataclass, and its conversion back."""
    hints = typing.get_type_hints(dc)
    fields: list[_Field] = []
    for f in dataclasses.fields(dc):
        if not f.init:
            continue
        required = f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
        spec = _request_field(f.name, hints[f.name], required)
        if spec is not None:
            fields.append(spec)
    model = _MODELS.get(dc)
    if model is None:
        model = _model(dc.__name__, dc.__doc__, fields)
        _MODELS[dc] = model

    def convert(data: Mapping[str, Any]) -> Any:
        return dc(**{f.name: f.to_twin(data[f.wire], _NO_STORE) for f in fields if f.wire in data})

    return model, convert


def _model(name: str, doc: str | None, fields: list[_Field]) -> type[BaseModel]:
    defs: dict[str, Any] = {
        f.wire: (f.annotation, ...) if f.required else (f.annotation | None, None) for f in fields
    }
    first_line = (doc or name).strip().splitlines()[0]
    return create_model(
        name,
        __config__=ConfigDict(extra="forbid"),
        __doc__=first_line,
        **defs,
    )


class _NoStore:
    def skill(self, skill_id: int) -> Any:
        raise ConfigurationError("a skill id is not accepted here")

    def demonstration(self, demonstration_id: int) -> Any:
        raise ConfigurationError("a demonstration id is not accepted here")

    def store_skill(self, skill: Any) -> int:
        raise ConfigurationError("nothing to store here")

    def store_demonstration(self, demo: Any) -> int:
        raise ConfigurationError("nothing to store here")


_NO_STORE = _NoStore()


@dataclass(frozen=True)
class ServiceSpec:
    """One service at the HTTP boundary."""

    name: str
    motion: bool
    request_type: type
    response_type: type
    request_model: type[BaseModel]
    response_model: type[BaseModel]
    fields: tuple[_Field, ...]
    doc: str

    def request(self, body: BaseModel, resolver: Resolver) -> Any:
        """The twin's request from the validated JSON body (unset fields keep defaults)."""
        data = body.model_dump(exclude_unset=True)
        kwargs = {f.name: f.to_twin(data[f.wire], resolver) for f in self.fields if f.wire in data}
        return self.request_type(**kwargs)


def response_json(response: Any, resolver: Resolver) -> dict[str, Any]:
    """A service's response as JSON: skills and demonstrations stored, answered by id."""
    from timbertwin.demo import Demonstration
    from timbertwin.twin.execution import ExecutionResult
    from timbertwin.twin.learning import LearnedSkill
    from timbertwin.twin.skill import Skill

    out: dict[str, Any] = {}
    for f in dataclasses.fields(response):
        v = getattr(response, f.name)
        if isinstance(v, Skill):
            out["skill_id"] = resolver.store_skill(v)
        elif isinstance(v, Demonstration):
            out["demonstration_id"] = resolver.store_demonstration(v)
        elif isinstance(v, ExecutionResult):
            out[f.name] = {
                "n_samples": v.n_samples,
                "duration_s": float(v.t[-1]) if v.n_samples else 0.0,
                "peak_force_n": v.peak_force_n,
                "final_pose": to_jsonable(v.final_pose),
                "stopped": v.stopped,
                "stop_reason": v.stop_reason,
            }
        elif isinstance(v, LearnedSkill):
            out[f.name] = {
                "reproduction": to_jsonable(v.reproduction),
                "goal_mismatch_mm": to_jsonable(v.goal_mismatch_mm),
                "goal_mismatch_deg": to_jsonable(v.goal_mismatch_deg),
                "problems": list(v.problems),
                "n_samples_fitted": v.n_samples_fitted,
            }
        else:
            out[f.name] = to_jsonable(v)
    return out


def server_registry() -> ServiceRegistry:
    """The twin's services outside an assembly: motion, tools, the skill, teach, learn.

    The step services of the assembly cell (``pick``, ``approach``, ``place``,
    ``release``, ``regrasp``) belong to a running assembly's sequencer and are not
    called alone.
    """
    from timbertwin.twin.sim.teach import TeachService
    from timbertwin.twin.skill_services import BackOutService, InsertSkillService, LearnService

    reg = default_registry()
    insert = InsertSkillService()
    reg.register(insert)
    reg.register(BackOutService(insert))
    reg.register(TeachService())
    reg.register(LearnService())
    return reg


def service_specs(registry: ServiceRegistry) -> dict[str, ServiceSpec]:
    """A :class:`ServiceSpec` for each service of ``registry``, from its annotations."""
    specs: dict[str, ServiceSpec] = {}
    for name in registry.names():
        service = registry.get(name)
        # resolved in the service's own module (a replaced __call__ keeps its types)
        module = sys.modules[type(service).__module__]
        hints = typing.get_type_hints(type(service).__call__, globalns=vars(module))
        req_t, resp_t = hints["request"], hints["return"]
        fields: list[_Field] = []
        for f in dataclasses.fields(req_t):
            required = f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
            spec = _request_field(f.name, hints_of(req_t)[f.name], required)
            if spec is not None:
                fields.append(spec)
        model = _model(f"{req_t.__name__}Body", req_t.__doc__, fields)
        doc = (type(service).__doc__ or req_t.__doc__ or name).strip()
        specs[name] = ServiceSpec(
            name,
            name in MOTION_SERVICES,
            req_t,
            resp_t,
            model,
            _response_model(resp_t),
            tuple(fields),
            doc,
        )
    return specs


def hints_of(t: type) -> dict[str, Any]:
    return typing.get_type_hints(t)


class ExecutionSummaryModel(BaseModel):
    """The executed signals of an ``insert_skill``, summarised (the series are in the store)."""

    n_samples: int
    duration_s: float
    peak_force_n: float
    final_pose: PoseModel
    stopped: bool
    stop_reason: str


def _response_model(resp_t: type) -> type[BaseModel]:
    """The JSON model of a response dataclass (what :func:`response_json` writes)."""
    from timbertwin.twin.execution import ExecutionResult
    from timbertwin.twin.skill import Skill

    defs: dict[str, Any] = {}
    for name, hint in hints_of(resp_t).items():
        t, _ = _split_optional(hint)
        if t is Skill:
            defs["skill_id"] = (int | None, None)
        elif name == "demonstration":
            defs["demonstration_id"] = (int | None, None)
        elif t is ExecutionResult:
            defs[name] = (ExecutionSummaryModel | None, None)
        elif t is Pose:
            defs[name] = (PoseModel | None, None)
        elif t in (bool, int, float, str):
            defs[name] = (t | None, None) if name not in ("ok",) else (t, ...)
        else:
            defs[name] = (dict[str, Any] | None, None)
    return create_model(f"{resp_t.__name__}Body", __doc__=_first_line(resp_t.__doc__), **defs)


def _first_line(doc: str | None) -> str:
    return (doc or "").strip().splitlines()[0] if doc and doc.strip() else ""
