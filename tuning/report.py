"""The study's report (``DIR/report.md``, also printed) and its ``DIR/best.toml``.

The report puts the best parameters' figures next to the defaults' on the tuning runs and on
the held-out runs, and says in words which is better on each: a tuning that is better on the
runs it was tuned on and worse on the held-out ones is reported as worse there.

``best.toml`` holds the tuned keys only, as a ``[controller]`` table: a scenario's
``[controller]`` takes it as it is, ``omnisurf controller --config FILE`` loads it
(``controller.params.load_params_file``, checked here over the defaults and over every
scenario's own parameters), and the console's tuning panel sends it as one parameter change.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import optuna
import tomli_w
from optuna.trial import FrozenTrial, TrialState

from analysis.files import write_text_whole
from controller.errors import ParameterError
from controller.params import ControllerParams, load_params_file
from tuning.errors import TuningError
from tuning.evaluation import Evaluation, pareto_front, trial_score
from tuning.scoring import CONSTRAINTS, OBJECTIVES, RunScore, Summary, feasible, weighted
from tuning.space import Space
from tuning.suite import Suite

ROWS = (
    ("force_rmse_n", "force RMSE [N]"),
    ("force_peak_abs_error_n", "peak force error [N]"),
    ("tilt_rms_deg", "tilt RMS [°]"),
)


def nest(params: dict[str, Any]) -> dict[str, Any]:
    """``{"admittance.damping": 88.0}`` -> ``{"admittance": {"damping": 88.0}}``."""
    table: dict[str, Any] = {}
    for key, value in params.items():
        node = table
        *heads, leaf = key.split(".")
        for head in heads:
            node = node.setdefault(head, {})
        node[leaf] = value
    return table


def write_best(out: Path, trial: FrozenTrial, score: float, bases: dict[Path, Any]) -> Path:
    """``out/best.toml`` of a trial's parameters, checked with ``load_params_file``.

    Raises:
        TuningError: the file would not load over the defaults or a scenario's parameters.
    """
    path = out / "best.toml"
    head = (
        f"# omnisurf tune: trial {trial.number}, score {score:.6g}.\n"
        "# A [controller] table: a scenario takes it as it is; so do\n"
        "# `omnisurf controller --config best.toml` and the console's tuning panel.\n"
    )
    write_text_whole(path, head + tomli_w.dumps({"controller": nest(dict(trial.params))}))
    for where, base in [("the defaults", ControllerParams()), *bases.items()]:
        try:
            load_params_file(path, base)
        except ParameterError as exc:
            raise TuningError(f"{path} does not load over {where}: {exc}") from None
    return path


def _cell(value: float | int | None, digits: int = 3) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "–"
    return f"{value:.{digits}f}" if isinstance(value, float) else str(value)


def _rows(columns: list[Summary | None]) -> list[str]:
    lines = []
    for key, label in ROWS:
        lines.append(f"| {label} | " + " | ".join(_cell(_mean(c, key)) for c in columns) + " |")
    for key in CONSTRAINTS:
        cells = [_cell(c.constraints[key]) if c is not None else "–" for c in columns]
        lines.append(f"| {key.replace('_', ' ')} | " + " | ".join(cells) + " |")
    cells = [_cell(c.score) if c is not None else "–" for c in columns]
    lines.append("| **score** (weighted) | " + " | ".join(cells) + " |")
    return lines


def _mean(summary: Summary | None, key: str) -> float | None:
    return None if summary is None else summary.means[key]


def verdict(what: str, defaults: Summary | None, best: Summary | None) -> str:
    """One sentence: better, worse or equal on ``what``, and infeasibility said first."""
    if defaults is None or best is None:
        return f"- {what}: not measured."
    if not best.feasible:
        return f"- {what}: the tuned parameters are **infeasible** here ({best.constraints})."
    if not defaults.feasible:
        return f"- {what}: the defaults are infeasible here, the tuned parameters are not."
    change = (best.score - defaults.score) / defaults.score * 100 if defaults.score else 0.0
    if best.score == defaults.score:
        return (
            f"- {what}: the tuned parameters score **the same** as the defaults ({best.score:.3f})."
        )
    word = "better" if best.score < defaults.score else "worse"
    return (
        f"- {what}: the tuned parameters are **{word}** than the defaults "
        f"(score {best.score:.3f} vs {defaults.score:.3f}, {change:+.1f} %)."
    )


def render(
    study: optuna.Study,
    space: Space,
    suite: Suite,
    holdout: Suite | None,
    best: FrozenTrial | None,
    evaluation: Evaluation,
    notes: list[str],
) -> str:
    """The report's Markdown."""
    trials = study.get_trials(deepcopy=False)
    count = {s.name.lower(): sum(t.state == s for t in trials) for s in TrialState}
    infeasible = sum(1 for t in trials if t.state == TrialState.COMPLETE and not feasible(t))
    weights = " + ".join(f"{w:g}·{k}" for k, w in space.weights.items() if w)
    lines = [
        f"# Tuning report: {study.study_name}",
        "",
        f"{len(trials)} trials: {count['complete']} complete ({infeasible} infeasible), "
        f"{count['pruned']} pruned, {count['fail']} failed, {count['running']} running.",
        f"Tuning runs: {', '.join(suite.names())}.",
        f"Held-out runs (never seen by the tuner): "
        f"{', '.join(holdout.names()) if holdout is not None else 'none'}.",
        f"Score: mean over the runs of {weights} (lower is better); a contact loss, a fault or "
        "a run without contact makes a trial infeasible.",
        "",
        "| | tuning: defaults | tuning: best | held-out: defaults | held-out: best |",
        "|---|---:|---:|---:|---:|",
        *_rows(
            [
                evaluation.tuning_defaults,
                evaluation.tuning_best,
                evaluation.holdout_defaults,
                evaluation.holdout_best,
            ]
        ),
        "",
        verdict("On the tuning runs", evaluation.tuning_defaults, evaluation.tuning_best),
        verdict("On the held-out runs", evaluation.holdout_defaults, evaluation.holdout_best),
        "",
    ]
    if best is None:
        lines += [
            "No feasible trial: every complete trial lost contact, faulted or had a run without"
            " contact; no best.toml is written.",
            "",
        ]
    else:
        lines += [
            f"## Best parameters (trial {best.number}, score "
            f"{trial_score(best, space.weights):.4f})",
            "",
            "| parameter | searched | default | best |",
            "|---|---|---:|---:|",
        ]
        defaults = _defaults(space)
        for key, described in space.describe().items():
            lines.append(f"| `{key}` | {described} | {defaults[key]} | {_fmt(best.params[key])} |")
        lines.append("")
    if study.directions and len(study.directions) > 1:
        front = pareto_front(study)
        lines += [f"## Pareto front ({len(front)} feasible trials)", ""]
        lines.append("| trial | " + " | ".join(OBJECTIVES) + " |")
        lines.append("|---:|" + "---:|" * len(OBJECTIVES))
        for t in sorted(front, key=lambda t: t.values[0]):
            lines.append(f"| {t.number} | " + " | ".join(f"{v:.3f}" for v in t.values) + " |")
        lines.append("")
    lines += _per_run(evaluation, holdout, space.weights)
    if notes:
        lines += ["## Notes", "", *[f"- {n}" for n in notes], ""]
    return "\n".join(lines)


def _per_run(evaluation: Evaluation, holdout: Suite | None, weights: dict[str, float]) -> list[str]:
    lines = [
        "## Per run (score; defaults → best)",
        "",
        "| run | set | defaults | best |",
        "|---|---|---:|---:|",
    ]
    pairs: list[tuple[str, Summary | None, Summary | None]] = [
        ("tuning", evaluation.tuning_defaults, evaluation.tuning_best)
    ]
    if holdout is not None:
        pairs.append(("held-out", evaluation.holdout_defaults, evaluation.holdout_best))
    for label, defaults, best in pairs:
        if defaults is None:
            continue
        tuned = {r.name: r for r in best.runs} if best is not None else {}
        for run in defaults.runs:
            mine = tuned.get(run.name)
            lines.append(
                f"| {run.name} | {label} | {_run_cell(run, weights)} | "
                f"{_run_cell(mine, weights) if mine is not None else '–'} |"
            )
    return [*lines, ""]


def _run_cell(run: RunScore, weights: dict[str, float]) -> str:
    if not run.in_contact:
        return "no contact"
    figures = {k: float(v) for k, v in run.figures.items() if v is not None}
    text = f"{weighted(figures, weights):.3f}"
    if run.contact_losses or run.faults:
        text += f" ({run.contact_losses} losses, {run.faults} faults)"
    return text


def _defaults(space: Space) -> dict[str, str]:
    out = {}
    for key in space.keys:
        value: Any = ControllerParams()
        for part in key.split("."):
            value = getattr(value, part)
        out[key] = _fmt(value)
    return out


def _fmt(value: Any) -> str:
    return f"{value:.5g}" if isinstance(value, float) else str(value)
