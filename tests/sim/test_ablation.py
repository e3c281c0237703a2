"""``omnisurf ablate``: every variant runs the same scenario and seed with its overrides only."""

from __future__ import annotations

import json
from pathlib import Path

from sim.ablation import VARIANTS, ablate, format_table
from sim.headless import RunResult, run_scenario
from sim.scenario import Scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def test_each_variant_changes_only_its_own_parameters(tmp_path):
    seen: dict[str, Scenario] = {}

    def run(scenario: Scenario, name: str) -> RunResult:
        seen[name] = scenario
        return run_scenario(scenario, world="inline")  # no world process to start per variant

    results = ablate(
        SCENARIOS / "flat_panel.toml", tmp_path, run, ["scenario.duration=0.2"], seed=3
    )
    assert list(results) == list(VARIANTS)
    on_disk = json.loads((tmp_path / "ablation.json").read_text())
    assert set(on_disk) == set(VARIANTS) and "force_rmse_n" in on_disk["full_shaping"]
    full = seen["full_shaping"].controller
    assert {s.disturbances.seed for s in seen.values()} == {3}
    assert not seen["no_acceleration_limit"].controller.base.limit_acceleration
    assert not seen["no_normal_scaling"].controller.base.scale_normal
    assert seen["w12_shared_base"].controller.weights != full.weights
    assert not seen["no_curvature_feedforward"].controller.alignment.feedforward
    assert not seen["no_drift_observer"].controller.bias_observer.enabled
    assert not seen["no_kinematic_slope"].controller.alignment.kinematic
    # Everything else as in the full variant.
    assert seen["no_drift_observer"].controller.alignment == full.alignment
    assert seen["no_curvature_feedforward"].controller.bias_observer == full.bias_observer
    assert seen["no_kinematic_slope"].controller.alignment.feedforward == full.alignment.feedforward
    assert seen["no_kinematic_slope"].controller.bias_observer == full.bias_observer
    table = format_table(results)
    assert all(name in table for name in VARIANTS)
