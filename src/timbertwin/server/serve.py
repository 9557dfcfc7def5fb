"""Run the app with uvicorn."""

from __future__ import annotations

from timbertwin.server.app import create_app
from timbertwin.server.config import ServerConfig


def serve(config: ServerConfig, *, log_level: str = "warning") -> None:
    """Serve until interrupted (Ctrl-C); running assemblies are aborted and recorded."""
    import uvicorn

    uvicorn.run(
        create_app(config),
        host=config.host,
        port=config.port,
        log_level=log_level,
        timeout_graceful_shutdown=5,
    )
