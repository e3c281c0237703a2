"""``omnisurf plot``: a recorded headless run gives back the run's metrics and plots, exactly; a
recording without the simulator's truth gives what measured data can."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mcap")

from typer.testing import CliRunner  # noqa: E402

from analysis.run_log import RunLog  # noqa: E402
from omnisurf_cli.main import app  # noqa: E402
from transport.recording.reader import recording_info  # noqa: E402

PLOTS = ("force.png", "base_velocity.png", "trace.png", "tilt.png", "tangential_speed.png")

# Tare, approach onto a flat panel, teleop with the base moving, then a short raster (open at
# the end): every figure of the metrics applies, coverage included.
SHORT_RASTER = """
[scenario]
name = "short_raster"
duration = 4.5

[world]
timestep = 0.001

[[world.surfaces]]
kind = "plane"
pos = [0.82, 0.0, 0.95]
rpy = [0.0, -1.5707963267948966, 0.0]
size = [1.0, 1.2]
thickness = 0.02

[controller]
force_setpoint = 25.0
tare_readings = 250  # 0.5 s, so that contact comes within the short run

[disturbances]
seed = 5

[[timeline]]
t = 0.05
action = "tare"

[[timeline]]
t = 0.6
action = "approach"

[[timeline]]
t = 2.0
base = [0.03, 0.02, 0.0]
ramp = 0.3

[[timeline]]
t = 2.4
action = "auto"
[timeline.trajectory]
kind = "raster"
width = 0.06
step_over = 0.02
passes = 2
speed = 0.05
start_direction = "+y"
"""


@pytest.fixture(scope="module")
def recorded_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``omnisurf run`` of the short raster scenario: its output folder (session.mcap inside)."""
    tmp = tmp_path_factory.mktemp("plot")
    scenario = tmp / "short_raster.toml"
    scenario.write_text(SHORT_RASTER)
    result = CliRunner().invoke(app, ["run", str(scenario), "--out", str(tmp / "run")])
    assert result.exit_code == 0, result.output
    return tmp / "run"


def _png_pixels(path: Path) -> np.ndarray:
    from matplotlib.image import imread

    return np.asarray(imread(path))


def test_plot_of_a_recorded_run_gives_the_runs_metrics_and_plots(
    recorded_run: Path, tmp_path: Path
) -> None:
    session = recorded_run / "session.mcap"
    rates = {c["topic"]: c["rate_hz"] for c in recording_info(session)["channels"]}
    assert rates["/omnisurf/sim/truth"] == pytest.approx(500.0, rel=0.01)
    assert "/omnisurf/cmd/trajectory" in rates

    result = CliRunner().invoke(app, ["plot", str(session), "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    run_metrics = json.loads((recorded_run / "metrics.json").read_text())
    plot_metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert plot_metrics == run_metrics  # exact: every figure, timing and faults included
    assert run_metrics["coverage_pct"] is not None and run_metrics["contact_losses"] == 0
    assert run_metrics["force_rmse_n"] is not None and run_metrics["wall_seconds"] > 0

    run_log, plot_log = RunLog.load(recorded_run), RunLog.load(tmp_path)
    assert plot_log.rows == run_log.rows == 2250
    for name in run_log.columns:
        np.testing.assert_array_equal(plot_log[name], run_log[name], err_msg=name)
    assert [s.trajectory for s in plot_log.segments] == [s.trajectory for s in run_log.segments]
    assert [text for _, text in plot_log.events] == [text for _, text in run_log.events]

    for name in PLOTS:
        pixels = _png_pixels(tmp_path / name)
        assert pixels.shape[0] > 300 and pixels.shape[1] > 600, name
        assert pixels[..., :3].std() > 0.05, name  # drawn, not blank
        assert (tmp_path / name).read_bytes() == (recorded_run / name).read_bytes(), name


def test_plot_without_sim_truth_writes_measured_figures_and_names_what_needs_truth(
    tmp_path: Path,
) -> None:
    from analysis.to_recording import headless_recorder
    from sim.headless import run_scenario, write_outputs
    from sim.scenario import load_scenario

    scenario_file = tmp_path / "short_raster.toml"
    scenario_file.write_text(SHORT_RASTER)
    sc = load_scenario(scenario_file, ["scenario.duration=3"])
    # As a robot's session would be: no truth, the state decimated to 100 Hz.
    rec = headless_recorder(tmp_path / "spool.mcap", sc, state_every=5, sim_truth=False)
    run = run_scenario(sc, recorder=rec)
    write_outputs(run, tmp_path / "run", recorder=rec)
    session = tmp_path / "run" / "session.mcap"
    assert "/omnisurf/sim/truth" not in {c["topic"] for c in recording_info(session)["channels"]}

    result = CliRunner().invoke(app, ["plot", str(session), "--out", str(tmp_path / "plot")])
    assert result.exit_code == 0, result.output
    assert "carries no simulator truth" in result.output and "force_rmse_n" in result.output
    metrics = json.loads((tmp_path / "plot" / "metrics.json").read_text())
    for key in metrics["needs_sim_truth"]:
        assert metrics[key] is None, key
    assert {"force_rmse_n", "tilt_rms_deg", "coverage_pct"} <= set(metrics["needs_sim_truth"])

    phase = metrics["phase_seconds"]
    run_phase = json.loads((tmp_path / "run" / "metrics.json").read_text())["phase_seconds"]
    assert phase == pytest.approx(run_phase, abs=0.011)  # rows every 10 ms instead of 2 ms
    log = run.log
    from analysis.metrics import in_contact_phase

    measured = log["press_measured"][in_contact_phase(log)]
    assert metrics["measured_force_mean_n"] == pytest.approx(float(measured.mean()), abs=0.05)
    assert 0.0 < metrics["measured_force_rmse_n"] < 5.0
    assert metrics["base_cmd_tracking_odometry_rmse"] is not None
    for name in PLOTS:
        pixels = _png_pixels(tmp_path / "plot" / name)
        assert pixels[..., :3].std() > 0.05, name
