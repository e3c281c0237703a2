"""Console commands: the browser console and the one-command demo."""

from __future__ import annotations

from pathlib import Path

import typer

from omnisurf_cli.app import app


@app.command("console")
def console(
    connect: list[str] = typer.Option(
        ["tcp/127.0.0.1:7447"], "--connect", help="Zenoh endpoint of the controller, repeatable."
    ),
    robot: str = typer.Option("sim", "--robot", help="Robot name of the keys omnisurf/<NAME>/."),
    host: str = typer.Option(
        "127.0.0.1",
        "--host",
        help="Web server address; beyond loopback needs --tls-cert and --tls-key (or --insecure).",
    ),
    port: int = typer.Option(8080, "--port", min=1, max=65535, help="Web server port."),
    credential: str | None = typer.Option(
        None,
        "--credential",
        envvar="OMNISURF_CONSOLE_TOKEN",
        help="Token the browser exchanges for a session: open https://HOST:PORT/?token=TOKEN "
        "once. At least 128 bits: 22+ characters of A-Z a-z 0-9 - _ or 32+ hex digits. Beyond "
        "loopback without one, one is generated and its URL printed once.",
    ),
    allow_origin: list[str] = typer.Option(
        [], "--allow-origin", help="Further accepted page origin, e.g. https://robot-pc:8080."
    ),
    tls_cert: Path | None = typer.Option(
        None, "--tls-cert", exists=True, dir_okay=False, help="PEM certificate: serve https/wss."
    ),
    tls_key: Path | None = typer.Option(
        None, "--tls-key", exists=True, dir_okay=False, help="PEM private key of --tls-cert."
    ),
    insecure: bool = typer.Option(
        False,
        "--insecure",
        help="Allow a non-loopback --host without TLS: anyone on the network could read the "
        "credential and the session cookie.",
    ),
    zenoh_config: Path | None = typer.Option(
        None, "--zenoh-config", exists=True, dir_okay=False, help="A full Zenoh config file."
    ),
    replay: bool = typer.Option(
        False,
        "--replay",
        help="Join a replay (omnisurf replay --robot NAME) instead of a controller: its own keys "
        "omnisurf_replay/NAME/, commands off. A console without it never listens to a replay.",
    ),
) -> None:
    """Runs the browser operator console, joined to a controller.

    The console (viser) speaks to the controller over Zenoh and serves
    http://HOST:PORT/ (https with --tls-cert and --tls-key) until SIGINT or
    SIGTERM.

    Beyond loopback (--host) it needs TLS (exit 2 without, unless --insecure)
    and a credential (--credential, or a generated one): open
    https://HOST:PORT/?token=TOKEN once in the browser; the page trades it for
    a session cookie (12 h) and drops it from the address. docs/deployment.md.
    """
    # lazy: keeps `omnisurf --help` from loading viser and Zenoh
    import logging
    import signal
    import threading

    from console.app import ConsoleApp
    from transport.wire.errors import TransportError

    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    try:
        app_ = ConsoleApp(
            connect,
            robot,
            host,
            port,
            credential,
            allow_origin,
            zenoh_config=str(zenoh_config) if zenoh_config else None,
            tls_cert=str(tls_cert) if tls_cert else None,
            tls_key=str(tls_key) if tls_key else None,
            insecure=insecure,
            replay=replay,
        )
    except (TransportError, OSError, ValueError) as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    joined = "replay" if replay else "controller"
    typer.echo(f"omnisurf console at {app_.url}, {joined} {connect}; Ctrl-C stops", err=True)
    if app_.generated_credential:  # shown here only: it is nowhere else
        typer.echo(f"open {app_.login_url} once (a generated credential)", err=True)
    try:
        app_.run(stop)
    except TransportError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None


@app.command("demo")
def demo(
    port: int = typer.Option(8080, "--port", min=1, max=65535, help="Console web port."),
    no_browser: bool = typer.Option(False, "--no-browser", help="Do not open a browser."),
) -> None:
    """Starts a simulated controller and a console joined to it.

    The controller runs in a process of its own, the console serves
    http://127.0.0.1:PORT/ (opened in a browser unless --no-browser); Ctrl-C
    stops both.
    """
    # lazy: keeps `omnisurf --help` from loading viser, Zenoh and MuJoCo
    import logging

    from console.demo import run_demo

    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    raise typer.Exit(run_demo(port=port, open_browser=not no_browser))
