"""A small suite for the tuning tests: the four scenarios of ``scenarios/tuning`` cut to 4.5 s
(about 2 s of contact each), two to tune on and two held out, and a space of two keys."""

from __future__ import annotations

import os
import subprocess
import sys
import tomllib
from collections.abc import Callable
from pathlib import Path

import pytest
import tomli_w

from tests.waits import wait_until

REPO = Path(__file__).resolve().parents[2]
SUITE = REPO / "scenarios" / "tuning"
DURATION = 4.5  # [s] tare 0.5 s, contact near 1.7 s, figures from 2.2 s
# The runs step their world in their own process (the same run, bit for bit, as a world process
# gives: sim.headless), which spares each run a process start on a busy machine.
INLINE = ("--world", "inline")
SPACE = """[space]
"admittance.damping" = { low = 60.0, high = 140.0, log = true }
"admittance.mass" = { low = 0.4, high = 1.2 }
"""


def shorten(source: Path, target: Path, duration: float = DURATION) -> Path:
    """``source`` with its duration cut and the timeline's later entries dropped."""
    table = tomllib.loads(source.read_text())
    table["scenario"]["duration"] = duration
    table["timeline"] = [e for e in table["timeline"] if e["t"] < duration]
    target.write_text(tomli_w.dumps(table))
    return target


@pytest.fixture(scope="session")
def small_suite(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """(the suite's folder with its space.toml, the held-out folder)."""
    root = tmp_path_factory.mktemp("suite")
    tune, held = root / "tune", root / "holdout"
    tune.mkdir()
    held.mkdir()
    for name in ("flat_teleop", "pipe_teleop"):
        shorten(SUITE / f"{name}.toml", tune / f"{name}.toml")
    for name in ("dome_spiral", "cylinder_raster"):
        shorten(SUITE / "holdout" / f"{name}.toml", held / f"{name}.toml")
    (tune / "space.toml").write_text(SPACE)
    return tune, held


def omnisurf(*args: str | Path) -> list[str]:
    """The command line of ``omnisurf ARGS`` in this interpreter."""
    return [sys.executable, "-m", "omnisurf_cli.main", *map(str, args)]


def run_omnisurf(
    *args: str | Path, timeout: float = 900.0, prefix: tuple[str, ...] = ()
) -> subprocess.CompletedProcess[str]:
    """Runs ``omnisurf ARGS`` (under ``prefix``, e.g. strace) from the repository."""
    env = {**os.environ, "COLUMNS": "120", "NO_COLOR": "1"}
    return subprocess.run(
        [*prefix, *omnisurf(*args)],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def wait_for(what: str, condition: Callable[[], bool], timeout: float) -> None:
    """Polls ``condition`` until it holds; fails naming ``what`` after ``timeout`` [s]."""
    wait_until(what, condition, timeout, poll=0.2)
