"""The alignment's edge hold in a MuJoCo world: the tool climbs steps of 2, 5 and 10 mm (the
hard suite's steps panel, its mesh made here) with and without the hold, and the hold keeps the
tool perpendicular to the treads where following the edges' contact normal tilted it."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from analysis.run_log import FLAGS
from sim.headless import run_scenario
from sim.scenario import load_scenario
from tests.sim.hard_panels import panel_mesh, panel_scenario

CLIMB_FROM = 10.0  # [s] the tool's stick turns from down the steps to up them

TIMELINE = f"""
[[timeline]]
t = 3.0
tool = [0.0, -0.04]
ramp = 0.3

[[timeline]]
t = {CLIMB_FROM}
tool = [0.0, 0.04]
ramp = 0.3
"""


def _steps_mesh(folder: Path) -> None:
    panel_mesh(folder, "steps_panel.obj", "steps", np.linspace(-0.25, 0.25, 11), "step_ys")


def _climb(folder: Path, edge_factor: float) -> tuple[float, int]:
    """The largest true tilt while climbing [deg], and the ticks the hold was on."""
    path = folder / f"climb_{edge_factor}.toml"
    path.write_text(
        panel_scenario(
            "steps_climb", 17.0, "steps_panel.obj", f"edge_factor = {edge_factor}", TIMELINE
        )
    )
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
