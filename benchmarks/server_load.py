"""Load on `timbertwin serve` during a running assembly: stream clients and reads.

    python benchmarks/server_load.py PLAN SKILL [--clients 50] [--reads-per-s 200]
        [--duration-s 30] [--steps 4] [--worker process|thread] [--server-nice N]
        [--worker-cpus auto|none|LIST] [--generator-cpus server|any]
        [--generator raw|httpx] [--generator-nice 10] [--decode-every 10]
        [--start-after-s 1] [--pairs 1] [--json]

Starts ``timbertwin serve`` on loopback in a process of its own (so that this load
generator does not share the server's GIL), runs an assembly of PLAN's first
``--steps`` steps with SKILL (operator: simulated) without load, then the same again
``--start-after-s`` (1 s) after the load starts (``--clients`` stream clients,
``--reads-per-s`` GET requests per second for ``--duration-s``), then once more
without load; ``--pairs N`` repeats the loaded and the quiet run N times (the quiet
runs vary by 10-20 % on the development machine, one pair cannot show 5 %).
Reports the reads' latency p50/p99 [ms], the stream frames received and dropped (gaps
in the frame counter, read from each frame's head; every ``--decode-every``-th frame of
a client decoded as JSON, each checked to be one whole event), the bytes per frame,
the simulation's slowdown (the
loaded assembly's wall time against the mean of the two quiet ones), the CPU the server
process and the load generator used, and whether the store's step records (index,
status) of the three runs are equal (nothing lost).

The load generator runs on the same machine and competes for its CPU: by default it
uses raw asyncio connections (``--generator httpx``: the first version's client,
several times the CPU) and lowers its own priority by ``--generator-nice`` once the
server runs (a viewer on the network runs elsewhere). Decoding every frame (``--decode-
every 1``) saturated the generator's core in an 18-step run (the frames grow with the
studs built): the load it then produced was its own limit, not the server's.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Awaitable, Callable
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))


def _run_assembly(
    url: str, plan: Path, skill: Path, steps: int, name: str
) -> tuple[float, dict[str, Any]]:
    import httpx

    with httpx.Client(base_url=url, timeout=120) as c:
        did = c.post("/api/plans", content=plan.read_bytes()).json()["design_id"]
        sid = c.post("/api/skills", content=skill.read_bytes()).json()["skill_id"]
        body = {"design_id": did, "skill_id": sid, "steps": steps, "operator": "simulated"}
        r = c.post("/api/assembly", json={**body, "name": name})
        assert r.status_code == 202, r.text
        while True:
            st = c.get("/api/assembly").json()
            if st["status"] not in ("starting", "running", "paused"):
                break
            time.sleep(0.1)
        rec = c.get(f"/api/assemblies/{st['assembly_id']}").json()
        st["stored_steps"] = [(s["step_index"], s["status"]) for s in rec["steps"]]
        return float(st["summary"]["wall_time_s"]), st


async def _load(
    url: str,
    clients: int,
    reads_per_s: float,
    duration_s: float,
    generator: str,
    decode_every: int = 10,
) -> dict[str, Any]:
    """The load, from one asyncio loop: ``clients`` streams and ``reads_per_s`` GETs."""
    lat: list[float] = []
    errors = [0]
    frames = [0] * clients
    dropped = [0] * clients
    first = [0.0] * clients  # when each client got its first frame [s, perf_counter]
    t_start = time.perf_counter()
    stop = t_start + duration_s

    nbytes = [0]

    def on_frame(i: int, f: int, last: int | None, size: int) -> None:
        nbytes[0] += size
        if not frames[i]:
            first[i] = time.perf_counter()
        frames[i] += 1
        if last is not None and f > last + 1:
            dropped[i] += f - last - 1

    if generator == "httpx":
        stream, get, close = _httpx_client(url, on_frame, stop)
    else:
        stream, get, close = _raw_client(url, on_frame, stop, decode_every)

    async def reads() -> None:
        period = 1.0 / reads_per_s
        t = time.perf_counter()
        tasks = []

        async def one(path: str) -> None:
            t0 = time.perf_counter()
            try:
                ok = await get(path)
            except (OSError, asyncio.IncompleteReadError):
                ok = False
            if ok:
                lat.append(time.perf_counter() - t0)
            else:
                errors[0] += 1

        k = 0
        while t < stop:
            path = ("/api/assembly", "/api/health", "/api/designs")[k % 3]
            tasks.append(asyncio.create_task(one(path)))
            k += 1
            t += period
            await asyncio.sleep(max(0.0, t - time.perf_counter()))
        await asyncio.gather(*tasks)

    streams = [asyncio.create_task(stream(i)) for i in range(clients)]
    cpu0 = time.thread_time()
    if reads_per_s > 0:
        await reads()
    await asyncio.sleep(max(0.0, stop - time.perf_counter()))
    for task in streams:
        task.cancel()
    await asyncio.gather(*streams, return_exceptions=True)
    cpu_s = time.thread_time() - cpu0
    await close()
    lat.sort()
    n = len(lat)
    return {
        "reads": n,
        "read_errors": errors[0],
        "latency_p50_ms": 1e3 * lat[n // 2] if n else None,
        "latency_p99_ms": 1e3 * lat[min(n - 1, int(0.99 * n))] if n else None,
        "frames_received": sum(frames),
        "frames_dropped": sum(dropped),
        "frames_per_s_per_client": sum(frames) / max(1, clients) / duration_s,
        "bytes_per_frame": nbytes[0] / max(1, sum(frames)),
        "frames_per_s_min_client": min(frames, default=0) / duration_s,
        # from each client's first frame to the end: the stream's rate once connected
        "stream_hz_per_client_connected": sum(
            (n - 1) / (stop - t) for n, t in zip(frames, first, strict=True) if n > 1
        )
        / max(1, clients),
        "generator_cpu_percent": 100.0 * cpu_s / duration_s,
    }


Client = tuple[Callable[[int], Awaitable[None]], Callable[[str], Awaitable[bool]], Any]


def _frame_number(event: bytes) -> int:
    """The frame counter from an event's head (``data: {"frame":N,...}``, stream.py)."""
    assert event.startswith(b'data: {"frame":') and event.endswith(b"}"), event[:80]
    return int(event[15 : event.index(b",", 15)])


def _raw_client(
    url: str, on_frame: Callable[..., None], stop: float, decode_every: int = 10
) -> Client:
    """Streams and reads on raw asyncio connections (HTTP/1.1, keep-alive): the load
    generator shares the machine with the server, so it should cost little."""
    host, port = url.removeprefix("http://").split(":")
    idle: list[tuple[asyncio.StreamReader, asyncio.StreamWriter]] = []
    opened: list[asyncio.StreamWriter] = []

    async def connect() -> tuple[asyncio.StreamReader, asyncio.StreamWriter]:
        reader, writer = await asyncio.open_connection(host, int(port), limit=1 << 20)
        opened.append(writer)
        return reader, writer

    def request(path: str) -> bytes:
        return f"GET {path} HTTP/1.1\r\nHost: {host}:{port}\r\n\r\n".encode()

    async def stream(i: int) -> None:
        reader, writer = await connect()
        writer.write(request("/api/stream"))
        head = await reader.readuntil(b"\r\n\r\n")
        assert head.startswith(b"HTTP/1.1 200"), head
        assert b"transfer-encoding: chunked" in head.lower(), head
        buf = bytearray()
        last = None
        while time.perf_counter() < stop:
            size = int((await reader.readuntil(b"\r\n")).split(b";")[0], 16)
            if size == 0:
                return
            buf += (await reader.readexactly(size + 2))[:-2]
            while (end := buf.find(b"\n\n")) >= 0:
                event = bytes(buf[:end])
                del buf[: end + 2]
                if event.startswith(b"data: "):
                    f = _frame_number(event)
                    if f % decode_every == 0:
                        assert json.loads(event[6:])["frame"] == f  # complete JSON
                    if time.perf_counter() < stop:
                        on_frame(i, f, last, len(event))
                    last = f

    async def get(path: str) -> bool:
        reused = bool(idle)
        reader, writer = idle.pop() if reused else await connect()
        writer.write(request(path))
        try:
            head = await reader.readuntil(b"\r\n\r\n")
        except (asyncio.IncompleteReadError, ConnectionResetError) as e:
            if not reused or (isinstance(e, asyncio.IncompleteReadError) and e.partial):
                raise
            # the server closed (or reset) this idle keep-alive connection before it got
            # the request: once more on a new one, as HTTP clients do for a GET
            reader, writer = await connect()
            writer.write(request(path))
            head = await reader.readuntil(b"\r\n\r\n")
        length = 0
        for line in head.split(b"\r\n"):
            if line[:15].lower() == b"content-length:":
                length = int(line[15:])
        await reader.readexactly(length)
        idle.append((reader, writer))
        return head.startswith(b"HTTP/1.1 200")

    async def close() -> None:
        for writer in opened:
            writer.close()

    return stream, get, close


def _httpx_client(url: str, on_frame: Callable[..., None], stop: float) -> Client:
    """Streams and reads with httpx (as the first version of this benchmark)."""
    import httpx

    reads = httpx.AsyncClient(base_url=url, timeout=30)

    async def stream(i: int) -> None:
        async with (
            httpx.AsyncClient(base_url=url, timeout=None) as c,
            c.stream("GET", "/api/stream") as r,
        ):
            last = None
            async for line in r.aiter_lines():
                if line.startswith("data: "):
                    f = json.loads(line[6:])["frame"]
                    if time.perf_counter() < stop:
                        on_frame(i, f, last, len(line))
                    last = f
                if time.perf_counter() > stop:
                    return

    async def get(path: str) -> bool:
        return (await reads.get(path)).status_code == 200

    return stream, get, reads.aclose


def _cpu_s(pid: int) -> float:
    """User + system CPU time of a process [s] (its threads; Linux ``/proc``)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _serve(
    db: str, port: int, worker: str, nice: int | None, worker_cpus: str | None
) -> subprocess.Popen[bytes]:
    """``timbertwin serve`` in a process of its own; returns once it answers."""
    import httpx

    env = {**os.environ, "TIMBERTWIN_SERVE_WORKER": worker}
    cmd = [sys.executable, "-m", "timbertwin", "serve", "--db", db, "--port", str(port)]
    cmd += [] if nice is None else ["--nice", str(nice)]
    cmd += [] if worker_cpus is None else ["--worker-cpus", worker_cpus]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL)
    t_end = time.time() + 60
    while True:
        try:
            if httpx.get(f"http://127.0.0.1:{port}/api/health", timeout=1).status_code == 200:
                return proc
        except httpx.HTTPError:
            pass
        if time.time() > t_end or proc.poll() is not None:
            proc.kill()
            raise RuntimeError("the server did not start")
        time.sleep(0.2)


def main() -> int:
    from support.server import free_port

    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("plan", type=Path)
    p.add_argument("skill", type=Path)
    p.add_argument("--clients", type=int, default=50)
    p.add_argument("--reads-per-s", type=float, default=200.0)
    p.add_argument("--duration-s", type=float, default=30.0)
    p.add_argument("--steps", type=int, default=4)
    p.add_argument(
        "--worker",
        choices=("process", "thread"),
        default="process",
        help="where the server runs the assembly (thread: as before the worker process)",
    )
    p.add_argument(
        "--server-nice",
        type=int,
        default=None,
        help="the server's --nice (default: the server's own default)",
    )
    p.add_argument(
        "--generator",
        choices=("raw", "httpx"),
        default="raw",
        help="the load generator's HTTP client: raw asyncio connections (cheap) or httpx",
    )
    p.add_argument(
        "--generator-nice",
        type=int,
        default=10,
        help="nice increment of this process (the load generator) once the server runs; "
        "it is not the system under test and on a real network runs elsewhere",
    )
    p.add_argument(
        "--worker-cpus",
        default=None,
        help="the server's --worker-cpus (default: the server's own, auto)",
    )
    p.add_argument(
        "--generator-cpus",
        choices=("server", "any"),
        default="server",
        help="server: keep this process (the load generator) on the CPUs the server keeps "
        "for itself, off the assembly worker's (a viewer on the network runs elsewhere); "
        "any: wherever the OS puts it",
    )
    p.add_argument(
        "--pairs",
        type=int,
        default=1,
        help="loaded runs, each followed by a quiet one; the slowdown is then the ratio "
        "of the medians",
    )
    p.add_argument(
        "--start-after-s",
        type=float,
        default=1.0,
        help="start the loaded assembly this long after the load [s]",
    )
    p.add_argument(
        "--decode-every",
        type=int,
        default=10,
        help="decode every N-th frame of a client as JSON (all are checked whole)",
    )
    p.add_argument("--json", action="store_true")
    a = p.parse_args()
    with tempfile.TemporaryDirectory() as d:
        port = free_port()
        url = f"http://127.0.0.1:{port}"
        server = _serve(f"sqlite:///{d}/load.db", port, a.worker, a.server_nice, a.worker_cpus)
        generator_cpus = None
        if a.generator_cpus == "server":
            from timbertwin.server.priority import available_cpus, resolve_worker_cpus

            worker_cpus = resolve_worker_cpus(a.worker_cpus)
            if worker_cpus is not None:
                generator_cpus = sorted(available_cpus() - worker_cpus)
                os.sched_setaffinity(0, generator_cpus)  # the load's thread inherits it
        if a.generator_nice:
            os.nice(a.generator_nice)  # this thread and the load's thread (started below)
        try:
            quiet, st_quiet = _run_assembly(url, a.plan, a.skill, a.steps, "quiet")
            quiets, loadeds, pairs = [quiet], [], []
            stored = [st_quiet["stored_steps"]]
            for i in range(a.pairs):
                loop = asyncio.new_event_loop()
                result: dict[str, Any] = {}

                def load(loop: asyncio.AbstractEventLoop = loop, result: dict = result) -> None:
                    result.update(
                        loop.run_until_complete(
                            _load(
                                url,
                                a.clients,
                                a.reads_per_s,
                                a.duration_s,
                                a.generator,
                                a.decode_every,
                            )
                        )
                    )

                cpu0, t0 = _cpu_s(server.pid), time.perf_counter()
                th = threading.Thread(target=load)
                th.start()
                time.sleep(a.start_after_s)
                loaded, st_loaded = _run_assembly(url, a.plan, a.skill, a.steps, f"loaded-{i}")
                th.join()
                result["server_cpu_percent"] = (
                    100.0 * (_cpu_s(server.pid) - cpu0) / (time.perf_counter() - t0)
                )
                load_avg = [round(x, 2) for x in os.getloadavg()]
                quiet_after, st_after = _run_assembly(url, a.plan, a.skill, a.steps, f"quiet-{i}")
                loadeds.append(loaded)
                quiets.append(quiet_after)
                pairs.append({**result, "assembly_wall_s_loaded": loaded})
                stored += [st_loaded["stored_steps"], st_after["stored_steps"]]
        finally:
            server.terminate()
            server.wait(30)
    out = {
        **pairs[-1],
        "worker": a.worker,
        "generator": a.generator,
        "generator_nice": a.generator_nice,
        "decode_every": a.decode_every,
        "start_after_s": a.start_after_s,
        "server_nice": a.server_nice,
        "worker_cpus": a.worker_cpus or "auto",
        "generator_cpus": generator_cpus,
        "load_average_1_5_15": load_avg,
        "clients": a.clients,
        "reads_per_s": a.reads_per_s,
        "duration_s": a.duration_s,
        "pairs": len(pairs),
        "assembly_wall_s_quiet": quiets,
        "assembly_wall_s_loaded": loadeds,
        # one pair: against the mean of the quiet runs before and after; more: medians
        "sim_slowdown_percent": 100.0
        * (
            (loadeds[0] / (0.5 * (quiets[0] + quiets[1])))
            if len(pairs) == 1
            else statistics.median(loadeds) / statistics.median(quiets)
        )
        - 100.0,
        "steps_completed_quiet_loaded": [
            st_quiet["summary"]["steps_completed"],
            st_loaded["summary"]["steps_completed"],
        ],
        "steps_recorded_equal": all(x == stored[0] for x in stored),
    }
    if len(pairs) > 1:
        keys = ("frames_per_s_per_client", "frames_dropped", "latency_p50_ms", "latency_p99_ms")
        out["per_pair"] = [{k: q.get(k) for k in (*keys, "read_errors")} for q in pairs]
        out["frames_dropped"] = sum(q["frames_dropped"] for q in pairs)
        out["frames_received"] = sum(q["frames_received"] for q in pairs)
        out["read_errors"] = sum(q["read_errors"] for q in pairs)
        # the top-level rate and latencies are the last pair's; the worst pair's too
        out["frames_per_s_per_client_worst_pair"] = min(q["frames_per_s_per_client"] for q in pairs)
        out["latency_p99_ms_worst_pair"] = max(q["latency_p99_ms"] or 0.0 for q in pairs)
    if a.json:
        print(json.dumps(out))
    else:
        for k, v in out.items():
            print(f"{k:34s} {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
