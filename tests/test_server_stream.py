"""The live stream's broadcast: each frame encoded once, slow or gone viewers never hold
anything, and the server's priority below its workers' (the control loop first)."""

from __future__ import annotations

import asyncio
import itertools
import json
import os
import socket
import subprocess
import sys
import threading
import time

import pytest

pytest.importorskip("fastapi", reason="needs the server extra: pip install -e '.[server]'")

from timbertwin.server.live import LiveState
from timbertwin.server.stream import StreamHub, encode_frame


def _request_scope() -> dict:
    return {"type": "http", "method": "GET", "path": "/api/stream", "headers": []}


class _Viewer:
    """One stream client in process: what it was sent; ``slow`` never returns from a send
    after the first frame (a viewer that stopped reading); ``leave()`` disconnects it."""

    def __init__(self, *, slow: bool = False) -> None:
        self.slow = slow
        self.bodies: list[bytes] = []
        self.gone = asyncio.Event()
        self._stuck = asyncio.Event()

    async def receive(self) -> dict:
        await self.gone.wait()
        return {"type": "http.disconnect"}

    async def send(self, message: dict) -> None:
        if message["type"] == "http.response.body" and message.get("body"):
            self.bodies.append(message["body"])
            if self.slow:
                await self._stuck.wait()  # never set: this send never completes

    def frames(self) -> list[int]:
        return [json.loads(b[6:])["frame"] for b in self.bodies]


async def _until(condition, timeout_s: float = 20.0) -> None:
    """Wait until ``condition()`` holds; fail (not hang) if it does not in time."""
    t_end = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < t_end, "timed out"
        await asyncio.sleep(0.005)


async def _serve(hub: StreamHub, viewer: _Viewer, hz: float) -> None:
    await hub.response(hz)(_request_scope(), viewer.receive, viewer.send)


def test_a_frame_is_the_snapshot_with_its_number_and_rate_first():
    live = LiveState()
    live.publish(robots={}, wrench_ext=[0.0, 0.0, -9.81, 0.0, 0.0, 0.0])
    event = encode_frame(7, 30.0, live.latest_json())
    assert event.startswith(b"data: ") and event.endswith(b"\n\n")
    frame = json.loads(event[6:])
    assert frame["frame"] == 7 and frame["hz"] == 30.0
    assert frame["seq"] == 1 and frame["wrench_ext"][2] == -9.81
    assert list(frame)[:2] == ["frame", "hz"]


def test_a_frame_keeps_six_decimals_of_every_number_and_the_rest_as_it_is():
    from timbertwin.server.live import STREAM_DECIMALS
    from timbertwin.spatial import Pose

    live = LiveState()
    pose = Pose([1.7247323228120472, 0.2431086469245477, 0.13017353344002802])
    live.publish(
        assembly={"steps": {"0": {"state": "done", "T": pose, "attempts": 2}}, "x": None},
        wrench_ext=[1e-9, -9.806650000001, 12.5],
    )
    frame = json.loads(live.latest_json())
    assert STREAM_DECIMALS == 6
    step = frame["assembly"]["steps"]["0"]
    assert step["T"]["position"] == [1.724732, 0.243109, 0.130174]
    assert step["T"]["quat_wxyz"] == [1.0, 0.0, 0.0, 0.0]
    assert step["state"] == "done" and step["attempts"] == 2 and frame["assembly"]["x"] is None
    assert frame["wrench_ext"] == [0.0, -9.80665, 12.5]
    assert abs(frame["t_wall"] - time.time()) < 60  # the wall clock, to the microsecond


def test_a_field_published_again_as_the_same_object_is_not_serialised_again(monkeypatch):
    import timbertwin.server.live as live_mod

    calls: list[object] = []
    real = live_mod.to_jsonable
    monkeypatch.setattr(live_mod, "to_jsonable", lambda v: calls.append(v) or real(v))
    live = LiveState()
    assembly = {"status": "running", "steps": {"0": {"state": "done"}}}
    live.publish(assembly=assembly, wrench_ext=[0.0] * 6)
    first = json.loads(live.latest_json())
    live.publish(wrench_ext=[1.0] * 6)  # a sample: the assembly's state is the same object
    calls.clear()
    second = json.loads(live.latest_json())
    assert assembly not in calls and [1.0] * 6 in calls  # only what changed
    assert second["assembly"] == first["assembly"] == assembly
    assert second["wrench_ext"] == [1.0] * 6 and second["seq"] == first["seq"] + 1
    live.publish(assembly={**assembly, "status": "finished"})
    assert json.loads(live.latest_json())["assembly"]["status"] == "finished"
    assert live.latest_json() == live.latest_json()  # once per snapshot


def test_each_frame_is_encoded_once_and_the_same_bytes_go_to_every_client():
    async def main() -> tuple[StreamHub, list[_Viewer], int]:
        hub = StreamHub(LiveState())
        viewers = [_Viewer() for _ in range(5)]
        tasks = [asyncio.ensure_future(_serve(hub, v, 100.0)) for v in viewers]
        await _until(lambda: min(len(v.bodies) for v in viewers) >= 6)
        encodings = hub.channels[100.0].encodings
        frame = hub.channels[100.0].frame
        for v in viewers:
            v.gone.set()
        await asyncio.gather(*tasks)
        return hub, viewers, encodings - (frame + 1)

    hub, viewers, extra_encodings = asyncio.run(main())
    # one encoding per tick (its number + 1, counting tick 0), however many clients
    assert extra_encodings <= 0
    by_frame: dict[int, list[bytes]] = {}
    for v in viewers:
        for body, f in zip(v.bodies, v.frames(), strict=True):
            by_frame.setdefault(f, []).append(body)
    shared = [bodies for bodies in by_frame.values() if len(bodies) == len(viewers)]
    assert shared, by_frame.keys()
    for bodies in shared:  # the very same bytes object, not equal copies
        assert all(b is bodies[0] for b in bodies)
    assert hub.channels == {}  # the last client gone: the channel stopped


def test_a_slow_client_drops_its_frames_and_holds_neither_the_others_nor_publishing():
    async def main() -> tuple[_Viewer, _Viewer, float, int]:
        live = LiveState()
        hub = StreamHub(live)
        slow, fast = _Viewer(slow=True), _Viewer()
        tasks = [asyncio.ensure_future(_serve(hub, v, 200.0)) for v in (slow, fast)]
        worst_publish_s = 0.0
        published = 0

        def publisher() -> None:  # the control loop's side: a thread that publishes
            nonlocal worst_publish_s, published
            while not stop.is_set():
                t0 = time.perf_counter()
                live.publish(t_sim=published * 0.002)
                worst_publish_s = max(worst_publish_s, time.perf_counter() - t0)
                published += 1
                time.sleep(0.001)

        stop = threading.Event()
        th = threading.Thread(target=publisher)
        th.start()
        try:
            await _until(lambda: len(fast.bodies) >= 40)
        finally:
            stop.set()
            th.join()
        for v in (slow, fast):
            v.gone.set()
        await asyncio.gather(*tasks)
        return slow, fast, worst_publish_s, published

    slow, fast, worst_publish_s, published = asyncio.run(main())
    assert len(slow.bodies) == 1  # stuck in its first send: it got nothing more
    frames = fast.frames()
    assert frames == sorted(set(frames)) and len(frames) >= 40
    assert published > 40
    # publishing is a few assignments under a lock, never a wait for a viewer (the bound
    # is loose on purpose: a scheduling hiccup, not a blocked send, would reach it)
    assert worst_publish_s < 0.5


def test_a_client_that_disconnects_ends_its_response_and_leaves_the_channel():
    async def main() -> tuple[StreamHub, _Viewer, _Viewer]:
        hub = StreamHub(LiveState())
        stays, goes = _Viewer(), _Viewer()
        t_stays = asyncio.ensure_future(_serve(hub, stays, 100.0))
        t_goes = asyncio.ensure_future(_serve(hub, goes, 100.0))
        await _until(lambda: len(goes.bodies) >= 3)
        goes.gone.set()
        await asyncio.wait_for(t_goes, 5.0)
        channel = hub.channels[100.0]
        assert channel.clients == 1
        n = len(stays.bodies)
        await _until(lambda: len(stays.bodies) >= n + 3)  # the others go on
        stays.gone.set()
        await asyncio.wait_for(t_stays, 5.0)
        return hub, stays, goes

    hub, stays, goes = asyncio.run(main())
    assert hub.channels == {}
    assert len(stays.bodies) > len(goes.bodies)


def test_frames_count_the_broadcasts_ticks_and_a_late_tick_shows_as_a_gap():
    async def main() -> list[int]:
        hub = StreamHub(LiveState())
        v = _Viewer()
        task = asyncio.ensure_future(_serve(hub, v, 100.0))
        await _until(lambda: len(v.bodies) >= 3)
        time.sleep(0.1)  # the event loop blocked for ~10 ticks
        n = len(v.bodies)
        await _until(lambda: len(v.bodies) >= n + 2)
        v.gone.set()
        await task
        return v.frames()

    frames = asyncio.run(main())
    steps = [b - a for a, b in itertools.pairwise(frames)]
    assert min(steps) >= 1 and max(steps) >= 5, frames


@pytest.mark.skipif(not os.path.isdir("/proc/self/task"), reason="per-thread nice: Linux")
def test_the_server_lowers_its_priority_and_its_workers_keep_the_starting_one(tmp_path):
    # in a process of its own: lowering a priority cannot be undone without privileges
    code = """
import multiprocessing, os, threading
from timbertwin.server.priority import lower_server_priority, thread_nice

def child_nice(q):
    q.put(os.getpriority(os.PRIO_PROCESS, 0))

if __name__ == "__main__":
    start = thread_nice()
    earlier = threading.Thread(target=threading.Event().wait, daemon=True)
    earlier.start()
    launcher = lower_server_priority(5)
    ctx = multiprocessing.get_context("spawn")
    q = ctx.Queue()
    p = ctx.Process(target=child_nice, args=(q,))
    launcher.launch(p.start)
    worker = q.get(timeout=60)
    p.join()
    print(start, thread_nice(), thread_nice(earlier.native_id),
          thread_nice(launcher.native_id), worker)
"""
    script = tmp_path / "nice_check.py"  # a file: spawn imports the main module
    script.write_text(code)
    out = subprocess.run(
        [sys.executable, str(script)], capture_output=True, text=True, timeout=120, check=True
    )
    start, main, earlier, launcher, worker = (int(x) for x in out.stdout.split())
    assert main == min(19, start + 5) and earlier == main  # every thread of the server
    assert launcher == start and worker == start  # the control loop first


@pytest.mark.skipif(
    not hasattr(os, "sched_setaffinity") or len(os.sched_getaffinity(0)) < 2,
    reason="CPU affinity: Linux, two CPUs or more",
)
def test_the_worker_has_a_cpu_of_its_own_from_its_start_and_the_server_keeps_off_it(tmp_path):
    # in a process of its own: pinning the test process's threads would outlive the test
    code = """
import multiprocessing, os, threading
from timbertwin.server.priority import available_cpus, pin_threads, resolve_worker_cpus, started_on

AT_IMPORT = sorted(os.sched_getaffinity(0))  # in the worker: before its target runs

def child_cpus(q):
    q.put((AT_IMPORT, sorted(os.sched_getaffinity(0))))

if __name__ == "__main__":
    earlier = threading.Thread(target=threading.Event().wait, daemon=True)
    earlier.start()
    worker = resolve_worker_cpus("auto")
    pin_threads(available_cpus() - worker)
    server = sorted(os.sched_getaffinity(0))
    ctx = multiprocessing.get_context("spawn")
    q = ctx.Queue()
    p = ctx.Process(target=child_cpus, args=(q,))
    started_on(worker, p.start)()
    at_import, in_target = q.get(timeout=60)
    p.join()
    print(sorted(worker), server, sorted(os.sched_getaffinity(earlier.native_id)),
          sorted(os.sched_getaffinity(0)), at_import, in_target, sep=";")
"""
    script = tmp_path / "cpus_check.py"  # a file: spawn imports the main module
    script.write_text(code)
    out = subprocess.run(
        [sys.executable, str(script)], capture_output=True, text=True, timeout=120, check=True
    )
    worker, server, earlier, after, at_import, in_target = (
        json.loads(x) for x in out.stdout.strip().split(";")
    )
    everything = sorted(os.sched_getaffinity(0))
    assert worker == [everything[-1]]  # auto: the last CPU
    assert server == earlier == after == everything[:-1]  # every thread, and restored
    assert at_import == in_target == worker  # the worker from its first import


def test_worker_cpus_are_checked_with_a_message_that_says_what_is_wrong():
    from timbertwin.errors import ConfigurationError
    from timbertwin.server import ServerConfig
    from timbertwin.server.priority import available_cpus, resolve_worker_cpus

    have = sorted(available_cpus())
    assert resolve_worker_cpus("none") is None
    if hasattr(os, "sched_setaffinity") and len(have) >= 2:
        assert resolve_worker_cpus(None) == resolve_worker_cpus("auto") == {have[-1]}
        assert resolve_worker_cpus(f" {have[0]}, ") == {have[0]}
        with pytest.raises(ValueError, match="leaves no CPU for the server"):
            resolve_worker_cpus(",".join(map(str, have)))
    if hasattr(os, "sched_setaffinity"):
        with pytest.raises(ValueError, match="may only use CPUs"):
            resolve_worker_cpus(str(max(have) + 1))
        with pytest.raises(ValueError, match="names no CPU"):
            resolve_worker_cpus(",")
        with pytest.raises(ConfigurationError, match="auto, none or CPU numbers"):
            ServerConfig(worker_cpus="last")


def test_a_negative_nice_is_refused():
    from timbertwin.errors import ConfigurationError
    from timbertwin.server import ServerConfig
    from timbertwin.server.priority import lower_server_priority

    with pytest.raises(ValueError, match=">= 0"):
        lower_server_priority(-1)
    with pytest.raises(ConfigurationError, match="--nice"):
        ServerConfig(nice=20)


def test_over_the_network_a_viewer_that_never_reads_does_not_stop_the_others(tmp_path):
    pytest.importorskip("uvicorn")
    pytest.importorskip("sqlalchemy", reason="needs the store extra")
    from support.server import LiveServer, free_port
    from timbertwin.server import ServerConfig

    config = ServerConfig(port=free_port(), db=f"sqlite:///{tmp_path / 'tw.db'}")
    with LiveServer(config) as server:
        live = server.app.state.twin.live
        live.publish(ballast="x" * 200_000)  # large frames: the stuck viewer's buffers fill
        stuck = socket.create_connection(("127.0.0.1", config.port))
        stuck.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        stuck.sendall(b"GET /api/stream?hz=50 HTTP/1.1\r\nHost: x\r\n\r\n")
        time.sleep(1.0)  # ~50 frames of 200 kB: far more than the socket buffers hold
        reader = socket.create_connection(("127.0.0.1", config.port))
        reader.sendall(b"GET /api/stream?hz=50 HTTP/1.1\r\nHost: x\r\n\r\n")
        reader.settimeout(10.0)
        got = b""
        t_end = time.time() + 30
        while got.count(b'data: {"frame":') < 10 and time.time() < t_end:
            got += reader.recv(1 << 20)
            live.publish(t_sim=time.time())  # the control loop's side keeps publishing
        reader.close()
        stuck.close()
    frames = [int(x.split(b",", 1)[0]) for x in got.split(b'data: {"frame":')[1:]]
    assert len(frames) >= 10, got[:200]
    assert frames == sorted(frames)
