"""The suite command: every scenario of a folder, headless and in parallel, against targets."""

from __future__ import annotations

import os
from pathlib import Path

import typer

from omnisurf_cli.app import app, cannot_write
from omnisurf_cli.tune_commands import WORLD_HELP, _check_world

TARGET_HELP = (
    "KEY<=VALUE or KEY>=VALUE a run must meet, a metric of metrics.json, repeatable; it replaces "
    "the key's default (contact_losses<=0, force_rmse_n<=1.3, force_peak_abs_error_n<=6, "
    "tilt_rms_deg<=2, tilt_max_deg<=8, faults<=0); KEY<=inf drops it."
)


@app.command("suite")
def suite(
    folder: Path = typer.Argument(
        ...,
        metavar="DIR",
        help="A folder of scenario TOMLs (each *.toml in it), a list file (PATH [SEED ...] a "
        "line) or a scenario.",
    ),
    out: Path = typer.Option(..., "--out", help="Output directory (created)."),
    seeds: int = typer.Option(1, "--seeds", min=1, help="Seeds per scenario: its own and next."),
    jobs: int | None = typer.Option(
        None, "--jobs", min=1, help="Runs at once, each a process (default: this machine's CPUs)."
    ),
    set_: list[str] = typer.Option(
        [], "--set", help="Override a key of every scenario: key=value (TOML value)."
    ),
    target: list[str] = typer.Option([], "--target", help=TARGET_HELP),
    world: str = typer.Option("process", "--world", help=WORLD_HELP),
) -> None:
    """Runs a folder of scenarios headless, checked against targets.

    Each scenario with --seeds seeds, --jobs at once. Prints a row per run
    (the figures, PASS or FAIL and the missed targets) and a summary, and
    writes OUT/suite.csv, OUT/suite.md (the table in Markdown),
    OUT/suite_<METRIC>.png (each metric across the scenarios, its target a
    line) and each run's metrics in OUT/runs/. Exit 0 when every run passes,
    1 when one fails or OUT cannot be written, 2 on bad input. docs/scenarios.md.
    """
    # lazy: MuJoCo and matplotlib only for this command
    from tuning.errors import TuningError
    from tuning.executor import LocalExecutor
    from tuning.scenario_suite import plan_suite, run_suite
    from tuning.study import DirLock
    from tuning.suite_plots import write_plots
    from tuning.suite_table import format_table, progress_line, summary
    from tuning.suite_targets import metric_columns, parse_targets

    out = out.resolve()
    try:
        targets = parse_targets(target)
        _check_world(world)
        plan = plan_suite(folder, seeds, set_, out)
        lock = DirLock(out)
    except TuningError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    cpus = getattr(os, "process_cpu_count", os.cpu_count)() or 1
    at_once = min(jobs or cpus, len(plan.jobs))
    typer.echo(f"suite: {len(plan.jobs)} runs, {at_once} at once", err=True)
    executor = LocalExecutor(at_once, world)
    try:
        result = run_suite(
            out,
            plan,
            targets,
            executor,
            at_once,
            lambda row, done, total: typer.echo(progress_line(row, done, total), err=True),
        )
        if not result.stopped:
            plots = write_plots(out, result.rows, metric_columns(targets), targets)
    except OSError as exc:
        cannot_write(out, exc, "the runs are deterministic: run the suite again")
    finally:
        executor.close()
        lock.close()
    typer.echo(format_table(result.rows, metric_columns(targets)))
    typer.echo(summary(result.rows, result.total))
    if result.stopped:
        typer.echo(
            f"stopped after {len(result.rows)} of {result.total} runs: {out}/suite.csv and"
            " suite.md hold those",
            err=True,
        )
        raise typer.Exit(130)
    typer.echo(f"wrote {out}/suite.csv, suite.md and {len(plots)} plot(s)", err=True)
    if any(row["result"] != "PASS" for row in result.rows):
        raise typer.Exit(1)
