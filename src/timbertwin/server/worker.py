"""Assemblies and campaigns in a worker process, so that the server only serves.

The simulation's control loop is Python: in a thread of the server's process it holds
the GIL nearly all the time, and uvicorn's event loop (every request, every stream
frame) waits for it, up to a switch interval at every turn (``docs/server.md``,
"Under load"). So :class:`AssemblyProcess` and :class:`CampaignProcess` run the same
:class:`~timbertwin.server.runner.AssemblyRun` and
:class:`~timbertwin.server.runner.CampaignRun` in a process of their own (the
``spawn`` start method: nothing of the server's threads is inherited), and keep in
the server what the API and the stream read:

* worker -> server, one pipe: ``("live", fields)``, the fields the run published since
  the last message, merged (latest wins: a slow server makes the worker send less
  often, never wait; :class:`_Publisher` sends from its own thread);
  ``("reply", id, error, seq, state)`` for each control; ``("exit", state)`` at the end.
* server -> worker, another pipe: ``(id, command, argument)`` with the commands
  ``pause``, ``resume``, ``abort`` and ``answer`` (the operator's confirmation).

The run state carries a sequence number so that a reply (which answers the API at
once) and a live message sent before it, but read after it, never go backwards. The
worker writes the store (it opens its own connection; the store is safe for several
processes, see :func:`~timbertwin.store.open_store`); the server only reads it. If the
server goes away, the worker aborts its assembly (recorded as failed, kind
``aborted``), and a campaign's worker exits (the campaign resumes by its name).
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import threading
import traceback
from collections.abc import Callable
from multiprocessing.connection import Connection
from typing import Any

from timbertwin.errors import ConfigurationError
from timbertwin.server.live import LiveState, ready_robots
from timbertwin.server.priority import started_on
from timbertwin.server.progress import CampaignProgress

#: statuses after which an assembly does nothing more
FINAL_STATUSES = frozenset({"finished", "failed", "stopped", "aborted", "error"})

#: how long a control waits for the worker's answer [s] (its start included)
CONTROL_TIMEOUT_S = 60.0

Send = Callable[[tuple[Any, ...]], None]

#: how a worker process is started: ``launch(process.start)`` (see :mod:`.priority`)
Launch = Callable[[Callable[[], None]], None]


def _call(start: Callable[[], None]) -> None:
    start()


def _sender(conn: Connection) -> Send:
    """``send(message)`` from any thread of the worker; a server gone is ignored."""
    lock = threading.Lock()

    def send(msg: tuple[Any, ...]) -> None:
        with lock, contextlib.suppress(OSError, EOFError, BrokenPipeError):
            conn.send(msg)

    return send


class _Publisher:
    """The worker's stand-in for :class:`~timbertwin.server.live.LiveState`.

    :meth:`publish` merges the fields into the pending message and returns (a few
    assignments under a lock: the control loop never waits); a thread sends the
    pending fields whenever there are some, so while the server reads slowly, updates
    coalesce (latest wins).
    """

    def __init__(self, send: Send) -> None:
        self._send = send
        self._lock = threading.Lock()
        self._pending: dict[str, Any] = {}
        self._wake = threading.Event()
        self._closed = False
        self.seq = 0
        self._thread = threading.Thread(target=self._loop, name="publisher", daemon=True)
        self._thread.start()

    def publish(self, **fields: Any) -> None:
        with self._lock:
            self.seq += 1
            self._pending.update(fields)
            if "assembly" in fields:
                self._pending["_seq"] = self.seq
        self._wake.set()

    def _loop(self) -> None:
        while True:
            self._wake.wait()
            with self._lock:
                self._wake.clear()
                batch, self._pending = self._pending, {}
                closed = self._closed
            if batch:
                self._send(("live", batch))
            if closed:
                return

    def close(self) -> None:
        """Send what is pending, then stop."""
        with self._lock:
            self._closed = True
        self._wake.set()
        self._thread.join()


# --- the worker processes ---------------------------------------------------------------
def _assembly_worker(ctl: Connection, out: Connection, spec: dict[str, Any]) -> None:
    """The worker of one assembly (the target of the spawned process)."""
    from timbertwin.design.exchange import plan_from_dict
    from timbertwin.server.runner import AssemblyRun
    from timbertwin.twin.skill import Skill

    send = _sender(out)
    pub = _Publisher(send)
    try:
        run = AssemblyRun(
            plan=plan_from_dict(spec["plan"]),
            skill=Skill.from_dict(spec["skill"], source=spec["skill_source"]),
            live=pub,
            db=spec["db"],
            name=spec["name"],
            plan_source=spec["plan_source"],
            skill_source=spec["skill_source"],
            options=spec["options"],
            web_human=spec["web_human"],
        )
        run.start()
        threading.Thread(
            target=_serve_controls, args=(ctl, run, pub, send), name="controls", daemon=True
        ).start()
        run.join()
        state = run.state()
    except Exception as e:  # the plan or the skill did not load: say so, end
        traceback.print_exc()
        state = {**_starting_state(spec["name"]), "status": "error", "error": f"{e}"}
    pub.close()
    send(("exit", state))


def _serve_controls(ctl: Connection, run: Any, pub: _Publisher, send: Send) -> None:
    """Apply the server's controls to ``run``; answer each with the run's state."""
    while True:
        try:
            req_id, command, arg = ctl.recv()
        except (EOFError, OSError):  # the server is gone: stop the assembly, recorded
            if run.active:
                with contextlib.suppress(ConfigurationError):
                    run.abort()
            return
        error = None
        try:
            if command == "pause":
                run.pause()
            elif command == "resume":
                run.resume()
            elif command == "abort":
                run.abort()
            elif command == "answer":
                run.answer(bool(arg))
            else:
                error = f"unknown command {command!r}"
        except ConfigurationError as e:
            error = str(e)
        seq = pub.seq  # read before the state: the state is at least as new
        send(("reply", req_id, error, seq, run.state()))


def _campaign_worker(ctl: Connection, out: Connection, spec: dict[str, Any]) -> None:
    """The worker of one campaign (the target of the spawned process)."""
    from timbertwin.server.runner import CampaignRun
    from timbertwin.twin.skill import Skill

    send = _sender(out)

    def server_gone() -> None:  # the server closed its end: stop (resumable by name)
        with contextlib.suppress(EOFError, OSError):
            ctl.recv()
        os._exit(3)

    threading.Thread(target=server_gone, name="server-watch", daemon=True).start()
    skill = Skill.from_dict(spec["skill"], source=spec["skill_source"])
    run = CampaignRun(
        skill=skill,
        db=spec["db"],
        options=spec["options"],
        on_change=lambda r: send(("progress", r.done)),
    )
    run._main()
    send(("exit", run.state()))


def _starting_state(name: str) -> dict[str, Any]:
    return {
        "name": name,
        "assembly_id": None,
        "status": "starting",
        "current": None,
        "prompt": None,
        "steps": {},
        "error": None,
        "summary": None,
    }


# --- the server's side ------------------------------------------------------------------
class AssemblyProcess:
    """An assembly in a worker process, as the server sees it (the API of
    :class:`~timbertwin.server.runner.AssemblyRun`): its controls are sent to the
    worker and answered by it; its state is the latest the worker published."""

    def __init__(
        self,
        *,
        plan: Any,
        plan_dict: dict[str, Any],
        skill: Any,
        live: LiveState,
        db: str | None,
        name: str,
        plan_source: str,
        skill_source: str,
        options: dict[str, Any],
        web_human: bool = True,
        launch: Launch | None = None,
        cpus: frozenset[int] | None = None,
    ) -> None:
        self.plan = plan
        self._launch = launch or _call
        self.name = name
        self.live = live
        self.superseded = False  # a newer run owns the live state
        self._spec = {
            "plan": plan_dict,
            "skill": skill.to_dict(),
            "db": db,
            "name": name,
            "plan_source": plan_source,
            "skill_source": skill_source,
            "options": options,
            "web_human": web_human,
        }
        mp = multiprocessing.get_context("spawn")
        self._ctl_recv, self._ctl_send = mp.Pipe(duplex=False)
        self._out_recv, self._out_send = mp.Pipe(duplex=False)
        self._proc = mp.Process(
            target=_assembly_worker,
            args=(self._ctl_recv, self._out_send, self._spec),
            name=f"assembly-{name}",
            daemon=True,
        )
        self._cond = threading.Condition()
        self._state: dict[str, Any] = _starting_state(name)
        self._seq = -1
        self._replies: dict[int, str | None] = {}
        self._next_id = 0
        self._ended = False
        self._reader = threading.Thread(target=self._read, name=f"reader-{name}", daemon=True)
        self._robots = ready_robots(plan)
        self._cpus = cpus

    @property
    def status(self) -> str:
        return str(self._state["status"])

    def start(self) -> None:
        self._launch(started_on(self._cpus, self._proc.start))
        self._ctl_recv.close()  # the worker's ends
        self._out_send.close()
        self._reader.start()
        self.live.publish(assembly=self.state(), robots=self._robots)

    @property
    def active(self) -> bool:
        return not self._ended and self.status not in FINAL_STATUSES

    def pause(self) -> None:
        self._control("pause")

    def resume(self) -> None:
        self._control("resume")

    def abort(self) -> None:
        self._control("abort")

    def answer(self, confirm: bool) -> None:
        self._control("answer", confirm, what="answer")

    def join(self, timeout: float | None = None) -> None:
        if self._proc.pid is None:  # never started
            return
        self._proc.join(timeout)
        if not self._proc.is_alive():
            self._reader.join(timeout)

    def terminate(self) -> None:
        if self._proc.pid is not None and self._proc.is_alive():
            self._proc.terminate()
            self._proc.join(5.0)

    def state(self) -> dict[str, Any]:
        """What ``GET /api/assembly`` answers (the worker's latest state)."""
        return self._state

    def _control(self, command: str, arg: Any = None, *, what: str | None = None) -> None:
        with self._cond:
            if not self.active:
                if command == "answer":
                    raise ConfigurationError("no step is waiting for the operator")
                raise ConfigurationError(f"cannot {what or command}: the assembly is {self.status}")
            self._next_id += 1
            req_id = self._next_id
            try:
                self._ctl_send.send((req_id, command, arg))
            except (OSError, BrokenPipeError):
                raise ConfigurationError(f"cannot {command}: the assembly has ended") from None
            ok = self._cond.wait_for(
                lambda: req_id in self._replies or self._ended, CONTROL_TIMEOUT_S
            )
            if req_id in self._replies:
                error = self._replies.pop(req_id)
                if error is not None:
                    raise ConfigurationError(error)
                return
        if not ok:
            raise ConfigurationError(f"the assembly's worker did not answer {command}")
        if command == "answer":
            raise ConfigurationError("no step is waiting for the operator")
        raise ConfigurationError(f"cannot {command}: the assembly is {self.status}")

    def _take(self, seq: int, state: dict[str, Any]) -> bool:
        """Take ``state`` if it is at least as new as the one held (under the lock)."""
        if seq < self._seq:
            return False
        self._seq, self._state = seq, state
        return True

    def _publish(self, **fields: Any) -> None:
        if not self.superseded and fields:
            self.live.publish(**fields)

    def _read(self) -> None:
        while True:
            try:
                msg = self._out_recv.recv()
            except (EOFError, OSError):
                break
            kind = msg[0]
            with self._cond:
                if kind == "live":
                    fields = dict(msg[1])
                    seq = fields.pop("_seq", None)
                    if "robots" in fields:
                        self._robots = fields["robots"]
                    if "assembly" in fields:
                        state = fields.pop("assembly")
                        if seq is not None and self._take(seq, state):
                            fields["assembly"] = state  # else older than a reply shown
                    self._publish(**fields)
                elif kind == "reply":
                    _, req_id, error, seq, state = msg
                    if self._take(seq, state):
                        self._publish(assembly=state)
                    self._replies[req_id] = error
                    self._cond.notify_all()
                elif kind == "exit":
                    self._take(1 << 62, msg[1])
                    self._publish(assembly=self._state, robots=self._robots)
        self._proc.join(10.0)
        with self._cond:
            if self.status not in FINAL_STATUSES:  # the worker died
                code = self._proc.exitcode
                self._take(
                    1 << 62,
                    {
                        **self._state,
                        "status": "error",
                        "current": None,
                        "prompt": None,
                        "error": f"the assembly's worker process ended (exit code {code})",
                    },
                )
                self._publish(assembly=self._state)
            self._ended = True
            self._cond.notify_all()


class CampaignProcess(CampaignProgress):
    """A campaign in a worker process, as the server sees it (the API of
    :class:`~timbertwin.server.runner.CampaignRun`)."""

    def __init__(
        self,
        *,
        skill: Any,
        db: str | None,
        options: dict[str, Any],
        launch: Launch | None = None,
        cpus: frozenset[int] | None = None,
    ) -> None:
        super().__init__(options)
        self._launch = launch or _call
        spec = {
            "skill": skill.to_dict(),
            "skill_source": "the server's campaign skill",
            "db": db,
            "options": options,
        }
        mp = multiprocessing.get_context("spawn")
        self._ctl_recv, self._ctl_send = mp.Pipe(duplex=False)
        self._out_recv, self._out_send = mp.Pipe(duplex=False)
        # not a daemon: a campaign with workers > 1 starts processes of its own
        self._proc = mp.Process(
            target=_campaign_worker,
            args=(self._ctl_recv, self._out_send, spec),
            name=f"campaign-{options.get('name')}",
        )
        self._reader = threading.Thread(target=self._read, name="campaign-reader", daemon=True)
        self._cpus = cpus

    def start(self) -> None:
        self._launch(started_on(self._cpus, self._proc.start))
        self._ctl_recv.close()
        self._out_send.close()
        self._reader.start()

    @property
    def active(self) -> bool:
        return self._reader.is_alive() or self.status == "running"

    def join(self, timeout: float | None = None) -> None:
        if self._proc.pid is None:  # never started
            return
        self._proc.join(timeout)
        if not self._proc.is_alive():
            self._reader.join(timeout)

    def terminate(self) -> None:
        """Stop the worker (the campaign resumes by its name: what is stored stays)."""
        self._ctl_send.close()  # the worker exits when it sees the server gone
        if self._proc.pid is None:
            return
        self._proc.join(5.0)
        if self._proc.is_alive():
            self._proc.terminate()
            self._proc.join(5.0)

    def _read(self) -> None:
        while True:
            try:
                msg = self._out_recv.recv()
            except (EOFError, OSError):
                break
            if msg[0] == "progress":
                self.done = int(msg[1])
            elif msg[0] == "exit":
                st = msg[1]
                self.done, self.summary, self.error = st["done"], st["summary"], st["error"]
                self.status = st["status"]
        self._proc.join(10.0)
        if self.status == "running":
            self.error = f"the campaign's worker process ended (exit code {self._proc.exitcode})"
            self.status = "error"
