"""Trials at once: K worker processes of this machine on the shared storage (``--workers``), or
K threads of this process each driving Ray tasks (``--ray``), or one thread running here.

Each worker opens the storage itself and runs ``tuning.trial_loop.worker_loop``. A worker
process dies with its parent (``tuning.executor.die_with_parent``): a SIGKILL of
``omnisurf tune`` stops every worker, and the next start finds their trials RUNNING and redoes
them (``tuning.study.recover``). SIGTERM or SIGINT asks a worker to stop after its current run.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import sys
import threading
import warnings
from dataclasses import dataclass
from typing import Any

import optuna

from tuning.errors import ExecutorFailed
from tuning.executor import LocalExecutor, die_with_parent
from tuning.study import open_storage, open_study
from tuning.trial_loop import Runner, TuneSetup, worker_loop

EXECUTOR_FAILED = 3  # a worker process's exit code when its runs could not run


@dataclass(frozen=True)
class StudyRef:
    """How a worker finds the study: the storage (None: the journal in DIR) and the name."""

    storage_url: str | None
    name: str


def sampler_seed(seed: int | None, worker: int, trials_before: int) -> int | None:
    """A worker's own sampler seed: two workers, or a resumed study, never draw the same
    random start-up points."""
    return None if seed is None else seed + 1000 * worker + trials_before


def _process_main(
    setup: TuneSetup, ref: StudyRef, seed: int | None, parent: int, quiet: bool
) -> None:
    die_with_parent(parent)
    stop = threading.Event()

    def ask_stop(*_: Any) -> None:
        stop.set()

    signal.signal(signal.SIGTERM, ask_stop)
    signal.signal(signal.SIGINT, ask_stop)
    if quiet:
        optuna.logging.set_verbosity(optuna.logging.WARNING)
        warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
    storage = open_storage(setup.out, ref.storage_url)
    study = open_study(storage, ref.name, None, setup.multi, seed)
    try:
        worker_loop(study, setup, LocalExecutor(1, setup.world).run, stop)
    except ExecutorFailed as exc:
        print(f"error: {exc}", file=sys.stderr)  # the parent names the worker and stops
        sys.exit(EXECUTOR_FAILED)


class Workers:
    """The workers of one ``omnisurf tune``, started at once.

    Args:
        setup: the trials' setup.
        ref: the study.
        count: how many trials at once.
        seed: the sampler seed (None: random), made distinct per worker.
        trials_before: the study's trials before this start (for the seeds).
        runner: with ``study``, run the workers as threads of this process on this runner
            (Ray tasks, or runs here for one worker); without, as processes.
        study: the study whose storage the threads share.
    """

    def __init__(
        self,
        setup: TuneSetup,
        ref: StudyRef,
        count: int,
        seed: int | None,
        trials_before: int,
        runner: Runner | None = None,
        study: optuna.Study | None = None,
    ) -> None:
        self.stop = threading.Event()
        self.errors: list[BaseException] = []
        self._procs: list[multiprocessing.process.BaseProcess] = []
        self._threads: list[threading.Thread] = []
        if runner is not None:
            assert study is not None
            for i in range(count):  # each thread its own sampler (seeded apart), one storage
                s = sampler_seed(seed, i, trials_before)
                worker_study = open_study(study._storage, ref.name, None, setup.multi, s)
                thread = threading.Thread(
                    target=self._thread_main,
                    args=(worker_study, setup, runner),
                    name=f"tune-worker-{i}",
                    daemon=True,
                )
                thread.start()
                self._threads.append(thread)
            return
        context = multiprocessing.get_context("spawn")
        for i in range(count):
            proc = context.Process(
                target=_process_main,
                args=(setup, ref, sampler_seed(seed, i, trials_before), os.getpid(), True),
                name=f"tune-worker-{i}",
            )
            proc.start()
            self._procs.append(proc)

    def _thread_main(self, study: optuna.Study, setup: TuneSetup, runner: Runner) -> None:
        try:
            worker_loop(study, setup, runner, self.stop)
        except BaseException as exc:  # handed to the main thread, which reports it
            self.errors.append(exc)
            self.stop.set()

    def alive(self) -> bool:
        return any(t.is_alive() for t in self._threads) or any(p.is_alive() for p in self._procs)

    def wait(self, timeout: float) -> bool:
        """Waits up to ``timeout`` [s] for every worker to end; True when they have."""
        for t in self._threads:
            t.join(timeout)
        for p in self._procs:
            p.join(timeout)
        return not self.alive()

    def failed_processes(self) -> list[str]:
        """Worker processes that ended with an error (their exit codes)."""
        return [f"{p.name} exit {p.exitcode}" for p in self._procs if p.exitcode not in (0, None)]

    def request_stop(self) -> None:
        """Each worker stops after its current run (its trial is redone at the next start)."""
        self.stop.set()
        for p in self._procs:
            if p.is_alive() and p.pid is not None:
                os.kill(p.pid, signal.SIGTERM)

    def kill(self) -> None:
        """Ends the worker processes at once (threads end with the process)."""
        for p in self._procs:
            if p.is_alive():
                p.kill()
                p.join(5.0)
