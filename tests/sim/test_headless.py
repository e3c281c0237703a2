"""Short versions of the shipped scenarios in the real MuJoCo world: contact held near the
setpoint, no NaN, no fault, deterministic for a seed; outputs written."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from analysis.metrics import compute_metrics, in_contact_phase
from sim.headless import run_scenario, write_outputs
from sim.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


@pytest.fixture(scope="module")
def pipe_short():
    """The paper's pipe: tare, approach, teleoperated brushing with the base moving (8 s)."""
    scenario = load_scenario(SCENARIOS / "pipe_brushing.toml", ["scenario.duration=8"])
    return run_scenario(scenario)


def test_pipe_contact_is_held_near_the_setpoint_without_fault(pipe_short):
    log = pipe_short.log
    phase = in_contact_phase(log)
    assert phase.sum() * 0.002 > 4.0  # contact within the first seconds, then held
    force = log["press_true"][phase]
    assert abs(force.mean() - 25.0) < 1.5
    assert np.sqrt(np.mean((force - 25.0) ** 2)) < 3.0
    assert (log["in_contact_true"][phase] > 0.5).mean() > 0.99
    assert not any(text.startswith("fault") for _, text in log.events)
    for name in ("press_true", "press_measured", "tilt_true", "base_command", "contact_point"):
        assert np.isfinite(log[name]).all(), name


def test_the_sensor_tare_and_the_approach_happen_as_scripted(pipe_short):
    texts = [text for _, text in pipe_short.log.events]
    assert any(t.startswith("tare: sensor bias captured over 1000 readings") for t in texts)
    assert "approach waits for the tare to finish" in texts  # scripted at 0.8 s, tare 0.1-2.1 s
    tared = next(t for t, text in pipe_short.log.events if text.startswith("tare: sensor"))
    touched = next(t for t, text in pipe_short.log.events if text.startswith("contact established"))
    assert 2.0 < tared < touched


def test_runs_are_deterministic_for_a_seed_and_differ_across_seeds():
    path = SCENARIOS / "pipe_brushing.toml"
    a = run_scenario(load_scenario(path, ["scenario.duration=4"], seed=7))
    b = run_scenario(load_scenario(path, ["scenario.duration=4"], seed=7))
    c = run_scenario(load_scenario(path, ["scenario.duration=4"], seed=8))
    for name in ("press_true", "press_measured", "base_true", "contact_point"):
        np.testing.assert_array_equal(a.log[name], b.log[name])
    assert not np.array_equal(a.log["press_measured"], c.log["press_measured"])
    ma = compute_metrics(a.log, 0.02, 1.0, {})
    mb = compute_metrics(b.log, 0.02, 1.0, {})
    assert ma == mb


def test_outputs_metrics_plots_log_and_scenario_are_written(pipe_short, tmp_path):
    metrics = write_outputs(pipe_short, tmp_path)
    on_disk = json.loads((tmp_path / "metrics.json").read_text())
    assert on_disk == json.loads(json.dumps(metrics))
    for key in (
        "force_rmse_n",
        "force_mean_abs_error_n",
        "force_p99_abs_error_n",
        "force_peak_abs_error_n",
        "contact_losses",
        "time_in_contact_s",
        "tilt_rms_deg",
        "tilt_max_deg",
        "tangential_speed_rmse_pct",
        "coverage_pct",
        "base_cmd_tracking_rmse",
        "sim_seconds",
        "wall_seconds",
        "real_time_factor",
        "tick_p50_us",
        "tick_p99_us",
        "faults",
    ):
        assert key in on_disk, key
    for png in ("force", "base_velocity", "trace", "tilt", "tangential_speed"):
        assert (tmp_path / f"{png}.png").stat().st_size > 10_000
    assert (tmp_path / "log.npz").exists() and (tmp_path / "events.json").exists()
    assert "pipe_brushing" in (tmp_path / "scenario.toml").read_text()


@pytest.mark.parametrize("name", ["flat_panel", "dome", "wavy_panel", "pipe_spiral"])
def test_other_surfaces_hold_contact_briefly(name):
    path = SCENARIOS / f"{name}.toml"
    if not path.exists():
        pytest.skip(f"{path.name} not shipped")
    result = run_scenario(load_scenario(path, ["scenario.duration=8"]))  # tare to 2.1 s
    log = result.log
    phase = in_contact_phase(log)
    assert phase.any(), "no contact within 8 s"
    force = log["press_true"][phase]
    assert abs(force.mean() - 25.0) < 2.0
    assert not any(text.startswith("fault") for _, text in log.events)
    assert np.isfinite(log["press_true"]).all()


def test_the_embedded_scenario_alone_reproduces_the_run_exactly(tmp_path):
    """A run's scenario.toml (overrides and seed applied) gives the same metrics, bit for bit."""
    import tomllib

    from sim.scenario import parse_scenario

    path = SCENARIOS / "flat_panel.toml"
    first = load_scenario(
        path, ["scenario.duration=4.5", "controller.admittance.damping=80"], seed=5
    )
    embedded = parse_scenario(tomllib.loads(first.source), base_dir=tmp_path, source=first.source)
    assert embedded.controller == first.controller
    assert embedded.disturbances == first.disturbances
    a, b = run_scenario(first), run_scenario(embedded)
    ma = compute_metrics(a.log, 0.02, 1.0, {})
    mb = compute_metrics(b.log, 0.02, 1.0, {})
    assert ma == mb and ma["time_in_contact_s"] > 0.5
    np.testing.assert_array_equal(a.log["press_true"], b.log["press_true"])
