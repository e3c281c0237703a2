"""A trial: the suite's runs with the trial's parameters, scored, pruned, told; and the loop of
one worker, asking trials until the study has its count.

Every worker (a thread of ``omnisurf tune``, a process of ``--workers``, a thread driving Ray
tasks) runs ``worker_loop`` on a study of the shared storage. It asks a trial only under the
claim lock (``DIR/claim.lock``), after counting the trials already finished or running, so K
workers on one machine never run past ``--trials``.

In a trial the runs go one by one, in the suite's order. Each run's outputs are written to
``DIR/trials/<number>/<run>/`` and the run is scored from that ``metrics.json``. After each run
the trial reports its running mean score (single objective) and the median pruner may stop it.
A run that loses contact, faults or never touches makes the trial infeasible: the remaining
runs are skipped (nothing they give can make it feasible) and the trial is told with its
figures so far and its constraints.
"""

from __future__ import annotations

import fcntl
import math
import threading
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import optuna
import tomli_w
from optuna.trial import TrialState

from analysis.files import write_text_whole
from tuning.errors import ExecutorFailed
from tuning.runs import RunOutcome, read_metrics, write_outcome
from tuning.scoring import Summary, score_run, summarize
from tuning.space import Space
from tuning.study import ERROR_ATTR, counted
from tuning.suite import RunSpec, Suite

Runner = Callable[[RunSpec, dict[str, Any]], RunOutcome]  # (run, parameters) -> outcome
RUN_ATTR = "run:"  # a trial's user attribute per run: "run:<name>" -> its figures
STOPPED_ATTR = "stopped"  # why a trial skipped its remaining runs


@dataclass(frozen=True)
class TuneSetup:
    """What every worker needs to run trials (picklable: it goes to worker processes).

    Attributes:
        out: the study's folder (DIR).
        space: the search space.
        suite: the runs a trial is scored on.
        trials: the study's total count of trials (``--trials``).
        multi: three objectives instead of the weighted score.
        world: ``process`` or ``inline`` (``sim.headless.run_scenario``).
    """

    out: Path
    space: Space
    suite: Suite
    trials: int
    multi: bool
    world: str = "process"


def trial_folder(out: Path, number: int) -> Path:
    return out / "trials" / f"{number:04d}"


class Interrupted(Exception):
    """The worker was asked to stop between two runs (Ctrl-C, SIGTERM)."""


class RunFailed(Exception):
    """A run could not run with the trial's parameters (a combination the controller or the
    scenario refuses); the message names the run and why. The trial fails and counts."""


def run_trial(
    trial: optuna.Trial, setup: TuneSetup, runner: Runner, stop: threading.Event | None = None
) -> Summary:
    """Runs and scores one trial (module docstring).

    Raises:
        optuna.TrialPruned: the pruner stopped it.
        Interrupted: ``stop`` was set between two runs.
        RunFailed: a run could not run with these parameters.
        ExecutorFailed: the run's executor failed.
    """
    params = setup.space.suggest(trial)
    folder = trial_folder(setup.out, trial.number)
    folder.mkdir(parents=True, exist_ok=True)
    write_text_whole(folder / "params.toml", tomli_w.dumps(params))
    scores = []
    summary = summarize([], setup.space.weights)
    for step, spec in enumerate(setup.suite.runs):
        if stop is not None and stop.is_set():
            raise Interrupted(f"trial {trial.number} stopped before {spec.name}")
        try:
            outcome = runner(spec, params)
        except Exception as exc:
            raise ExecutorFailed(f"{spec.name}: {type(exc).__name__}: {exc}") from exc
        write_outcome(outcome, folder / spec.name)
        if outcome.error:
            raise RunFailed(outcome.error)
        score = score_run(spec.name, read_metrics(folder / spec.name))
        scores.append(score)
        trial.set_user_attr(RUN_ATTR + spec.name, score.as_record())
        summary = summarize(scores, setup.space.weights)
        if not score.feasible:
            trial.set_user_attr(STOPPED_ATTR, _why_infeasible(spec.name, score.as_record()))
            break
        if not setup.multi:
            trial.report(summary.score, step)
            if trial.should_prune():
                _set_constraints(trial, summary)
                raise optuna.TrialPruned(f"after {spec.name}: {summary.score:.4g}")
    _set_constraints(trial, summary)
    return summary


def _set_constraints(trial: optuna.Trial, summary: Summary) -> None:
    """The trial's constraints, once, as it is told (Optuna keeps the first value set)."""
    for key, value in summary.constraints.items():
        trial.set_constraint(key, float(value))


def _why_infeasible(name: str, record: dict[str, Any]) -> str:
    if record["contact_losses"]:
        return f"{name}: {record['contact_losses']} contact loss(es)"
    if record["faults"]:
        return f"{name}: {record['faults']} fault(s)"
    return f"{name}: no in-contact phase"


class Claim:
    """The lock under which a worker counts the trials and asks one (``DIR/claim.lock``): a file
    lock, so it holds between threads and between processes of this machine."""

    def __init__(self, out: Path) -> None:
        self.path = out / "claim.lock"

    def __enter__(self) -> Claim:
        self._file = self.path.open("a")
        fcntl.flock(self._file, fcntl.LOCK_EX)
        return self

    def __exit__(self, *exc: object) -> None:
        fcntl.flock(self._file, fcntl.LOCK_UN)
        self._file.close()


def worker_loop(
    study: optuna.Study,
    setup: TuneSetup,
    runner: Runner,
    stop: threading.Event | None = None,
) -> int:
    """Asks and runs trials until the study counts ``setup.trials`` (or ``stop`` is set).

    Returns:
        The number of trials this worker finished.
    """
    claim = Claim(setup.out)
    done = 0
    while stop is None or not stop.is_set():
        if _has_heartbeat(study):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
                optuna.storages.fail_stale_trials(study)  # a database's dead trials
        with claim:
            if counted(study) >= setup.trials:
                break
            with warnings.catch_warnings():  # this loop records the heartbeat (_Heartbeat)
                warnings.filterwarnings("ignore", message="Heartbeat of storage is supposed")
                trial = study.ask()
        beat = _Heartbeat(study, trial)
        try:
            summary = run_trial(trial, setup, runner, stop)
        except optuna.TrialPruned:
            study.tell(trial, state=TrialState.PRUNED)
        except Interrupted:
            study.tell(trial, state=TrialState.FAIL)  # not counted: its parameters rerun
            break
        except ExecutorFailed:
            study.tell(trial, state=TrialState.FAIL)  # not counted: its parameters rerun
            raise
        except RunFailed as exc:
            trial.set_user_attr(ERROR_ATTR, str(exc))
            study.tell(trial, state=TrialState.FAIL)
        except BaseException:
            study.tell(trial, state=TrialState.FAIL)
            raise
        else:
            values = summary.values(setup.multi)
            if all(math.isfinite(v) for v in values):
                study.tell(trial, values)
            else:  # no run made contact: nothing to score
                trial.set_user_attr(ERROR_ATTR, "no run had an in-contact phase")
                study.tell(trial, state=TrialState.FAIL)
        finally:
            beat.stop()
        done += 1
    return done


def _has_heartbeat(study: optuna.Study) -> bool:
    get = getattr(study._storage, "get_heartbeat_interval", None)
    return bool(get is not None and get())


class _Heartbeat:
    """Records a running trial's heartbeat in a database storage (Optuna's ``optimize`` does it
    for its own trials; ``worker_loop`` asks and tells by hand). The journal has none."""

    def __init__(self, study: optuna.Study, trial: optuna.Trial) -> None:
        self._stop = threading.Event()
        storage: Any = study._storage
        interval = getattr(storage, "get_heartbeat_interval", lambda: None)()
        self._thread = None
        if interval:
            storage.record_heartbeat(trial._trial_id)

            def beat() -> None:
                while not self._stop.wait(interval):
                    storage.record_heartbeat(trial._trial_id)

            self._thread = threading.Thread(target=beat, name="trial-heartbeat", daemon=True)
            self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(5.0)
