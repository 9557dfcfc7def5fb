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
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

#: how much ``timbertwin serve`` lowers its own priority (nice increment; 0: not at all)
DEFAULT_SERVER_NICE = 10

_TASKS = "/proc/self/task"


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
