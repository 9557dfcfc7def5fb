"""Run the app with uvicorn."""

from __future__ import annotations

from timbertwin.server.app import create_app
from timbertwin.server.config import ServerConfig
from timbertwin.server.priority import (
    available_cpus,
    lower_server_priority,
    pin_threads,
    resolve_worker_cpus,
)


def serve(config: ServerConfig, *, log_level: str = "warning") -> None:
    """Serve until interrupted (Ctrl-C); running assemblies are aborted and recorded.

    The server lowers its own priority by ``config.nice`` first; its worker processes
    (the simulation's control loop) keep the priority it was started with.
    """
    import gc

    import uvicorn

    app = create_app(config)
    # the control loop first: this process's threads below its workers (priority.py)
    twin = app.state.twin
    twin.launcher = lower_server_priority(config.nice)
    # and a CPU of its own, the server's threads (the launcher's too) off it
    cpus = resolve_worker_cpus(config.worker_cpus)
    if cpus is not None:
        everything = available_cpus()
        pin_threads(everything - cpus)
        twin.worker_cpus, twin.campaign_cpus = cpus, everything
    # what is loaded by now (the app, numpy, MuJoCo, SQLAlchemy) lives as long as the
    # server: out of the collector's sight, a full collection does not walk it and
    # does not hold up the stream's ticks
    gc.collect()
    gc.freeze()
    uvicorn.run(
        app,
        host=config.host,
        port=config.port,
        log_level=log_level,
        timeout_graceful_shutdown=5,
    )
