"""The alignment's edge hold in a MuJoCo world: the tool climbs steps of 2, 5 and 10 mm (the
hard suite's steps panel, its mesh made here) with and without the hold, and the hold keeps the
tool perpendicular to the treads where following the edges' contact normal tilted it."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

from analysis.run_log import FLAGS
from sim.headless import run_scenario
from sim.scenario import load_scenario

HARD = Path(__file__).resolve().parents[2] / "scenarios" / "hard"
CLIMB_FROM = 10.0  # [s] the tool's stick turns from down the steps to up them

SCENARIO = """
[scenario]
name = "steps_climb"
duration = 17.0

[[world.surfaces]]
kind = "mesh"
path = "steps_panel.obj"
pos = [0.82, 0.0, 0.95]
rpy = [0.0, -1.5707963267948966, 0.0]

[controller.alignment]
edge_factor = {edge_factor}

[[timeline]]
t = 0.1
action = "tare"

[[timeline]]
t = 0.8
action = "approach"

[[timeline]]
t = 3.0
tool = [0.0, -0.04]
ramp = 0.3

[[timeline]]
t = {climb}
tool = [0.0, 0.04]
ramp = 0.3
"""


def _steps_mesh(folder: Path) -> None:
    spec = importlib.util.spec_from_file_location("make_meshes", HARD / "make_meshes.py")
    assert spec is not None and spec.loader is not None
    make = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(make)
    mesh = make.height_solid(make.steps, np.linspace(-0.25, 0.25, 11), make.step_ys())
    mesh.export(folder / "steps_panel.obj")


def _climb(folder: Path, edge_factor: float) -> tuple[float, int]:
    """The largest true tilt while climbing [deg], and the ticks the hold was on."""
    path = folder / f"climb_{edge_factor}.toml"
    path.write_text(SCENARIO.format(edge_factor=edge_factor, climb=CLIMB_FROM))
    log = run_scenario(load_scenario(path), world="inline").log
    n = log.rows
    c = log.columns
    t, tilt = c["t"][:n], c["tilt_true"][:n]
    climbing = (t > CLIMB_FROM + 0.5) & c["in_contact_true"][:n].astype(bool)
    held = (c["flags"][:n].astype(np.int64) >> FLAGS.index("edge_hold")) & 1
    assert climbing.sum() > 2000  # over 4 s of the climb in contact
    return float(np.degrees(tilt[climbing].max())), int(held.sum())


def test_climbing_steps_the_hold_keeps_the_tool_on_the_treads_normal(tmp_path: Path) -> None:
    _steps_mesh(tmp_path)
    followed, never = _climb(tmp_path, 0.0)
    held, ticks = _climb(tmp_path, 1.5)
    print(
        f"largest tilt climbing: {followed:.1f} deg followed, {held:.1f} deg held ({ticks} ticks)"
    )
    assert never == 0 and ticks > 0
    assert followed > 12.0  # the 10 mm edge's contact normal, followed
    assert held < 8.0 and held < 0.5 * followed
