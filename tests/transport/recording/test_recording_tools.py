"""Recording tools: CSV export of a headless session and its replay on Zenoh at recorded timing."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mcap")
mcap_ros2_decoder = pytest.importorskip("mcap_ros2.decoder")

from mcap.reader import make_reader  # noqa: E402

from tests.priority import prioritised  # noqa: E402
from tests.transport.recording.recorded_run import record_headless_run  # noqa: E402
from transport.recording.reader import recording_info  # noqa: E402
from transport.replay.routes import ReplayError, check_not_command, command_keys, routes  # noqa: E402
from transport.wire import keys  # noqa: E402
from transport.wire.session import free_tcp_endpoint  # noqa: E402

REPO = Path(__file__).resolve().parents[3]
ROBOT = "replaybot"


@pytest.fixture(scope="module")
def session_mcap(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return record_headless_run(tmp_path_factory.mktemp("rec"), 2.0)[0]


def _decoded(path: Path) -> dict[str, list]:
    out: dict[str, list] = {}
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[mcap_ros2_decoder.DecoderFactory()])
        for _s, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
            out.setdefault(channel.topic, []).append((message.log_time, decoded))
    return out


def _read_csv(path: Path) -> tuple[list[str], list[dict[str, str]]]:
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        return list(reader.fieldnames or []), list(reader)


def test_export_csv_rows_and_values(session_mcap: Path, tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from omnisurf_cli.main import app

    out = CliRunner().invoke(
        app, ["recording", "export", str(session_mcap), "--csv", str(tmp_path)]
    )
    assert out.exit_code == 0, out.output
    info = recording_info(session_mcap)
    counts = {c["topic"]: c["count"] for c in info["channels"]}
    files = {
        "/omnisurf/state": "omnisurf_state.csv",
        "/omnisurf/cmd/operator": "omnisurf_cmd_operator.csv",
        "/joint_states": "joint_states.csv",
        "/force_torque_sensor_broadcaster/wrench": "force_torque_sensor_broadcaster_wrench.csv",
        "/robot/robotnik_base_control/cmd_vel": "robot_robotnik_base_control_cmd_vel.csv",
        "/omnisurf/events": "omnisurf_events.csv",
        "/robot/robotnik_base_control/odom": "robot_robotnik_base_control_odom.csv",
        "/omnisurf/sim/truth": "omnisurf_sim_truth.csv",
    }
    assert set(files) == set(counts)
    decoded = _decoded(session_mcap)
    tables = {topic: _read_csv(tmp_path / name) for topic, name in files.items()}
    for topic, (_cols, rows) in tables.items():
        assert len(rows) == counts[topic] == len(decoded[topic]), topic

    cols, rows = tables["/omnisurf/state"]
    assert cols[:4] == ["log_time_s", "header.stamp.sec", "header.stamp.nanosec", "header.frame_id"]
    for name in ("press_force", "wrench_contact.force.x", "joint_positions[8]", "tilt_estimate"):
        assert name in cols
    for i in (0, 517, len(rows) - 1):
        log_time, msg = decoded["/omnisurf/state"][i]
        row = rows[i]
        assert float(row["log_time_s"]) == pytest.approx(log_time / 1e9, abs=1e-9)
        assert int(row["header.stamp.nanosec"]) == msg.header.stamp.nanosec
        assert int(row["tick"]) == msg.tick and row["mode"] == msg.mode
        assert float(row["press_force"]) == msg.press_force  # repr: exact round trip
        assert float(row["wrench_contact.force.x"]) == msg.wrench_contact.force.x
        assert float(row["joint_positions[8]"]) == msg.joint_positions[8]
        flags = [row[c] for c in cols if c.startswith("flags[") and row[c] != ""]
        assert flags == list(msg.flags)

    _cols, rows = tables["/joint_states"]
    _, js = decoded["/joint_states"][300]
    assert rows[300]["name[2]"] == js.name[2]
    assert float(rows[300]["position[2]"]) == js.position[2]
    _cols, rows = tables["/omnisurf/events"]
    assert [r["text"] for r in rows] == [m.text for _, m in decoded["/omnisurf/events"]]


def test_routes_never_reach_command_keys() -> None:
    table = routes(ROBOT, robot_feedback=True)
    assert table["/omnisurf/state"].key == keys.state(ROBOT, keys.REPLAY_ROOT)
    assert table["/omnisurf/events"].key == keys.events(ROBOT, keys.REPLAY_ROOT)
    assert table["/joint_states"].key == f"omnisurf_replay/{ROBOT}/ros/joint_states"
    assert "/omnisurf/cmd/operator" not in table
    assert "/robot/robotnik_base_control/cmd_vel" not in table
    assert set(routes(ROBOT)) == {"/omnisurf/state", "/omnisurf/events"}
    for key in (
        keys.operator(ROBOT),
        keys.mode(ROBOT),
        "omnisurf/*/cmd/**",
        "**",
        *command_keys(ROBOT),
        keys.state(ROBOT),  # a live robot's keys, outside the replay's root
        keys.events(ROBOT),
        "joint_states",
        keys.mode(ROBOT, keys.REPLAY_ROOT),
        f"omnisurf_replay/{ROBOT}/**",
        "omnisurf_replay/other/state",
    ):
        with pytest.raises(ReplayError):
            check_not_command(key, ROBOT)


def _replay_and_listen(
    path: Path, speed: float, expected: int
) -> tuple[list[tuple[float, int]], set[str], str]:
    """Runs ``omnisurf replay`` in a subprocess connected to a listener of this test
    (``replay_listener``, a process of its own); returns the state samples' (arrival [s],
    header stamp [ns]), every key seen, and the replay's stderr, once ``expected`` states
    have arrived (or 30 s after the replay ended)."""
    endpoint = free_tcp_endpoint()
    arrivals: list[tuple[float, int]] = []
    seen: set[str] = set()
    ready = threading.Event()
    listener = subprocess.Popen(
        [sys.executable, "-m", "tests.transport.recording.replay_listener", "--listen", endpoint,
         "--state-key", keys.state(ROBOT, keys.REPLAY_ROOT)],
        cwd=REPO, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
        start_new_session=True, preexec_fn=prioritised,  # its arrival stamps: real time
    )  # fmt: skip

    def read() -> None:
        assert listener.stdout is not None
        for line in listener.stdout:
            rec = json.loads(line)
            if rec["k"] == "state":
                assert rec["encoding_ok"], rec
                arrivals.append((rec["t"], rec["stamp"]))
            elif rec["k"] == "key":
                seen.add(rec["key"])
            elif rec["k"] == "ready":
                ready.set()

    threading.Thread(target=read, daemon=True).start()
    try:
        assert ready.wait(60.0), "the listener never started"
        proc = subprocess.run(
            [sys.executable, "-m", "omnisurf_cli.main", "replay", str(path), "--speed", str(speed),
             "--connect", endpoint, "--robot", ROBOT, "--robot-feedback", "--wait", "10"],
            cwd=REPO, capture_output=True, text=True, timeout=60,
            start_new_session=True, preexec_fn=prioritised,  # it paces 500 Hz: real time
        )  # fmt: skip
        assert proc.returncode == 0, proc.stderr
        deadline = time.monotonic() + 30.0  # the last samples in flight
        while len(arrivals) < expected and time.monotonic() < deadline:
            time.sleep(0.01)
    finally:
        listener.kill()
        listener.wait(10.0)
    return list(arrivals), set(seen), proc.stderr


PACED_MS = 100.0  # [ms]: the median timing error of a paced replay, on a loaded machine too


def _timing_error_ms(arrivals: list[tuple[float, int]], speed: float) -> np.ndarray:
    """|arrival - recorded time / speed| per sample, after removing the median offset [ms]."""
    arr = np.array([a for a, _ in arrivals])
    log = np.array([s for _, s in arrivals], dtype=float) / 1e9 / speed
    offset = arr - log
    return np.abs(offset - np.median(offset)) * 1e3


def _wall_per_recorded_second(arrivals: list[tuple[float, int]], speed: float) -> float:
    """The slope of arrival time against recorded time, fitted over the least late sample of
    each tenth of the recording, of the tenths whose least late sample came on time.

    A sample never arrives before its time, only after it (held while a route is set up, or by
    a busy machine's scheduler, which may hold most of them), so the earliest arrivals trace
    the replay's own clock whatever the load. A tenth whose every sample was held (the first
    ones while the routes are set up: up to 0.25 s) is left out: its least late sample is more
    than ``ON_TIME_S`` behind the earliest of all. A replay at the wrong speed drifts from its
    clock by seconds, leaving too few tenths on time to fit, and fails.
    """
    arr = np.array([a for a, _ in arrivals])
    log = np.array([s for _, s in arrivals], dtype=float) / 1e9
    late = arr - log / speed  # up to a constant, how late each sample came
    bins = np.array_split(np.arange(len(arr)), 10)
    least = np.array([b[np.argmin(late[b])] for b in bins if len(b)])
    on_time = least[late[least] <= late[least].min() + ON_TIME_S]
    assert len(on_time) >= 5, f"{len(on_time)} tenths on time of {len(least)}: {late[least]}"
    return float(np.polyfit(log[on_time], arr[on_time], 1)[0])


ON_TIME_S = 0.02  # [s]: a tenth's least late sample within this of the earliest is on time


def test_replay_timing_count_and_speed(session_mcap: Path) -> None:
    recorded = [log for log, _ in _decoded(session_mcap)["/omnisurf/state"]]

    arrivals, seen, stderr = _replay_and_listen(session_mcap, 1.0, len(recorded))
    assert [s for _, s in arrivals] == recorded  # every state, in order, with its stamp
    root = keys.REPLAY_ROOT  # nothing on a live robot's keys or the bridge's
    assert seen == {keys.state(ROBOT, root), keys.events(ROBOT, root), keys.replay_status(ROBOT),
                    f"{root}/{ROBOT}/ros/joint_states",
                    f"{root}/{ROBOT}/ros/force_torque_sensor_broadcaster/wrench"}  # fmt: skip
    err = _timing_error_ms(arrivals, 1.0)
    gaps = np.diff([a for a, _ in arrivals]) * 1e3 - np.diff(recorded) / 1e6
    span_1 = arrivals[-1][0] - arrivals[0][0]
    print(
        f"\nreplay speed 1.0: {len(arrivals)} states, timing |error| median {np.median(err):.3f} "
        f"ms, p99 {np.percentile(err, 99):.3f} ms, max {err.max():.3f} ms; inter-arrival "
        f"|error| median {np.median(np.abs(gaps)):.3f} ms, p99 "
        f"{np.percentile(np.abs(gaps), 99):.3f} ms\n{stderr}"
    )
    # Paced, not dumped: a replay that sent everything at once would be off by about half the
    # recording (seconds); how close to its time each sample comes is a benchmark's figure.
    assert np.median(err) < PACED_MS
    recorded_span = (recorded[-1] - recorded[0]) / 1e9
    assert span_1 == pytest.approx(recorded_span, abs=0.15)  # the first sample may come late
    assert _wall_per_recorded_second(arrivals, 1.0) == pytest.approx(1.0, abs=0.01)

    arrivals, _seen, _ = _replay_and_listen(session_mcap, 2.0, len(recorded))
    assert len(arrivals) == len(recorded)
    span_2 = arrivals[-1][0] - arrivals[0][0]
    err = _timing_error_ms(arrivals, 2.0)
    print(f"replay speed 2.0: span {span_2:.3f} s (speed 1.0: {span_1:.3f} s), timing |error| "
          f"median {np.median(err):.3f} ms, p99 {np.percentile(err, 99):.3f} ms")  # fmt: skip
    assert _wall_per_recorded_second(arrivals, 2.0) == pytest.approx(0.5, abs=0.01)
    assert np.median(err) < PACED_MS
