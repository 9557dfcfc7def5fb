"""Load on `timbertwin serve` during a running assembly: stream clients and reads.

    python benchmarks/server_load.py PLAN SKILL [--clients 50] [--reads-per-s 200]
        [--duration-s 30] [--steps 4] [--worker process|thread] [--json]

Starts ``timbertwin serve`` on loopback in a process of its own (so that this load
generator does not share the server's GIL), starts an assembly of PLAN's first
``--steps`` steps with SKILL (operator: simulated), opens ``--clients`` stream
clients and sends ``--reads-per-s`` GET requests per second for ``--duration-s``
(the assembly starts 1 s after the load).
Reports the reads' latency p50/p99 [ms], the stream frames received and dropped (gaps
in the frame counter), and the simulation's slowdown: the same assembly's wall time
without load against with load (the store's step records compared: nothing lost).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))


def _run_assembly(
    url: str, plan: Path, skill: Path, steps: int, name: str
) -> tuple[float, dict[str, Any]]:
    import httpx

    with httpx.Client(base_url=url, timeout=30) as c:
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
        st["stored_steps"] = [s["step_index"] for s in rec["steps"]]
        return float(st["summary"]["wall_time_s"]), st


async def _load(url: str, clients: int, reads_per_s: float, duration_s: float) -> dict:
    import httpx

    lat: list[float] = []
    frames = [0] * clients
    dropped = [0] * clients
    stop = time.perf_counter() + duration_s

    async def stream(i: int) -> None:
        async with (
            httpx.AsyncClient(base_url=url, timeout=None) as c,
            c.stream("GET", "/api/stream") as r,
        ):
            last = None
            async for line in r.aiter_lines():
                if line.startswith("data: "):
                    f = json.loads(line[6:])["frame"]
                    frames[i] += 1
                    if last is not None and f > last + 1:
                        dropped[i] += f - last - 1
                    last = f
                if time.perf_counter() > stop:
                    return

    async def reads() -> None:
        async with httpx.AsyncClient(base_url=url, timeout=30) as c:
            period = 1.0 / reads_per_s
            t = time.perf_counter()
            tasks = []

            async def one(path: str) -> None:
                t0 = time.perf_counter()
                r = await c.get(path)
                assert r.status_code == 200
                lat.append(time.perf_counter() - t0)

            k = 0
            while t < stop:
                path = ("/api/assembly", "/api/health", "/api/designs")[k % 3]
                tasks.append(asyncio.create_task(one(path)))
                k += 1
                t += period
                await asyncio.sleep(max(0.0, t - time.perf_counter()))
            await asyncio.gather(*tasks)

    await asyncio.gather(reads(), *(stream(i) for i in range(clients)))
    lat.sort()
    n = len(lat)
    return {
        "reads": n,
        "latency_p50_ms": 1e3 * lat[n // 2] if n else None,
        "latency_p99_ms": 1e3 * lat[min(n - 1, int(0.99 * n))] if n else None,
        "frames_received": sum(frames),
        "frames_dropped": sum(dropped),
        "frames_per_s_per_client": sum(frames) / clients / duration_s,
    }


def _serve(db: str, port: int, worker: str) -> subprocess.Popen[bytes]:
    """``timbertwin serve`` in a process of its own; returns once it answers."""
    import httpx

    env = {**os.environ, "TIMBERTWIN_SERVE_WORKER": worker}
    cmd = [sys.executable, "-m", "timbertwin", "serve", "--db", db, "--port", str(port)]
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
    p.add_argument("--json", action="store_true")
    a = p.parse_args()
    with tempfile.TemporaryDirectory() as d:
        port = free_port()
        url = f"http://127.0.0.1:{port}"
        server = _serve(f"sqlite:///{d}/load.db", port, a.worker)
        try:
            quiet, st_quiet = _run_assembly(url, a.plan, a.skill, a.steps, "quiet")
            loop = asyncio.new_event_loop()
            result: dict[str, Any] = {}

            def load() -> None:
                result.update(
                    loop.run_until_complete(_load(url, a.clients, a.reads_per_s, a.duration_s))
                )

            th = threading.Thread(target=load)
            th.start()
            time.sleep(1.0)
            loaded, st_loaded = _run_assembly(url, a.plan, a.skill, a.steps, "loaded")
            th.join()
        finally:
            server.terminate()
            server.wait(30)
    out = {
        **result,
        "worker": a.worker,
        "load_average_1_5_15": [round(x, 2) for x in os.getloadavg()],
        "clients": a.clients,
        "reads_per_s": a.reads_per_s,
        "duration_s": a.duration_s,
        "assembly_wall_s_quiet": quiet,
        "assembly_wall_s_loaded": loaded,
        "sim_slowdown_percent": 100.0 * (loaded / quiet - 1.0),
        "steps_completed_quiet_loaded": [
            st_quiet["summary"]["steps_completed"],
            st_loaded["summary"]["steps_completed"],
        ],
        "steps_recorded_equal": st_quiet["stored_steps"] == st_loaded["stored_steps"],
    }
    if a.json:
        print(json.dumps(out))
    else:
        for k, v in out.items():
            print(f"{k:28s} {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
