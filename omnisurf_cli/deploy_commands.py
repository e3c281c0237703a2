"""``omnisurf deploy-config``: the deployment's Zenoh config files from a robot profile."""

from __future__ import annotations

from pathlib import Path

import typer

from omnisurf_cli.app import ROBOT_PROFILE_OPTION, app


@app.command("deploy-config")
def deploy_config(
    out: Path = typer.Option(..., "--out", file_okay=False, help="Directory to write into."),
    robot_profile: Path | None = ROBOT_PROFILE_OPTION,
    hub: str = typer.Option(
        "robot-hub.lan:7447",
        "--hub",
        help="host:port the clients connect to over TLS (a name of the router's certificate).",
    ),
    listen: str = typer.Option(
        "tls/0.0.0.0:7447", "--listen", help="The router's listen endpoint."
    ),
    cert_dir: str = typer.Option(
        "/etc/omnisurf/zenoh",
        "--cert-dir",
        help="The directory deploy/make_certs.sh filled, on every host.",
    ),
    console: list[str] | None = typer.Option(
        None,
        "--console",
        help="An operator console's name (repeatable): its own user console-NAME and file "
        "console-NAME.json5. Without it one shared user console.",
    ),
    mtls: bool = typer.Option(
        False,
        "--mtls",
        help="Mutual TLS: every client shows its own certificate, the router's access "
        "control matches its common name with its user name.",
    ),
    force: bool = typer.Option(
        False, "--force", help="Replace existing files whose contents differ."
    ),
) -> None:
    """Writes a deployment's Zenoh configs from a robot profile.

    From one robot profile: the bridge's allow-lists (exactly the profile's
    topics and service, its namespace), the router's access control (only the
    relay puts on the robot's command topics; the controller on the relay's
    keys), and the controller's, relay's and consoles' client files: one per
    --console NAME (user console-NAME, so one station is revoked alone by its line
    in users.txt), else one shared console.json5. With --mtls every client also
    shows its own certificate (deploy/make_certs.sh, NODES naming each console).
    Each file is written atomically; an existing file with other contents is
    refused (nothing written) unless --force. Prints each file and what happened
    to it.
    """
    # lazy: keeps `omnisurf --help` from loading the wire's type store
    from transport.deploy import DeployError, Site, render, write_files
    from transport.wire.robot_profile import ProfileError, load_profile

    try:
        profile = load_profile(robot_profile)
        site = Site(
            hub=hub, listen=listen, cert_dir=cert_dir, consoles=tuple(console or ()), mtls=mtls
        )
        files = render(profile, site)
        written = write_files(files, out, force=force)
    except (ProfileError, DeployError) as exc:
        typer.echo(f"omnisurf deploy-config: {exc}", err=True)
        raise typer.Exit(2) from None
    for w in written:
        typer.echo(f"{w.action:9s} {w.path}")
