"""The hard suite's panels in tests: their meshes made in a test's folder (by
``scenarios/hard/make_meshes.py``), and a scenario on one of them, the tool pressed on it."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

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
