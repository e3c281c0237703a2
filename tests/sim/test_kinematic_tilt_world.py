"""The slope the tool's motion reads (``controller.kinematic_tilt``) in a MuJoCo world: a raster
over the hard suite's dented panel (its mesh made here), the full disturbance profile, with the
slope and without it. Along the path the slope is read with less noise than the torques, so the
loop turns faster there and the tool keeps closer to the dents' normal, at no cost in force."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tests.sim.hard_panels import RASTER, PanelRun, panel_mesh, panel_scenario


def _figures(folder: Path, kinematic: bool) -> tuple[float, float]:
    """The true tilt's RMS [deg] and the force's RMSE [N] from 4 s to the raster's end."""
    alignment = f"kinematic = {str(kinematic).lower()}"
    toml = panel_scenario("dents_raster", 22.0, "dented.ply", alignment, RASTER)
    run = PanelRun(folder, f"dents_{kinematic}.toml", toml)
    t, c = run.t, run.columns
    assert run.touching[t > 4.0].all()  # no loss, either way
    window = run.touching & (t > 4.0) & (t < 21.0)
    assert window.sum() > 8000
    error = c["press_true"][window] - c["setpoint"][window]
    return float(np.sqrt(np.mean(run.tilt[window] ** 2))), float(np.sqrt(np.mean(error**2)))


def test_over_dents_the_slope_keeps_the_tool_closer_to_the_normal(tmp_path: Path) -> None:
    xs, ys = np.linspace(-0.25, 0.25, 61), np.linspace(-0.5, 0.5, 121)
    panel_mesh(tmp_path, "dented.ply", "dented", xs, ys)
    tilt_off, rmse_off = _figures(tmp_path, False)
    tilt_on, rmse_on = _figures(tmp_path, True)
    print(
        f"tilt RMS / force RMSE: torques only {tilt_off:.2f} deg / {rmse_off:.3f} N, "
        f"with the slope {tilt_on:.2f} deg / {rmse_on:.3f} N"
    )
    assert tilt_on < 0.85 * tilt_off
    assert rmse_on < 1.1 * rmse_off
