"""Headless commands: run, ablate and the controller benchmark."""

from __future__ import annotations

from pathlib import Path

import typer

from omnisurf_cli.app import app, bench_app, load_or_exit, run_with_progress


@bench_app.command("controller")
def bench_controller(
    ticks: int = typer.Option(20_000, min=100, help="Timed ticks."),
) -> None:
    """Times the full control-law step() at 9 DOF (target p99 <= 200 us)."""
    import json

    from bench.controller_tick import run

    typer.echo(json.dumps(run(ticks=ticks)))


@bench_app.command("transport")
def bench_transport(
    seconds: float = typer.Option(60.0, min=5.0, help="Measured streaming time [s]."),
) -> None:
    """Operator-command-to-state latency, state rate and loop overruns across two processes
    over Zenoh on loopback (targets: p99 <= 5 ms, state >= 50 Hz)."""
    import json

    from bench.transport_latency import run

    typer.echo(json.dumps(run(seconds=seconds)))


@app.command("run")
def run(
    scenario: Path = typer.Argument(..., exists=True, dir_okay=False, help="Scenario TOML file."),
    out: Path = typer.Option(..., "--out", help="Output directory (created)."),
    seed: int | None = typer.Option(None, "--seed", help="Disturbance seed (replaces the file's)."),
    set_: list[str] = typer.Option([], "--set", help="Override a key: key=value (TOML value)."),
    record: bool = typer.Option(
        True, "--record/--no-record", help="Record the session into OUT/session.mcap (MCAP)."
    ),
) -> None:
    """Runs a scenario headless in lockstep; writes metrics.json, plots, the log and the recorded
    session into OUT."""
    import json

    from sim.headless import run_scenario, write_outputs

    sc = load_or_exit(scenario, set_, seed)
    recorder = None
    if record:
        from transport.recorder import headless_recorder

        out.mkdir(parents=True, exist_ok=True)
        recorder = headless_recorder(out / "session.mcap.part", sc)

    def runner(s, on_progress):  # noqa: ANN001, ANN202
        return run_scenario(s, on_progress=on_progress, recorder=recorder)

    result = run_with_progress(sc, runner)
    metrics = write_outputs(result, out, recorder=recorder)
    typer.echo(json.dumps(metrics, indent=2))
    typer.echo(
        f"wrote {out}/metrics.json, plots, log" + (" and session.mcap" if record else ""), err=True
    )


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

    load_or_exit(scenario, set_, seed)  # refuse a bad file before any run
    results = run_ablation(
        scenario,
        out,
        lambda sc, name: run_with_progress(sc, run_scenario, label=name),
        set_,
        seed,
    )
    typer.echo(format_table(results))


recording_app = typer.Typer(help="Session recordings (MCAP, profile ros2).")
app.add_typer(recording_app, name="recording")


@recording_app.command("info")
def recording_info_command(
    file: Path = typer.Argument(..., exists=True, dir_okay=False, help="An MCAP recording."),
    as_json: bool = typer.Option(False, "--json", help="Print the summary as JSON."),
) -> None:
    """Prints a recording's duration, channels (counts, rates) and metadata."""
    import json

    from transport.recording_reader import format_info, recording_info

    info = recording_info(file)
    typer.echo(json.dumps(info, indent=2) if as_json else format_info(info))
