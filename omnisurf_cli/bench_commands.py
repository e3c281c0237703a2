"""Benchmark commands (``omnisurf bench ...``): each prints its figures as JSON."""

from __future__ import annotations

import typer

from omnisurf_cli.app import bench_app


@bench_app.command("controller")
def bench_controller(
    ticks: int = typer.Option(20_000, min=100, help="Timed ticks."),
    pin_cpu: bool = typer.Option(False, "--pin-cpu", help="Pin the benchmark to one core."),
) -> None:
    """Times the control law's full step() at 9 DOF.

    Target: p99 <= 200 us. Prints the figures as JSON.
    """
    # lazy: the benchmarks load what they measure (pinocchio, MuJoCo, Zenoh, chromium)
    import json

    from bench.controller_tick import run

    typer.echo(json.dumps(run(ticks=ticks, pin_cpu=pin_cpu)))


@bench_app.command("headless")
def bench_headless(
    seconds: float = typer.Option(12.0, min=1.0, help="Simulated seconds of the pipe per run."),
    repeats: int = typer.Option(3, min=1, help="Runs per mode."),
) -> None:
    """Headless run's real-time factor, world process vs inline.

    The two modes alternate in the same run (target: 15). Prints the figures
    as JSON.
    """
    # lazy: the benchmarks load what they measure (pinocchio, MuJoCo, Zenoh, chromium)
    import json

    from bench.headless_rtf import run

    typer.echo(json.dumps(run(seconds=seconds, repeats=repeats)))


@bench_app.command("world")
def bench_world(
    seconds: float = typer.Option(12.0, min=3.0, help="Simulated seconds of the pipe replayed."),
    repeats: int = typer.Option(3, min=1, help="Replays (the fastest counts)."),
) -> None:
    """The world process's work per control period, part by part.

    A recorded run's commands are replayed into a fresh world (the same
    states, checked). Prints the figures as JSON.
    """
    # lazy: the benchmarks load what they measure (pinocchio, MuJoCo, Zenoh, chromium)
    import json

    from bench.world_step import run

    typer.echo(json.dumps(run(seconds=seconds, repeats=repeats)))


@bench_app.command("transport")
def bench_transport(
    seconds: float = typer.Option(60.0, min=5.0, help="Measured streaming time \\[s]."),
    state_rate: float = typer.Option(
        100.0, "--state-rate", min=10.0, max=500.0, help="The service's state rate [Hz]."
    ),
) -> None:
    """Command-to-state latency between two processes over Zenoh.

    From an operator command to the state that answers it, on loopback; also
    the state rate and the loop overruns (targets: p99 <= 5 ms,
    state >= 50 Hz). Prints the figures as JSON.
    """
    # lazy: the benchmarks load what they measure (pinocchio, MuJoCo, Zenoh, chromium)
    import json

    from bench.transport_latency import run

    typer.echo(json.dumps(run(seconds=seconds, state_rate=state_rate)))


@bench_app.command("console")
def bench_console(
    seconds: float = typer.Option(20.0, min=5.0, help="Measured time \\[s]."),
) -> None:
    """The demo console's update rates and CPU share, in chromium.

    The scene and plot update rates reached in the browser and the console's
    CPU share (targets: scene >= 30 Hz, plots >= 10 Hz, < 0.5 core). Prints
    the figures as JSON.
    """
    # lazy: the benchmarks load what they measure (pinocchio, MuJoCo, Zenoh, chromium)
    import json

    from bench.console_bench import run

    typer.echo(json.dumps(run(seconds=seconds)))


@bench_app.command("relay")
def bench_relay(
    seconds: float = typer.Option(20.0, min=2.0, help="Measured streaming time \\[s]."),
    rate: float = typer.Option(500.0, min=10.0, max=2000.0, help="Commands per path [Hz]."),
) -> None:
    """Latency to the bridge key through the safety relay vs direct.

    The relay runs in its own process; each period one arm command goes
    through it and one straight to the bridge key, measured in the same run
    on loopback. Prints p50/p99 of both and their difference as JSON.
    """
    # lazy: the benchmarks load what they measure (pinocchio, MuJoCo, Zenoh, chromium)
    import json

    from bench.relay_latency import run

    typer.echo(json.dumps(run(seconds=seconds, rate=rate)))
