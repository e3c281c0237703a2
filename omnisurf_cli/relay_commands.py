"""``omnisurf relay``: the safety relay on the robot's computer, beside zenoh-bridge-ros2dds."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer

from omnisurf_cli.app import ROBOT_PROFILE_OPTION, app

SWITCH_INTERVAL = 0.0005  # [s]: a woken watchdog waits at most this for the GIL (default 5 ms)


@app.command("relay")
def relay(
    connect: list[str] = typer.Option(
        ..., "--connect", help="Zenoh endpoint to connect to (the bridge's), repeatable."
    ),
    listen: list[str] = typer.Option(
        [], "--listen", help="Zenoh endpoint to listen on (for the controller), repeatable."
    ),
    robot_profile: Path | None = ROBOT_PROFILE_OPTION,
    robot: str | None = typer.Option(
        None,
        "--robot",
        help="The controller's robot name (keys omnisurf/ROBOT/...; default: the profile's).",
    ),
    timeout: float | None = typer.Option(
        None,
        "--timeout",
        help="No valid command for this long stops the robot \\[s], 0.010 to 0.200 "
        "(default: the profile's relay.timeout).",
    ),
    zenoh_config: Path | None = typer.Option(
        None, "--zenoh-config", exists=True, dir_okay=False, help="A full Zenoh config file."
    ),
) -> None:
    """Runs the safety relay: zeros the robot when commands stop.

    The only publisher of the robot's command topics: it forwards the
    controller's commands (omnisurf/ROBOT/relay/arm and relay/base) at once
    to the bridge keys of the profile's arm and base command topics,
    clamped to the profile's limits, and zeroes both when
    they stop for --timeout, turn malformed or non-finite, or the
    controller's liveliness token goes away; reasons on
    omnisurf/ROBOT/relay/events and stderr. SIGINT or SIGTERM: zeros, then
    exit 0.
    """
    # lazy: the relay loads only the wire (Zenoh), never the controller or MuJoCo
    import logging
    import signal
    import sys
    import threading

    from transport.relay import Relay, RelayConfig, realtime_priority
    from transport.wire.errors import TransportError
    from transport.wire.robot_profile import RELAY_TIMEOUT_RANGE, load_profile
    from transport.wire.session import open_session

    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    lo, hi = RELAY_TIMEOUT_RANGE
    if timeout is not None and not lo <= timeout <= hi:
        typer.echo(f"error: --timeout {timeout} s is not allowed: [{lo:.3f}, {hi:.3f}] s", err=True)
        raise typer.Exit(2)
    try:
        profile = load_profile(robot_profile)
        config = RelayConfig(profile=profile, timeout=timeout, robot=robot)
        realtime_priority()  # before the session: Zenoh's threads inherit it
        # A client of the bridge's router (it runs as one by default): a Zenoh 1.x router
        # routes between its clients and a peer, never between two peers attached to it, so a
        # relay in peer mode would not see the controller (nor it the relay). Listening for the
        # controller directly takes peer mode.
        mode = None if zenoh_config else ("peer" if listen else "client")
        session = _open_when_reachable(
            lambda: open_session(
                listen=listen, connect=connect, config_file=zenoh_config, mode=mode
            )
        )
    except (TransportError, ValueError) as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    except KeyboardInterrupt:
        raise typer.Exit(0) from None
    sys.setswitchinterval(SWITCH_INTERVAL)
    stop = threading.Event()
    why: list[str] = []

    def on_signal(signum: int, _frame: object) -> None:
        why.append(signal.Signals(signum).name)
        stop.set()

    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, on_signal)
    r = Relay(session, config)
    try:
        r.start()
        typer.echo(
            f"omnisurf relay: robot {r.robot!r} ({profile.source}), arm -> {r.arm_key}, base -> "
            f"{r.base_key} ({r.base_type}), timeout {r.timeout * 1e3:.0f} ms, listen {listen}, "
            f"connect {connect}; SIGINT or SIGTERM stops it",
            err=True,
        )
        while not stop.wait(0.2) and r.alive():
            pass
    finally:
        r.close(why[0] if why else "the watchdog stopped")
        session.close()
    st = r.stats
    typer.echo(
        f"omnisurf relay stopped: forwarded arm {st.forwarded['arm']}, base "
        f"{st.forwarded['base']}; refused arm {st.refused['arm']}, base {st.refused['base']}; "
        f"clamped arm {st.clamped['arm']}, base {st.clamped['base']}; {len(st.stops)} stops; "
        f"watchdog real-time priority: {'yes' if st.realtime else 'no'}, latest wake-up "
        f"{st.late_max * 1e3:.2f} ms, {st.late_over_period} over one period",
        err=True,
    )
    if not why:
        raise typer.Exit(1)


def _open_when_reachable(open_: Any) -> Any:
    """Opens the session, retrying while the router is not reachable yet (the relay may start
    before the bridge, as a service does at boot); a bad argument fails at once."""
    # lazy: keeps `omnisurf --help` from loading zenoh
    import time

    from transport.wire.errors import SessionError

    said = False
    while True:
        try:
            return open_()
        except SessionError as exc:
            if "cannot open" not in str(exc):
                raise
            if not said:
                typer.echo(f"omnisurf relay: waiting for the bridge's router ({exc})", err=True)
                said = True
            time.sleep(0.5)
