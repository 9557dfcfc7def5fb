"""What one server holds: the store, the live snapshot, the runs, the services' workbench.

The **workbench** is the simulated cell that direct service calls act on (``POST
/api/services/{name}``): one cross-lap joint cell (:func:`~timbertwin.twin.sim.joint_cell.
open_joint_cell`) with the receiving stud at :data:`WORKBENCH_T_WORLD_JOINT` and the
stud to insert in the gripper, opened on the first motion call, kept between calls (so
``back_out`` backs out the last ``insert_skill``), reopened by ``POST
/api/workbench/reset``. Calls are serialised by a lock. Assemblies run in their own
cells, in a worker process each (:mod:`.worker`) unless the config says ``thread``.
"""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Callable
from typing import Any

import numpy as np

from timbertwin.errors import ConfigurationError
from timbertwin.server.config import ServerConfig
from timbertwin.server.live import LiveState
from timbertwin.server.priority import Launcher
from timbertwin.server.runner import AssemblyRun, CampaignRun
from timbertwin.server.service_api import ServiceSpec, server_registry, service_specs
from timbertwin.server.stream import StreamHub
from timbertwin.server.worker import AssemblyProcess, CampaignProcess
from timbertwin.spatial import Pose, quat_wxyz_from_axis_angle
from timbertwin.twin.services import ServiceContext

#: the workbench joint's pose in its cell (the default of ``timbertwin teach``)
WORKBENCH_T_WORLD_JOINT = Pose(
    [-0.75, 0.2, 0.15], quat_wxyz_from_axis_angle([0.0, 0.0, 1.0], np.deg2rad(17.0))
)


class StoreResolver:
    """Skills and demonstrations by store id, for the services' JSON boundary."""

    def __init__(self, store: Any) -> None:
        self.store = store

    def skill(self, skill_id: int) -> Any:
        from timbertwin.twin.skill import Skill

        rec = self.store.get_skill(skill_id)
        return Skill.from_dict(rec.skill, source=f"skill {skill_id} of the store")

    def demonstration(self, demonstration_id: int) -> Any:
        from timbertwin.demo import DemoMetadata, Demonstration

        rec = self.store.get_demonstration(demonstration_id)
        ts = rec.timeseries
        return Demonstration(
            t=np.asarray(ts["t"]),
            position=np.asarray(ts["position"]),
            quat_wxyz=np.asarray(ts["quat_wxyz"]),
            joints=None if "joints" not in ts else np.asarray(ts["joints"]),
            wrench=None if "wrench" not in ts else np.asarray(ts["wrench"]),
            metadata=DemoMetadata.from_dict(rec.metadata),
        )

    def store_skill(self, skill: Any) -> int:
        return int(self.store.add_skill(skill.name, skill.to_dict()))

    def store_demonstration(self, demo: Any) -> int:
        from timbertwin.experiments.campaign_run import store_demonstration

        return store_demonstration(self.store, "served", demo)


class Workbench:
    """The simulated joint cell that direct service calls move (see the module docstring)."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self._robot: Any = None

    def context(self) -> ServiceContext:
        if self._robot is None:
            from timbertwin.design.joint import CrossLapJoint
            from timbertwin.twin.sim.joint_cell import joint_cell_spec, open_joint_cell

            spec = joint_cell_spec(CrossLapJoint(), WORKBENCH_T_WORLD_JOINT)
            self._robot = open_joint_cell(spec, rng=np.random.default_rng(0))
        return ServiceContext(robot=self._robot)

    def reset(self) -> None:
        if self._robot is not None:
            self._robot.disconnect()
        self._robot = None


class ServerState:
    """The state of one server (``app.state.twin``)."""

    def __init__(self, config: ServerConfig) -> None:
        from timbertwin.store import open_store

        self.config = config
        self.store = open_store(config.db)
        self.db = self.store.url if config.db is None else config.db
        self.resolver = StoreResolver(self.store)
        self.live = LiveState()
        self.stream = StreamHub(self.live)
        self.registry = server_registry()
        self.specs: dict[str, ServiceSpec] = service_specs(self.registry)
        self.workbench = Workbench()
        self.assembly: AssemblyRun | AssemblyProcess | None = None
        self.campaigns: dict[str, CampaignRun | CampaignProcess] = {}
        self.closing = False
        #: starts worker processes at the server's starting priority (set by ``serve``)
        self.launcher: Launcher | None = None
        #: the CPUs of an assembly's worker, and of a campaign's (set by ``serve``;
        #: None: not pinned)
        self.worker_cpus: frozenset[int] | None = None
        self.campaign_cpus: frozenset[int] | None = None
        self.live.publish(assembly=None, robots={}, moving=None, wrench_ext=None)

    def call_service(self, name: str, request: Any) -> Any:
        """Call a service on the workbench (motion services) or with no robot."""
        spec = self.specs[name]
        with self.workbench.lock:
            ctx = self.workbench.context() if spec.motion else ServiceContext(robot=None)
            ctx.emit = self._record_event
            return self.registry.call(name, ctx, request)

    def _record_event(self, kind: str, message: str, data: dict[str, Any]) -> None:
        self.store.add_event(kind, message, data)

    def new_assembly(
        self, *, plan: Any, plan_dict: dict[str, Any], **kwargs: Any
    ) -> AssemblyRun | AssemblyProcess:
        """An assembly run, in a worker process or a thread (``config.worker_mode()``)."""
        if self.config.worker_mode() == "thread":
            return AssemblyRun(plan=plan, live=self.live, db=self.db, **kwargs)
        return AssemblyProcess(
            plan=plan,
            plan_dict=plan_dict,
            live=self.live,
            db=self.db,
            launch=self.launch,
            cpus=self.worker_cpus,
            **kwargs,
        )

    def new_campaign(self, *, skill: Any, options: dict[str, Any]) -> CampaignRun | CampaignProcess:
        """A campaign run, in a worker process or a thread (``config.worker_mode()``)."""
        if self.config.worker_mode() == "thread":
            return CampaignRun(skill=skill, db=self.db, options=options)
        return CampaignProcess(
            skill=skill, db=self.db, options=options, launch=self.launch, cpus=self.campaign_cpus
        )

    def launch(self, start: Callable[[], None]) -> None:
        """Start a worker process: from the launcher if there is one (its priority)."""
        if self.launcher is None:
            start()
        else:
            self.launcher.launch(start)

    def start_assembly(self, run: AssemblyRun | AssemblyProcess) -> None:
        if self.assembly is not None and self.assembly.active:
            raise ConfigurationError(
                f"assembly {self.assembly.name} is {self.assembly.status}: abort it or wait "
                "until it ends (one assembly at a time)"
            )
        if isinstance(self.assembly, AssemblyProcess):
            self.assembly.superseded = True
        self.assembly = run
        run.start()

    def close(self) -> None:
        self.closing = True
        self.stream.closing = True
        run = self.assembly
        if run is not None and run.active:
            with contextlib.suppress(ConfigurationError):
                run.abort()
            run.join(10.0)
        if isinstance(run, AssemblyProcess):
            run.terminate()
        for campaign in self.campaigns.values():
            if isinstance(campaign, CampaignProcess) and campaign.active:
                campaign.terminate()
        self.workbench.reset()
        self.store.close()
        if self.launcher is not None:
            self.launcher.close()
