"""How a trial is scored from its runs' ``metrics.json`` (``analysis.metrics``).

Objectives, each the mean over the trial's runs (minimised):

- ``force_rmse_n``: RMS of the true pressing force's error over the in-contact phase [N];
- ``force_peak_abs_error_n``: the largest force error of the run [N];
- ``tilt_rms_deg``: RMS of the tool axis' angle to the true surface normal [°].

The single objective (without ``--multi``) is their weighted sum, by default
``force_rmse_n + 0.25 · force_peak_abs_error_n + 0.5 · tilt_rms_deg``: about equal parts on
the shipped scenarios (1 N of RMSE, 4-5 N of peak, 1-2° of tilt), overridable in the space's
``[objective]`` table. ``--multi`` keeps the three apart and the study finds their Pareto front.

Constraints (each trial's ``Trial.set_constraint``, Optuna 5's form of a ``constraints_func``;
feasible when each is <= 0), summed over the runs:
contact losses, faults (a fault or an E-STOP event), and runs without an in-contact phase
(the force figures do not exist). A trial with any of them is infeasible whatever its average:
a tuning that loses the surface once is not a good tuning.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from tuning.errors import TuningError

OBJECTIVES = ("force_rmse_n", "force_peak_abs_error_n", "tilt_rms_deg")
DEFAULT_WEIGHTS = {"force_rmse_n": 1.0, "force_peak_abs_error_n": 0.25, "tilt_rms_deg": 0.5}
CONSTRAINTS = ("contact_losses", "faults", "runs_without_contact")


def check_weights(raw: Any, where: str) -> dict[str, float]:
    """The objective's weights: ``DEFAULT_WEIGHTS`` with those of ``raw`` replaced.

    Raises:
        TuningError: an unknown metric or a weight that is not a finite number >= 0.
    """
    if not isinstance(raw, dict):
        raise TuningError(f"{where}: expected a table of metric = weight")
    weights = dict(DEFAULT_WEIGHTS)
    for key, value in raw.items():
        if key not in DEFAULT_WEIGHTS:
            raise TuningError(f"{where}: unknown metric {key!r}; allowed {', '.join(OBJECTIVES)}")
        if isinstance(value, bool) or not isinstance(value, int | float) or not value >= 0:
            raise TuningError(f"{where}: {key} = {value!r}: expected a number >= 0")
        weights[key] = float(value)
    if not any(weights.values()):
        raise TuningError(f"{where}: every weight is 0: nothing to minimise")
    return weights


@dataclass(frozen=True, slots=True)
class RunScore:
    """One run's share of a trial.

    Attributes:
        name: the run (``flat_short-s3``).
        figures: objective -> value (None: the run had no in-contact phase).
        contact_losses: contact losses of the run.
        faults: fault and E-STOP events of the run.
    """

    name: str
    figures: dict[str, float | None]
    contact_losses: int
    faults: int

    @property
    def in_contact(self) -> bool:
        return all(v is not None for v in self.figures.values())

    @property
    def feasible(self) -> bool:
        return self.in_contact and self.contact_losses == 0 and self.faults == 0

    def as_record(self) -> dict[str, Any]:
        """The run's figures as stored with the trial (JSON)."""
        return {**self.figures, "contact_losses": self.contact_losses, "faults": self.faults}


def score_run(name: str, metrics: Mapping[str, Any]) -> RunScore:
    """A run's figures from its metrics (``metrics.json``)."""
    figures: dict[str, float | None] = {}
    for key in OBJECTIVES:
        value = metrics.get(key)
        if isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value):
            figures[key] = float(value)
        else:  # null in metrics.json: the run had no in-contact phase
            figures[key] = None
    losses = metrics.get("contact_losses") or 0
    faults = metrics.get("faults") or []
    return RunScore(name, figures, int(losses), len(faults))


@dataclass(frozen=True, slots=True)
class Summary:
    """A set of runs summed up: the trial's objectives and constraints.

    Attributes:
        means: objective -> mean over the runs that had contact (nan: none had).
        score: the weighted sum of the means.
        constraints: ``CONSTRAINTS`` -> total over the runs (feasible when all are 0).
        runs: the runs.
    """

    means: dict[str, float]
    score: float
    constraints: dict[str, int]
    runs: tuple[RunScore, ...]

    @property
    def feasible(self) -> bool:
        return not any(self.constraints.values())

    def values(self, multi: bool) -> list[float]:
        """The trial's objective values: the score, or the three means (``--multi``)."""
        return [self.means[k] for k in OBJECTIVES] if multi else [self.score]


def summarize(runs: Sequence[RunScore], weights: Mapping[str, float]) -> Summary:
    """The runs' means, weighted score and constraint totals."""
    means = {}
    for key in OBJECTIVES:
        values = [r.figures[key] for r in runs if r.figures[key] is not None]
        means[key] = sum(v for v in values if v is not None) / len(values) if values else math.nan
    constraints = {
        "contact_losses": sum(r.contact_losses for r in runs),
        "faults": sum(r.faults for r in runs),
        "runs_without_contact": sum(not r.in_contact for r in runs),
    }
    return Summary(means, weighted(means, weights), constraints, tuple(runs))


def weighted(means: Mapping[str, float], weights: Mapping[str, float]) -> float:
    """The single objective of a set of means (``DEFAULT_WEIGHTS`` and the module docstring)."""
    return sum(weights[k] * means[k] for k in OBJECTIVES if weights[k])


def feasible(trial: Any) -> bool:
    """A finished trial's constraints all hold (a trial without any was never scored)."""
    constraints = trial.constraints
    return bool(constraints) and all(v <= 0 for v in constraints.values())
