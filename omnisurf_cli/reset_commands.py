"""``omnisurf reset``: resets a latched stop on the controller's own host.

The console that pressed a stop resets it from its own page; this command is for when it cannot
(the console is gone, or the stop latched in nobody's name). It reaches the running controller
only through its local socket (``transport.service.local_control``), which only the user running
the controller can open, so being at the controller's host is what allows it.
"""

from __future__ import annotations

import typer

from omnisurf_cli.app import app


@app.command("reset")
def reset(
    robot: str = typer.Option(
        ..., "--robot", help="Robot name of the controller to reset (its --robot)."
    ),
    yes: bool = typer.Option(
        False, "--yes", help="Reset without asking (the cause is still shown)."
    ),
) -> None:
    """Resets a latched stop of the controller running on this host.

    Shows what stopped the robot (an E-stop and which console pressed it, a
    force over the limit, a robot fault) and asks to type yes, unless --yes;
    then resets it. The controller refuses while the cause still holds (the
    force still over the limit, the robot's fault still present), and when the
    stop changed after it was shown. Exit 0 when reset (or nothing to reset),
    1 when refused or not confirmed, 2 when no controller of that robot runs
    here as this user.
    """
    # lazy: keeps `omnisurf --help` from loading the service (controller, Zenoh)
    from transport.service.local_control import LocalControlError, request
    from transport.wire.errors import KeyExprError

    try:
        status = request(robot, {"request": "status"})
    except (LocalControlError, KeyExprError) as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    if not status.get("ok"):
        typer.echo(f"error: {status.get('reason', 'the controller refused the status')}", err=True)
        raise typer.Exit(2)
    name = f"robot {robot!r} (controller {status.get('controller_id', '?')})"
    if not status.get("latched"):
        typer.echo(f"{name}: nothing to reset, no stop is latched (mode {status.get('mode')})")
        return
    causes = status.get("causes") or [f"fault {status.get('fault')}"]
    typer.echo(f"{name} is stopped (mode {status.get('mode')}):")
    for cause in causes:
        typer.echo(f"  - {cause}")
    if refusal := status.get("refusal"):
        typer.echo(f"note: {refusal}")
    if not yes:
        answer = typer.prompt("Type yes to reset it", default="", show_default=False)
        if answer.strip() != "yes":
            typer.echo("not reset", err=True)
            raise typer.Exit(1)
    try:
        done = request(robot, {"request": "reset", "generation": status.get("generation")})
    except LocalControlError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    if not done.get("ok"):
        typer.echo(f"refused: {done.get('reason', '')}", err=True)
        raise typer.Exit(1)
    typer.echo(f"{name}: reset; the controller is idle again")
