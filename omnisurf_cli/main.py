"""``omnisurf``: one command, with a subcommand for each way omnisurf is used."""

from __future__ import annotations

from pathlib import Path

import typer

app = typer.Typer(
    help="Force-controlled surface tracking with omnidirectional mobile manipulators.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
)
bench_app = typer.Typer(help="Benchmarks: print figures as JSON, never pass/fail on timing.")
app.add_typer(bench_app, name="bench")


@bench_app.command("controller")
def bench_controller(
    ticks: int = typer.Option(20_000, min=100, help="Timed ticks."),
) -> None:
    """Times the full control-law step() at 9 DOF (target p99 <= 200 us)."""
    import json

    from bench.controller_tick import run

    typer.echo(json.dumps(run(ticks=ticks)))


@app.command("run")
def run(
    scenario: Path = typer.Argument(..., exists=True, dir_okay=False, help="Scenario TOML file."),
    out: Path = typer.Option(..., "--out", help="Output directory (created)."),
    seed: int | None = typer.Option(None, "--seed", help="Disturbance seed (replaces the file's)."),
    set_: list[str] = typer.Option([], "--set", help="Override a key: key=value (TOML value)."),
) -> None:
    """Runs a scenario headless in lockstep; writes metrics.json, plots and the log into OUT."""
    import json

    from sim.headless import run_scenario, write_outputs

    sc = _load(scenario, set_, seed)
    result = _run_with_progress(sc, run_scenario)
    metrics = write_outputs(result, out)
    typer.echo(json.dumps(metrics, indent=2))
    typer.echo(f"wrote {out}/metrics.json, plots and log", err=True)


@app.command("ablate")
def ablate(
    scenario: Path = typer.Argument(..., exists=True, dir_okay=False, help="Scenario TOML file."),
    out: Path = typer.Option(..., "--out", help="Output directory (created)."),
    seed: int | None = typer.Option(None, "--seed", help="Disturbance seed (replaces the file's)."),
    set_: list[str] = typer.Option([], "--set", help="Override a key: key=value (TOML value)."),
) -> None:
    """Runs a scenario with and without the paper's base shaping and with W (12); writes
    OUT/ablation.json and prints the table."""
    from sim.ablation import ablate as run_ablation
    from sim.ablation import format_table
    from sim.headless import run_scenario

    _load(scenario, set_, seed)  # refuse a bad file before any run
    results = run_ablation(
        scenario,
        out,
        lambda sc, name: _run_with_progress(sc, run_scenario, label=name),
        set_,
        seed,
    )
    typer.echo(format_table(results))


def _load(path: Path, overrides: list[str], seed: int | None):  # noqa: ANN202
    from sim.errors import SimError
    from sim.scenario import load_scenario

    try:
        return load_scenario(path, overrides, seed)
    except (SimError, ValueError) as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None


def _run_with_progress(sc, runner, label: str = ""):  # noqa: ANN001, ANN202
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    with Progress(
        TextColumn(f"[bold]{label or sc.name}"),
        BarColumn(),
        TextColumn("{task.completed:.1f}/{task.total:.1f} s simulated"),
        TimeRemainingColumn(),
        transient=False,
    ) as progress:
        task = progress.add_task("run", total=sc.duration)
        return runner(sc, on_progress=lambda done, total: progress.update(task, completed=done))


if __name__ == "__main__":
    app()
