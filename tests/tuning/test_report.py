"""The study's answer: only feasible trials can be best, the Pareto front keeps the trials no
other beats on all three objectives, a tuning worse than the defaults on the held-out runs is
called worse, and best.toml loads as the controller's parameters."""

from __future__ import annotations

import tomllib
from pathlib import Path

import optuna
from optuna.distributions import FloatDistribution
from optuna.trial import create_trial

from controller.params import ControllerParams, load_params_file
from tuning.evaluation import best_trial, pareto_front
from tuning.report import verdict, write_best
from tuning.scoring import DEFAULT_WEIGHTS, RunScore, score_run, summarize

DIST = {"admittance.damping": FloatDistribution(40.0, 200.0, log=True)}


def _trial(values: list[float], losses: float = 0.0, damping: float = 90.0) -> object:
    return create_trial(
        params={"admittance.damping": damping},
        distributions=DIST,
        values=values,
        system_attrs={
            "constraints:contact_losses": losses,
            "constraints:faults": 0.0,
            "constraints:runs_without_contact": 0.0,
        },
    )


def test_an_infeasible_trial_is_never_the_best_however_low_its_score() -> None:
    study = optuna.create_study()
    study.add_trials(
        [
            _trial([1.0], losses=1.0),
            _trial([2.5]),
            _trial([2.0]),
        ]
    )
    best = best_trial(study, DEFAULT_WEIGHTS)
    assert best is not None and best.values == [2.0]


def test_the_pareto_front_drops_dominated_and_infeasible_trials() -> None:
    study = optuna.create_study(directions=["minimize"] * 3)
    study.add_trials(
        [
            _trial([1.0, 4.0, 2.0]),
            _trial([1.2, 3.0, 2.0]),
            _trial([1.3, 4.5, 2.5]),  # dominated by the first
            _trial([0.5, 1.0, 1.0], losses=2.0),  # beats all, lost contact
        ]
    )
    front = sorted(t.values[0] for t in pareto_front(study))
    assert front == [1.0, 1.2]


def test_a_tuning_worse_on_the_held_out_runs_is_called_worse() -> None:
    def run(rmse: float) -> RunScore:
        return RunScore(
            "r", {"force_rmse_n": rmse, "force_peak_abs_error_n": 4.0, "tilt_rms_deg": 1.0}, 0, 0
        )

    defaults = summarize([run(1.0)], DEFAULT_WEIGHTS)
    tuned = summarize([run(1.4)], DEFAULT_WEIGHTS)
    text = verdict("On the held-out runs", defaults, tuned)
    assert "**worse**" in text and "+16.0 %" in text  # 2.9 against 2.5
    lost = summarize([RunScore("r", dict(run(1.0).figures), 1, 0)], DEFAULT_WEIGHTS)
    assert "**infeasible**" in verdict("On the held-out runs", defaults, lost)


def test_a_run_without_contact_is_scored_as_such() -> None:
    score = score_run("r", {"force_rmse_n": None, "tilt_rms_deg": None, "contact_losses": 0})
    assert not score.in_contact and not score.feasible
    summary = summarize([score], DEFAULT_WEIGHTS)
    assert summary.constraints["runs_without_contact"] == 1 and not summary.feasible


def test_best_toml_is_a_controller_table_load_params_file_takes(tmp_path: Path) -> None:
    study = optuna.create_study()
    study.add_trial(_trial([2.0], damping=123.25))
    path = write_best(tmp_path, study.trials[0], 2.0, {})
    assert tomllib.loads(path.read_text()) == {"controller": {"admittance": {"damping": 123.25}}}
    assert load_params_file(path, ControllerParams()).admittance.damping == 123.25
