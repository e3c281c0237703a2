"""The study's answer and how honest it is: the best trial, and the best parameters next to the
defaults on the tuning runs and on held-out runs the tuner never saw.

The best trial is the feasible complete trial with the lowest weighted score (``--multi``:
the Pareto front's trial with the lowest weighted score; the report lists the whole front).
Its figures on the tuning runs are the trial's own, as stored with it (the runs are
deterministic for a seed); the defaults (each scenario as written, its own ``[controller]``)
on the tuning runs, and both on the held-out runs, are run once more here, into
``DIR/eval/defaults/`` and ``DIR/eval/best/``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import optuna
from optuna.trial import FrozenTrial, TrialState

from tuning.executor import Executor, Job
from tuning.runs import read_metrics, write_outcome
from tuning.scoring import (
    OBJECTIVES,
    RunScore,
    Summary,
    feasible,
    score_run,
    summarize,
    weighted,
)
from tuning.space import Space
from tuning.suite import Suite
from tuning.trial_loop import RUN_ATTR


def feasible_trials(study: optuna.Study) -> list[FrozenTrial]:
    """Complete trials whose constraints all hold."""
    return [
        t for t in study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)) if feasible(t)
    ]


def trial_score(trial: FrozenTrial, weights: dict[str, float]) -> float:
    """A complete trial's weighted score (its value, or the weighted sum of its three)."""
    values = trial.values
    if len(values) == 1:
        return float(values[0])
    return weighted(dict(zip(OBJECTIVES, values, strict=True)), weights)


def best_trial(study: optuna.Study, weights: dict[str, float]) -> FrozenTrial | None:
    """The feasible complete trial of lowest weighted score (None: no feasible trial)."""
    trials = feasible_trials(study)
    return min(trials, key=lambda t: (trial_score(t, weights), t.number), default=None)


def pareto_front(study: optuna.Study) -> list[FrozenTrial]:
    """The feasible trials no other feasible trial beats on all three objectives."""
    trials = [t for t in feasible_trials(study) if len(t.values) > 1]
    return [
        t
        for t in trials
        if not any(
            all(a <= b for a, b in zip(o.values, t.values, strict=True)) and o.values != t.values
            for o in trials
        )
    ]


def recorded_summary(trial: FrozenTrial, suite: Suite, weights: dict[str, float]) -> Summary:
    """A trial's figures on the suite's runs, from what it stored."""
    runs = []
    for spec in suite.runs:
        record: dict[str, Any] = trial.user_attrs[RUN_ATTR + spec.name]
        figures = {k: record[k] for k in OBJECTIVES}
        runs.append(RunScore(spec.name, figures, record["contact_losses"], record["faults"]))
    return summarize(runs, weights)


@dataclass(frozen=True)
class Evaluation:
    """The four columns of the report: tuning and held-out runs, defaults and best."""

    tuning_defaults: Summary
    tuning_best: Summary | None
    holdout_defaults: Summary | None
    holdout_best: Summary | None


def evaluate(
    out: Path,
    space: Space,
    suite: Suite,
    holdout: Suite | None,
    best: FrozenTrial | None,
    executor: Executor,
) -> Evaluation:
    """Runs what the report needs beyond the study (module docstring) on ``executor``."""
    jobs: list[Job] = [(spec, {}) for spec in suite.runs]
    folders = [out / "eval" / "defaults" / spec.name for spec in suite.runs]
    held = holdout.runs if holdout is not None else ()
    for spec in held:
        jobs.append((spec, {}))
        folders.append(out / "eval" / "defaults" / spec.name)
        if best is not None:
            jobs.append((spec, dict(best.params)))
            folders.append(out / "eval" / "best" / spec.name)
    scores: dict[Path, RunScore] = {}
    for index, outcome in executor.map(jobs):
        write_outcome(outcome, folders[index])
        if outcome.error:
            raise RuntimeError(outcome.error)
        scores[folders[index]] = score_run(outcome.name, read_metrics(folders[index]))

    def column(kind: str, runs: Any) -> Summary:
        return summarize([scores[out / "eval" / kind / s.name] for s in runs], space.weights)

    return Evaluation(
        tuning_defaults=column("defaults", suite.runs),
        tuning_best=recorded_summary(best, suite, space.weights) if best is not None else None,
        holdout_defaults=column("defaults", held) if held else None,
        holdout_best=column("best", held) if held and best is not None else None,
    )
