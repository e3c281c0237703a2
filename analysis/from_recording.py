"""A run rebuilt from its recording: the run log, then the metrics and plots ``omnisurf run``
wrote (``omnisurf plot``).

One row per recorded ControllerState (every tick in a headless run). The controller's side of a
row comes from the state, the measured base velocity from the odometry of the same stamp, the
simulator's raw truth from the SimTruth of the same tick; the scenario (surfaces, coverage
radius, name) from the recording's ``scenario.toml`` attachment, the trajectories of the
automatic segments from the recorded TrajectoryRequests, the run's wall time and tick
percentiles from the metadata ``run``. With all of them the rebuilt log holds the numbers the
run held, and its metrics equal the run's ``metrics.json``.

A recording without SimTruth (a real robot's session) gives a log of measured data only: the
truth columns are NaN, ``contact_point`` is the controller's contact pose (odom), and the
metrics that need the truth are null and listed in ``needs_sim_truth``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from analysis.files import write_text_whole
from analysis.metrics import compute_metrics
from analysis.plots import write_plots
from analysis.run_log import (
    DERIVED_TRUTH,
    FAULTS,
    MODES,
    RAW_TRUTH,
    RunLog,
    SurfaceQuery,
    auto_segments,
    flag_bits,
)
from controller.modes import Mode
from transport.recording.metadata import SCENARIO_METADATA
from transport.recording.reader import iter_messages, recording_info
from transport.recording.sim_truth import read_sim_truth
from transport.service import operator_requests
from transport.wire import codec, ros_messages, topics
from transport.wire import msgtypes as t
from transport.wire.geometry import twist6_array, vector3_array, wrench_array

_TOPICS = (
    topics.STATE,
    topics.SIM_TRUTH,
    topics.EVENTS,
    topics.TRAJECTORY,
    topics.ODOMETRY,
    topics.JOINT_STATES,
    topics.WRENCH,
    topics.OPERATOR,
)


class RecordedScenario(Protocol):
    """The scenario a recording ran, as the rebuilt run needs it (``sim.scenario.Scenario``)."""

    # Read-only members, as the frozen ``Scenario`` dataclass has them.
    @property
    def name(self) -> str: ...

    @property
    def source(self) -> str: ...  # the scenario TOML as run

    @property
    def coverage_radius(self) -> float: ...  # the brush's disc radius for coverage [m]

    @property
    def surfaces(self) -> Sequence[SurfaceQuery]: ...


ScenarioReader = Callable[[str], RecordedScenario]  # scenario TOML as run -> scenario
_TIMING = ("tick_p50_us", "tick_p99_us")


@dataclass
class RecordedRun:
    """What a recording holds of a run.

    Attributes:
        log: the rebuilt run log (truth columns derived when ``has_truth``).
        scenario: the scenario as run, None when the recording has none (a robot session).
        name: the scenario's name, else the recording's file stem.
        wall_seconds: the run's wall time [s] (metadata ``run``), NaN when absent.
        tick_percentiles_us: tick time percentiles [µs] (metadata ``run``).
        has_truth: the recording carries the simulator's truth for every row.
        coverage_radius: the brush's disc radius for coverage [m] (the scenario's).
    """

    log: RunLog
    scenario: RecordedScenario | None
    name: str
    wall_seconds: float = math.nan
    tick_percentiles_us: dict[str, float] = field(default_factory=dict)
    has_truth: bool = False
    coverage_radius: float = 0.02


def load_recorded_run(path: str | Path, read_scenario: ScenarioReader | None = None) -> RecordedRun:
    """Rebuilds the run of a recording (see the module).

    Args:
        path: the MCAP file.
        read_scenario: reads the recorded scenario TOML (``sim.scenario.parse_recorded``); None
            ignores the scenario, as for a robot's session, and leaves the truth underived.

    Raises:
        ValueError: the recording holds no ControllerState.
    """
    path = Path(path)
    info = recording_info(path)
    states: list[Any] = []
    truth: dict[int, Any] = {}
    odometry: dict[int, Any] = {}
    measured: dict[str, dict[int, Any]] = {"joints": {}, "wrench": {}, "operator": {}}
    events: list[tuple[int, str]] = []
    requests: list[tuple[int, Any]] = []
    for topic, type_name, log_time, data in iter_messages(path, _TOPICS):
        if topic == topics.STATE:
            states.append(codec.decode(data, type_name or t.CONTROLLER_STATE))
        elif topic == topics.SIM_TRUTH:
            msg = codec.decode(data, t.SIM_TRUTH)
            truth[int(msg.tick)] = msg
        elif topic == topics.ODOMETRY:
            odometry[log_time] = codec.decode(data, t.ODOMETRY)
        elif topic == topics.JOINT_STATES:
            measured["joints"][log_time] = codec.decode(data, t.JOINT_STATE)
        elif topic == topics.WRENCH:
            measured["wrench"][log_time] = codec.decode(data, t.WRENCH_STAMPED)
        elif topic == topics.OPERATOR:
            measured["operator"][log_time] = codec.decode(data, t.OPERATOR_COMMAND)
        elif topic == topics.EVENTS:
            events.append((log_time, codec.decode(data, t.CONTROLLER_EVENT).text))
        elif topic == topics.TRAJECTORY:
            requests.append((log_time, codec.decode(data, t.TRAJECTORY_REQUEST)))
    if not states:
        raise ValueError(f"{path}: no {topics.STATE} messages: nothing to rebuild a run from")
    states.sort(key=lambda m: int(m.tick))
    has_truth = all(int(m.tick) in truth for m in states)
    log = _log(states, truth if has_truth else {}, odometry, measured)
    text = info["metadata"].get(SCENARIO_METADATA, {}).get("text", "")
    scenario = read_scenario(text) if text and read_scenario is not None else None
    time_of = {_stamp_ns(m.header.stamp): float(log["t"][i]) for i, m in enumerate(states)}
    log.events = [(time_of.get(ns, ns / 1e9), text) for ns, text in events]
    submitted = [
        (time_of.get(ns, ns / 1e9), operator_requests.msg_to_trajectory(m).params)
        for ns, m in requests
    ]
    dt = float(np.median(np.diff(log["t"]))) if log.rows > 1 else 0.0
    log.segments = auto_segments(log, submitted, end=float(log["t"][-1]) + dt)
    if has_truth and scenario is not None:
        log.finalize(scenario.surfaces)
    run = info["metadata"].get("run", {})
    return RecordedRun(
        log=log,
        scenario=scenario,
        name=scenario.name if scenario is not None else path.stem,
        wall_seconds=float(run.get("wall_seconds", "nan")),
        tick_percentiles_us={k: float(run[k]) for k in _TIMING if k in run},
        has_truth=has_truth and scenario is not None,
        coverage_radius=scenario.coverage_radius if scenario is not None else 0.02,
    )


def write_recorded_outputs(run: RecordedRun, out: Path) -> dict[str, Any]:
    """Writes metrics.json, the plots and the log of a rebuilt run into ``out``; returns the
    metrics (see ``analysis.metrics.compute_metrics``)."""

    out.mkdir(parents=True, exist_ok=True)
    metrics = compute_metrics(
        run.log,
        coverage_radius=run.coverage_radius,
        wall_seconds=run.wall_seconds,
        tick_percentiles_us=run.tick_percentiles_us,
    )
    write_text_whole(out / "metrics.json", json.dumps(metrics, indent=2) + "\n")
    if run.scenario is not None:
        write_text_whole(out / "scenario.toml", run.scenario.source)
    run.log.save(out)
    write_plots(run.log, out, title=run.name)
    return metrics


def _log(
    states: list[Any],
    truth: dict[int, Any],
    odometry: dict[int, Any],
    measured: dict[str, dict[int, Any]],
) -> RunLog:
    n = len(states)
    log = RunLog(n=n)
    log.has_truth = bool(truth)
    c = log.columns
    if not truth:
        for name in (*RAW_TRUTH, *DERIVED_TRUTH):
            c[name][:] = np.nan
    modes = {m.value: k for k, m in enumerate(MODES)}
    faults = {f.value: k for k, f in enumerate(FAULTS)}
    joints, wrenches, operators = measured["joints"], measured["wrench"], measured["operator"]
    for i, s in enumerate(states):
        ns = _stamp_ns(s.header.stamp)
        sim = truth.get(int(s.tick))
        c["t"][i] = sim.time if sim is not None else ns / 1e9
        c["mode"][i] = modes.get(s.mode, modes[Mode.IDLE.value])
        c["flags"][i] = flag_bits(s.flags)
        c["setpoint"][i] = s.force_setpoint
        c["press_measured"][i] = s.press_force
        c["tilt_estimate"][i] = s.tilt_estimate
        tw = s.tool_twist
        c["trajectory_progress"][i] = s.trajectory_progress
        c["base_operator"][i] = _planar(s.operator_base_command)
        c["base_command"][i] = _planar(s.base_command)
        c["lambda"][i] = s.damping_lambda
        c["sigma_min"][i] = s.sigma_min
        c["manipulability"][i] = s.manipulability
        c["base_normal_scale"][i] = s.base_normal_scale
        c["fault"][i] = faults.get(s.fault, 0)
        q = np.asarray(s.joint_positions, dtype=float)
        c["base_pose_odometry"][i], c["q_arm"][i] = q[:3], q[3:9]
        c["qd_arm_command"][i] = np.asarray(s.joint_velocity_command, dtype=float)[3:9]
        c["wrench_contact"][i] = wrench_array(s.wrench_contact)
        c["tool_twist"][i] = twist6_array(tw)
        c["reach_margin"][i] = s.reach_margin
        c["joint_limit_margin"][i] = s.joint_limit_margin
        c["dexterity_direction"][i] = (s.dexterity_direction.x, s.dexterity_direction.y)
        c["dexterity_magnitude"][i] = s.dexterity_magnitude
        js, w, op = joints.get(ns), wrenches.get(ns), operators.get(ns)
        c["qd_arm"][i] = np.asarray(js.velocity, dtype=float) if js is not None else np.nan
        c["wrench_sensor"][i] = ros_messages.read_wrench_stamped(w) if w is not None else np.nan
        c["tool_operator"][i] = (
            (op.tool_velocity.x, op.tool_velocity.y) if op is not None else (np.nan, np.nan)
        )
        odom = odometry.get(ns)
        c["base_odometry"][i] = _planar(odom.twist.twist) if odom is not None else np.nan
        if sim is not None:
            for name, value in read_sim_truth(sim).items():
                c[name][i] = value
        else:
            c["contact_point"][i] = vector3_array(s.contact_pose.position)
    log.rows = n
    return log


def _planar(tw: Any) -> tuple[float, float, float]:
    return (tw.linear.x, tw.linear.y, tw.angular.z)


def _stamp_ns(stamp: Any) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)
