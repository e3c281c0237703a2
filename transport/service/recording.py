"""Recording of a live controller service session into one MCAP file (``SessionRecorder``).

What goes in (ROS 2 types, CDR; log times and header stamps on the controller's monotonic
clock [ns], its offset to Unix time in the ``session`` metadata):

- the commands as received, the sample's own bytes: ``/omnisurf/cmd/operator``,
  ``/omnisurf/cmd/mode``, ``/omnisurf/cmd/params``, ``/omnisurf/cmd/trajectory`` (refused ones
  too: the events say what became of each);
- every control tick (500 Hz): the feedback the tick used (``/joint_states``, the F/T
  ``/force_torque_sensor_broadcaster/wrench``, the base ``/robot/robotnik_base_control/odom``)
  and what it commanded (``/forward_velocity_controller/commands``,
  ``/robot/robotnik_base_control/cmd_vel``);
- what the service published, the bytes it put: ``/omnisurf/state``, ``/omnisurf/events``,
  ``/omnisurf/status``;
- metadata ``session`` (robot, target, controller id, clocks), ``parameters`` (the parameters
  at start), ``config`` (the service's options), the robot's MJCF (metadata ``robot_mjcf``,
  attachment ``robot.xml``) and the scenario TOML (attachment and metadata ``scenario_toml``).

The loop thread only appends a reference to the tick's feedback and command to a bounded deque
(no encoding and no lock on the loop thread; a full deque drops and counts, it never waits). A
converter thread encodes the messages every 10 ms (``transport.wire.cdr_template``: new numbers
written into fixed CDR bytes, a fraction of the cost of building message objects;
docs/performance.md gives the figures) and hands the bytes to
``SessionRecorder``, whose own thread writes them (and drops and counts when its queue is full).
``dropped`` is both counts; ``failed`` counts the ticks and messages that could not be encoded
(each skipped, the rest recorded on).
"""

from __future__ import annotations

import collections
import math
import threading
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from controller.description import ARM_JOINTS
from controller.robot_io import Command, Feedback
from transport.recording.metadata import parameters_metadata, record_mjcf, session_metadata
from transport.recording.writer import (
    SessionRecorder,
)
from transport.wire import msgtypes as t
from transport.wire import ros_messages, topics
from transport.wire.cdr_template import CdrTemplate

# Command key -> (recorded topic, type), for the samples and queries the service receives.
COMMANDS = {
    "operator": (topics.OPERATOR, t.OPERATOR_COMMAND),
    "mode": (topics.MODE, t.MODE_REQUEST),
    "params": (topics.PARAMS, t.PARAMETER_CHANGE),
    "trajectory": (topics.TRAJECTORY, t.TRAJECTORY_REQUEST),
}
MAX_TICKS = 5000  # ticks waiting for the converter (10 s at 500 Hz) before they are dropped


def recording_path(directory: str | Path, robot: str, target: str) -> Path:
    """A new file in ``directory``: ``<robot>-<target>-<local YYYYmmdd-HHMMSS>.mcap`` (``-2``,
    ``-3`` ... appended when taken)."""
    base = f"{robot}-{target}-{time.strftime('%Y%m%d-%H%M%S')}"
    path, n = Path(directory) / f"{base}.mcap", 1
    while path.exists():
        n += 1
        path = Path(directory) / f"{base}-{n}.mcap"
    return path


class ServiceRecording:
    """Records one controller service session (see the module docstring).

    Args:
        path: the MCAP file to write (its folder is created).
        robot: the robot name of the keys.
        target: ``sim`` or ``ros``.
        params: the controller parameters at start (metadata ``parameters``).
        scenario_name: the scenario's name ("" on the real robot).
        scenario_toml: the scenario's TOML text ("" on the real robot).
        mjcf: the robot description the controller runs, MJCF text ("": not recorded).
        config: the service's options as strings (metadata ``config``).
        clock: the controller's monotonic clock [s].

    Attributes:
        path: the file (absolute).
        ticks: ticks recorded so far.
        last_failure: why the last tick could not be converted, or None.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        robot: str,
        target: str,
        params: Any,
        scenario_name: str = "",
        scenario_toml: str = "",
        mjcf: str = "",
        config: Mapping[str, str] | None = None,
        clock: Any = time.monotonic,
    ) -> None:
        self.clock = clock
        offset = time.time() - clock()
        meta = session_metadata(
            robot=robot,
            scenario=scenario_name,
            target=target,
            source="controller service",
            clock="controller monotonic clock (CLOCK_MONOTONIC) [ns]",
            clock_to_unix_offset_s=f"{offset:.6f}",
        )
        self.recorder = SessionRecorder(Path(path).absolute(), meta)
        self.path = self.recorder.path
        self.recorder.add_metadata("parameters", parameters_metadata(params))
        self.recorder.add_metadata("config", dict(config or {}))
        if mjcf:
            record_mjcf(self.recorder, mjcf)
        if scenario_toml:
            self.recorder.attach("scenario.toml", scenario_toml.encode(), "application/toml")
            self.recorder.add_metadata("scenario_toml", {"text": scenario_toml})
        self.ticks = 0
        self._dropped_ticks = 0
        self._failed_ticks = 0
        self.last_failure: str | None = None
        self._cdr = tick_templates()
        self._pending: collections.deque[tuple[Feedback, Command]] = collections.deque()
        self._halt = threading.Event()
        self._closed = False
        self._thread = threading.Thread(target=self._run, name="omnisurf-recording", daemon=True)
        self._thread.start()

    @property
    def dropped(self) -> int:
        """Ticks and messages dropped so far (the loop and the writer never wait)."""
        return self._dropped_ticks + self.recorder.dropped

    @property
    def failed(self) -> int:
        """Ticks and messages that could not be encoded, skipped (the rest is recorded)."""
        return self._failed_ticks + self.recorder.failed

    # --- producers (never block) --------------------------------------------------------------

    def tick(self, feedback: Feedback, command: Command) -> None:
        """One control tick (loop thread): queues references, converts later."""
        if self._closed or len(self._pending) >= MAX_TICKS:
            self._dropped_ticks += 1
            return
        self._pending.append((feedback, command))

    def command(self, key: str, payload: bytes) -> None:
        """A command sample or query payload as received on ``cmd/<key>`` (Zenoh threads)."""
        topic, type_name = COMMANDS[key]
        self.recorder.record(topic, type_name, payload, _ns(self.clock()))

    def published(self, topic: str, type_name: str, payload: bytes, stamp: float) -> None:
        """A message the service put: its bytes, with its stamp [s] (publisher threads)."""
        self.recorder.record(topic, type_name, payload, _ns(stamp))

    # --- lifecycle ----------------------------------------------------------------------------

    def close(self) -> None:
        """Converts what is queued, then writes the counts and the footer
        (``SessionRecorder.close``; raises ``RecorderError`` if writing failed)."""
        if self._closed:
            return
        self._closed = True
        try:
            self._halt.set()
            self._thread.join(timeout=10.0)
            self._convert()
            counts = {
                "ticks": self.ticks,
                "dropped_ticks": self._dropped_ticks,
                "failed_ticks": self._failed_ticks,
            }
            self.recorder.add_metadata("service_recording", {k: str(v) for k, v in counts.items()})
        finally:
            self.recorder.close()

    # --- the converter thread -----------------------------------------------------------------

    def _run(self) -> None:
        while not self._halt.wait(0.01):
            self._convert()

    def _convert(self) -> None:
        pending = self._pending
        while pending:
            fb, cmd = pending.popleft()
            try:
                self._convert_tick(fb, cmd)
            except Exception as exc:  # one bad tick (a NaN stamp, a wrong shape): skip it
                self._failed_ticks += 1
                self.last_failure = f"tick {self.ticks + self._failed_ticks}: {exc!r}"
            time.sleep(0)  # hand the GIL over after each tick: the loop and callbacks first

    def _convert_tick(self, fb: Feedback, cmd: Command) -> None:
        """Encodes all of a tick's messages before recording any: a failed tick leaves none."""
        joints, wrench, odom, arm, base = self._cdr
        ns, stamp = _ns(fb.stamp), fb.stamp
        x, y, yaw = fb.base_pose
        v = (x, y, math.sin(yaw / 2.0), math.cos(yaw / 2.0), *fb.base_velocity)
        messages = (
            (topics.JOINT_STATES, t.JOINT_STATE, joints.encode(stamp, (*fb.q_arm, *fb.qd_arm))),
            (topics.WRENCH, t.WRENCH_STAMPED, wrench.encode(stamp, fb.wrench_sensor)),
            (topics.ODOMETRY, t.ODOMETRY, odom.encode(stamp, v)),
            (topics.ARM_COMMAND, t.FLOAT64_MULTI_ARRAY, arm.encode(stamp, cmd.qd_arm)),
            (topics.BASE_COMMAND, t.TWIST_STAMPED, base.encode(stamp, cmd.base_velocity)),
        )
        for topic, type_name, data in messages:
            self.recorder.record(topic, type_name, data, ns)
        self.ticks += 1


def _odometry(stamp: float, v: np.ndarray) -> Any:
    """Odometry from (x, y [m], quaternion z, w, v_x, v_y [m/s], ω [rad/s]) as
    ``ros_messages.odometry_msg`` lays it out (the quaternion of a yaw: z = sin(yaw/2), w = cos)."""
    msg = ros_messages.odometry_msg((v[0], v[1], 0.0), v[4:7], stamp=stamp)
    msg.pose.pose.orientation.z, msg.pose.pose.orientation.w = float(v[2]), float(v[3])
    return msg


def tick_templates(arm_joints: Sequence[str] = ARM_JOINTS) -> tuple[CdrTemplate, ...]:
    """Joint states, wrench, odometry, arm command, base command: the per-tick messages."""
    names = tuple(arm_joints)
    return (
        CdrTemplate(lambda s, v: ros_messages.joint_state_msg(names, v[:6], v[6:], stamp=s), 12),
        CdrTemplate(lambda s, v: ros_messages.wrench_stamped_msg(v, stamp=s), 6),
        CdrTemplate(_odometry, 7),
        CdrTemplate(lambda s, v: ros_messages.float64_multi_array_msg(v), 6, stamped=False),
        CdrTemplate(lambda s, v: ros_messages.twist_stamped_msg(v, stamp=s), 3),
    )


def _ns(stamp: float) -> int:
    return max(0, int(round(stamp * 1e9)))


__all__ = [
    "COMMANDS",
    "ServiceRecording",
    "recording_path",
]
