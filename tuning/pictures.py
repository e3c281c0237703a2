"""The study's pictures, drawn by ``optuna.visualization.matplotlib`` into DIR:

- ``history.png``: the score of every trial and the best so far;
- ``pareto.png`` (``--multi``): the three objectives of the feasible and infeasible trials;
- ``importances.png``: how much of the score's variance each parameter explains (fANOVA);
- ``slice.png``: the score against each parameter.

A picture the study cannot have yet (importances need two complete trials with different
values) is left out with the reason, which the report lists.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # files only, never a window

import matplotlib.pyplot as plt  # noqa: E402
import optuna  # noqa: E402
from matplotlib.ticker import FuncFormatter, LogLocator  # noqa: E402
from optuna.trial import FrozenTrial, TrialState  # noqa: E402
from optuna.visualization import matplotlib as ovm  # noqa: E402

from analysis.files import write_figure
from tuning.evaluation import trial_score  # noqa: E402
from tuning.scoring import OBJECTIVES  # noqa: E402


def write_pictures(study: optuna.Study, out: Path, weights: dict[str, float]) -> list[str]:
    """Draws the pictures into ``out``; returns a note for each one left out."""
    multi = len(study.directions) > 1
    complete = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))

    def score(t: FrozenTrial) -> float:
        return trial_score(t, weights)

    target: Callable[[FrozenTrial], float] | None = score if multi else None
    name = "score"
    plots: dict[str, Callable[[], Any]] = {
        "history.png": lambda: ovm.plot_optimization_history(
            study, target=target, target_name=name
        ),
        "importances.png": lambda: ovm.plot_param_importances(
            study, target=target, target_name=name
        ),
        "slice.png": lambda: ovm.plot_slice(study, target=target, target_name=name),
    }
    if multi:
        plots["pareto.png"] = lambda: ovm.plot_pareto_front(study, target_names=list(OBJECTIVES))
    notes = []
    for file, draw in plots.items():
        if not complete:
            notes.append(f"{file}: no complete trial yet")
            continue
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # "experimental" and sampling notes
                drawn = draw()
        except (ValueError, RuntimeError, ZeroDivisionError) as exc:
            notes.append(f"{file}: not drawn: {exc}")
            continue
        figure = _figure(drawn)
        panels = len(complete[-1].params) if file == "slice.png" else 1
        figure.set_size_inches(max(8.0, 3.6 * panels + 1.5), 5.0, forward=True)
        for axes in figure.axes:
            if axes.get_xscale() == "log":  # 1, 2, 5 a decade, as plain numbers: no overlap
                plain = FuncFormatter(lambda v, _: f"{v:g}")
                axes.xaxis.set_major_formatter(plain)
                axes.xaxis.set_minor_locator(LogLocator(subs=(2.0, 5.0)))
                axes.xaxis.set_minor_formatter(plain)
        if file != "slice.png":  # the slice plot's colour bar has its own place
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                figure.tight_layout()
        write_figure(out / file, figure, 110)
        plt.close(figure)
    return notes


def _figure(drawn: Any) -> Any:
    """The Figure of what a plot function returned (one Axes, or an array of them)."""
    first = drawn.flat[0] if hasattr(drawn, "flat") else drawn
    return first.figure
