"""``omnisurf``: one command, with a subcommand for each way omnisurf is used."""

from __future__ import annotations

from omnisurf_cli import console_commands, headless_commands, service_commands  # noqa: F401
from omnisurf_cli.app import app

__all__ = ["app"]

if __name__ == "__main__":
    app()
