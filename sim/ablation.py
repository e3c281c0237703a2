"""Ablation of the paper's base-command shaping and of its weighting choice, and of the three
additions to its torque alignment (the curvature feed-forward, the F/T drift observer, the
kinematic slope), same scenario and seed for every variant."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

from analysis.files import write_text_whole
from sim.headless import RunResult, write_outputs
from sim.scenario import Scenario, load_scenario

VARIANTS: dict[str, list[str]] = {
    "full_shaping": [],
    "no_acceleration_limit": ["controller.base.limit_acceleration=false"],
    "no_normal_scaling": ["controller.base.scale_normal=false"],
    "no_shaping": [
        "controller.base.limit_acceleration=false",
        "controller.base.scale_normal=false",
    ],
    "w12_shared_base": ['controller.weights="shared_base"'],
    "no_curvature_feedforward": ["controller.alignment.feedforward=false"],
    "no_drift_observer": ["controller.bias_observer.enabled=false"],
    "no_kinematic_slope": ["controller.alignment.kinematic=false"],
}
TABLE_KEYS = (
    "force_rmse_n",
    "force_p99_abs_error_n",
    "force_peak_abs_error_n",
    "contact_losses",
    "tilt_rms_deg",
    "tangential_speed_rmse_pct",
    "base_cmd_tracking_rmse",
)

Runner = Callable[[Scenario, str], RunResult]


def ablate(
    path: Path,
    out: Path,
    run: Runner,
    overrides: list[str] | None = None,
    seed: int | None = None,
) -> dict[str, dict[str, object]]:
    """Runs every variant; writes ``out/<variant>/`` and ``out/ablation.json``."""
    results: dict[str, dict[str, object]] = {}
    for name, extra in VARIANTS.items():
        scenario = load_scenario(path, [*(overrides or []), *extra], seed)
        result = run(scenario, name)
        results[name] = dict(write_outputs(result, out / name))
    out.mkdir(parents=True, exist_ok=True)
    write_text_whole(out / "ablation.json", json.dumps(results, indent=2) + "\n")
    return results


def format_table(results: dict[str, dict[str, object]]) -> str:
    """A fixed-width table of the headline metrics, one row per variant."""
    head = f"{'variant':24s}" + "".join(f"{k:>27s}" for k in TABLE_KEYS)
    lines = [head, "-" * len(head)]
    for name, m in results.items():
        cells = []
        for k in TABLE_KEYS:
            v = m.get(k)
            cells.append(f"{v:27.3f}" if isinstance(v, float) else f"{v!s:>27s}")
        lines.append(f"{name:24s}" + "".join(cells))
    full, none = results.get("full_shaping"), results.get("no_shaping")
    if full and none:
        a, b = full["force_peak_abs_error_n"], none["force_peak_abs_error_n"]
        if isinstance(a, float) and isinstance(b, float) and b > 0:
            lines.append(f"peak force error, full shaping vs none: {100 * (1 - a / b):.0f}% lower")
    return "\n".join(lines)
