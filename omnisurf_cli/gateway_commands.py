"""``omnisurf sim-gateway``: the MuJoCo world behind the keys the real robot's Zenoh/ROS 2 bridge
shows."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer

from omnisurf_cli.app import SCENARIO_OPTION, FieldDefault, app


def _gateway_config() -> Any:
    # lazy: read for `omnisurf sim-gateway` and its --help only, never for `omnisurf --help`
    from sim.gateway import GatewayConfig

    return GatewayConfig()


@app.command("sim-gateway")
def sim_gateway(
    scenario: Path | None = SCENARIO_OPTION,
    listen: list[str] = typer.Option(
        [], "--listen", help="Zenoh endpoint to listen on (default tcp/127.0.0.1:7448)."
    ),
    connect: list[str] = typer.Option([], "--connect", help="Zenoh endpoint to connect to."),
    namespace: str = typer.Option(
        ...,
        "--namespace",
        default_factory=FieldDefault(_gateway_config, "topics.namespace"),
        help="The bridge namespace (keys NS/...).",
    ),
    joint_prefix: str = typer.Option(
        ...,
        "--joint-prefix",
        default_factory=FieldDefault(_gateway_config, "joint_prefix"),
        help="Arm joint name prefix.",
    ),
    zenoh_config: Path | None = typer.Option(
        None, "--zenoh-config", exists=True, dir_okay=False, help="A full Zenoh config file."
    ),
) -> None:
    """Runs the MuJoCo world behind the real robot's bridge keys.

    The world runs in real time behind the keys zenoh-bridge-ros2dds shows
    for the real robot (the UR driver's and the Robotnik base's topics), so
    `omnisurf controller --target ros` can drive it; until SIGINT or SIGTERM.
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
    from transport.wire.keys import RosTopics
    from transport.wire.session import open_session

    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    if not (listen or connect or zenoh_config):
        listen = ["tcp/127.0.0.1:7448"]
    try:
        sc = load_scenario(scenario or DEFAULT_SCENARIO)
        cfg = GatewayConfig(topics=RosTopics(namespace=namespace), joint_prefix=joint_prefix)
        session = open_session(listen=listen, connect=connect, config_file=zenoh_config)
    except (SimError, TransportError, ValueError) as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    gateway = SimGateway(sc, session, cfg)
    try:
        gateway.start()
        typer.echo(
            f"omnisurf sim-gateway: {sc.name}, namespace {namespace!r}, listen {listen}, "
            f"connect {connect}; SIGINT or SIGTERM stops it",
            err=True,
        )
        while not stop.wait(0.1) and gateway.alive():
            pass
    finally:
        gateway.stop()
        session.close()
    typer.echo(f"sim-gateway stopped after {gateway.periods} periods", err=True)
