"""Service commands: the headless controller service (``omnisurf controller``) on the simulated
or the real robot, run by ``omnisurf_cli.service_lifecycle``."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer

from omnisurf_cli.app import ROS_ROBOT_PROFILE_OPTION, SCENARIO_OPTION, FieldDefault, app
from omnisurf_cli.service_lifecycle import ros_target, serve, sim_target


def _ros_config() -> Any:
    # lazy: read for `omnisurf controller` and its --help only, never for `omnisurf --help`
    from transport.ros_gateway.config import RosRobotConfig

    return RosRobotConfig()


def _ros_option(field: str, text: str, **kwargs: Any) -> Any:
    """A --target ros option whose default is ``RosRobotConfig``'s ``field`` (dotted if nested)."""
    name = "--" + field.rsplit(".", 1)[-1].replace("_", "-")
    default = FieldDefault(_ros_config, field)
    return typer.Option(..., name, default_factory=default, help=f"--target ros: {text}", **kwargs)


@app.command("controller")
def controller(
    target: str = typer.Option(
        "sim", "--target", help="Robot to drive: sim (MuJoCo world) or ros (zenoh-bridge-ros2dds)."
    ),
    scenario: Path | None = SCENARIO_OPTION,
    robot: str | None = typer.Option(
        None,
        "--robot",
        help="Robot name of the keys omnisurf/<NAME>/ (default: sim on --target sim, the "
        "profile's robot name on ros, as the relay's).",
    ),
    listen: list[str] = typer.Option(
        [],
        "--listen",
        help="Zenoh endpoint to listen on, repeatable (default, with no --connect or "
        "--zenoh-config: tcp/127.0.0.1:7447 on sim; none on ros).",
    ),
    connect: list[str] = typer.Option(
        [],
        "--connect",
        help="Zenoh endpoint to connect to, repeatable (default, with no --listen or "
        "--zenoh-config: tcp/127.0.0.1:7448 on ros, the bridge; none on sim).",
    ),
    zenoh_config: Path | None = typer.Option(
        None, "--zenoh-config", exists=True, dir_okay=False, help="Zenoh JSON5 config file."
    ),
    config: Path | None = typer.Option(
        None, "--config", exists=True, dir_okay=False, help="Controller parameters TOML."
    ),
    robot_profile: Path | None = ROS_ROBOT_PROFILE_OPTION,
    no_relay: bool = typer.Option(
        False,
        "--no-relay",
        help="--target ros: command the bridge's keys directly, without the safety relay "
        "(`omnisurf relay`), for a bench only: if this process dies the arm keeps its last "
        "joint speeds.",
    ),
    stale_after: float = _ros_option(
        "stale_after",
        "joint states or wrench older than this \\[s] (receive time) and without a new sample "
        "for --stale-ticks ticks are a fault.",
        min=0.001,
    ),
    stale_ticks: int = _ros_option("stale_ticks", "see --stale-after.", min=1),
    odom_stale_after: float = _ros_option(
        "odom_stale_after", "odometry older than this \\[s] is a fault.", min=0.01
    ),
    state_rate: float = typer.Option(
        100.0,
        "--state-rate",
        min=10.0,
        max=500.0,
        help="Controller state publication rate [Hz] (a decimation of the 500 Hz loop: a "
        "missed period delays the next state).",
    ),
    record_dir: Path = typer.Option(
        Path("recordings"),
        "--record-dir",
        file_okay=False,
        help="Folder of the session recordings: one MCAP file per run, named after the "
        "robot, the target and the start time.",
    ),
    no_record: bool = typer.Option(False, "--no-record", help="Do not record the session."),
    insecure: bool = typer.Option(
        False,
        "--insecure",
        help="Allow a non-loopback --listen/--connect without a --zenoh-config (TLS and "
        "authentication): anyone on the network could then take the lease.",
    ),
    tare: bool | None = typer.Option(
        None,
        "--tare/--no-tare",
        help="Tare the F/T sensor when the service starts, the tool free "
        "(default: yes on sim, no on ros, where the console's Tare does it).",
    ),
) -> None:
    """Runs the controller service: the 500 Hz loop over Zenoh.

    It runs until SIGINT or SIGTERM, then retracts if in contact, stops and
    exits 0 (1 if the control loop died, 2 for a bad option or file).

    --target sim drives a scenario's MuJoCo world in real time; --target ros
    the real robot through zenoh-bridge-ros2dds and the safety relay, as its
    robot profile says (it loads no MuJoCo). Before any command it checks the
    bridge's route types against the profile (another type: exit 2, nothing
    sent), and waits for the relay, the robot's feedback, NORMAL, RUNNING and
    the External Control program.

    The session is recorded to MCAP: the commands as received, every tick's
    feedback and commands, the state, the status and the events.
    """
    # lazy: keeps `omnisurf --help` from loading the controller and Zenoh
    import logging

    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    _refuse_plain_network(listen + connect, zenoh_config, insecure)
    options = {
        k: str(v)
        for k, v in locals().items()
        if k in _OPTIONS and not (k == "record_dir" and no_record)
    }
    if target == "ros":
        if not (listen or connect or zenoh_config):
            connect = ["tcp/127.0.0.1:7448"]
        built = ros_target(
            robot,
            listen,
            connect,
            zenoh_config,
            config,
            robot_profile,
            no_relay,
            stale_after,
            stale_ticks,
            odom_stale_after,
        )
    elif target == "sim":
        if not (listen or connect or zenoh_config):
            listen = ["tcp/127.0.0.1:7447"]
        robot = robot or "sim"
        built = sim_target(robot, scenario, listen, connect, zenoh_config, config)
    else:
        typer.echo(f"error: --target {target!r}: allowed sim or ros", err=True)
        raise typer.Exit(2)
    options["robot"] = built.robot
    serve(
        built,
        built.robot,
        listen,
        connect,
        state_rate,
        None if no_record else record_dir,
        options,
        tare,
    )


_OPTIONS = (
    "target",
    "scenario",
    "robot",
    "listen",
    "connect",
    "zenoh_config",
    "config",
    "robot_profile",
    "no_relay",
    "stale_after",
    "stale_ticks",
    "odom_stale_after",
    "state_rate",
    "record_dir",
)


def _refuse_plain_network(endpoints: list[str], zenoh_config: Path | None, insecure: bool) -> None:
    """Exit 2 for an endpoint off loopback without a Zenoh config file (which sets TLS and
    authentication: docs/deployment.md), unless --insecure (then a warning)."""
    if zenoh_config is not None:
        return
    exposed = [e for e in endpoints if not _loopback(e)]
    if not exposed:
        return
    if insecure:
        typer.echo(
            f"warning: --insecure: {', '.join(exposed)} is plain TCP without authentication: "
            "anyone who reaches it can take the lease and move the robot",
            err=True,
        )
        return
    typer.echo(
        f"error: {', '.join(exposed)} is reachable off this machine without TLS or "
        "authentication: give --zenoh-config (omnisurf deploy-config writes one; "
        "docs/deployment.md), use a loopback address, or --insecure on a closed bench network",
        err=True,
    )
    raise typer.Exit(2)


def _loopback(endpoint: str) -> bool:
    """An endpoint on this machine only: 127.0.0.0/8, ::1 or localhost."""
    # lazy: the standard library's address parser, only for this check
    import ipaddress

    _, _, address = endpoint.partition("/")
    host = address.rsplit(":", 1)[0].strip("[]")
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False  # a host name: assume it is reachable from elsewhere
