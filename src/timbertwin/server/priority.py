"""The control loop first: the server runs below the priority of its worker processes.

A deliberate choice of ``timbertwin serve`` (``--nice``, default
:data:`DEFAULT_SERVER_NICE`): when the CPU is short, the simulation's control loop (in
its worker process, :mod:`.worker`) keeps its share, and what waits is the server (the
API, the stream, the page). On Linux a thread's nice value is its own and is inherited
by the threads and processes that thread starts, so :func:`lower_server_priority`
first starts a *launcher* thread, which keeps the priority the server was started
with, then raises the nice value of every other thread of the process; worker
processes are started from the launcher (:meth:`Launcher.launch`), at the starting
priority. Elsewhere (no ``/proc/self/task``) nothing is changed.

The same for the CPUs (``--worker-cpus``, default ``auto``): a priority decides who
waits when a CPU is contended, but a server thread or a viewer woken on the control
loop's CPU still takes it for a moment, thousands of times a second under the stream's
load. So on a machine with at least two CPUs an assembly's worker process gets a CPU of
its own (:func:`resolve_worker_cpus`: ``auto`` is the last CPU this process may use),
from its first instruction (:func:`started_on`), and every thread of the server is
kept off it (:func:`pin_threads`); a campaign's workers may use every CPU again (they
are throughput, not a control loop).
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

from timbertwin.errors import ConfigurationError

#: how much ``timbertwin serve`` lowers its own priority (nice increment; 0: not at all)
DEFAULT_SERVER_NICE = 10

_TASKS = "/proc/self/task"


def available_cpus() -> frozenset[int]:
    """The CPUs this process may run on (all of them where Linux cannot say)."""
    if hasattr(os, "sched_getaffinity"):
        return frozenset(os.sched_getaffinity(0))
    return frozenset(range(os.cpu_count() or 1))


def resolve_worker_cpus(spec: str | None) -> frozenset[int] | None:
    """The CPUs an assembly's worker process is kept on, from ``--worker-cpus``.

    ``auto`` (the default): the last available CPU, if there are at least two (else
    None); ``none``: no pinning (None); else a comma-separated list of CPU numbers,
    each available, leaving at least one for the server. Raises
    :class:`~timbertwin.errors.ConfigurationError` with what is wrong.
    """
    spec = "auto" if spec is None else spec.strip().lower()
    if spec == "none" or not hasattr(os, "sched_setaffinity"):
        return None
    have = available_cpus()
    if spec == "auto":
        return frozenset({max(have)}) if len(have) >= 2 else None
    try:
        cpus = frozenset(int(v) for v in spec.split(",") if v.strip())
    except ValueError:
        raise ConfigurationError(
            f"--worker-cpus must be auto, none or CPU numbers like 1 or 2,3; got {spec!r}"
        ) from None
    if not cpus:
        raise ConfigurationError("--worker-cpus names no CPU")
    if not cpus <= have:
        raise ConfigurationError(
            f"--worker-cpus {sorted(cpus)}: this process may only use CPUs {sorted(have)}"
        )
    if cpus == have:
        raise ConfigurationError(
            f"--worker-cpus {sorted(cpus)} leaves no CPU for the server (it may use "
            f"{sorted(have)}); name fewer, or none"
        )
    return cpus


def pin_threads(cpus: frozenset[int]) -> None:
    """Keep every thread of this process (and what they start later) on ``cpus``."""
    tids = [int(t) for t in os.listdir(_TASKS)] if os.path.isdir(_TASKS) else [0]
    for tid in tids:
        try:
            os.sched_setaffinity(tid, cpus)
        except ProcessLookupError:  # a thread that ended meanwhile
            continue


def started_on(cpus: frozenset[int] | None, start: Callable[[], None]) -> Callable[[], None]:
    """``start`` (a ``Process.start``) run with the calling thread on ``cpus`` for the
    moment, so that the new process is on them from its first instruction (its
    interpreter's start and imports included, which would otherwise take the server's
    CPU at the worker's priority). None: ``start`` itself."""
    if cpus is None or not hasattr(os, "sched_setaffinity"):
        return start

    def run() -> None:
        before = os.sched_getaffinity(0)
        os.sched_setaffinity(0, cpus)  # 0: the calling thread, on Linux
        try:
            start()
        finally:
            os.sched_setaffinity(0, before)

    return run


class Launcher:
    """Starts worker processes from a thread that keeps the server's starting priority."""

    def __init__(self) -> None:
        self._pool = ThreadPoolExecutor(1, thread_name_prefix="worker-launcher")
        # the thread exists (and has its priority) from now on, not from the first launch
        self.native_id = self._pool.submit(threading.get_native_id).result()

    def launch(self, start: Callable[[], None]) -> None:
        """Run ``start`` (a ``Process.start``) on the launcher thread; wait for it."""
        self._pool.submit(start).result()

    def close(self) -> None:
        self._pool.shutdown(wait=False)


def lower_server_priority(increment: int) -> Launcher | None:
    """Raise the nice value of this process's threads by ``increment``, but keep a
    launcher at the old priority for the worker processes. None if nothing changed
    (``increment`` 0, or not Linux)."""
    if increment < 0:
        raise ValueError(f"the server's nice increment must be >= 0, got {increment}")
    if increment == 0 or not os.path.isdir(_TASKS):
        return None
    launcher = Launcher()
    for name in os.listdir(_TASKS):
        tid = int(name)
        if tid == launcher.native_id:
            continue
        try:
            nice = os.getpriority(os.PRIO_PROCESS, tid)
            os.setpriority(os.PRIO_PROCESS, tid, min(19, nice + increment))
        except ProcessLookupError:  # a thread that ended meanwhile
            continue
    return launcher


def thread_nice(native_id: int | None = None) -> int:
    """The nice value of a thread of this process (default: the calling thread)."""
    return os.getpriority(os.PRIO_PROCESS, native_id or threading.get_native_id())
