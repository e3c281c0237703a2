"""``omnisurf sim-gateway``: the MuJoCo world behind the keys the real robot's Zenoh/ROS 2 bridge
shows."""

from __future__ import annotations

from pathlib import Path

import typer

from omnisurf_cli.app import ROBOT_PROFILE_OPTION, SCENARIO_OPTION, app


@app.command("sim-gateway")
def sim_gateway(
    scenario: Path | None = SCENARIO_OPTION,
    listen: list[str] = typer.Option(
        [], "--listen", help="Zenoh endpoint to listen on (default tcp/127.0.0.1:7448)."
    ),
    connect: list[str] = typer.Option([], "--connect", help="Zenoh endpoint to connect to."),
    robot_profile: Path | None = ROBOT_PROFILE_OPTION,
    arm_watchdog: float | None = typer.Option(
        None,
        "--arm-watchdog",
        min=0.001,
        help="Stop the arm this long \\[s] after its last command. Default: no arm watchdog, as "
        "on the real robot (the stock forward_velocity_controller holds its last command "
        "forever); a bench safeguard the real stack LACKS.",
    ),
    zenoh_config: Path | None = typer.Option(
        None, "--zenoh-config", exists=True, dir_okay=False, help="A full Zenoh config file."
    ),
) -> None:
    """Runs the MuJoCo world behind the real robot's bridge keys.

    The world runs in real time behind the keys and route tokens
    zenoh-bridge-ros2dds shows for the real robot (the UR driver's and the
    Robotnik base's topics, as the robot profile says), so `omnisurf
    controller --target ros` can drive it; until SIGINT or SIGTERM. Like the
    real robot, the arm keeps its last joint speeds if the controller dies
    (unless --arm-watchdog); the base stops after the profile's timeout.
    """
    # lazy: keeps `omnisurf --help` from loading MuJoCo
    import logging
    import signal
    import threading

    from sim.errors import SimError
    from sim.gateway import GatewayConfig, SimGateway
    from sim.scenario import load_scenario
    from sim.service_target import DEFAULT_SCENARIO
    from transport.wire.errors import TransportError
    from transport.wire.robot_profile import load_profile
    from transport.wire.session import open_session

    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    if not (listen or connect or zenoh_config):
        listen = ["tcp/127.0.0.1:7448"]
    try:
        sc = load_scenario(scenario or DEFAULT_SCENARIO)
        profile = load_profile(robot_profile)
        cfg = GatewayConfig(profile=profile, arm_watchdog=arm_watchdog)
        # A router, as zenoh-bridge-ros2dds runs by default (zenoh-bridge-ros2dds/src/
        # zenoh_args.rs: "set Router mode by default"): the relay and the controller attached
        # to it reach each other through it, as on the robot's computer.
        session = open_session(
            listen=listen,
            connect=connect,
            config_file=zenoh_config,
            mode=None if zenoh_config else "router",
            timestamping=True,
        )
    except (SimError, TransportError, ValueError) as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    gateway = SimGateway(sc, session, cfg)
    try:
        gateway.start()
        watchdog = (
            "no arm watchdog (as the real robot)"
            if arm_watchdog is None
            else f"arm watchdog {arm_watchdog} s (a safeguard the real robot lacks)"
        )
        typer.echo(
            f"omnisurf sim-gateway: {sc.name}, profile {profile.source}, {watchdog}, base "
            f"timeout {cfg.base_watchdog} s, listen {listen}, connect {connect}; SIGINT or "
            "SIGTERM stops it",
            err=True,
        )
        while not stop.wait(0.1) and gateway.alive():
            pass
    finally:
        gateway.stop()
        session.close()
    typer.echo(f"sim-gateway stopped after {gateway.periods} periods", err=True)
