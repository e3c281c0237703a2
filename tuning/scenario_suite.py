"""``omnisurf suite``: every scenario of a folder run headless, each run checked against targets;
one table and a plot of each headline metric across the scenarios.

The scenarios are read as a study's suite is (``tuning.suite.load_suite``: a folder, a list file
or one file), each with its own seed and the next ``--seeds``-1 (as ``omnisurf sweep``). ``--set``
overrides apply to every scenario, each checked with them before any run; the scenarios as they
run are written to ``OUT/scenarios/``, which the runs read.

A run passes when its figures (``analysis.metrics.compute_metrics``) meet every target
(``DEFAULT_TARGETS``, each replaced by a ``--target`` of its key); a figure a run does not have
(``null``: no contact) misses its target, and a run that could not run fails. The runs are
independent: one that fails or raises leaves the others running. Each finished run is written at
once (``runs/<name>/``, then ``suite.csv`` and ``suite.md`` again), each file whole, so a stop
leaves what finished.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from analysis.files import write_text_whole
from sim.errors import SimError
from sim.scenario import Scenario, load_scenario
from tuning.errors import TuningError
from tuning.executor import Executor, Job
from tuning.runs import RunOutcome, write_outcome
from tuning.suite import RunSpec, load_suite
from tuning.suite_table import write_tables
from tuning.suite_targets import Target, figure, metric_columns
from tuning.sweep import grid_jobs


@dataclass(frozen=True)
class SuitePlan:
    """The suite's runs, checked.

    Attributes:
        jobs: every run, scenario by scenario and seed by seed; no controller parameters.
        scenarios: files to write before the runs (with ``--set``: each scenario as it runs,
            which the runs read), path -> TOML text.
    """

    jobs: tuple[Job, ...]
    scenarios: dict[Path, str]


def plan_suite(source: Path, seeds: int, overrides: list[str], out: Path) -> SuitePlan:
    """The runs of ``source`` (a folder, a list file or a scenario) with ``seeds`` seeds each.

    Args:
        overrides: ``--set`` items (``scenario.duration=6``) over every scenario.
        out: the suite's folder, whose ``scenarios/`` the overridden scenarios go to.

    Raises:
        TuningError: a missing folder or file, a bad scenario, an override a scenario refuses,
            two runs of one name.
    """
    specs = list(load_suite(source).runs)
    scenarios: dict[Path, str] = {}
    if overrides:
        specs, scenarios = _overridden(specs, overrides, out / "scenarios")
    jobs = [job for spec in specs for job in grid_jobs(spec, [], seeds)]
    names = [spec.name for spec, _ in jobs]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise TuningError(
            f"--seeds {seeds}: run(s) {twice} come twice (a scenario listed with nearby seeds):"
            " give fewer seeds or other seeds in the list"
        )
    return SuitePlan(tuple(jobs), scenarios)


def _overridden(
    specs: list[RunSpec], overrides: list[str], folder: Path
) -> tuple[list[RunSpec], dict[Path, str]]:
    """The runs on their scenarios with the overrides applied, and those files' texts."""
    if any(item.partition("=")[0].strip() == "disturbances.seed" for item in overrides):
        raise TuningError(
            "--set disturbances.seed: the seeds are each file's own and --seeds (or a list"
            " file's PATH SEED ...)"
        )
    texts: dict[Path, str] = {}
    written: dict[Path, Path] = {}  # scenario file -> the file its runs read
    runs = []
    for spec in specs:
        if spec.path not in written:
            target = folder / spec.path.name
            if target in texts:
                raise TuningError(
                    f"--set: two scenarios named {spec.path.name} (each written as {target}):"
                    " rename one"
                )
            texts[target] = _load(spec.path, overrides, None).source
            written[spec.path] = target
        scenario = _load(spec.path, overrides, spec.seed)  # as its run will load it
        runs.append(RunSpec(spec.name, written[spec.path], spec.seed, scenario.name))
    return runs, texts


def _load(path: Path, overrides: list[str], seed: int | None) -> Scenario:
    try:
        return load_scenario(path, overrides, seed)
    except (SimError, ValueError) as exc:
        said = str(exc)  # the override's own complaint names it; a file's does not
        what = said if said.startswith("--set") else f"--set on {path}: {said}"
        raise TuningError(what) from None


def judge(
    spec: RunSpec, outcome: RunOutcome, targets: dict[str, Target], columns: list[str]
) -> dict[str, Any]:
    """A run's row: scenario, seed, the figures of ``columns``, PASS or FAIL and why.

    ``failed`` lists the missed targets (``force_rmse_n>1.3``), or ``error`` for a run that
    could not run (its ``error`` says why).
    """
    m = outcome.metrics
    row: dict[str, Any] = {"run": spec.name, "scenario": spec.path.stem, "seed": spec.seed}
    row.update({key: figure(m, key) for key in columns})
    row["wall_s"] = outcome.where.get("wall_s")
    if outcome.error or not m:
        failed = ["error"]
    else:
        failed = [t.failure(figure(m, k)) for k, t in targets.items() if t.missed(figure(m, k))]
    row["result"] = "FAIL" if failed else "PASS"
    row["failed"] = failed
    row["error"] = outcome.error or ("" if m else "the run gave no metrics")
    return row


@dataclass(frozen=True)
class SuiteResult:
    """What a suite ran: ``rows`` of the finished runs in the plan's order, of ``total``;
    ``stopped``: Ctrl-C came first."""

    rows: list[dict[str, Any]]
    total: int
    stopped: bool


def run_suite(
    out: Path,
    plan: SuitePlan,
    targets: dict[str, Target],
    executor: Executor,
    at_once: int,
    on_done: Callable[[dict[str, Any], int, int], None] | None = None,
) -> SuiteResult:
    """Runs the plan into ``out`` and returns the rows; a KeyboardInterrupt stops it (the
    executor kills its running workers) and returns what finished.

    Args:
        at_once: the executor's runs at once, to find which run a dead worker had.
        on_done: called with each finished run's row, how many are done and the total.
    """
    for path, text in plan.scenarios.items():
        path.parent.mkdir(parents=True, exist_ok=True)
        write_text_whole(path, text)
    columns = metric_columns(targets)
    rows: list[dict[str, Any] | None] = [None] * len(plan.jobs)

    def finished() -> list[dict[str, Any]]:
        return [r for r in rows if r is not None]

    def finish(index: int, outcome: RunOutcome) -> None:
        spec = plan.jobs[index][0]
        _write_run(outcome, out / "runs" / spec.name)
        row = rows[index] = judge(spec, outcome, targets, columns)
        done = finished()
        write_tables(out, done, columns, targets, len(rows))
        if on_done is not None:
            on_done(row, len(done), len(rows))

    try:
        _run_all(list(plan.jobs), executor, at_once, finish)
    except KeyboardInterrupt:
        write_tables(out, finished(), columns, targets, len(rows))
        return SuiteResult(finished(), len(rows), stopped=True)
    write_tables(out, finished(), columns, targets, len(rows))
    return SuiteResult(finished(), len(rows), stopped=False)


def _run_all(
    jobs: list[Job], executor: Executor, at_once: int, finish: Callable[[int, RunOutcome], None]
) -> None:
    """Runs every job, ``finish`` called as each ends; a run that kills its worker (or raises,
    in this process) is found and given an error, and the others run on."""
    left = list(range(len(jobs)))
    while left:
        done: set[int] = set()
        outcomes = executor.map([jobs[i] for i in left])
        try:
            while True:
                try:
                    k, outcome = next(outcomes)
                except StopIteration:
                    return
                except Exception:  # a worker died, or a run raised here: map says not whose
                    break
                finish(left[k], outcome)
                done.add(left[k])
        finally:  # a stop (or a death) kills the running workers
            close = getattr(outcomes, "close", None)
            if close is not None:
                close()
        left = [i for i in left if i not in done]
        # The executor hands jobs out in order, so the dead run is among the first ones left:
        # each runs alone, where a death is its own; the rest go on at once as before.
        for i in left[:at_once]:
            finish(i, _run_alone(executor, jobs[i]))
        left = left[at_once:]


def _run_alone(executor: Executor, job: Job) -> RunOutcome:
    spec, params = job
    try:
        return executor.run(spec, params)
    except Exception as exc:  # whatever one run raises is that run's row, never the suite's
        return RunOutcome(spec.name, {}, error=f"{spec.name}: {type(exc).__name__}: {exc}")


def _write_run(outcome: RunOutcome, folder: Path) -> None:
    """``write_outcome`` into a fresh folder put in place whole."""
    fresh = folder.with_name(f".{folder.name}.partial")
    shutil.rmtree(fresh, ignore_errors=True)
    try:
        write_outcome(outcome, fresh)
    except BaseException:
        shutil.rmtree(fresh, ignore_errors=True)
        raise
    if folder.exists():
        shutil.rmtree(folder)
    os.replace(fresh, folder)
