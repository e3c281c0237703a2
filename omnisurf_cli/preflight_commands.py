"""``omnisurf preflight``: checks the real robot's stack before any motion (motion disabled)."""

from __future__ import annotations

from pathlib import Path

import typer

from omnisurf_cli.app import ROBOT_PROFILE_OPTION, app


@app.command("preflight")
def preflight(
    connect: list[str] = typer.Option(
        [], "--connect", help="Zenoh endpoint of the robot's bridge or router."
    ),
    robot_profile: Path | None = ROBOT_PROFILE_OPTION,
    robot: str | None = typer.Option(
        None,
        "--robot",
        help="Robot name of the keys omnisurf/<NAME>/ (default: the profile's robot.name).",
    ),
    listen_s: float = typer.Option(
        2.0, "--listen-s", min=0.5, max=60.0, help="How long the streams are counted, in seconds."
    ),
    zero_ft: bool = typer.Option(
        False, "--zero-ft", help="Zero the F/T sensor first (its service; no motion)."
    ),
    no_relay: bool = typer.Option(
        False, "--no-relay", help="Do not require the safety relay (a bench without one)."
    ),
    zenoh_config: Path | None = typer.Option(
        None, "--zenoh-config", exists=True, dir_okay=False, help="A full Zenoh config file."
    ),
) -> None:
    """Checks the real robot's stack with motion disabled.

    With motion disabled (nothing is put on a command key): the bridge's route
    types against the profile, every feedback stream and its rate, the latched
    robot and safety modes, the External Control program, the safety relay,
    the F/T reading at rest against the tool's weight, speed scaling, and the
    robot's clock when a stamped command is used. Prints a table.
    """
    # lazy: keeps `omnisurf --help` from loading zenoh and pinocchio
    from transport.ros_gateway.preflight import failures, format_table, run_preflight
    from transport.wire.errors import TransportError
    from transport.wire.robot_profile import load_profile
    from transport.wire.session import open_session

    if not (connect or zenoh_config):
        connect = ["tcp/127.0.0.1:7448"]
    try:
        profile = load_profile(robot_profile)
        session = open_session(connect=connect, config_file=zenoh_config)
    except TransportError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    try:
        checks = run_preflight(
            session,
            profile,
            robot or profile.name,
            listen=listen_s,
            relay_required=not no_relay,
            zero_ft=zero_ft,
            progress=lambda line: typer.echo(line, err=True),
        )
    finally:
        session.close()
    typer.echo(f"preflight of {profile.name} ({profile.source}):")
    typer.echo(format_table(checks))
    failed = failures(checks)
    if failed:
        typer.echo(f"{len(failed)} check(s) failed: {', '.join(c.item for c in failed)}", err=True)
        raise typer.Exit(1)
    typer.echo("all checks passed")
