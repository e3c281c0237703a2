"""Independent runs on this machine: in this process, or on K worker processes.

``omnisurf sweep`` and the final evaluation of ``omnisurf tune`` have runs that do not wait on
each other; ``LocalExecutor.map`` runs them and yields each outcome as it comes. The Ray
counterpart is ``tuning.ray_pool.RayExecutor``, with the same two methods.

Worker processes are started with ``spawn`` (a fresh interpreter: no copy of this process's
threads or MuJoCo state) and die with their parent (``die_with_parent``), so a SIGKILL of
``omnisurf`` leaves no worker running.
"""

from __future__ import annotations

import contextlib
import ctypes
import multiprocessing
import os
import signal
import threading
import typing
from collections.abc import Iterator, Sequence
from multiprocessing.connection import Connection, wait
from typing import Any, Protocol

from tuning.runs import RunOutcome, run_one
from tuning.suite import RunSpec

Job = tuple[RunSpec, dict[str, Any]]  # a run and the parameters it runs with
PR_SET_PDEATHSIG = 1  # linux/prctl.h


class Executor(Protocol):
    """Runs scenario runs: one, blocking (a trial's next run), or many, as they complete."""

    def run(self, spec: RunSpec, params: dict[str, Any]) -> RunOutcome: ...

    def map(self, jobs: Sequence[Job]) -> Iterator[tuple[int, RunOutcome]]: ...

    def close(self) -> None: ...


def die_with_parent(parent: int) -> None:
    """Asks the kernel to SIGKILL this process when its parent dies (Linux), and exits at once
    if the parent is already gone. An initializer of worker processes."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    except (OSError, AttributeError):  # not Linux: the world process's own check remains
        pass
    if os.getppid() != parent:
        os._exit(1)


class LocalExecutor:
    """Runs on this machine: in this process (``workers`` 1) or on ``workers`` processes.

    The processes take jobs over a pipe each, not through ``concurrent.futures``: its queues
    use named semaphores in ``/dev/shm``, which a cleaner of that folder can take from under a
    live pool (the pool then breaks), while a pipe lives only in its two processes.

    Args:
        workers: processes at once (1: this process, one run after the other).
        world: ``sim.headless`` world mode of every run.
    """

    def __init__(self, workers: int = 1, world: str = "process") -> None:
        self.workers = workers
        self.world = world
        self._procs: list[tuple[Any, Connection]] = []
        self._lock = threading.Lock()  # one caller hands out jobs at a time

    def _start(self) -> None:
        context = multiprocessing.get_context("spawn")
        while len(self._procs) < self.workers:
            mine, theirs = context.Pipe()
            # not a daemon: a run's world steps in a child process of its own
            proc = context.Process(target=_serve, args=(theirs, os.getpid()), name="omnisurf-run")
            proc.start()
            theirs.close()
            self._procs.append((proc, mine))

    def run(self, spec: RunSpec, params: dict[str, Any]) -> RunOutcome:
        if self.workers == 1:
            return run_one(spec, params, self.world)
        return next(iter(self.map([(spec, params)])))[1]

    def map(self, jobs: Sequence[Job]) -> Iterator[tuple[int, RunOutcome]]:
        """Each job's index and outcome, in the order they finish."""
        if self.workers == 1:
            for i, (spec, params) in enumerate(jobs):
                yield i, run_one(spec, params, self.world)
            return
        with self._lock:
            self._start()
            todo = list(enumerate(jobs))
            busy: dict[Connection, int] = {}
            idle = [conn for _, conn in self._procs]
            try:
                while todo or busy:
                    while todo and idle:
                        conn = idle.pop()
                        index, (spec, params) = todo.pop(0)
                        conn.send((spec, params, self.world))
                        busy[conn] = index
                    for ready in wait(list(busy)):
                        conn = typing.cast(Connection, ready)
                        try:
                            outcome = conn.recv()
                        except EOFError:
                            raise RuntimeError("a run's worker process died") from None
                        idle.append(conn)
                        yield busy.pop(conn), outcome
            finally:
                if busy:  # left early: those answers would come to the next caller
                    self._stop_all(kill=True)

    def close(self) -> None:
        self._stop_all(kill=False)

    def _stop_all(self, kill: bool) -> None:
        for proc, conn in self._procs:
            if kill:
                proc.kill()
            with contextlib.suppress(OSError):
                conn.send(None)  # the end of the jobs
            proc.join(10.0)
            if proc.is_alive():
                proc.kill()
            conn.close()
        self._procs = []


def _serve(conn: Connection, parent: int) -> None:
    """A worker process: runs the jobs it receives until it receives None."""
    die_with_parent(parent)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides when to stop
    while (job := conn.recv()) is not None:
        spec, params, world = job
        conn.send(run_one(spec, params, world))
