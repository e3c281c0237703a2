"""Recording of headless runs: what the controller received and sent, the robot's feedback, the
controller state, events and the simulator's truth, as ROS 2 messages into a SessionRecorder,
written from the run log's columns."""

from __future__ import annotations

import contextlib
import datetime
import json
import signal
import threading
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from transport import msgtypes as t_
from transport.cdr_template import CdrTemplate
from transport.codec import (
    encode,
    event_msg,
    operator_command_to_msg,
    step_result_to_state_msg,
    trajectory_request_to_msg,
)
from transport.geometry import quaternion_from_matrix
from transport.sim_truth import sim_truth_msg

if TYPE_CHECKING:
    from sim.run_log import RunLog

from transport.recorder import (
    TOPIC_BASE_CMD,
    TOPIC_EVENTS,
    TOPIC_JOINT_STATES,
    TOPIC_ODOMETRY,
    TOPIC_OPERATOR,
    TOPIC_SIM_TRUTH,
    TOPIC_STATE,
    TOPIC_TRAJECTORY,
    TOPIC_WRENCH,
    SessionRecorder,
)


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


MJCF_METADATA = "robot_mjcf"  # metadata {"text": the robot description's MJCF}
MJCF_ATTACHMENT = "robot.xml"


def record_mjcf(rec: SessionRecorder, mjcf: str) -> None:
    """Records the robot description a session ran with (metadata ``robot_mjcf`` and attachment
    ``robot.xml``), so a replay can draw the robot without the source tree it ran from."""
    rec.attach(MJCF_ATTACHMENT, mjcf.encode(), "application/xml")
    rec.add_metadata(MJCF_METADATA, {"text": mjcf})


def parameters_metadata(params: Any) -> dict[str, str]:
    """A dataclass of parameters as metadata: one string per field (JSON for non-scalars)."""
    import dataclasses

    out: dict[str, str] = {}
    for name, value in dataclasses.asdict(params).items():
        out[name] = value if isinstance(value, str) else json.dumps(value, default=_jsonable)
    return out


class TickRecorder:
    """Records a headless run's ticks from its run log into a ``SessionRecorder``.

    A lockstep run keeps every tick in its ``sim.run_log.RunLog``; the messages are built from
    those columns when the recording closes (``close``), through fixed CDR templates
    (``transport.cdr_template``), all ticks of a topic at once. The loop pays nothing per tick
    for its recording, and what is written is exactly what the codec would encode from the
    tick's objects (``tests/transport/test_tick_recorder.py``).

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
        topics = tick_messages(log, rows, self.arm_joints, self.state_every, self.sim_truth)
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
                put(TOPIC_TRAJECTORY, t_.TRAJECTORY_REQUEST, data, int(round(ts * 1e9)))
                k += 1
            for topic, type_name, messages in topics:
                message = messages[j]
                if message is not None:
                    put(topic, type_name, message, ns)
            for event in events.get(i, ()):
                put(TOPIC_EVENTS, t_.CONTROLLER_EVENT, event, ns)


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


def tick_messages(
    log: RunLog, rows: slice, arm_joints: Sequence[str], state_every: int, sim_truth: bool
) -> list[tuple[str, str, Sequence[bytes | None]]]:
    """The per-tick messages of a run log's rows, topic by topic in recording order:
    (topic, type, CDR bytes per row, None where a topic skips the row)."""
    c = {k: v[rows] for k, v in log.columns.items()}
    N = len(c["t"])
    stamp = c["t"]
    tick = np.arange(rows.start, rows.start + N, dtype=np.uint64)
    out: list[tuple[str, str, Sequence[bytes | None]]] = []
    if sim_truth:
        values = np.column_stack(
            [
                stamp,
                c["contact_point"],
                c["R_tool"],
                c["tip_velocity"],
                c["pad_force_world"],
                c["base_pose_true"],
                c["base_true"],
            ]
        )
        ints = np.column_stack([tick, c["pad_surface"].astype(np.int64)])
        out.append(
            (TOPIC_SIM_TRUTH, t_.SIM_TRUTH, _truth_template().encode_many(stamp, values, ints))
        )
    out.append((TOPIC_STATE, t_.CONTROLLER_STATE, _state_messages(c, tick, state_every)))
    op = np.column_stack([c["tool_operator"], c["base_operator"]])
    out.append(
        (
            TOPIC_OPERATOR,
            t_.OPERATOR_COMMAND,
            _operator_template().encode_many(stamp, op, tick[:, None]),
        )
    )
    joints, wrench, odom, _, base = _per_tick_templates(tuple(arm_joints))
    qs = np.column_stack([c["q_arm"], c["qd_arm"]])
    out.append((TOPIC_JOINT_STATES, t_.JOINT_STATE, joints.encode_many(stamp, qs)))
    out.append((TOPIC_WRENCH, t_.WRENCH_STAMPED, wrench.encode_many(stamp, c["wrench_sensor"])))
    pose = c["base_pose_odometry"]
    yaw = pose[:, 2]
    ov = np.column_stack(
        [pose[:, 0], pose[:, 1], np.sin(yaw / 2.0), np.cos(yaw / 2.0), c["base_odometry"]]
    )
    out.append((TOPIC_ODOMETRY, t_.ODOMETRY, odom.encode_many(stamp, ov)))
    out.append((TOPIC_BASE_CMD, t_.TWIST_STAMPED, base.encode_many(stamp, c["base_command"])))
    return out


def _state_messages(
    c: Mapping[str, np.ndarray], tick: np.ndarray, every: int
) -> list[bytes | None]:
    """ControllerState of every ``every``-th row (by tick number), None for the others: one
    template per (mode, fault, flags) combination."""
    from sim.run_log import FAULTS, MODES

    N = len(c["t"])
    out: list[bytes | None] = [None] * N
    sel = np.flatnonzero(tick % np.uint64(every) == 0)
    if sel.size == 0:
        return out
    quats = np.array([quaternion_from_matrix(R.reshape(3, 3)) for R in c["R_tool"][sel]])
    values = np.column_stack(
        [
            c["press_measured"][sel],
            c["setpoint"][sel],
            c["wrench_contact"][sel],
            c["tool_twist"][sel],
            c["base_command"][sel],
            c["base_operator"][sel],
            c["base_pose_odometry"][sel],
            c["q_arm"][sel],
            c["base_command"][sel],
            c["qd_arm_command"][sel],
            c["contact_point"][sel],
            quats,
            c["lambda"][sel],
            c["sigma_min"][sel],
            c["manipulability"][sel],
            c["base_normal_scale"][sel],
            c["tilt_estimate"][sel],
            c["trajectory_progress"][sel],
            c["reach_margin"][sel],
            c["joint_limit_margin"][sel],
            c["dexterity_direction"][sel],
            c["dexterity_magnitude"][sel],
        ]
    )
    keys = np.column_stack([c["mode"][sel], c["fault"][sel], c["flags"][sel]]).astype(np.int64)
    combos, which = np.unique(keys, axis=0, return_inverse=True)
    which = which.reshape(-1)
    for g, (mode, fault, bits) in enumerate(combos.tolist()):
        members = np.flatnonzero(which == g)
        template = _state_template(MODES[mode].value, FAULTS[fault].value, _flag_names(bits))
        encoded = template.encode_many(
            c["t"][sel][members], values[members], tick[sel][members, None]
        )
        for m, data in zip(members.tolist(), encoded, strict=True):
            out[int(sel[m])] = data
    return out


_STATE_VALUES = 56


def _state_template(mode: str, fault: str, flags: tuple[str, ...]) -> CdrTemplate:
    """The ControllerState template of one (mode, fault, flags): ``step_result_to_state_msg``
    with every number taken from the values (layout: ``_state_messages``)."""

    def build(stamp: float, v: np.ndarray, ints: Sequence[int]) -> Any:
        from controller.modes import Mode
        from controller.robot import Command, Feedback
        from controller.tracker import Diagnostics, StepResult

        z6 = np.zeros(6)
        feedback = Feedback(stamp, v[23:29], z6, v[20:23], np.zeros(3), z6)
        diag = Diagnostics(
            press_force=v[0],
            force_error=0.0,
            wrench_contact=v[2:8],
            tilt_estimate=v[49],
            tool_twist=v[8:14],
            lambda_=v[45],
            sigma_min=v[46],
            manipulability=v[47],
            base_normal_scale=v[48],
            induced_normal_speed=0.0,
            arm_speed_scale=1.0,
            alignment_gain=0.0,
            trajectory_progress=v[50],
            flags=frozenset(flags),
            reach_margin=v[51],
            joint_limit_margin=v[52],
            dexterity_direction=v[53:55],
            dexterity_magnitude=v[55],
        )
        result = StepResult(Command(v[32:38], v[14:17]), Mode(mode), fault, (), diag)
        msg = step_result_to_state_msg(
            feedback,
            result,
            T_odom_contact=np.eye(4),
            force_setpoint=v[1],
            operator_base_velocity=v[17:20],
            tick=int(ints[0]),
        )
        msg.joint_velocity_command = np.asarray(v[29:38], dtype=np.float64).copy()
        p, o = msg.contact_pose.position, msg.contact_pose.orientation
        p.x, p.y, p.z = (float(x) for x in v[38:41])
        o.x, o.y, o.z, o.w = (float(x) for x in v[41:45])
        return msg

    key = (mode, fault, flags)
    template = _STATE_TEMPLATES.get(key)
    if template is None:
        template = _STATE_TEMPLATES[key] = CdrTemplate(build, _STATE_VALUES, ints=("<Q",))
    return template


_STATE_TEMPLATES: dict[tuple[str, str, tuple[str, ...]], CdrTemplate] = {}


def _flag_names(bits: int) -> tuple[str, ...]:
    from sim.run_log import FLAGS, flag_bits

    return tuple(name for name in FLAGS if bits & flag_bits((name,)))


def _operator_template() -> CdrTemplate:
    return CdrTemplate(
        lambda s, v, k: operator_command_to_msg(v[:2], v[2:5], stamp=s, seq=int(k[0])),
        5,
        ints=("<Q",),
    )


def _truth_template() -> CdrTemplate:
    def build(stamp: float, v: np.ndarray, k: Sequence[int]) -> Any:
        truth = {
            "contact_point": v[1:4],
            "R_tool": v[4:13],
            "tip_velocity": v[13:16],
            "pad_force_world": v[16:19],
            "pad_surface": int(k[1]),
            "base_pose_true": v[19:22],
            "base_true": v[22:25],
        }
        msg = sim_truth_msg(stamp, int(k[0]), truth)
        msg.time = float(v[0])
        return msg

    return CdrTemplate(build, 25, ints=("<Q", "<i"))


def _per_tick_templates(arm_joints: tuple[str, ...]) -> tuple[CdrTemplate, ...]:
    from transport.service_recording import tick_templates

    return tick_templates(arm_joints)


def _jsonable(value: Any) -> Any:
    return value.tolist() if isinstance(value, np.ndarray) else str(value)


def headless_recorder(
    path: str | Path, scenario: Any, state_every: int = 1, sim_truth: bool = True
) -> TickRecorder:
    """A ``TickRecorder`` for a headless run of ``scenario`` (a ``sim.scenario.Scenario``): the
    session metadata, the controller parameters (metadata ``parameters``), the robot's MJCF
    (``record_mjcf``) and the scenario TOML (attachment ``scenario.toml``); ``sim_truth``
    False leaves the simulator's truth out (a recording as a real robot's would be)."""
    from controller.description import ARM_JOINTS, MJCF_PATH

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
    record_mjcf(rec, MJCF_PATH.read_text())  # the world is built from it (sim.world)
    source = getattr(scenario, "source", "")
    if source:
        rec.attach("scenario.toml", source.encode(), "application/toml")
        rec.add_metadata("scenario_toml", {"text": source})
    return TickRecorder(rec, ARM_JOINTS, state_every=state_every, sim_truth=sim_truth)
