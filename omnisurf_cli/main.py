"""``omnisurf``: one command, with a subcommand for each way omnisurf is used."""

from __future__ import annotations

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


if __name__ == "__main__":
    app()
