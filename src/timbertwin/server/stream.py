"""The live stream (server-sent events): each frame encoded once, sent to every client.

One :class:`StreamChannel` per requested rate broadcasts the twin's latest snapshot
(:class:`~timbertwin.server.live.LiveState`): a single task of the event loop ticks at
``hz``, encodes the frame once (``data: {"frame":N,"hz":HZ,...snapshot}``, the
snapshot serialised once per published version) and wakes the clients, each of which
writes those same bytes to its connection. A client that reads slowly blocks only its
own writer: it misses the ticks it was not ready for and then takes the latest frame,
so its ``frame`` counter jumps (a dropped frame). Nothing here waits for a client, and
the simulation (in its worker process, or its thread) only ever swaps a dictionary.

``frame`` counts the channel's ticks on the wall clock since it started (a channel
starts with its first client and stops with its last): a gap means frames were dropped,
by the client or by a server too busy to tick in time.
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from typing import Any

import anyio
from starlette.responses import Response
from starlette.types import Receive, Scope, Send

from timbertwin.server.live import LiveState

#: the response headers of the stream
STREAM_HEADERS = [
    (b"content-type", b"text/event-stream; charset=utf-8"),
    (b"cache-control", b"no-cache"),
    (b"x-accel-buffering", b"no"),
]


def encode_frame(frame: int, hz: float, snapshot_json: str) -> bytes:
    """One server-sent event: the snapshot's JSON object with ``frame`` and ``hz`` first."""
    return f'data: {{"frame":{frame},"hz":{hz},{snapshot_json[1:]}\n\n'.encode()


class StreamChannel:
    """The broadcast at one rate ``hz`` [Hz]: one ticking task, one encoding per tick."""

    def __init__(self, live: LiveState, hz: float, *, on_idle: Callable[[], object]) -> None:
        self.live = live
        self.hz = hz
        self.period_s = 1.0 / hz
        self.frame = -1  # the last tick's number (-1: none yet)
        self.data = b""  # the last tick's bytes, the same object for every client
        self.encodings = 0  # frames encoded (one per tick)
        self.clients = 0
        self._on_idle = on_idle
        self._tick = asyncio.Event()
        self._task: asyncio.Task[None] | None = None

    def join(self) -> None:
        """A client joins; the first starts the ticking task (in the running loop)."""
        self.clients += 1
        if self._task is None:
            self._emit(0)
            self._task = asyncio.get_running_loop().create_task(self._run())

    def leave(self) -> None:
        """A client leaves; with the last one the task stops."""
        self.clients -= 1
        if self.clients <= 0 and self._task is not None:
            self._task.cancel()
            self._task = None
            self._on_idle()

    async def next_frame(self, after: int) -> tuple[int, bytes]:
        """The latest frame once it is newer than ``after`` (-1: the current one)."""
        while self.frame <= after:
            await self._tick.wait()
        return self.frame, self.data

    def _emit(self, frame: int) -> None:
        self.frame = frame
        self.data = encode_frame(frame, self.hz, self.live.latest_json())
        self.encodings += 1
        tick, self._tick = self._tick, asyncio.Event()
        tick.set()  # wakes every client waiting for this tick

    async def _run(self) -> None:
        loop = asyncio.get_running_loop()
        t0 = loop.time()
        frame = 0
        while True:
            await asyncio.sleep(max(0.0, t0 + (frame + 1) * self.period_s - loop.time()))
            # late (the loop was busy): the ticks missed are dropped, the frame number says so
            frame = max(frame + 1, int((loop.time() - t0) / self.period_s))
            self._emit(frame)


class StreamHub:
    """The server's stream channels, one per rate in use."""

    def __init__(self, live: LiveState) -> None:
        self.live = live
        self.channels: dict[float, StreamChannel] = {}
        self.closing = False

    def channel(self, hz: float) -> StreamChannel:
        ch = self.channels.get(hz)
        if ch is None:
            ch = StreamChannel(self.live, hz, on_idle=lambda: self.channels.pop(hz, None))
            self.channels[hz] = ch
        return ch

    def response(self, hz: float) -> EventStreamResponse:
        """The response of ``GET /api/stream`` at ``hz``."""
        return EventStreamResponse(self, hz)


class EventStreamResponse(Response):
    """The stream's ASGI response: the channel's frames until the client disconnects."""

    media_type = "text/event-stream"

    def __init__(self, hub: StreamHub, hz: float) -> None:
        super().__init__(status_code=200)
        self.hub = hub
        self.hz = hz

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        await send({"type": "http.response.start", "status": 200, "headers": STREAM_HEADERS})
        channel = self.hub.channel(self.hz)
        channel.join()
        ended = False
        try:
            async with anyio.create_task_group() as tg:

                async def write() -> None:
                    nonlocal ended
                    await self._write(channel, send)
                    ended = True
                    tg.cancel_scope.cancel()

                tg.start_soon(write)
                await _until_disconnect(receive)
                tg.cancel_scope.cancel()
        finally:
            channel.leave()
        if ended:  # the server closes: end the response (a client gone needs nothing)
            await send({"type": "http.response.body", "body": b"", "more_body": False})

    async def _write(self, channel: StreamChannel, send: Send) -> None:
        frame = -1
        while not self.hub.closing:
            frame, data = await channel.next_frame(frame)
            await send({"type": "http.response.body", "body": data, "more_body": True})


async def _until_disconnect(receive: Receive) -> Any:
    while True:
        message = await receive()
        if message["type"] == "http.disconnect":
            return message
