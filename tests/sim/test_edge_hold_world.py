"""The alignment's edge hold in a MuJoCo world: the tool climbs steps of 2, 5 and 10 mm (the
hard suite's steps panel, its mesh made here) with and without the hold, and the hold keeps the
tool perpendicular to the treads where following the edges' contact normal tilted it."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from analysis.run_log import FLAGS
from tests.sim.hard_panels import PanelRun, panel_mesh, panel_scenario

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


def _steps(folder: Path, alignment: str) -> tuple[float, float, int, int]:
    """Down the steps, then up them: the largest true tilt going down and going up [deg], and
    the ticks the hold was on going down and going up."""
    toml = panel_scenario("steps", 17.0, "steps_panel.obj", alignment, TIMELINE)
    run = PanelRun(folder, f"steps_{abs(hash(alignment))}.toml", toml)
    t, tilt, touching, c = run.t, run.tilt, run.touching, run.columns
    down = (t > 4.0) & (t < CLIMB_FROM) & touching
    up = (t > CLIMB_FROM + 0.5) & touching
    held = (c["flags"].astype(np.int64) >> FLAGS.index("edge_hold")) & 1
    assert down.sum() > 2000 and up.sum() > 2000  # over 4 s each way in contact
    return (
        float(tilt[down].max()),
        float(tilt[up].max()),
        int(held[down].sum()),
        int(held[up].sum()),
    )


def test_climbing_steps_the_hold_keeps_the_tool_on_the_treads_normal(tmp_path: Path) -> None:
    _steps_mesh(tmp_path)
    _, followed, _, never = _steps(tmp_path, "edge_factor = 0.0")
    _, held, _, ticks = _steps(tmp_path, "")
    print(
        f"largest tilt climbing: {followed:.1f} deg followed, {held:.1f} deg held ({ticks} ticks)"
    )
    assert never == 0 and ticks > 0
    assert followed > 12.0  # the 10 mm edge's contact normal, followed
    assert held < 8.0 and held < 0.5 * followed


def test_going_down_steps_on_a_surface_felt_flat_the_hold_keeps_the_tool_on_the_treads_normal(
    tmp_path: Path,
) -> None:
    """Rolling over a step down's edge the misalignment grows at about v / R, as on a pipe of
    the pad's radius: only against the curvature the tool has felt (flat treads: none) is it
    an edge. With edge_curvature at curvature_max it is told from the bound alone, and missed."""
    _steps_mesh(tmp_path)
    bound, _, missed, _ = _steps(tmp_path, "edge_curvature = 20.0")
    felt, _, ticks, _ = _steps(tmp_path, "")
    print(
        f"largest tilt going down: {bound:.1f} deg against the bound ({missed} ticks held), "
        f"{felt:.1f} deg against the curvature felt ({ticks} ticks held)"
    )
    assert ticks > 0
    assert felt < 8.0 and felt < 0.7 * bound
