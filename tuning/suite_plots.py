"""A suite's plots: ``suite_<metric>.png`` per metric column, the figure of each scenario (a bar,
or a dot per run and a bar for the mean when a scenario ran with several seeds), with the
metric's target as a dashed line; a run that misses it is red, a run without the figure is
marked under its scenario.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # files only, never a window

import matplotlib.pyplot as plt  # noqa: E402

from analysis.files import write_figure
from tuning.suite_targets import Target  # noqa: E402

PASS_COLOUR = "tab:blue"
MISS_COLOUR = "tab:red"
MEAN_LABEL = "mean over the seeds"


def write_plots(
    out: Path, rows: list[dict[str, Any]], columns: list[str], targets: dict[str, Target]
) -> list[Path]:
    """Draws ``out/suite_<metric>.png`` for each metric of ``columns``; returns the paths."""
    scenarios = list(dict.fromkeys(r["scenario"] for r in rows))
    by_scenario = {s: [r for r in rows if r["scenario"] == s] for s in scenarios}
    several = any(len(runs) > 1 for runs in by_scenario.values())
    paths = []
    for metric in columns:
        target = targets.get(metric)
        figure, axes = plt.subplots(figsize=(max(6.0, 0.7 * len(scenarios) + 2.0), 4.2))
        for x, runs in enumerate(by_scenario.values()):
            _draw_scenario(axes, x, runs, metric, target, several)
        if target is not None and math.isfinite(target.limit):
            axes.axhline(
                target.limit, color=MISS_COLOUR, linestyle="--", label=f"target {target.text()}"
            )
        if axes.get_legend_handles_labels()[0]:
            axes.legend(fontsize=8, loc="best")
        axes.set_xticks(range(len(scenarios)), scenarios, rotation=30, ha="right", fontsize=8)
        axes.set_xlim(-0.6, len(scenarios) - 0.4)
        axes.set_ylabel(metric)
        axes.grid(axis="y", alpha=0.3)
        missed = sum(1 for r in rows if _misses(r, metric, target))
        tail = f", {missed} missing the target" if target is not None else ""
        axes.set_title(f"{metric} across {len(scenarios)} scenarios ({len(rows)} runs{tail})")
        figure.tight_layout()
        path = out / f"suite_{metric}.png"
        write_figure(path, figure, 100)
        plt.close(figure)
        paths.append(path)
    return paths


def _draw_scenario(
    axes: Any,
    x: int,
    runs: list[dict[str, Any]],
    metric: str,
    target: Target | None,
    several: bool,
) -> None:
    values = [r[metric] for r in runs if r[metric] is not None]
    colours = [
        MISS_COLOUR if _misses(r, metric, target) else PASS_COLOUR
        for r in runs
        if r[metric] is not None
    ]
    if len(values) < len(runs):  # a run without the figure: an error, or no contact
        axes.annotate(
            f"{len(runs) - len(values)} n/a",
            (x, 0.0),
            xycoords=("data", "axes fraction"),
            xytext=(0, 3),
            textcoords="offset points",
            ha="center",
            fontsize=7,
            color=MISS_COLOUR,
        )
    if not values:
        return
    if several:
        mean = sum(values) / len(values)
        drawn = any(c.get_label() == MEAN_LABEL for c in axes.containers)
        label = "_mean" if drawn else MEAN_LABEL  # one entry in the legend
        axes.bar(x, mean, width=0.6, color="0.85", zorder=1, label=label)
        axes.scatter([x] * len(values), values, s=18, c=colours, zorder=2)
    else:
        axes.bar(x, values[0], width=0.6, color=colours[0], zorder=1)


def _misses(row: dict[str, Any], metric: str, target: Target | None) -> bool:
    return target is not None and target.missed(row.get(metric))
