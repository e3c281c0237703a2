"""``omnisurf --help`` and its groups list each command with a one-line summary, the first line
of its docstring; the details are in the command's own help; option defaults come from the
config dataclasses."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import typer

from omnisurf_cli.main import app

REPO = Path(__file__).resolve().parents[2]
ROW = re.compile(r"^│ (\S+)\s+(\S.*?)\s*│$")


def _help(*args: str, columns: int = 80) -> str:
    env = {k: v for k, v in os.environ.items() if k not in ("FORCE_COLOR", "TERMINAL_WIDTH")}
    env.update(COLUMNS=str(columns), NO_COLOR="1", PYTHONIOENCODING="utf-8")
    done = subprocess.run(
        [sys.executable, "-m", "omnisurf_cli.main", *args, "--help"],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout


def _commands_panel(text: str) -> list[str]:
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if "─ Commands ─" in line)
    end = next(i for i in range(start, len(lines)) if lines[i].startswith("╰"))
    return lines[start + 1 : end]


def _group(*path: str) -> Any:
    """The click group of ``omnisurf PATH...`` (typer's own click)."""
    group: Any = typer.main.get_command(app)
    for name in path:
        group = group.commands[name]
    return group


@pytest.mark.parametrize("group", [(), ("recording",), ("bench",)])
def test_each_command_has_a_one_line_summary(group: tuple[str, ...]) -> None:
    commands = _group(*group).commands
    rows = _commands_panel(_help(*group))
    summaries = {}
    for line in rows:
        match = ROW.match(line)
        assert match, f"not one line per command (a summary wrapped or broken): {line!r}"
        summaries[match[1]] = match[2]
    assert sorted(summaries) == sorted(commands)
    for name, summary in summaries.items():
        first = (commands[name].help or "").strip().split("\n\n")[0]
        assert "\n" not in first, f"{name}: the docstring's first paragraph is not one line"
        assert summary == first, name
        assert summary.endswith("."), f"{name}: {summary!r} is not a whole sentence"


def test_a_command_help_shows_its_details() -> None:
    text = _help("controller", columns=100)
    assert "Runs the controller service" in text
    assert "--target ros" in text.split("Options")[0]  # the details, before the options
    assert "older than this [s]" in text  # units in brackets survive the rich markup


def test_the_ros_options_default_to_ros_robot_config() -> None:
    from transport.ros_gateway.config import RosRobotConfig

    command = _group().commands["controller"]
    defaults = command.make_context("controller", []).params  # no option given: the defaults
    config = RosRobotConfig()
    # The robot's own facts (namespace, joint prefix, wrench sign ...) come from the profile.
    assert defaults["robot_profile"] is None and defaults["no_relay"] is False
    for name in ("stale_after", "stale_ticks"):
        assert defaults[name] == getattr(config, name), name
    assert defaults["odom_stale_after"] == config.odom_stale_after
    wide = _help("controller", columns=200)
    assert f"[default: {config.stale_after}]" in wide
