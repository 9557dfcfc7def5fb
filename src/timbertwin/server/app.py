"""The FastAPI application of ``timbertwin serve``: errors, limits, token, page, stream.

:func:`create_app` builds the app for a :class:`~timbertwin.server.config.ServerConfig`;
the routes are in :mod:`.routes`. Every error a client can cause is a 4xx JSON answer
``{"detail": "..."}`` that says what was wrong; an unexpected error is a 500 with a
one-line message, never a traceback; the twin keeps running.
"""

from __future__ import annotations

import contextlib
import hmac
from collections.abc import AsyncIterator
from pathlib import Path

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, JSONResponse
from fastapi.staticfiles import StaticFiles
from starlette.datastructures import Headers
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from timbertwin import __version__
from timbertwin.errors import TimbertwinError
from timbertwin.server.config import ServerConfig
from timbertwin.server.state import ServerState
from timbertwin.server.stream import EventStreamResponse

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

    @app.get(
        "/api/stream",
        tags=["live"],
        responses={200: {"content": {"text/event-stream": {}}, "description": "the frames"}},
    )
    async def stream(hz: float | None = None) -> EventStreamResponse:
        """Server-sent events: the live snapshot at ``hz`` frames per second (latest wins).

        Each frame is encoded once and sent to every client of that rate; its ``frame``
        counts the broadcast's ticks: a gap means frames were dropped (a client, the
        network or the server too slow). See :mod:`timbertwin.server.stream`.
        """
        rate = min(max(hz or config.stream_hz, 1.0), 240.0)
        return state.stream.response(rate)

    app.add_middleware(Guard, config=config)
    return app


class Guard:
    """The token and body-size rules, and a one-line 500, as pure ASGI middleware.

    Pure ASGI (not ``@app.middleware("http")``, whose wrapper copies every response
    message through a stream of its own): what a long-lived stream sends passes through
    one function call here.
    """

    def __init__(self, app: ASGIApp, config: ServerConfig) -> None:
        self.app = app
        self.config = config

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        if scope["method"] not in SAFE_METHODS:
            refused = self._refusal(Headers(scope=scope))
            if refused is not None:
                await refused(scope, receive, send)
                return
        started = False

        async def sender(message: Message) -> None:
            nonlocal started
            started = started or message["type"] == "http.response.start"
            await send(message)

        try:
            await self.app(scope, receive, sender)
        except Exception as e:  # not a client error: one line, no traceback
            if started:
                raise
            await _error(500, f"internal error: {type(e).__name__}: {e}")(scope, receive, send)

    def _refusal(self, headers: Headers) -> JSONResponse | None:
        config = self.config
        if config.token is not None and not _token_ok(headers, config.token):
            return _error(
                401,
                "this request changes the twin's state and needs the server's token: "
                "send 'Authorization: Bearer <token>'",
            )
        length = headers.get("content-length")
        if length is not None and (not length.isdigit() or int(length) > config.max_body_bytes):
            return _error(413, f"request body larger than {config.max_body_bytes} bytes")
        if length is None and headers.get("transfer-encoding"):
            return _error(411, "send the body with a Content-Length")
        return None


def _token_ok(headers: Headers, token: str) -> bool:
    auth = headers.get("authorization", "")
    given = auth[7:] if auth.lower().startswith("bearer ") else ""
    return hmac.compare_digest(given.encode(), token.encode())
