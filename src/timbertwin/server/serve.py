"""Run the app with uvicorn."""

from __future__ import annotations

from timbertwin.server.app import create_app
from timbertwin.server.config import ServerConfig
from timbertwin.server.priority import lower_server_priority


def serve(config: ServerConfig, *, log_level: str = "warning") -> None:
    """Serve until interrupted (Ctrl-C); running assemblies are aborted and recorded.

    The server lowers its own priority by ``config.nice`` first; its worker processes
    (the simulation's control loop) keep the priority it was started with.
    """
    import gc

    import uvicorn

    app = create_app(config)
    # the control loop first: this process's threads below its workers (priority.py)
    app.state.twin.launcher = lower_server_priority(config.nice)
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
