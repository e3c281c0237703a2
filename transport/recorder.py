"""Session recording: every message of a run into one MCAP file (profile ``ros2``).

Channels carry ``ros2msg`` schemas (``transport.msgtypes.schema_text``, the project's own ``.msg``
types embedded) and ``cdr`` payloads (``transport.codec.encode``), so Foxglove, ``ros2 bag`` (MCAP
storage) and ``mcap`` read the file as any ROS 2 recording.

``SessionRecorder.record`` never blocks the control loop: it puts the message on a bounded queue
and a background thread encodes and writes it; when the queue is full the message is dropped and
counted. Chunks are small (64 KiB) so that a process killed before ``close`` loses at most the
open chunk: ``mcap.stream_reader.StreamReader`` recovers every complete one.
"""

from __future__ import annotations

import collections
import datetime
import json
import threading
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from mcap.writer import CompressionType, Writer

from transport import msgtypes as t
from transport.codec import (
    encode,
    event_msg,
    joint_state_msg,
    operator_command_to_msg,
    step_result_to_state_msg,
    twist_stamped_msg,
    wrench_stamped_msg,
)
from transport.msgtypes import schema_text

if TYPE_CHECKING:
    from controller.robot import Feedback
    from controller.tracker import StepResult

PROFILE = "ros2"
SCHEMA_ENCODING = "ros2msg"
MESSAGE_ENCODING = "cdr"
LIBRARY = "omnisurf-recorder"

TOPIC_STATE = "/omnisurf/state"
TOPIC_OPERATOR = "/omnisurf/cmd/operator"
TOPIC_JOINT_STATES = "/joint_states"
TOPIC_WRENCH = "/force_torque_sensor_broadcaster/wrench"
TOPIC_BASE_CMD = "/robot/robotnik_base_control/cmd_vel"
TOPIC_EVENTS = "/omnisurf/events"

_COMPRESSION = {
    "zstd": CompressionType.ZSTD,
    "lz4": CompressionType.LZ4,
    "none": CompressionType.NONE,
}


class RecorderError(RuntimeError):
    """The recorder could not write its file (raised by ``close``)."""


class SessionRecorder:
    """Writes one MCAP recording from a background thread.

    Args:
        path: the file to write (its folder is created).
        metadata: session facts (robot, start time, version, scenario, ...) written as the MCAP
            metadata record ``session``; values are strings.
        chunk_size: uncompressed bytes per chunk; a killed process loses at most one chunk.
        compression: ``zstd``, ``lz4`` or ``none``.
        queue_size: messages the queue holds before ``record`` drops.

    Attributes:
        path: the file.
        dropped: messages dropped because the queue was full.
        written: messages written so far.
    """

    def __init__(
        self,
        path: str | Path,
        metadata: Mapping[str, str],
        chunk_size: int = 64 * 1024,
        compression: str = "zstd",
        queue_size: int = 50_000,
    ) -> None:
        if compression not in _COMPRESSION:
            raise ValueError(f"compression {compression!r}: allowed {', '.join(_COMPRESSION)}")
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.dropped = 0
        self.written = 0
        # A deque, not a queue.Queue: append is atomic and wakes nobody (a Queue's notify per
        # message tripled the cost per tick); the writer polls every ``poll_s``.
        self._queue: collections.deque[Any] = collections.deque()
        self._queue_size = int(queue_size)
        self._poll_s = 0.01
        self._stop = threading.Event()
        self._busy = False
        self._drop_lock = threading.Lock()
        self._closed = False
        self._error: BaseException | None = None
        self._file = self.path.open("wb")
        self._writer = Writer(
            self._file, chunk_size=chunk_size, compression=_COMPRESSION[compression]
        )
        self._writer.start(profile=PROFILE, library=LIBRARY)
        self._writer.add_metadata("session", {str(k): str(v) for k, v in metadata.items()})
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._sequence: dict[int, int] = {}
        self._thread = threading.Thread(target=self._run, name="session-recorder", daemon=True)
        self._thread.start()

    # --- producer side (any thread, never blocks) ------------------------------------------------

    def record(self, topic: str, type_name: str, msg_or_bytes: Any, log_time_ns: int) -> bool:
        """Queues one message; returns False when it was dropped (queue full or closed).

        Args:
            topic: the channel, e.g. ``/omnisurf/state``.
            type_name: the ROS 2 type, ``package/msg/Type``.
            msg_or_bytes: a message object of the type store, or its CDR bytes.
            log_time_ns: when it was logged [ns] (simulated time in a headless run).
        """
        if self._closed or len(self._queue) >= self._queue_size:
            self._count_drop()
            return False
        self._queue.append(("msg", topic, type_name, msg_or_bytes, int(log_time_ns)))
        return True

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """Queues a metadata record (never dropped)."""
        self._queue.append(("metadata", name, {str(k): str(v) for k, v in data.items()}))

    def attach(self, name: str, data: bytes, media_type: str, log_time_ns: int = 0) -> None:
        """Queues an attachment, e.g. the scenario TOML (never dropped)."""
        self._queue.append(("attachment", name, bytes(data), media_type, int(log_time_ns)))

    def close(self) -> None:
        """Writes what is queued, the recorder's counts (metadata ``recording``) and the footer.

        Raises:
            RecorderError: the background thread failed (the file may lack its footer).
        """
        if self._closed:
            return
        self._closed = True
        self._stop.set()
        self._thread.join()
        try:
            if self._error is None:
                self._writer.add_metadata(
                    "recording", {"written": str(self.written), "dropped": str(self.dropped)}
                )
                self._writer.finish()
        finally:
            self._file.close()
        if self._error is not None:
            raise RecorderError(f"{self.path}: recording failed: {self._error}") from self._error

    def wait_idle(self, timeout: float = 10.0) -> bool:
        """Waits until the queue is empty and its messages are handed to the file (tests)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if not self._queue and not self._busy:
                return True
            time.sleep(0.005)
        return False

    def __enter__(self) -> SessionRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _count_drop(self) -> None:
        with self._drop_lock:
            self.dropped += 1

    # --- writer thread ---------------------------------------------------------------------------

    def _run(self) -> None:
        while True:
            stopping = self._stop.wait(self._poll_s)
            self._drain()
            if stopping:
                self._drain()  # what came in while the flag was read
                return

    def _drain(self) -> None:
        q = self._queue
        while q:
            self._busy = True
            item = q.popleft()
            if self._error is not None:
                continue  # keep draining; close() reports the error
            try:
                self._write(item)
            except BaseException as exc:
                self._error = exc
        if self._busy and self._error is None:
            self._file.flush()  # completed chunks reach the OS: a kill keeps them
        self._busy = False

    def _write(self, item: tuple[Any, ...]) -> None:
        kind = item[0]
        if kind == "msg":
            _, topic, type_name, payload, log_time = item
            data = payload if isinstance(payload, bytes | bytearray) else encode(payload)
            channel = self._channel(topic, type_name)
            seq = self._sequence[channel] = self._sequence[channel] + 1
            self._writer.add_message(channel, log_time, bytes(data), log_time, seq)
            self.written += 1
        elif kind == "metadata":
            self._writer.add_metadata(item[1], item[2])
        elif kind == "attachment":
            _, name, data, media_type, log_time = item
            self._writer.add_attachment(time.time_ns(), log_time, name, media_type, data)

    def _channel(self, topic: str, type_name: str) -> int:
        channel = self._channels.get(topic)
        if channel is not None:
            return channel
        schema = self._schemas.get(type_name)
        if schema is None:
            schema = self._writer.register_schema(
                type_name, SCHEMA_ENCODING, schema_text(type_name).encode()
            )
            self._schemas[type_name] = schema
        channel = self._writer.register_channel(topic, MESSAGE_ENCODING, schema)
        self._channels[topic] = channel
        self._sequence[channel] = 0
        return channel


# --- a session of the controller ---------------------------------------------------------------


def session_metadata(
    *, robot: str, scenario: str = "", seed: int | None = None, **extra: str
) -> dict[str, str]:
    """The ``session`` metadata: robot, start time (UTC, ISO 8601), omnisurf version, scenario."""
    try:
        from importlib.metadata import version

        omnisurf_version = version("omnisurf")
    except Exception:  # not installed (source tree)
        omnisurf_version = "unknown"
    data = {
        "robot": robot,
        "start_time": datetime.datetime.now(datetime.UTC).isoformat(),
        "omnisurf_version": omnisurf_version,
        "scenario": scenario,
        "seed": "" if seed is None else str(seed),
    }
    data.update(extra)
    return data


def parameters_metadata(params: Any) -> dict[str, str]:
    """A dataclass of parameters as metadata: one string per field (JSON for non-scalars)."""
    import dataclasses

    out: dict[str, str] = {}
    for name, value in dataclasses.asdict(params).items():
        out[name] = value if isinstance(value, str) else json.dumps(value, default=_jsonable)
    return out


class TickRecorder:
    """Records the topics of each control tick into a ``SessionRecorder``.

    Per tick: ``/omnisurf/state`` (every ``state_every``-th tick), the operator command as
    received, ``/joint_states``, the F/T wrench, the base command, and one
    ``/omnisurf/events`` message per event. Log times are the feedback's stamp [ns].

    Args:
        recorder: where to write.
        arm_joints: names of the arm joints, in ``Feedback.q_arm`` order.
        state_every: record the ControllerState every n-th tick (1: every tick).
    """

    def __init__(
        self, recorder: SessionRecorder, arm_joints: Sequence[str], state_every: int = 1
    ) -> None:
        self.recorder = recorder
        self.arm_joints = tuple(arm_joints)
        self.state_every = max(1, int(state_every))

    def tick(
        self,
        tick: int,
        feedback: Feedback,
        result: StepResult,
        *,
        T_odom_contact: np.ndarray,
        force_setpoint: float,
        tool_velocity: np.ndarray,
        base_velocity: np.ndarray,
        operator_stamp: float,
        operator_seq: int,
    ) -> None:
        """Records one tick (see the class)."""
        stamp = float(feedback.stamp)
        ns = int(round(stamp * 1e9))
        rec = self.recorder.record
        if tick % self.state_every == 0:
            state = step_result_to_state_msg(
                feedback,
                result,
                T_odom_contact=T_odom_contact,
                force_setpoint=force_setpoint,
                operator_base_velocity=base_velocity,
                tick=tick,
            )
            rec(TOPIC_STATE, t.CONTROLLER_STATE, state, ns)
        op = operator_command_to_msg(
            tool_velocity, base_velocity, stamp=operator_stamp, seq=operator_seq
        )
        rec(TOPIC_OPERATOR, t.OPERATOR_COMMAND, op, ns)
        joints = joint_state_msg(self.arm_joints, feedback.q_arm, feedback.qd_arm, stamp=stamp)
        rec(TOPIC_JOINT_STATES, t.JOINT_STATE, joints, ns)
        rec(
            TOPIC_WRENCH,
            t.WRENCH_STAMPED,
            wrench_stamped_msg(feedback.wrench_sensor, stamp=stamp),
            ns,
        )
        rec(
            TOPIC_BASE_CMD,
            t.TWIST_STAMPED,
            twist_stamped_msg(result.command.base_velocity, stamp=stamp),
            ns,
        )
        for text in result.events:
            rec(TOPIC_EVENTS, t.CONTROLLER_EVENT, event_msg(text, stamp=stamp), ns)

    def tick_sim(
        self,
        tick: int,
        robot: Any,
        feedback: Feedback,
        result: StepResult,
        op: Any,
        force_setpoint: float,
    ) -> None:
        """Records one tick of a headless run: ``robot`` a ``sim.robot.SimRobot`` (its pad pose
        stands for the contact pose), ``op`` the operator script's tick (``tool``, ``base``), sent
        with the tick's stamp and the tick as its sequence number."""
        self.tick(
            tick,
            feedback,
            result,
            T_odom_contact=site_pose(robot.data, robot.world.contact_site_id),
            force_setpoint=force_setpoint,
            tool_velocity=op.tool,
            base_velocity=op.base,
            operator_stamp=feedback.stamp,
            operator_seq=tick,
        )

    def close(self) -> None:
        """Closes the recording (``SessionRecorder.close``)."""
        self.recorder.close()

    def close_into(self, path: str | Path) -> Path:
        """Closes the recording and moves it to ``path`` (if elsewhere); returns ``path``."""
        self.recorder.close()
        target = Path(path)
        if self.recorder.path.resolve() != target.resolve():
            target.parent.mkdir(parents=True, exist_ok=True)
            self.recorder.path.replace(target)
            self.recorder.path = target
        return target


def _jsonable(value: Any) -> Any:
    return value.tolist() if isinstance(value, np.ndarray) else str(value)


def site_pose(data: Any, site_id: int) -> np.ndarray:
    """The (4, 4) pose of a MuJoCo site in the world frame (``mujoco.MjData``, site index): the
    simulator's pad pose, cheaper than the controller's forward kinematics."""
    T = np.eye(4)
    T[:3, :3] = np.asarray(data.site_xmat[site_id]).reshape(3, 3)
    T[:3, 3] = data.site_xpos[site_id]
    return T


def headless_recorder(path: str | Path, scenario: Any, state_every: int = 1) -> TickRecorder:
    """A ``TickRecorder`` for a headless run of ``scenario`` (a ``sim.scenario.Scenario``): the
    session metadata, the controller parameters (metadata ``parameters``) and the scenario TOML
    (attachment ``scenario.toml``)."""
    from controller.description import ARM_JOINTS

    meta = session_metadata(
        robot="rb-kairos-ur5e (sim)",
        scenario=str(getattr(scenario, "name", "")),
        seed=getattr(getattr(scenario, "disturbances", None), "seed", None),
        target="sim",
        duration_s=str(getattr(scenario, "duration", "")),
        state_every=str(state_every),
    )
    rec = SessionRecorder(path, meta)
    rec.add_metadata("parameters", parameters_metadata(scenario.controller))
    source = getattr(scenario, "source", "")
    if source:
        rec.attach("scenario.toml", source.encode(), "application/toml")
        rec.add_metadata("scenario_toml", {"text": source})
    return TickRecorder(rec, ARM_JOINTS, state_every=state_every)
