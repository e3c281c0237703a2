"""``omnisurf sweep``: one scenario over the Cartesian grid of a few parameter values, each point
with several seeds; one table and a plot of each metric against each swept key.

``--grid admittance.damping=60,90,120`` gives a key and its values (TOML values, so
``weights="operator_base","shared_base"`` and lists ``[0.2,0.2,0.5],[0.3,0.3,0.5]`` work);
every value is checked by the controller over the scenario's own parameters before any run.
Unlike a study's space, a start-only key may be swept: each run starts with its value. The
seeds are the scenario's own and the next ones: ``--seeds 3`` on a file of seed 3 runs 3, 4, 5.

DIR gets ``runs/<index>/`` (each run's metrics and scenario as run), ``sweep.csv`` (a row per
run: the swept values, the seed, the figures) and ``sweep_<key>.png`` (each metric against that
key, every run a point, the mean over the other keys and the seeds a line).
"""

from __future__ import annotations

import csv
import io
import itertools
import math
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # files only, never a window

import matplotlib.pyplot as plt  # noqa: E402

from analysis.files import write_figure, write_text_whole
from controller.errors import ParameterError  # noqa: E402
from controller.params import ControllerParams, with_overrides  # noqa: E402
from tuning.errors import TuningError  # noqa: E402
from tuning.executor import Executor, Job  # noqa: E402
from tuning.runs import RunOutcome, write_outcome  # noqa: E402
from tuning.suite import RunSpec  # noqa: E402

METRICS = (
    "force_rmse_n",
    "force_peak_abs_error_n",
    "tilt_rms_deg",
    "contact_losses",
    "faults",
)


@dataclass(frozen=True)
class Axis:
    """One swept key and its values, in the order given."""

    key: str
    values: tuple[Any, ...]


def parse_grid(items: list[str], base: ControllerParams) -> list[Axis]:
    """``KEY=V1,V2,...`` items into axes, each value checked over ``base``.

    Raises:
        TuningError: a malformed item, a key given twice, a value the controller refuses.
    """
    if not items:
        raise TuningError("--grid: give at least one KEY=V1,V2,...")
    axes: list[Axis] = []
    for item in items:
        key, sep, raw = item.partition("=")
        key = key.strip().removeprefix("controller.")
        if not sep or not key or not raw.strip():
            raise TuningError(f"--grid {item!r}: expected KEY=V1,V2,... (controller keys)")
        if any(a.key == key for a in axes):
            raise TuningError(f"--grid {key}: given twice; give its values in one --grid")
        try:
            values = tomllib.loads(f"v = [{raw}]")["v"]
        except tomllib.TOMLDecodeError:
            raise TuningError(
                f"--grid {key}: {raw!r} is not a comma list of TOML values (strings in quotes)"
            ) from None
        if not values:
            raise TuningError(f"--grid {key}: no value")
        for value in values:
            try:
                with_overrides(base, {key: value})
            except ParameterError as exc:
                raise TuningError(
                    f"--grid {key} = {value!r}: the controller refuses it: {exc}"
                ) from None
        axes.append(Axis(key, tuple(values)))
    return axes


def grid_jobs(spec: RunSpec, axes: list[Axis], seeds: int) -> list[Job]:
    """Every point of the grid with every seed, the point's values as parameters."""
    if seeds < 1:
        raise TuningError(f"--seeds {seeds}: allowed 1 or more")
    jobs: list[Job] = []
    for point in itertools.product(*(a.values for a in axes)):
        params = {a.key: v for a, v in zip(axes, point, strict=True)}
        for k in range(seeds):
            seed = spec.seed + k
            run = RunSpec(f"{spec.name.rsplit('-s', 1)[0]}-s{seed}", spec.path, seed, spec.scenario)
            jobs.append((run, params))
    return jobs


def run_sweep(
    out: Path,
    jobs: list[Job],
    axes: list[Axis],
    executor: Executor,
    on_done: Callable[[int, RunOutcome], None] | None = None,
) -> list[dict[str, Any]]:
    """Runs the jobs, writes ``runs/<index>/`` and returns a row per run, in the grid's order."""
    rows: list[dict[str, Any] | None] = [None] * len(jobs)
    for index, outcome in executor.map(jobs):
        write_outcome(outcome, out / "runs" / f"{index:03d}")
        spec, params = jobs[index]
        row: dict[str, Any] = {"run": f"{index:03d}", **params, "seed": spec.seed}
        m = outcome.metrics
        for key in METRICS:
            value = m.get(key)
            row[key] = len(value) if key == "faults" and isinstance(value, list) else value
        row["error"] = outcome.error
        rows[index] = row
        if on_done is not None:
            on_done(index, outcome)
    done = [r for r in rows if r is not None]
    write_csv(out / "sweep.csv", done, axes)
    return done


def write_csv(path: Path, rows: list[dict[str, Any]], axes: list[Axis]) -> None:
    columns = ["run", *(a.key for a in axes), "seed", *METRICS, "error"]
    text = io.StringIO(newline="")
    writer = csv.DictWriter(text, fieldnames=columns)
    writer.writeheader()
    for row in rows:
        writer.writerow({k: _csv_value(row.get(k)) for k in columns})
    write_text_whole(path, text.getvalue())


def _csv_value(value: Any) -> Any:
    if isinstance(value, list):
        return " ".join(str(v) for v in value)
    return "" if value is None else value


def format_table(rows: list[dict[str, Any]], axes: list[Axis]) -> str:
    """The rows as a fixed-width table (what ``omnisurf sweep`` prints)."""
    columns = [*(a.key for a in axes), "seed", *METRICS]
    widths = [max(len(c), 10) for c in columns]
    lines = ["  ".join(c.rjust(w) for c, w in zip(columns, widths, strict=True))]
    for row in rows:
        cells = []
        for c, w in zip(columns, widths, strict=True):
            v = row.get(c)
            text = f"{v:.3f}" if isinstance(v, float) else "–" if v is None else str(v)
            cells.append(text.rjust(w))
        lines.append("  ".join(cells) + (f"  error: {row['error']}" if row.get("error") else ""))
    return "\n".join(lines)


def write_plots(out: Path, rows: list[dict[str, Any]], axes: list[Axis]) -> list[Path]:
    """``sweep_<key>.png`` per swept key: a panel per metric against that key's values."""
    paths = []
    for axis in axes:
        labels = [_label(v) for v in axis.values]
        figure, panels = plt.subplots(1, len(METRICS), figsize=(3.2 * len(METRICS), 3.4))
        for panel, metric in zip(panels, METRICS, strict=True):
            means = []
            for x, value in enumerate(axis.values):
                found = [_number(r.get(metric)) for r in rows if r.get(axis.key) == value]
                ys = [y for y in found if y is not None]
                panel.scatter([x] * len(ys), ys, s=14, alpha=0.6, color="tab:blue")
                means.append(sum(ys) / len(ys) if ys else math.nan)
            panel.plot(range(len(labels)), means, color="tab:orange", marker="o", label="mean")
            panel.set_xticks(range(len(labels)), labels, rotation=20)
            panel.set_xlabel(axis.key)
            panel.set_title(metric, fontsize=9)
            panel.grid(alpha=0.3)
        panels[0].legend(fontsize=8)
        figure.suptitle(f"sweep over {axis.key} ({len(rows)} runs)")
        figure.tight_layout()
        path = out / f"sweep_{axis.key}.png"
        write_figure(path, figure, 100)
        plt.close(figure)
        paths.append(path)
    return paths


def _number(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    return float(value) if math.isfinite(value) else None


def _label(value: Any) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)
