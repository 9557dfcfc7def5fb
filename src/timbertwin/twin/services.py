"""Services of the digital twin: typed requests and responses, and a registry.

Every robot action of the paper's service-oriented twin (section 4.1, phases 3–4) is a
:class:`Service`: a name, a request type, a response type and a call. The sequencer
only ever calls ``registry.call(name, request)``, so a new service (a vision
localisation, a second tool) plugs in by registering it, without touching the
sequencer.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Generic, Protocol, TypeVar

import numpy as np

from timbertwin.errors import (
    ConfigurationError,
    NotSupportedError,
    ProtectiveStopError,
    RobotError,
    UnreachableError,
)
from timbertwin.robot.base import Robot
from timbertwin.spatial import FloatArray, Pose

Req = TypeVar("Req", contravariant=True)
Resp = TypeVar("Resp", covariant=True)


@dataclass
class ServiceContext:
    """What a service may use: the robot and an event sink (the store, a log).

    ``robot`` is None for a step that the cell checks only kinematically; services that
    move take it with :meth:`require_robot`.
    """

    robot: Robot | None
    emit: Callable[[str, str, dict[str, Any]], None] = field(
        default=lambda kind, message, data: None
    )

    def require_robot(self) -> Robot:
        if self.robot is None:
            raise RobotError("this service needs a robot, and the step has none")
        return self.robot


class Service(Protocol, Generic[Req, Resp]):
    """A twin service: ``name`` and ``__call__(ctx, request) -> response``."""

    name: str

    def __call__(self, ctx: ServiceContext, request: Req) -> Resp: ...


@dataclass(frozen=True)
class ServiceResponse:
    """Common part of every response: did the action complete, and why not."""

    ok: bool
    message: str = ""
    duration_s: float = 0.0


# --- motion ------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class MovePTPRequest:
    """Joint-space point-to-point move to ``joints`` [rad] (6,) or to ``T_world_tcp``."""

    joints: FloatArray | None = None
    T_world_tcp: Pose | None = None
    speed_rad_s: float = 1.0

    def __post_init__(self) -> None:
        if (self.joints is None) == (self.T_world_tcp is None):
            raise ConfigurationError("MovePTPRequest needs exactly one of joints or T_world_tcp")


@dataclass(frozen=True, kw_only=True)
class MoveLinearRequest:
    """Straight-line TCP move to ``T_world_tcp`` at ``speed_m_s``."""

    T_world_tcp: Pose
    speed_m_s: float = 0.1


@dataclass(frozen=True, kw_only=True)
class MoveResponse(ServiceResponse):
    final_tcp: Pose | None = None


class MovePTPService:
    name = "move_ptp"

    def __call__(self, ctx: ServiceContext, request: MovePTPRequest) -> MoveResponse:
        robot = ctx.require_robot()
        t0 = robot.get_time()
        try:
            if request.joints is not None:
                q = np.asarray(request.joints, dtype=np.float64)
            else:
                assert request.T_world_tcp is not None
                q = _ik_for(robot, request.T_world_tcp)
            robot.move_joints(q, speed_rad_s=request.speed_rad_s)
        except (RobotError, UnreachableError) as e:
            return MoveResponse(ok=False, message=str(e), duration_s=robot.get_time() - t0)
        return MoveResponse(
            ok=True, duration_s=robot.get_time() - t0, final_tcp=robot.get_tcp_pose()
        )


class MoveLinearService:
    name = "move_linear"

    def __call__(self, ctx: ServiceContext, request: MoveLinearRequest) -> MoveResponse:
        robot = ctx.require_robot()
        t0 = robot.get_time()
        try:
            robot.move_linear(request.T_world_tcp, speed_m_s=request.speed_m_s)
        except (RobotError, ProtectiveStopError) as e:
            return MoveResponse(ok=False, message=str(e), duration_s=robot.get_time() - t0)
        return MoveResponse(
            ok=True, duration_s=robot.get_time() - t0, final_tcp=robot.get_tcp_pose()
        )


def _ik_for(robot: Robot, T_world_tcp: Pose) -> FloatArray:
    return np.asarray(robot.inverse_kinematics(T_world_tcp), dtype=np.float64)


# --- tools -------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class GripperRequest:
    closed: bool


@dataclass(frozen=True, kw_only=True)
class GripperResponse(ServiceResponse):
    grasped: str | None = None


class GripperService:
    name = "gripper"

    def __call__(self, ctx: ServiceContext, request: GripperRequest) -> GripperResponse:
        robot = ctx.require_robot()
        t0 = robot.get_time()
        try:
            robot.set_gripper(request.closed)
        except (RobotError, ProtectiveStopError) as e:
            return GripperResponse(ok=False, message=str(e), duration_s=robot.get_time() - t0)
        try:
            grasped = robot.grasped_stud()
            can_tell = True
        except NotSupportedError:  # no grip sensor: trust the command
            grasped, can_tell = None, False
        ok = (grasped is not None) if (request.closed and can_tell) else True
        msg = "" if ok else "gripper closed on nothing"
        return GripperResponse(
            ok=ok, message=msg, duration_s=robot.get_time() - t0, grasped=grasped
        )


@dataclass(frozen=True, kw_only=True)
class ScrewRequest:
    """Drive a screw at ``T_world_screw`` (screw axis = its z) to ``torque_nm``."""

    T_world_screw: Pose
    torque_nm: float = 4.0


@dataclass(frozen=True, kw_only=True)
class ScrewResponse(ServiceResponse):
    torque_nm: float = 0.0


class SimulatedScrewdriverService:
    """The screwdriver at 90° to the gripper (paper section 4.2), simulated as an action.

    The simulated cell has no screw physics: the service records the request, waits
    the screwing time on the robot's clock and reports the nominal torque. It is
    honest about that in its message.
    """

    name = "screw"

    def __init__(self, screw_time_s: float = 2.0) -> None:
        self.screw_time_s = screw_time_s

    def __call__(self, ctx: ServiceContext, request: ScrewRequest) -> ScrewResponse:
        robot = ctx.robot
        if robot is None:  # a step the cell checks only kinematically
            ctx.emit("screw", "screw (kinematic step, no robot)", request.T_world_screw.to_dict())
            return ScrewResponse(ok=True, message="simulated screwdriver: kinematic step")
        t0 = robot.get_time()
        with contextlib.suppress(NotSupportedError):
            robot.step_idle(self.screw_time_s)
        ctx.emit(
            "screw", "screw driven (simulated, no screw physics)", request.T_world_screw.to_dict()
        )
        return ScrewResponse(
            ok=True,
            message="simulated screwdriver: no screw physics",
            duration_s=robot.get_time() - t0,
            torque_nm=request.torque_nm,
        )


# --- registry ----------------------------------------------------------------------


class ServiceRegistry:
    """Name -> service. The sequencer calls services only through this."""

    def __init__(self) -> None:
        self._services: dict[str, Any] = {}

    def register(self, service: Any, name: str | None = None, *, replace: bool = False) -> None:
        key = name or getattr(service, "name", None)
        if not key or not callable(service):
            raise ConfigurationError("a service must be callable and have a name")
        if key in self._services and not replace:
            raise ConfigurationError(
                f"service {key!r} is already registered (replace=True to swap)"
            )
        self._services[key] = service

    def names(self) -> list[str]:
        return sorted(self._services)

    def get(self, name: str) -> Any:
        """The service registered as ``name`` (:class:`ConfigurationError` if none)."""
        if name not in self._services:
            raise ConfigurationError(
                f"no service named {name!r}; registered: {', '.join(self.names()) or 'none'}"
            )
        return self._services[name]

    def __contains__(self, name: object) -> bool:
        return name in self._services

    def call(self, name: str, ctx: ServiceContext, request: Any) -> Any:
        try:
            service = self._services[name]
        except KeyError:
            raise ConfigurationError(
                f"no service named {name!r}; registered: {', '.join(self.names()) or 'none'}"
            ) from None
        ctx.emit("service", f"call {name}", {"request": type(request).__name__})
        return service(ctx, request)


def default_registry() -> ServiceRegistry:
    """The motion and tool services every cell has (the skill service is added by the twin)."""
    reg = ServiceRegistry()
    for s in (
        MovePTPService(),
        MoveLinearService(),
        GripperService(),
        SimulatedScrewdriverService(),
    ):
        reg.register(s)
    return reg
