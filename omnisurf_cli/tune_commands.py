"""Tuning commands: tune (an Optuna study over a suite) and sweep (a grid over one scenario)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer

from omnisurf_cli.app import app

WORKERS_HELP = "Runs at once on this machine (processes); with --ray, Ray tasks at once."
RAY_HELP = (
    "Run on Ray: local or auto (a local instance when this host has joined no cluster), or a "
    "cluster's address (HOST:6379, ray://HOST:10001)."
)
WORLD_HELP = "process: the world steps in a child process of each run; inline: in the run's own."


@app.command("tune")
def tune(
    suite: Path = typer.Argument(
        ...,
        exists=True,
        help="A folder of scenario TOMLs, a list file (PATH [SEED ...] a line) or a scenario.",
    ),
    out: Path = typer.Option(..., "--out", help="The study's folder (created; reused to resume)."),
    trials: int = typer.Option(
        ..., "--trials", min=1, help="The study's total of trials (a resumed one runs the rest)."
    ),
    space: Path | None = typer.Option(
        None,
        "--space",
        exists=True,
        dir_okay=False,
        help="The search space TOML (default: space.toml beside the suite's scenarios).",
    ),
    holdout: str | None = typer.Option(
        None, "--holdout", help="Scenarios the tuner never sees, comma separated (for the report)."
    ),
    multi: bool = typer.Option(
        False, "--multi", help="Force RMSE, peak error and tilt as three objectives (Pareto)."
    ),
    storage: str | None = typer.Option(
        None, "--storage", help="SQLAlchemy URL of the study (default: the journal OUT/study.log)."
    ),
    study: str = typer.Option("omnisurf", "--study", help="The study's name in the storage."),
    workers: int | None = typer.Option(None, "--workers", min=1, help=WORKERS_HELP),
    ray_address: str | None = typer.Option(None, "--ray", help=RAY_HELP),
    seed: int | None = typer.Option(None, "--seed", help="The sampler's seed (default: random)."),
    world: str = typer.Option("process", "--world", help=WORLD_HELP),
) -> None:
    """Tunes the law's parameters on a suite of scenarios (Optuna).

    Every trial runs each scenario of SUITE (with its seeds) with the trial's
    parameters from the --space ranges and is scored from their metrics:
    force RMSE, peak error and tilt (a weighted sum, or three objectives with
    --multi); a contact loss, a fault or a run without contact makes a trial
    infeasible. Trials are pruned after each scenario. The study lives in
    OUT/study.log (or --storage): the same command again continues it.

    At the end it runs the best parameters and the defaults on the suite and
    on the --holdout scenarios, and writes OUT/report.md (printed), OUT/best.toml
    (a [controller] table) and the pictures. docs/tuning.md.
    """
    # lazy: optuna, MuJoCo and Ray only for this command
    import warnings

    import optuna

    from tuning.errors import TuningError
    from tuning.space import load_space
    from tuning.suite import SPACE_FILE, load_holdout, load_suite, refuse_overlap
    from tuning.trial_loop import TuneSetup

    try:
        space_path = space or (suite if suite.is_dir() else suite.parent) / SPACE_FILE
        if not space_path.is_file():
            raise TuningError(f"no search space: {space_path} does not exist (give --space FILE)")
        the_space = load_space(space_path)
        the_suite = load_suite(suite)
        the_holdout = load_holdout(holdout) if holdout else None
        if the_holdout is not None:
            refuse_overlap(the_suite, the_holdout)
        for path, params in the_suite.params.items():
            the_space.check_against(params, f"the [controller] of {path}")
        _check_world(world)
    except TuningError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
    setup = TuneSetup(out.resolve(), the_space, the_suite, trials, multi, world)
    executor, count = _executor(workers, ray_address, world)
    try:
        _tune(setup, the_holdout, executor, count, ray_address is not None, storage, study, seed)
    finally:
        _close(executor, ray_address)


def _tune(setup: Any, holdout: Any, executor: Any, count: int, remote: bool, *args: Any) -> None:
    # lazy: the study's modules only for the tune command
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
    )

    from tuning.errors import ExecutorFailed, TuningError
    from tuning.tune import Snapshot, run_study

    storage, name, seed = args
    with Progress(
        TextColumn("[bold]tune"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("trials  {task.fields[state]}"),
        TimeElapsedColumn(),
        console=Console(stderr=True),  # the report goes to stdout
    ) as progress:
        task = progress.add_task("tune", total=setup.trials, state="")

        def show(s: Snapshot) -> None:
            best = (
                f"best {s.best_score:.4f} (#{s.best_number})" if s.best_number is not None else ""
            )
            state = f"{s.running} running, {s.pruned} pruned, {s.infeasible} infeasible  {best}"
            progress.update(task, completed=s.done, state=state)

        try:
            result = run_study(
                setup, holdout, executor, count, remote, storage, name, seed, on_progress=show
            )
        except TuningError as exc:
            typer.echo(f"error: {exc}", err=True)
            raise typer.Exit(2) from None
        except ExecutorFailed as exc:
            typer.echo(
                f"error: {exc}\nstopped: the study keeps its finished trials in {setup.out}; "
                "the same command continues it",
                err=True,
            )
            raise typer.Exit(1) from None
        except KeyboardInterrupt:
            typer.echo(
                f"stopped: the study keeps its finished trials in {setup.out}; the same command "
                "continues it",
                err=True,
            )
            raise typer.Exit(130) from None
    if result.recovered:
        redone = ", ".join(map(str, result.recovered))
        typer.echo(f"continued: trial(s) {redone} of a killed run are queued again", err=True)
    if not result.finished:
        typer.echo(f"stopped before {setup.trials} trials; the same command continues", err=True)
        raise typer.Exit(1)
    typer.echo(result.report)
    typer.echo(f"wrote {setup.out}/report.md, best.toml and the pictures", err=True)
    if result.best is None:
        raise typer.Exit(1)


@app.command("sweep")
def sweep(
    scenario: Path = typer.Argument(..., exists=True, dir_okay=False, help="Scenario TOML file."),
    grid: list[str] = typer.Option(
        ..., "--grid", help="KEY=V1,V2,... of a controller parameter, repeatable (a grid)."
    ),
    seeds: int = typer.Option(1, "--seeds", min=1, help="Seeds per point: the file's and next."),
    out: Path = typer.Option(..., "--out", help="Output directory (created)."),
    workers: int | None = typer.Option(None, "--workers", min=1, help=WORKERS_HELP),
    ray_address: str | None = typer.Option(None, "--ray", help=RAY_HELP),
    world: str = typer.Option("process", "--world", help=WORLD_HELP),
) -> None:
    """Runs a scenario over a grid of parameter values and seeds.

    The Cartesian product of every --grid's values, each point with --seeds
    seeds, in parallel on --workers processes or on Ray. Writes OUT/sweep.csv
    (printed as a table), OUT/sweep_<KEY>.png (each metric against each swept
    key) and each run's metrics in OUT/runs/. docs/tuning.md.
    """
    # lazy: MuJoCo and Ray only for this command
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

    from tuning.errors import TuningError
    from tuning.study import DirLock
    from tuning.suite import load_suite
    from tuning.sweep import format_table, grid_jobs, parse_grid, run_sweep, write_plots

    try:
        base = load_suite(scenario)
        axes = parse_grid(grid, base.params[base.runs[0].path])
        jobs = grid_jobs(base.runs[0], axes, seeds)
        _check_world(world)
        lock = DirLock(out.resolve())
    except TuningError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    executor, _ = _executor(workers, ray_address, world)
    try:
        with Progress(
            TextColumn("[bold]sweep"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("runs"),
            console=Console(stderr=True),  # the table goes to stdout
        ) as progress:
            task = progress.add_task("sweep", total=len(jobs))
            rows = run_sweep(out.resolve(), jobs, axes, executor, lambda *_: progress.advance(task))
        plots = write_plots(out.resolve(), rows, axes)
    finally:
        lock.close()
        _close(executor, ray_address)
    typer.echo(format_table(rows, axes))
    typer.echo(f"wrote {out}/sweep.csv ({len(rows)} runs) and {len(plots)} plot(s)", err=True)


def _executor(workers: int | None, ray_address: str | None, world: str) -> tuple[Any, int]:
    """The runs' executor and how many at once: Ray tasks or this machine's processes."""
    # lazy: Ray only with --ray
    if ray_address is None:
        from tuning.executor import LocalExecutor

        return LocalExecutor(workers or 1, world), workers or 1
    from tuning import ray_pool
    from tuning.errors import TuningError

    try:
        said = ray_pool.connect(ray_address, num_cpus=workers)
    except TuningError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    typer.echo(said, err=True)
    return ray_pool.RayExecutor(world), workers or ray_pool.cpus()


def _close(executor: Any, ray_address: str | None) -> None:
    # lazy: Ray only with --ray
    executor.close()
    if ray_address is not None:
        from tuning import ray_pool

        ray_pool.shutdown()


def _check_world(world: str) -> None:
    # lazy: keeps `omnisurf --help` from loading MuJoCo
    from sim.headless import WORLD_MODES
    from tuning.errors import TuningError

    if world not in WORLD_MODES:
        raise TuningError(f"--world {world!r} is not allowed: one of {', '.join(WORLD_MODES)}")
