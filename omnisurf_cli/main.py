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


@app.command("controller")
def controller(
    target: str = typer.Option("sim", "--target", help="Robot to drive: sim (MuJoCo world)."),
    scenario: Path | None = typer.Option(
        None,
        "--scenario",
        exists=True,
        dir_okay=False,
        help="Scenario TOML of the simulated world (default: scenarios/pipe_brushing.toml).",
    ),
    robot: str = typer.Option("sim", "--robot", help="Robot name of the keys omnisurf/<NAME>/."),
    listen: list[str] = typer.Option(
        [],
        "--listen",
        help="Zenoh endpoint to listen on, repeatable (default, with no --connect or "
        "--zenoh-config: tcp/127.0.0.1:7447).",
    ),
    connect: list[str] = typer.Option([], "--connect", help="Zenoh endpoint to connect to."),
    zenoh_config: Path | None = typer.Option(
        None, "--zenoh-config", exists=True, dir_okay=False, help="Zenoh JSON5 config file."
    ),
    config: Path | None = typer.Option(
        None, "--config", exists=True, dir_okay=False, help="Controller parameters TOML."
    ),
) -> None:
    """Runs the controller service: the 500 Hz control loop served over Zenoh until SIGINT or
    SIGTERM (then it retracts if in contact, stops and exits 0)."""
    import logging
    import signal
    import sys
    import threading

    from controller.errors import ParameterError
    from sim.errors import SimError
    from transport.errors import TransportError
    from transport.keys import check_name
    from transport.service import ControllerService
    from transport.session import open_session
    from transport.sim_target import DEFAULT_SCENARIO, build_sim_target

    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    if target != "sim":
        typer.echo(f"error: --target {target!r}: allowed sim (ros is not available yet)", err=True)
        raise typer.Exit(2)
    if not (listen or connect or zenoh_config):
        listen = ["tcp/127.0.0.1:7447"]
    try:
        check_name("robot name", robot)
        sim = build_sim_target(scenario or DEFAULT_SCENARIO, config)
        session = open_session(listen=listen, connect=connect, config_file=zenoh_config)
    except (SimError, ParameterError, TransportError, ValueError) as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    # The loop thread shares the GIL with Zenoh callbacks and the publishers: hand it over
    # sooner than the default 5 ms so a waiting 2 ms tick is not held up by another thread.
    sys.setswitchinterval(0.0005)
    service = ControllerService(
        sim.loop, session, robot, mjcf=sim.mjcf, scenario_toml=sim.scenario_toml, target="sim"
    )
    try:
        service.start()
        typer.echo(
            f"omnisurf controller {service.controller_id}: robot {robot!r}, target sim, "
            f"listen {listen}, connect {connect}; SIGINT or SIGTERM stops it",
            err=True,
        )
        while not stop.wait(0.1) and not service.failed.is_set():
            pass
        service.stop()
    finally:
        session.close()
    if service.failed.is_set():
        typer.echo(f"error: the control loop stopped: {service.loop_error}", err=True)
        raise typer.Exit(1)
    stats = sim.loop.stats
    typer.echo(f"stopped after {stats.ticks} ticks, {stats.overruns} overruns", err=True)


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
