"""``omnisurf``: one command, with a subcommand for each way omnisurf is used."""

from __future__ import annotations

from omnisurf_cli import (  # noqa: F401
    bench_commands,
    console_commands,
    deploy_commands,
    gateway_commands,
    headless_commands,
    preflight_commands,
    relay_commands,
    reset_commands,
    service_commands,
    suite_commands,
    tune_commands,
)
from omnisurf_cli.app import app

__all__ = ["app"]

if __name__ == "__main__":
    app()
