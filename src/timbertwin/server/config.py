"""What ``timbertwin serve`` is started with, and the rules it enforces at start.

Bound to a loopback address the server needs no token; bound to any other address it
refuses to start without one (:func:`check_bind`). When a token is set, every request
that changes state (``POST``) must carry it (``Authorization: Bearer <token>``).
Services that move a robot are refused unless ``allow_motion``.
"""

from __future__ import annotations

import ipaddress
import os
import secrets
from dataclasses import dataclass

from timbertwin.errors import ConfigurationError
from timbertwin.server.priority import DEFAULT_SERVER_NICE, resolve_worker_cpus

#: largest request body accepted [bytes] (a plan of a large truss is ~1 MB)
DEFAULT_MAX_BODY_BYTES = 4_000_000

#: where assemblies and campaigns run: a worker process each, or a thread of the server
WORKER_MODES = ("process", "thread")

#: the environment variable that chooses the worker mode when the config does not
WORKER_ENV = "TIMBERTWIN_SERVE_WORKER"


def is_loopback(host: str) -> bool:
    """True for ``localhost`` and the loopback addresses (127.0.0.0/8, ::1)."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def generate_token() -> str:
    """A fresh random token (URL-safe, 32 characters)."""
    return secrets.token_urlsafe(24)


@dataclass(frozen=True, kw_only=True)
class ServerConfig:
    """Settings of one server.

    Attributes:
        host, port: where to listen.
        db: the store's SQLAlchemy URL (None: ``$TIMBERTWIN_DB`` or ``sqlite:///timbertwin.db``).
        token: needed by every state-changing request (None: no token, loopback only).
        allow_motion: allow the services that move a robot.
        max_body_bytes: largest request body [bytes].
        stream_hz: frames per second of the live stream [Hz].
        nice: how much :func:`~timbertwin.server.serve` lowers the server's own
            priority (a nice increment, 0-19; 0: not at all); its worker processes keep
            the priority it was started with: the control loop first
            (:mod:`timbertwin.server.priority`).
        worker: where assemblies and campaigns run: ``"process"`` (a worker process
            each, so the simulation never holds the server's GIL; docs/server.md,
            "Under load") or ``"thread"`` (a thread of the server: for debugging, and
            for tests that replace a service in their own process). None:
            ``$TIMBERTWIN_SERVE_WORKER``, else ``"process"``.
        worker_cpus: the CPUs :func:`~timbertwin.server.serve` keeps an assembly's
            worker process on, the server's threads kept off them: ``"auto"`` (None
            means it too: the last CPU, on a machine with two or more), ``"none"``, or
            CPU numbers ``"1"``, ``"2,3"``
            (:func:`~timbertwin.server.priority.resolve_worker_cpus`).
    """

    host: str = "127.0.0.1"
    port: int = 8765
    db: str | None = None
    token: str | None = None
    allow_motion: bool = False
    max_body_bytes: int = DEFAULT_MAX_BODY_BYTES
    stream_hz: float = 30.0
    worker: str | None = None
    nice: int = DEFAULT_SERVER_NICE
    worker_cpus: str | None = None

    def __post_init__(self) -> None:
        if not 0 <= self.port <= 65535:
            raise ConfigurationError(f"--port must be 0-65535, got {self.port}")
        if self.token is not None and len(self.token) < 8:
            raise ConfigurationError("--token must have at least 8 characters")
        if self.max_body_bytes < 1024:
            raise ConfigurationError(f"max_body_bytes must be >= 1024, got {self.max_body_bytes}")
        if not 1.0 <= self.stream_hz <= 240.0:
            raise ConfigurationError(f"stream_hz must be 1-240 Hz, got {self.stream_hz}")
        if not 0 <= self.nice <= 19:
            raise ConfigurationError(f"--nice must be 0-19, got {self.nice}")
        if self.worker is not None and self.worker not in WORKER_MODES:
            raise ConfigurationError(f"--worker must be process or thread, got {self.worker!r}")
        resolve_worker_cpus(self.worker_cpus)
        check_bind(self.host, self.token)

    def worker_mode(self) -> str:
        """``worker``, else ``$TIMBERTWIN_SERVE_WORKER``, else ``"process"`` (read now)."""
        mode = self.worker or os.environ.get(WORKER_ENV) or "process"
        if mode not in WORKER_MODES:
            raise ConfigurationError(f"${WORKER_ENV} must be process or thread, got {mode!r}")
        return mode


def check_bind(host: str, token: str | None) -> None:
    """Refuse a non-loopback address without a token."""
    if token is None and not is_loopback(host):
        raise ConfigurationError(
            f"--host {host} is not a loopback address: the twin would be reachable from the "
            "network, so it needs a token (--token TOKEN, or --token generate to make one)"
        )
