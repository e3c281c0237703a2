"""Recording of headless runs: what the controller received and sent, the robot's feedback, the
controller state, events and the simulator's truth, as ROS 2 messages into a SessionRecorder,
written from the run log's columns."""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

from analysis.run_log import RunLog
from analysis.tick_messages import tick_messages
from controller.description import ARM_JOINTS, MJCF_PATH
from transport.recording.metadata import (
    PARAMETERS_METADATA,
    SCENARIO_ATTACHMENT,
    SCENARIO_METADATA,
    parameters_metadata,
    record_mjcf,
    session_metadata,
)
from transport.recording.writer import SessionRecorder
from transport.service.operator_requests import trajectory_request_to_msg
from transport.wire import msgtypes as t_
from transport.wire import topics
from transport.wire.codec import encode
from transport.wire.controller_messages import event_msg


class TickRecorder:
    """Records a headless run's ticks from its run log into a ``SessionRecorder``.

    A lockstep run keeps every tick in its ``analysis.run_log.RunLog``; the messages are built from
    those columns when the recording closes (``close``), through fixed CDR templates
    (``transport.wire.cdr_template``), all ticks of a topic at once. The loop pays nothing per tick
    for its recording, and what is written is exactly what the codec would encode from the
    tick's objects (``tests/analysis/test_to_recording.py``).

    Per tick: ``/omnisurf/state`` (every ``state_every``-th tick), the operator command as
    received, ``/joint_states``, the F/T wrench, the base odometry, the base command, one
    ``/omnisurf/events`` message per event, the simulator's truth (``/omnisurf/sim/truth``,
    SimTruth) unless ``sim_truth`` is False; and each trajectory submitted
    (``/omnisurf/cmd/trajectory``) before the tick it was submitted at. Log times are the
    feedback's stamp [ns].

    Args:
        recorder: where to write.
        arm_joints: names of the arm joints, in ``Feedback.q_arm`` order.
        state_every: record the ControllerState every n-th tick (1: every tick).
        sim_truth: record the simulator's truth.
    """

    def __init__(
        self,
        recorder: SessionRecorder,
        arm_joints: Sequence[str],
        state_every: int = 1,
        sim_truth: bool = True,
    ) -> None:
        self.recorder = recorder
        self.arm_joints = tuple(arm_joints)
        self.state_every = max(1, int(state_every))
        self.sim_truth = bool(sim_truth)
        self._trajectories: list[tuple[float, bytes]] = []
        self._log: RunLog | None = None
        self._written_rows = 0

    def begin(self, log: RunLog) -> None:
        """The run log whose rows are the ticks to record."""
        self._log = log

    def trajectory(self, spec: Any, stamp: float) -> None:
        """A trajectory submitted at ``stamp`` [s] (``RasterParams`` or ``SpiralParams``), kept
        as the TrajectoryRequest a console would send."""
        seq = len(self._trajectories) + 1
        msg = trajectory_request_to_msg(spec, stamp=stamp, seq=seq)
        self._trajectories.append((float(stamp), bytes(encode(msg))))

    def run_summary(self, wall_seconds: float, tick_percentiles_us: Mapping[str, float]) -> None:
        """Records the run's timing (metadata ``run``: ``wall_seconds`` [s], tick percentiles
        [µs], as exact float reprs), which only the running process knows."""
        data = {"wall_seconds": repr(float(wall_seconds))}
        data.update({k: repr(float(v)) for k, v in tick_percentiles_us.items()})
        self.recorder.add_metadata("run", data)

    def flush(self) -> None:
        """Hands the log's rows not yet written to the recorder (the run goes on)."""
        if self._log is not None:
            self._write_ticks(self._log)

    def close(self) -> None:
        """Writes the log's ticks (those run so far, after an interruption) and closes the
        recording (``SessionRecorder.close``). Ctrl-C or SIGTERM meanwhile waits until the file
        is finished, then raises ``KeyboardInterrupt``."""
        with _signals_held():
            if not self.recorder.closed:
                self.flush()
            self.recorder.close()

    def close_into(self, path: str | Path) -> Path:
        """Closes the recording and moves it to ``path`` (if elsewhere); returns ``path``."""
        self.close()
        target = Path(path)
        if self.recorder.path.resolve() != target.resolve():
            target.parent.mkdir(parents=True, exist_ok=True)
            self.recorder.path.replace(target)
            self.recorder.path = target
        return target

    def _write_ticks(self, log: RunLog) -> None:
        start, n = self._written_rows, log.rows
        if n <= start:
            return
        self._written_rows = n
        rows = slice(start, n)
        per_topic = tick_messages(log, rows, self.arm_joints, self.state_every, self.sim_truth)
        events: dict[int, list[bytes]] = {}
        t = log["t"]
        ticks = {float(stamp): i for i, stamp in enumerate(t[rows].tolist(), start)}
        for stamp, text in log.events:
            i = ticks.get(float(stamp))
            if i is not None:
                events.setdefault(i, []).append(bytes(encode(event_msg(text, stamp=stamp))))
        trajectories = sorted(self._trajectories)
        put = self.recorder.record_blocking
        k = 0
        for j, i in enumerate(range(start, n)):
            stamp = float(t[i])
            ns = int(round(stamp * 1e9))
            while k < len(trajectories) and trajectories[k][0] <= stamp:
                ts, data = trajectories[k]
                put(topics.TRAJECTORY, t_.TRAJECTORY_REQUEST, data, int(round(ts * 1e9)))
                k += 1
            for topic, type_name, messages in per_topic:
                message = messages[j]
                if message is not None:
                    put(topic, type_name, message, ns)
            for event in events.get(i, ()):
                put(topics.EVENTS, t_.CONTROLLER_EVENT, event, ns)


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """SIGINT and SIGTERM wait for the end of the block, then raise ``KeyboardInterrupt``
    (in the main thread; elsewhere signals are not delivered anyway)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    held = (signal.SIGINT, signal.SIGTERM)
    previous = {s: signal.signal(s, lambda signum, _frame: caught.append(signum)) for s in held}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
    if caught:
        raise KeyboardInterrupt


def headless_recorder(
    path: str | Path, scenario: Any, state_every: int = 1, sim_truth: bool = True
) -> TickRecorder:
    """A ``TickRecorder`` for a headless run of ``scenario`` (a ``sim.scenario.Scenario``): the
    session metadata, the controller parameters (metadata ``parameters``), the robot's MJCF
    (``record_mjcf``) and the scenario TOML (attachment ``scenario.toml``); ``sim_truth``
    False leaves the simulator's truth out (a recording as a real robot's would be)."""

    meta = session_metadata(
        robot="rb-kairos-ur5e (sim)",
        scenario=str(getattr(scenario, "name", "")),
        seed=getattr(getattr(scenario, "disturbances", None), "seed", None),
        target="sim",
        duration_s=str(getattr(scenario, "duration", "")),
        state_every=str(state_every),
    )
    rec = SessionRecorder(path, meta)
    rec.add_metadata(PARAMETERS_METADATA, parameters_metadata(scenario.controller))
    record_mjcf(rec, MJCF_PATH.read_text())  # the world is built from it (sim.world)
    source = getattr(scenario, "source", "")
    if source:
        rec.attach(SCENARIO_ATTACHMENT, source.encode(), "application/toml")
        rec.add_metadata(SCENARIO_METADATA, {"text": source})
    return TickRecorder(rec, ARM_JOINTS, state_every=state_every, sim_truth=sim_truth)
