"""The hard suite's panels in tests: their meshes made in a test's folder (by
``scenarios/hard/make_meshes.py``), and a scenario on one of them, the tool pressed on it."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

from sim.headless import run_scenario
from sim.scenario import load_scenario

HARD = Path(__file__).resolve().parents[2] / "scenarios" / "hard"

_HEAD = """
[scenario]
name = "{name}"
duration = {duration}

[[world.surfaces]]
kind = "mesh"
path = "{mesh}"
pos = [0.82, 0.0, 0.95]
rpy = [0.0, -1.5707963267948966, 0.0]

[controller.alignment]
{alignment}

[[timeline]]
t = 0.1
action = "tare"

[[timeline]]
t = 0.8
action = "approach"
"""

# From 3 s, an automatic raster of three 0.3 m passes along local y at 5 cm/s, 3 cm apart.
RASTER = """
[[timeline]]
t = 3.0
action = "auto"
trajectory = { kind = "raster", width = 0.3, step_over = 0.03, passes = 3, speed = 0.05, \
start_direction = "+y" }
"""


def panel_mesh(folder: Path, name: str, shape: str, xs: np.ndarray, ys: np.ndarray | str) -> None:
    """Writes folder/name: make_meshes' height solid of its function ``shape`` on xs × ys
    (ys, or the name of make_meshes' function that gives them)."""
    spec = importlib.util.spec_from_file_location("make_meshes", HARD / "make_meshes.py")
    assert spec is not None and spec.loader is not None
    make = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(make)
    grid_y = getattr(make, ys)() if isinstance(ys, str) else ys
    make.height_solid(getattr(make, shape), xs, grid_y).export(folder / name)


def panel_scenario(name: str, duration: float, mesh: str, alignment: str, timeline: str) -> str:
    """A scenario's TOML: the panel ``mesh`` where the hard suite puts it, the ``alignment``
    lines, tare and approach, then ``timeline`` (TOML text from 3 s on)."""
    head = _HEAD.format(name=name, duration=duration, mesh=mesh, alignment=alignment)
    return head + timeline


class PanelRun:
    """A panel scenario's run, inline: its log's columns cut to the rows logged, and the three
    the tests read most, t [s], the true tilt [deg] and whether the pad touched."""

    def __init__(self, folder: Path, file: str, toml: str) -> None:
        path = folder / file
        path.write_text(toml)
        log = run_scenario(load_scenario(path), world="inline").log
        self.columns = {k: v[: log.rows] for k, v in log.columns.items()}
        self.t = self.columns["t"]
        self.tilt = np.degrees(self.columns["tilt_true"])
        self.touching = self.columns["in_contact_true"].astype(bool)
