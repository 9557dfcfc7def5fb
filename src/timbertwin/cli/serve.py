"""``timbertwin serve``: the twin on the network — its services over HTTP, a live view of
the cell in the browser, the human in the loop from a page.

Open http://HOST:PORT/ for the page, http://HOST:PORT/docs for the API (OpenAPI at
/openapi.json). Binds to 127.0.0.1 unless --host says otherwise; bound to any other
address it refuses to start without a token (--token TOKEN, or --token generate: a new
one is printed once), and every request that changes state must then carry it
(``Authorization: Bearer TOKEN``; the page takes it from its address,
``/#token=TOKEN``). Services that move a robot are refused unless --allow-motion.
Needs ``pip install 'timbertwin[server]'``; see docs/server.md.
"""

from __future__ import annotations

import argparse
from typing import Any

from timbertwin.cli._common import add_db_option


def add_parser(sub: Any) -> argparse.ArgumentParser:
    p: argparse.ArgumentParser = sub.add_parser(
        "serve",
        help="the twin's HTTP API, live stream and web page",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--host", default="127.0.0.1", help="address to listen on")
    p.add_argument("--port", type=int, default=8765, help="TCP port")
    add_db_option(p)
    p.add_argument(
        "--token",
        default=None,
        help="token that state-changing requests must carry; 'generate' makes one and "
        "prints it (needed for any --host other than loopback)",
    )
    p.add_argument(
        "--allow-motion", action="store_true", help="allow the services that move a robot"
    )
    p.add_argument(
        "--max-body-mb", type=float, default=4.0, help="largest request body accepted [MB]"
    )
    p.add_argument("--stream-hz", type=float, default=30.0, help="live stream rate [Hz]")
    p.add_argument(
        "--worker",
        choices=("process", "thread"),
        default=None,
        help="where assemblies and campaigns run: a worker process each (default, or "
        "$TIMBERTWIN_SERVE_WORKER) or a thread of the server (debugging)",
    )
    p.add_argument(
        "--nice",
        type=int,
        default=None,
        help="lower the server's own priority by this nice increment (0-19, 0: no; "
        "default 10); its worker processes, the simulation's control loop, keep the "
        "priority it was started with",
    )
    p.add_argument(
        "--worker-cpus",
        default=None,
        help="CPUs an assembly's worker process (the control loop) runs on, the server's "
        "threads kept off them: auto (default: the last CPU, if there are two or more), "
        "none, or numbers like 1 or 2,3",
    )
    return p


def run(args: argparse.Namespace) -> int:
    from timbertwin.server import ServerConfig, serve
    from timbertwin.server.config import generate_token

    token = generate_token() if args.token == "generate" else args.token
    config = ServerConfig(
        host=args.host,
        port=args.port,
        db=args.db,
        token=token,
        allow_motion=args.allow_motion,
        max_body_bytes=int(args.max_body_mb * 1e6),
        stream_hz=args.stream_hz,
        worker=args.worker,
        worker_cpus=args.worker_cpus,
        **({} if args.nice is None else {"nice": args.nice}),
    )
    shown = f"[{args.host}]" if ":" in args.host else args.host
    url = f"http://{shown}:{args.port}/"
    if token is not None:
        if args.token == "generate":
            print(f"token (shown once): {token}", flush=True)
        url += "#token=" + token
    motion = "on" if args.allow_motion else "off (--allow-motion)"
    print(f"timbertwin serve: {url} (API docs /docs, motion services {motion})", flush=True)
    serve(config)
    return 0
