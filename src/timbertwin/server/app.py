"""The FastAPI application of ``timbertwin serve``: errors, limits, token, page, stream.

:func:`create_app` builds the app for a :class:`~timbertwin.server.config.ServerConfig`;
the routes are in :mod:`.routes`. Every error a client can cause is a 4xx JSON answer
``{"detail": "..."}`` that says what was wrong; an unexpected error is a 500 with a
one-line message, never a traceback; the twin keeps running.
"""

from __future__ import annotations

import asyncio
import contextlib
import hmac
import time
from collections.abc import AsyncIterator, Awaitable, Callable
from pathlib import Path

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, JSONResponse, Response, StreamingResponse
from fastapi.staticfiles import StaticFiles

from timbertwin import __version__
from timbertwin.errors import TimbertwinError
from timbertwin.server.config import ServerConfig
from timbertwin.server.state import ServerState

STATIC_DIR = Path(__file__).parent / "static"

#: methods that only read; every other request changes state and needs the token
SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})


def _error(status: int, detail: str) -> JSONResponse:
    return JSONResponse({"detail": detail}, status_code=status)


def status_for(e: TimbertwinError) -> int:
    """404 for a missing record, 409 for a conflict with a run, else 422."""
    from timbertwin.store import RecordNotFoundError
    from timbertwin.twin.resume import ResumeMismatchError

    if isinstance(e, RecordNotFoundError):
        return 404
    if isinstance(e, ResumeMismatchError):
        return 409
    return 422


def create_app(config: ServerConfig | None = None) -> FastAPI:
    """The app; its state (store, runs, live snapshot) is ``app.state.twin``."""
    from timbertwin.server.routes import add_routes

    config = config or ServerConfig()
    state = ServerState(config)

    @contextlib.asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        yield
        state.close()

    app = FastAPI(
        lifespan=lifespan,
        title="timbertwin",
        version=__version__,
        description=(
            "The digital twin of the timber assembly cell (Kramberger et al. 2022): its "
            "services, plans, assemblies, campaigns, the store, the live state."
        ),
    )
    app.state.twin = state

    @app.middleware("http")
    async def guard(
        request: Request, call_next: Callable[[Request], Awaitable[Response]]
    ) -> Response:
        if request.method not in SAFE_METHODS:
            if config.token is not None and not _token_ok(request, config.token):
                return _error(
                    401,
                    "this request changes the twin's state and needs the server's token: "
                    "send 'Authorization: Bearer <token>'",
                )
            length = request.headers.get("content-length")
            if length is not None and (not length.isdigit() or int(length) > config.max_body_bytes):
                return _error(413, f"request body larger than {config.max_body_bytes} bytes")
            if length is None and request.headers.get("transfer-encoding"):
                return _error(411, "send the body with a Content-Length")
        try:
            return await call_next(request)
        except Exception as e:  # not a client error: one line, no traceback
            return _error(500, f"internal error: {type(e).__name__}: {e}")

    @app.exception_handler(TimbertwinError)
    async def twin_error(request: Request, e: TimbertwinError) -> JSONResponse:
        return _error(status_for(e), str(e))

    @app.exception_handler(RequestValidationError)
    async def invalid(request: Request, e: RequestValidationError) -> JSONResponse:
        parts = []
        for err in e.errors():
            where = ".".join(str(x) for x in err.get("loc", ()) if x != "body")
            parts.append(f"{where or 'body'}: {err.get('msg', 'invalid')}")
        return _error(422, "invalid request: " + "; ".join(parts))

    add_routes(app, state)

    @app.get("/", include_in_schema=False)
    def index() -> FileResponse:
        return FileResponse(STATIC_DIR / "index.html")

    app.mount("/static", StaticFiles(directory=STATIC_DIR), name="static")

    @app.get("/api/stream", tags=["live"])
    async def stream(request: Request, hz: float | None = None) -> StreamingResponse:
        """Server-sent events: the live snapshot at ``hz`` frames per second (latest wins).

        Each event's ``frame`` counts the stream's ticks since the client connected: a
        gap means the client (or the network) was too slow and frames were dropped.
        """
        rate = min(max(hz or config.stream_hz, 1.0), 240.0)
        return StreamingResponse(
            _events(request, state, rate),
            media_type="text/event-stream",
            headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"},
        )

    return app


def _token_ok(request: Request, token: str) -> bool:
    auth = request.headers.get("authorization", "")
    given = auth[7:] if auth.lower().startswith("bearer ") else ""
    return hmac.compare_digest(given.encode(), token.encode())


async def _events(request: Request, state: ServerState, hz: float) -> AsyncIterator[bytes]:
    period = 1.0 / hz
    t0 = time.perf_counter()
    while not state.closing:
        now = time.perf_counter()
        frame = int((now - t0) / period)
        body = state.live.latest_json()  # serialised once per snapshot, shared
        yield f'data: {{"frame":{frame},"hz":{hz},{body[1:]}\n\n'.encode()
        if await request.is_disconnected():
            return
        await asyncio.sleep(max(0.0, t0 + (frame + 1) * period - time.perf_counter()))
