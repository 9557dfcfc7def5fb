"""The HTTP API of the twin (see docs/server.md for the table of endpoints)."""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Callable
from typing import Any, Literal

from fastapi import FastAPI, HTTPException, Request, Response
from pydantic import BaseModel, ConfigDict, Field
from starlette.concurrency import run_in_threadpool

from timbertwin import __version__
from timbertwin.errors import ConfigurationError, DesignError
from timbertwin.server.jsonio import to_jsonable
from timbertwin.server.runner import AssemblyRun
from timbertwin.server.service_api import ServiceSpec
from timbertwin.server.state import ServerState
from timbertwin.server.worker import AssemblyProcess

#: the largest plan (and skill) accepted in one body [bytes]; the body limit applies too
MAX_PLAN_BYTES = 4_000_000

#: how long ``GET /api/designs`` serves its encoded listing before reading the store
#: again [s]. A design posted to this server is listed at once (the post clears it); one
#: stored by another process (``timbertwin design --db``) at most this late. Chosen a
#: priori (a person would not notice a second), not tuned.
LISTING_MAX_AGE_S = 1.0


class ListingCache:
    """A store listing, read and encoded once, then served as bytes for ``max_age_s``.

    Under read load the listing was the server's dearest request (a SQLAlchemy session
    and query in a worker thread; BENCHMARKS.md, "Server under load"); served from here
    it costs the routing alone.
    """

    def __init__(self, read: Callable[[], Any], max_age_s: float = LISTING_MAX_AGE_S) -> None:
        self._read = read
        self.max_age_s = max_age_s
        self._body: bytes | None = None
        self._t = 0.0
        self._generation = 0  # counts clears: a read begun before one is not kept
        self.reads = 0  # times the store was read

    def clear(self) -> None:
        self._body = None
        self._generation += 1

    async def response(self) -> Response:
        body = self._body
        if body is None or time.monotonic() - self._t > self.max_age_s:
            t, generation = time.monotonic(), self._generation
            body = await run_in_threadpool(lambda: json.dumps(self._read()).encode())
            self.reads += 1
            if generation == self._generation:
                self._body, self._t = body, t
        return Response(body, media_type="application/json")


class AssemblyStart(BaseModel):
    """Start (or resume) an assembly of a stored design with a stored skill."""

    model_config = ConfigDict(extra="forbid")
    design_id: int = Field(ge=1)
    skill_id: int = Field(ge=1)
    name: str | None = Field(default=None, min_length=1, max_length=200)
    steps: int | None = Field(default=None, ge=1, description="run steps 1 to N")
    profile: Literal["paper", "stress", "none"] = "paper"
    seed: int = 0
    max_retries: int = Field(default=1, ge=0, le=10)
    collaboration: bool = True
    adaptation: bool = True
    stop_on_failure: bool = True
    place_physics: bool = Field(
        default=True,
        description="lay the place steps' studs in physics (as timbertwin assemble does); "
        "false: check them kinematically",
    )
    feed_pick: bool = Field(
        default=False,
        description="pick each interlocking step's stud from the stock feed in physics "
        "(experimental, as timbertwin assemble --feed-pick); false: hand it into the "
        "gripper at the skill's start",
    )
    operator: Literal["web", "simulated"] = Field(
        default="web",
        description="who answers collaboration mode: the page (web) or the simulated human",
    )


class CampaignStart(BaseModel):
    """Start (or resume) a campaign of a stored skill."""

    model_config = ConfigDict(extra="forbid")
    skill_id: int = Field(ge=1)
    name: str | None = Field(default=None, min_length=1, max_length=200)
    n: int = Field(default=10, ge=1, le=10_000)
    profile: Literal["paper", "stress", "none"] = "paper"
    seed: int = 0
    arms: list[Literal["adaptive", "position"]] = Field(
        default=["adaptive", "position"], min_length=1
    )
    workers: int = Field(default=1, ge=1, le=64)
    tilted_share: float = Field(default=0.1, ge=0.0, le=1.0)


class Answer(BaseModel):
    """The operator's answer in collaboration mode."""

    model_config = ConfigDict(extra="forbid")
    confirm: bool = Field(description="true: the stud is realigned, go on; false: fail the step")


def record_json(rec: Any, *, drop: tuple[str, ...] = ()) -> dict[str, Any]:
    """A store record as JSON (datetimes as ISO text)."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(rec):
        if f.name in drop:
            continue
        v = getattr(rec, f.name)
        out[f.name] = v.isoformat() if hasattr(v, "isoformat") else to_jsonable(v)
    return out


async def json_body(request: Request, what: str) -> Any:
    raw = await request.body()
    if len(raw) > MAX_PLAN_BYTES:
        raise HTTPException(413, f"{what} larger than {MAX_PLAN_BYTES} bytes")
    try:
        return json.loads(raw)
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise HTTPException(400, f"{what} is not valid JSON: {e}") from None


def validate_plan(data: Any) -> Any:
    """The plan from JSON data, or a 422 that says what is wrong with it."""
    from timbertwin.design.exchange import plan_from_dict

    if not isinstance(data, dict):
        raise HTTPException(422, f"a plan is a JSON object, got {type(data).__name__}")
    try:
        return plan_from_dict(data)
    except DesignError as e:
        raise HTTPException(422, f"not a valid plan: {e}") from None
    except (KeyError, TypeError, ValueError, AttributeError, IndexError) as e:
        raise HTTPException(422, f"not a timbertwin plan: {type(e).__name__}: {e}") from None


def add_routes(app: FastAPI, st: ServerState) -> None:
    """Register every route of the API on ``app``."""

    @app.get("/api/health", tags=["twin"])
    async def health() -> dict[str, Any]:
        """200 when the twin is ready: the store is open and the services registered."""
        return {
            "status": "ok",
            "version": __version__,
            "database": st.store.url,
            "services": len(st.specs),
            "allow_motion": st.config.allow_motion,
            "token_required": st.config.token is not None,
        }

    # --- services ---------------------------------------------------------------------
    @app.get("/api/services", tags=["services"])
    def services() -> list[dict[str, Any]]:
        """Every service of the registry, whether it moves a robot, and whether it is on."""
        return [
            {
                "name": s.name,
                "motion": s.motion,
                "enabled": st.config.allow_motion or not s.motion,
                "doc": s.doc.splitlines()[0],
                "path": f"/api/services/{s.name}",
            }
            for s in st.specs.values()
        ]

    for spec in st.specs.values():
        _add_service_route(app, st, spec)

    @app.post("/api/services/{name}", tags=["services"], include_in_schema=False)
    def unknown_service(name: str) -> None:
        raise HTTPException(
            404, f"no service named {name!r}; the twin's services: {', '.join(st.specs)}"
        )

    @app.post("/api/workbench/reset", tags=["services"])
    def reset_workbench() -> dict[str, str]:
        """Reopen the services' simulated workbench cell."""
        with st.workbench.lock:
            st.workbench.reset()
        return {"status": "reset"}

    # --- designs, skills, records -----------------------------------------------------
    design_listing = ListingCache(
        lambda: [record_json(d, drop=("plan",)) for d in st.store.designs(plans=False)]
    )
    app.state.design_listing = design_listing

    @app.post("/api/plans", tags=["store"], status_code=201)
    async def post_plan(request: Request, name: str = "posted-plan") -> dict[str, Any]:
        """Store a plan (schema ``timbertwin.assembly_plan``, see docs/design.md)."""
        body = await json_body(request, "the plan")

        def store() -> dict[str, Any]:  # off the event loop: the stream keeps its ticks
            plan = validate_plan(body)
            data = json.loads(plan.to_json())
            design_id = st.store.add_design(name, data, dict(plan.design))
            return {"design_id": design_id, "steps": len(plan.steps), "studs": len(plan.studs)}

        out = await run_in_threadpool(store)
        design_listing.clear()
        return out

    @app.get("/api/designs", tags=["store"], response_model=list[dict[str, Any]])
    async def designs() -> Response:
        """Stored designs without their plans (read one: ``/api/designs/{id}``).

        Served from a listing at most :data:`LISTING_MAX_AGE_S` old (a design posted
        here is listed at once).
        """
        return await design_listing.response()

    @app.get("/api/designs/{design_id}", tags=["store"])
    def design(design_id: int) -> dict[str, Any]:
        return record_json(st.store.get_design(design_id))

    @app.post("/api/skills", tags=["store"], status_code=201)
    async def post_skill(request: Request) -> dict[str, Any]:
        """Store a skill (the JSON of ``timbertwin learn --out skill.json``)."""
        from timbertwin.twin.skill import Skill

        data = await json_body(request, "the skill")

        def store() -> dict[str, Any]:  # off the event loop
            try:
                skill = Skill.from_dict(data, source="the posted skill")
            except (KeyError, TypeError, ValueError) as e:
                raise HTTPException(422, f"not a timbertwin skill: {e}") from None
            return {"skill_id": st.resolver.store_skill(skill), "name": skill.name}

        return await run_in_threadpool(store)

    @app.get("/api/skills/{skill_id}", tags=["store"])
    def skill(skill_id: int) -> dict[str, Any]:
        return record_json(st.store.get_skill(skill_id))

    @app.get("/api/demonstrations/{demonstration_id}", tags=["store"])
    def demonstration(demonstration_id: int) -> dict[str, Any]:
        rec = st.store.get_demonstration(demonstration_id)
        out = record_json(rec, drop=("timeseries",))
        out["timeseries"] = {k: to_jsonable(v) for k, v in dict(rec.timeseries).items()}
        return out

    @app.get("/api/campaigns", tags=["campaigns"])
    def campaigns() -> list[dict[str, Any]]:
        return [record_json(c) for c in st.store.campaigns()]

    @app.get("/api/campaigns/{campaign_id}", tags=["campaigns"])
    def campaign(campaign_id: int) -> dict[str, Any]:
        rec = st.store.get_campaign(campaign_id)
        out = record_json(rec)
        run = st.campaigns.get(rec.name)
        out["run"] = None if run is None else run.state()
        out["executions_stored"] = len(st.store.completed_executions(campaign_id))
        return out

    @app.get("/api/campaigns/{campaign_id}/executions", tags=["campaigns"])
    def executions(campaign_id: int) -> list[dict[str, Any]]:
        recs = st.store.executions(campaign_id, with_timeseries=False)
        return [
            record_json(e, drop=("timeseries_blob", "timeseries_loaded", "timeseries"))
            for e in recs
        ]

    @app.get("/api/executions/{execution_id}/timeseries", tags=["campaigns"])
    def execution_timeseries(execution_id: int) -> dict[str, Any]:
        ts = st.store.execution_timeseries(execution_id)
        if ts is None:
            raise HTTPException(404, f"execution {execution_id} has no time series")
        return {k: to_jsonable(v) for k, v in ts.items()}

    @app.post("/api/campaigns", tags=["campaigns"], status_code=202)
    def start_campaign(body: CampaignStart) -> dict[str, Any]:
        """Start (or resume) a campaign in the background; read its progress by name."""
        skill = st.resolver.skill(body.skill_id)
        name = body.name or f"{skill.name}-{body.profile}-n{body.n}-seed{body.seed}"
        if name in st.campaigns and st.campaigns[name].active:
            raise HTTPException(409, f"campaign {name} is already running")
        opts = body.model_dump(exclude={"skill_id"})
        opts.update(name=name, arms=tuple(body.arms))
        run = st.new_campaign(skill=skill, options=opts)
        st.campaigns[name] = run
        run.start()
        return run.state()

    @app.get("/api/campaign_runs/{name}", tags=["campaigns"])
    def campaign_run(name: str) -> dict[str, Any]:
        """Progress of a campaign started by this server (executions done of total)."""
        if name not in st.campaigns:
            raise HTTPException(404, f"no campaign {name!r} was started by this server")
        return st.campaigns[name].state()

    # --- assemblies -------------------------------------------------------------------
    @app.post("/api/assembly", tags=["assembly"], status_code=202)
    def start_assembly(body: AssemblyStart) -> dict[str, Any]:
        """Start (or resume, same name and options) an assembly in the simulated cell."""
        from timbertwin.design.exchange import plan_from_dict

        design_rec = st.store.get_design(body.design_id)
        plan = plan_from_dict(design_rec.plan)
        skill = st.resolver.skill(body.skill_id)
        if body.steps is not None and body.steps > len(plan.steps):
            raise HTTPException(
                422, f"steps {body.steps}: the plan has {len(plan.steps)} steps (give 1 to that)"
            )
        name = body.name or f"{design_rec.name}-{body.profile}-{body.seed}"
        options = body.model_dump(exclude={"design_id", "skill_id", "name", "operator"})
        run = st.new_assembly(
            plan=plan,
            plan_dict=design_rec.plan,
            skill=skill,
            name=name,
            plan_source=f"design {body.design_id}",
            skill_source=f"skill {body.skill_id}",
            options=options,
            web_human=body.operator == "web",
        )
        st.start_assembly(run)
        return run.state()

    def current() -> AssemblyRun | AssemblyProcess:
        if st.assembly is None:
            raise HTTPException(404, "no assembly was started on this server")
        return st.assembly

    @app.get("/api/assembly", tags=["assembly"])
    async def assembly_state() -> dict[str, Any]:
        """The current (or last) assembly: status, step, prompt, each step's verdict."""
        return current().state()

    @app.get("/api/assembly/scene", tags=["assembly"])
    def scene() -> dict[str, Any]:
        """What the 3D view draws that does not move: robots' bases, tables, studs as designed."""
        run = current()
        plan = run.plan
        return {
            "cell": {
                "robots": [
                    {"name": r.name, "T_world_base": to_jsonable(r.T_world_base)}
                    for r in plan.cell.robots
                ],
                "tables_m": [list(t) for t in plan.cell.tables_m],
                "table_height_m": plan.cell.table_height_m,
            },
            "studs": [
                {
                    "name": s.name,
                    "size_m": [s.length_m, s.width_m, s.height_m],
                    "T_world_stud": to_jsonable(s.T_world_stud),
                }
                for s in plan.studs
            ],
            "steps": [
                {"index": s.index, "stud": s.stud, "mode": s.mode, "robot": s.robot}
                for s in plan.steps
            ],
        }

    @app.post("/api/assembly/pause", tags=["assembly"])
    def pause() -> dict[str, Any]:
        """Pause before the next step."""
        current().pause()
        return current().state()

    @app.post("/api/assembly/resume", tags=["assembly"])
    def resume() -> dict[str, Any]:
        current().resume()
        return current().state()

    @app.post("/api/assembly/abort", tags=["assembly"])
    def abort() -> dict[str, Any]:
        """Abort: the running skill stops, the assembly is recorded as failed (aborted)."""
        current().abort()
        return current().state()

    @app.post("/api/assembly/answer", tags=["assembly"])
    def answer(body: Answer) -> dict[str, Any]:
        """Answer collaboration mode's prompt (confirm: the step is retried)."""
        try:
            current().answer(body.confirm)
        except ConfigurationError as e:
            raise HTTPException(409, str(e)) from None
        return current().state()

    @app.get("/api/assemblies/{assembly_id}", tags=["assembly"])
    def assembly_record(assembly_id: int) -> dict[str, Any]:
        """A stored assembly: its record, its steps, its events."""
        rec = st.store.get_assembly(assembly_id)
        return {
            **record_json(rec),
            "steps": [record_json(s) for s in st.store.steps(assembly_id)],
            "events": [record_json(e) for e in st.store.events(assembly_id=assembly_id)],
        }

    @app.get("/api/assemblies/{assembly_id}/as_built", tags=["assembly"])
    def as_built(assembly_id: int) -> dict[str, Any]:
        """The structure as built, in the plan's JSON schema (docs/server.md, "As built")."""
        from timbertwin.twin.as_built import as_built_plan

        rec = st.store.get_assembly(assembly_id)
        design_rec = st.store.get_design(rec.design_id)
        return as_built_plan(design_rec.plan, st.store.steps(assembly_id))


def _add_service_route(app: FastAPI, st: ServerState, spec: ServiceSpec) -> None:
    request_model = spec.request_model

    def call(body: Any) -> Any:
        if spec.motion and not st.config.allow_motion:
            raise HTTPException(
                403,
                f"service {spec.name} moves the robot: start the server with --allow-motion",
            )
        request = spec.request(body, st.resolver)
        response = st.call_service(spec.name, request)
        from timbertwin.server.service_api import response_json

        return response_json(response, st.resolver)

    call.__annotations__ = {"body": request_model, "return": spec.response_model}
    call.__name__ = f"service_{spec.name}"
    call.__doc__ = spec.doc
    app.post(
        f"/api/services/{spec.name}",
        tags=["services"],
        response_model=spec.response_model,
        summary=f"service {spec.name}",
    )(call)
