"""Headless runs: a scenario in lockstep (deterministic for a seed), its log, metrics and plots."""

from __future__ import annotations

import gc
import json
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from analysis.files import write_text_whole
from analysis.metrics import compute_metrics
from analysis.plots import write_plots
from analysis.run_log import RunLog, auto_segments
from analysis.to_recording import TickRecorder
from controller.configuration import RobotModel
from controller.loop import ControlLoop
from controller.modes import Request
from controller.params import with_overrides
from controller.raster import Raster, RasterParams
from controller.robot_io import OperatorInput
from controller.spiral import Spiral, SpiralParams
from controller.tracker import SurfaceTracker
from controller.trajectory import Trajectory
from sim.operator_script import OperatorScript
from sim.scenario import Scenario, TrajectorySpec
from sim.world_process import DelayedCommands, WorldProcess, scenario_robot

ProgressCallback = Callable[[float, float], None]  # (simulated seconds done, total)


@dataclass
class RunResult:
    scenario: Scenario
    log: RunLog
    wall_seconds: float
    tick_percentiles_us: dict[str, float]


def make_trajectory(spec: TrajectorySpec) -> Trajectory:
    if isinstance(spec, RasterParams):
        return Raster(spec)
    if isinstance(spec, SpiralParams):
        return Spiral(spec)
    raise TypeError(f"unknown trajectory {spec!r}")


WORLD_MODES = ("process", "inline")


def run_scenario(
    scenario: Scenario,
    on_progress: ProgressCallback | None = None,
    robot_model: RobotModel | None = None,
    recorder: TickRecorder | None = None,
    world: str = "process",
) -> RunResult:
    """Runs a scenario to its end in lockstep and returns the log; ``recorder`` (e.g.
    ``analysis.to_recording.headless_recorder``) records every tick, closed by ``write_outputs``.

    Each command takes effect one control period after the reading it answers
    (``sim.world_process``). ``world``: ``process`` steps the world in a child process while
    the law computes (faster on two cores: docs/scenarios.md and docs/performance.md give the
    factor), ``inline`` steps it in this process; both give the same run, bit for bit.
    """
    if world not in WORLD_MODES:
        raise ValueError(f"world = {world!r} is not allowed: one of {', '.join(WORLD_MODES)}")
    model = robot_model or RobotModel()
    if world == "process":
        robot: WorldProcess | DelayedCommands = WorldProcess(scenario, model.path)
    else:
        robot = DelayedCommands(scenario_robot(scenario), model)
    try:
        return _run(scenario, robot, on_progress, model, recorder)
    finally:
        robot.close()


def _run(
    scenario: Scenario,
    robot: WorldProcess | DelayedCommands,
    on_progress: ProgressCallback | None,
    robot_model: RobotModel,
    recorder: TickRecorder | None,
) -> RunResult:
    params = scenario.controller
    tracker = SurfaceTracker(params, robot_model)
    loop = ControlLoop(tracker, robot, clock=lambda: robot.t)
    script = OperatorScript(scenario.timeline)
    ticks = int(round(scenario.duration / robot.control_dt))
    log = RunLog(n=ticks)
    if recorder is not None:
        recorder.begin(log)  # the recording is written from the log's rows when it closes
    submitted: list[tuple[float, TrajectorySpec]] = []  # (stamp [s], trajectory)
    report_every = max(1, ticks // 200)
    # What exists now lives through the run: keep the collector from rescanning it every few
    # ticks (the loop allocates a few hundred objects a tick, and each scan walks them all).
    gc.freeze()
    start = time.perf_counter()
    for i in range(ticks):
        t = robot.t
        op = script.tick(t)
        for entry in op.fired:
            if entry.set:
                params = with_overrides(loop.tracker.params, dict(entry.set))
                loop.submit_params(params)
            if entry.trajectory is not None:
                submitted.append((t, entry.trajectory))
                loop.submit_trajectory(make_trajectory(entry.trajectory))
                if recorder is not None:
                    recorder.trajectory(entry.trajectory, t)
            for action in entry.actions:
                if action == "tare":
                    loop.submit_tare()
                else:
                    loop.submit_request(Request(action))
        loop.submit_operator(OperatorInput(op.tool, op.base, t, i))
        result = loop.tick()
        feedback = loop.last_feedback
        assert feedback is not None
        truth = robot.truth()
        setpoint = loop.tracker.params.force_setpoint
        log.record(feedback, result, op.base, setpoint, truth, op.tool)
        if on_progress is not None and (i % report_every == 0 or i == ticks - 1):
            on_progress(robot.t, scenario.duration)
    gc.unfreeze()
    log.segments = auto_segments(log, submitted, end=robot.t)
    log.finalize(scenario.surfaces)
    wall = time.perf_counter() - start
    return RunResult(scenario, log, wall, loop.stats.percentiles_us())


def write_outputs(
    result: RunResult, out: Path, recorder: TickRecorder | None = None
) -> dict[str, float | int | list[str] | None]:
    """Writes metrics.json, the log and the plots into ``out`` (and closes ``recorder`` into
    ``out/session.mcap``); returns the metrics."""

    out.mkdir(parents=True, exist_ok=True)
    try:
        metrics = compute_metrics(
            result.log,
            coverage_radius=result.scenario.coverage_radius,
            wall_seconds=result.wall_seconds,
            tick_percentiles_us=result.tick_percentiles_us,
        )
        write_text_whole(out / "metrics.json", json.dumps(metrics, indent=2) + "\n")
        write_text_whole(out / "scenario.toml", result.scenario.source)
        result.log.save(out)
        write_plots(result.log, out, title=result.scenario.name)
    finally:  # the run is recorded whole even if a figure or Ctrl-C stops the outputs
        if recorder is not None:
            recorder.run_summary(result.wall_seconds, result.tick_percentiles_us)
            recorder.close_into(out / "session.mcap")
    return metrics
