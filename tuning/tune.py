"""``omnisurf tune``, whole: open or resume the study, run its trials on the workers, then
evaluate the best parameters against the defaults, write the report, ``best.toml`` and the
pictures.

DIR holds everything: ``study.log`` (the journal, unless ``--storage``), ``trials/<n>/`` (each
trial's parameters and runs), ``eval/`` (the defaults and the best on every run), ``report.md``,
``best.toml`` and the PNGs. Starting again with the same DIR continues the study where it
stopped; once it has its ``--trials``, a start only evaluates and reports again.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import optuna
from optuna.trial import FrozenTrial, TrialState

from analysis.files import write_text_whole
from controller.params import ControllerParams, with_overrides
from tuning.errors import ExecutorFailed
from tuning.evaluation import Evaluation, best_trial, evaluate, feasible_trials, trial_score
from tuning.executor import Executor
from tuning.pictures import write_pictures
from tuning.report import render, write_best
from tuning.scoring import feasible
from tuning.space import Space
from tuning.study import DirLock, counted, open_storage, open_study, recover
from tuning.suite import Suite
from tuning.trial_loop import TuneSetup
from tuning.workers import StudyRef, Workers


@dataclass(frozen=True)
class Snapshot:
    """The study now, for the progress bar."""

    done: int
    target: int
    running: int
    pruned: int
    failed: int
    infeasible: int
    best_score: float | None
    best_number: int | None


@dataclass
class TuneResult:
    """What a start of ``omnisurf tune`` did."""

    study: optuna.Study
    finished: bool  # the study has its count (else it was stopped)
    best: FrozenTrial | None = None
    evaluation: Evaluation | None = None
    report: str = ""
    notes: list[str] = field(default_factory=list)
    recovered: list[int] = field(default_factory=list)
    wall_seconds: float = 0.0


def study_config(setup: TuneSetup, holdout: Suite | None) -> dict[str, Any]:
    """What a study is made for; a resumed one must match it (``tuning.study.open_study``)."""
    return {
        "space": setup.space.describe(),
        "suite": setup.suite.record(),
        "holdout": holdout.record() if holdout is not None else [],
        "weights": setup.space.weights,
        "multi": setup.multi,
    }


def snapshot(study: optuna.Study, setup: TuneSetup) -> Snapshot:
    trials = study.get_trials(deepcopy=False)
    infeasible = [t for t in trials if t.state == TrialState.COMPLETE and not feasible(t)]
    best = best_trial(study, setup.space.weights)
    return Snapshot(
        done=counted(study) - sum(t.state == TrialState.RUNNING for t in trials),
        target=setup.trials,
        running=sum(t.state == TrialState.RUNNING for t in trials),
        pruned=sum(t.state == TrialState.PRUNED for t in trials),
        failed=sum(t.state == TrialState.FAIL for t in trials),
        infeasible=len(infeasible),
        best_score=trial_score(best, setup.space.weights) if best is not None else None,
        best_number=best.number if best is not None else None,
    )


def enqueue_defaults(study: optuna.Study, space: Space) -> str:
    """Queues the controller's defaults as the study's first trial, when the space holds them,
    so the study knows where it starts from; returns a note when it does not."""
    params: dict[str, Any] = {}
    base = ControllerParams()
    for d in space.dimensions:
        value: Any = base
        for part in d.key.split("."):
            value = getattr(value, part)
        if d.kind == "choice":
            same = [
                c for c in d.choices if _field(with_overrides(base, {d.key: c}), d.key) == value
            ]
            if not same:
                return f"defaults not tried as a trial: {d.key} = {value!r} is not a choice"
            params[d.key] = same[0]
        elif d.low is not None and d.high is not None and d.low <= value <= d.high:
            params[d.key] = value
        else:
            return f"defaults not tried as a trial: {d.key} = {value!r} is outside {d.describe()}"
    study.enqueue_trial(params, user_attrs={"defaults": True})
    return ""


def _field(params: Any, key: str) -> Any:
    for part in key.split("."):
        params = getattr(params, part)
    return params


def run_study(
    setup: TuneSetup,
    holdout: Suite | None,
    executor: Executor,
    workers: int,
    remote: bool,
    storage_url: str | None = None,
    study_name: str = "omnisurf",
    seed: int | None = None,
    on_progress: Callable[[Snapshot], None] | None = None,
) -> TuneResult:
    """Runs the study to its count, then evaluates and reports (module docstring).

    Args:
        setup: the trials' setup.
        holdout: runs the tuner never sees, for the report (None: none).
        executor: runs the evaluation; with ``remote`` (Ray) the trials' runs too.
        workers: trials at once.
        remote: the trials' runs go to ``executor`` from threads of this process (Ray); else
            ``workers`` processes (one: a thread here) run them on this machine.
        storage_url: None for the journal DIR/study.log.
        study_name: the study's name in the storage.
        seed: the samplers' seed (None: random).
        on_progress: called about twice a second with the study's state.

    Raises:
        TuningError: DIR in use, a bad storage, a study of another config.
        ExecutorFailed: runs could not run on this machine or cluster; the study keeps its
            trials and the same command continues it.
        KeyboardInterrupt: stopped; the study keeps every finished trial.
    """
    started = time.perf_counter()
    lock = DirLock(setup.out)
    try:
        storage = open_storage(setup.out, storage_url, repair=storage_url is None)
        study = open_study(storage, study_name, study_config(setup, holdout), setup.multi, seed)
        result = TuneResult(study, finished=False)
        if storage_url is None:
            result.recovered = recover(study)
        if not study.get_trials(deepcopy=False) and (note := enqueue_defaults(study, setup.space)):
            result.notes.append(note)
        if counted(study) < setup.trials:
            _run_workers(
                setup,
                study,
                executor,
                workers,
                remote,
                StudyRef(storage_url, study_name),
                seed,
                on_progress,
            )
        if on_progress is not None:
            on_progress(snapshot(study, setup))
        if counted(study) < setup.trials or any(
            t.state == TrialState.RUNNING for t in study.get_trials(deepcopy=False)
        ):
            return result
        result.finished = True
        _conclude(result, setup, holdout, executor)
        result.wall_seconds = time.perf_counter() - started
        return result
    finally:
        lock.close()


def _run_workers(
    setup: TuneSetup,
    study: optuna.Study,
    executor: Executor,
    workers: int,
    remote: bool,
    ref: StudyRef,
    seed: int | None,
    on_progress: Callable[[Snapshot], None] | None,
) -> None:
    """Runs the trials on ``workers`` workers until the study has its count."""
    before = len(study.get_trials(deepcopy=False))
    in_threads = remote or workers == 1
    pool = Workers(
        setup,
        ref,
        workers,
        seed,
        before,
        runner=executor.run if in_threads else None,
        study=study if in_threads else None,
    )
    try:
        while pool.alive():
            if on_progress is not None:
                on_progress(snapshot(study, setup))
            pool.wait(0.5)
    except KeyboardInterrupt:
        pool.request_stop()
        try:
            pool.wait(120.0)
        finally:
            pool.kill()
        raise
    if pool.errors:
        raise pool.errors[0]
    if failed := pool.failed_processes():
        raise ExecutorFailed(
            f"worker process(es) stopped: {', '.join(failed)} (their errors above)"
        )


def _conclude(
    result: TuneResult, setup: TuneSetup, holdout: Suite | None, executor: Executor
) -> None:
    study = result.study
    best = best_trial(study, setup.space.weights)
    result.best = best
    try:
        result.evaluation = evaluate(setup.out, setup.space, setup.suite, holdout, best, executor)
    except Exception as exc:  # a run of the defaults or a pool process that died
        raise ExecutorFailed(f"the evaluation: {type(exc).__name__}: {exc}") from exc
    if best is not None:
        bases = dict(setup.suite.params)
        if holdout is not None:
            bases.update(holdout.params)
        write_best(setup.out, best, trial_score(best, setup.space.weights), bases)
    result.notes += write_pictures(study, setup.out, setup.space.weights)
    if not feasible_trials(study):
        result.notes.append("no feasible trial")
    result.report = render(
        study, setup.space, setup.suite, holdout, best, result.evaluation, result.notes
    )
    write_text_whole(setup.out / "report.md", result.report)
