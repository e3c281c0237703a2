"""One scenario run with a set of controller parameters, and its outputs.

``run_one`` is what every executor calls (this process, a worker process, a Ray task): it
loads the scenario with the parameters as ``controller.*`` overrides, runs it headless
(``sim.headless.run_scenario``) and returns its metrics, computed as ``omnisurf run`` computes
them. The caller writes the outcome into the study's folder (``write_outcome``), so a run on
another host still lands in DIR.
"""

from __future__ import annotations

import json
import os
import socket
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import tomli_w

from analysis.files import write_text_whole
from analysis.metrics import compute_metrics
from sim.headless import WORLD_MODES, run_scenario
from sim.scenario import load_scenario
from tuning.errors import TuningError
from tuning.suite import RunSpec


@dataclass(frozen=True)
class RunOutcome:
    """What one run gives back.

    Attributes:
        name: the run (``RunSpec.name``).
        metrics: its ``metrics.json`` (``analysis.metrics.compute_metrics``); empty on error.
        source: the scenario as run (the file, with the overrides and seed).
        where: host and process that ran it, and its wall time [s].
        error: why the run could not run ("" when it ran).
    """

    name: str
    metrics: dict[str, Any]
    source: str = ""
    where: dict[str, Any] = field(default_factory=dict)
    error: str = ""


def override_items(params: dict[str, Any]) -> list[str]:
    """``--set`` style overrides (``controller.admittance.damping=88.5``) of dotted parameters.

    Values are written as TOML, so a float reads back as the same float.
    """
    items = []
    for key, value in params.items():
        text = tomli_w.dumps({"v": value}).strip()
        items.append(f"controller.{key}={text.partition('=')[2].strip()}")
    return items


def run_one(spec: RunSpec, params: dict[str, Any], world: str = "process") -> RunOutcome:
    """Runs ``spec`` with ``params`` (dotted controller keys) applied over its ``[controller]``.

    A scenario the parameters make invalid (a combination the controller refuses) comes back
    as an outcome with ``error`` set, never raised: a worker or a Ray task always answers.
    """
    if world not in WORLD_MODES:
        raise TuningError(f"world = {world!r} is not allowed: one of {', '.join(WORLD_MODES)}")
    where = {"host": socket.gethostname(), "pid": os.getpid()}
    start = time.perf_counter()
    try:
        scenario = load_scenario(spec.path, override_items(params), spec.seed)
        result = run_scenario(scenario, world=world)
        metrics = compute_metrics(
            result.log,
            coverage_radius=scenario.coverage_radius,
            wall_seconds=result.wall_seconds,
            tick_percentiles_us=result.tick_percentiles_us,
        )
    except ValueError as exc:  # ScenarioError, ParameterError, SurfaceError ...
        where["wall_s"] = time.perf_counter() - start
        return RunOutcome(spec.name, {}, where=where, error=f"{spec.name}: {exc}")
    where["wall_s"] = round(time.perf_counter() - start, 3)
    return RunOutcome(spec.name, dict(metrics), scenario.source, where)


def write_outcome(outcome: RunOutcome, folder: Path) -> None:
    """``folder/metrics.json``, ``folder/scenario.toml`` (as run) and ``folder/run.json``
    (where it ran, or why it could not)."""
    folder.mkdir(parents=True, exist_ok=True)
    if outcome.metrics:
        write_text_whole(folder / "metrics.json", json.dumps(outcome.metrics, indent=2) + "\n")
    if outcome.source:
        write_text_whole(folder / "scenario.toml", outcome.source)
    info = {"name": outcome.name, **outcome.where}
    if outcome.error:
        info["error"] = outcome.error
    write_text_whole(folder / "run.json", json.dumps(info, indent=2) + "\n")


def read_metrics(folder: Path) -> dict[str, Any]:
    """A run's ``metrics.json`` as written by ``write_outcome``."""
    return dict(json.loads((folder / "metrics.json").read_text()))
