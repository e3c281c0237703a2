"""The alignment's normal map in a MuJoCo world: a raster across ribs (the hard suite's ribbed
panel, its mesh made here) with and without the map. The first pass has no map; on the passes
after it the tool turns ahead of each rib's flank and keeps closer to the surface's normal."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tests.sim.hard_panels import RASTER, PanelRun, panel_mesh, panel_scenario

FIRST_PASS_END = 9.5  # [s] the raster starts at 3 s; a 0.3 m pass at 5 cm/s takes 6 s


def _ribs_mesh(folder: Path) -> None:
    xs, ys = np.linspace(-0.25, 0.25, 26), np.linspace(-0.5, 0.5, 121)
    panel_mesh(folder, "ribbed_panel.glb", "ribbed", xs, ys)


def _tilts(folder: Path, normal_map: bool) -> tuple[float, float]:
    """The true tilt's RMS [deg] on the first pass and on the passes after it."""
    alignment = f"normal_map = {str(normal_map).lower()}"
    toml = panel_scenario("ribs_raster", 22.0, "ribbed_panel.glb", alignment, RASTER)
    run = PanelRun(folder, f"ribs_{normal_map}.toml", toml)
    t, tilt, touching = run.t, run.tilt, run.touching
    assert touching[t > 4.0].all()  # no loss, either way
    first = touching & (t > 4.0) & (t < FIRST_PASS_END)
    later = touching & (t > FIRST_PASS_END) & (t < 21.0)
    assert later.sum() > 4000
    return float(np.sqrt(np.mean(tilt[first] ** 2))), float(np.sqrt(np.mean(tilt[later] ** 2)))


def test_on_the_passes_after_the_first_the_map_keeps_the_tool_closer_to_the_normal(
    tmp_path: Path,
) -> None:
    _ribs_mesh(tmp_path)
    first_off, later_off = _tilts(tmp_path, False)
    first_on, later_on = _tilts(tmp_path, True)
    print(
        f"tilt RMS, first pass / later passes: without the map {first_off:.2f} / "
        f"{later_off:.2f} deg, with it {first_on:.2f} / {later_on:.2f} deg"
    )
    assert abs(first_on - first_off) < 0.1 * first_off  # nothing to read on the first pass
    assert later_on < 0.85 * later_off
