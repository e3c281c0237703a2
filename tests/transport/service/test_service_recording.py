"""``omnisurf controller`` records its session: the service in its own process (sim target,
real Zenoh on loopback), a console-like client in this one, SIGINT, then the MCAP file read back
with the ``mcap`` reader and its ROS 2 decoder, and with ``rosbags`` (ROS tooling without ROS)."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import zenoh
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from controller import description
from controller.raster import RasterParams
from tests.transport.service.service_rig import wait_for
from transport.service import operator_requests
from transport.wire import codec, keys, operator_messages, qos
from transport.wire import msgtypes as t
from transport.wire.session import free_tcp_endpoint, open_session

REPO = Path(__file__).resolve().parents[3]
ROBOT = "svcrec"
SENT = 100  # operator commands, at 50 Hz


def _controller(endpoint: str, record_dir: Path) -> subprocess.Popen[bytes]:
    exe = Path(sys.executable).with_name("omnisurf")
    return subprocess.Popen(
        [str(exe), "controller", "--target", "sim", "--robot", ROBOT, "--listen", endpoint]
        + ["--record-dir", str(record_dir)],
        cwd=REPO,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        env={**os.environ, "PYTHONUNBUFFERED": "1", "OMNISURF_RUNTIME_DIR": str(record_dir / "rt")},
    )


def _query(session: Any, key: str, msg: Any, reply_type: str) -> Any:
    for _ in range(100):
        replies = list(
            session.get(
                key,
                payload=codec.encode(msg),
                encoding=codec.encoding_of(msg.__msgtype__),
                timeout=2.0,
            )
        )
        if replies and replies[0].ok is not None:
            return codec.decode_sample(replies[0].ok, reply_type)[0]
        time.sleep(0.05)
    raise AssertionError(f"no reply on {key}")


def _console_session(endpoint: str, record_dir: Path) -> tuple[list[int], list[Any], str]:
    """Lease, one mode request, one parameter change, one trajectory, SENT operator commands;
    returns (seqs sent, statuses received, the controller's stderr)."""
    statuses: list[Any] = []
    proc = _controller(endpoint, record_dir)
    session = open_session(connect=[endpoint])
    sent: list[int] = []
    try:
        session.declare_subscriber(
            keys.status(ROBOT),
            lambda s: statuses.append(codec.decode_sample(s, t.CONTROLLER_STATUS)[0]),
        )
        # Blocking congestion control: no sample is dropped on the way (the console's DROP
        # may lose some under load), so what is recorded must be exactly what was sent.
        pub = session.declare_publisher(
            keys.operator(ROBOT),
            encoding=codec.encoding_of(t.OPERATOR_COMMAND),
            congestion_control=zenoh.CongestionControl.BLOCK,
        )
        assert wait_for(lambda: bool(statuses) and pub.matching_status.matching, 30.0)
        cid = "rec1"
        lease = operator_messages.lease_request_to_msg(
            "acquire", stamp=time.monotonic(), seq=0, console_id=cid
        )
        granted = _query(session, keys.lease(ROBOT), lease, t.LEASE_REPLY)
        assert granted.accepted
        token = granted.lease_token
        mode = operator_messages.mode_request_to_msg(
            "stop", stamp=time.monotonic(), seq=1, console_id=cid, lease_token=token
        )
        assert _query(session, keys.mode(ROBOT), mode, t.MODE_REPLY).accepted
        change = operator_messages.parameter_change_to_msg(
            {"force_setpoint": 20.0},
            stamp=time.monotonic(),
            seq=2,
            console_id=cid,
            lease_token=token,
        )
        assert _query(session, keys.params(ROBOT), change, t.PARAMETER_REPLY).accepted
        raster = RasterParams(width=0.2, step_over=0.03, passes=4, speed=0.05)
        trajectory = operator_requests.trajectory_request_to_msg(
            raster, stamp=time.monotonic(), seq=3, console_id=cid
        )
        trajectory.lease_token = token
        session.put(
            keys.trajectory(ROBOT),
            codec.encode(trajectory),
            encoding=codec.encoding_of(t.TRAJECTORY_REQUEST),
            **qos.TRAJECTORY.put_options(),
        )
        for seq in range(1, SENT + 1):
            msg = operator_messages.operator_command_to_msg(
                (0.0, 0.0),
                (0.0, 0.01, 0.0),
                stamp=time.monotonic(),
                seq=seq,
                console_id=cid,
                lease_token=token,
            )
            pub.put(codec.encode(msg))
            sent.append(seq)
            time.sleep(0.02)
        n = len(statuses)
        assert wait_for(lambda: len(statuses) >= n + 2, 5.0)  # the last commands have landed
    finally:
        session.close()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=20.0)
    assert proc.returncode == 0, err.decode(errors="replace")[-2000:]
    return sent, statuses, err.decode(errors="replace")


def test_controller_records_commands_as_received_every_tick_and_finalizes_on_sigint(
    tmp_path: Path,
) -> None:
    sent, statuses, stderr = _console_session(free_tcp_endpoint(), tmp_path)
    files = list(tmp_path.glob(f"{ROBOT}-sim-*.mcap"))
    assert len(files) == 1, (files, stderr)
    path = files[0]
    assert Path(statuses[-1].recording_path) == path
    assert statuses[-1].recording_dropped == 0
    ticks = int(re.search(r"stopped after (\d+) ticks", stderr).group(1))  # type: ignore[union-attr]

    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()  # the footer and summary are there: finalized
        assert summary is not None and summary.statistics is not None
        counts: Counter[str] = Counter()
        operator_seqs: list[int] = []
        joint_ns: list[int] = []
        requests: dict[str, Any] = {}
        events: list[str] = []
        for _schema, channel, message, decoded in reader.iter_decoded_messages():
            counts[channel.topic] += 1
            if channel.topic == "/omnisurf/cmd/operator":
                operator_seqs.append(decoded.seq)
                assert decoded.console_id == "rec1"
                assert decoded.lease_token == "*" * 32  # recorded without the live token
            elif channel.topic == "/joint_states":
                joint_ns.append(message.log_time)
                assert list(decoded.name)[0] == "shoulder_pan_joint"
            elif channel.topic in ("/omnisurf/cmd/mode", "/omnisurf/cmd/params"):
                requests[channel.topic] = decoded
                assert decoded.lease_token == "*" * 32
            elif channel.topic == "/omnisurf/events":
                events.append(decoded.text)
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
        attachments = [a.name for a in reader.iter_attachments()]

    # Every operator command sent arrived and is recorded once, in order.
    assert operator_seqs == sent
    assert counts["/omnisurf/cmd/mode"] == 1 and requests["/omnisurf/cmd/mode"].request == "stop"
    assert counts["/omnisurf/cmd/params"] == 1
    assert list(requests["/omnisurf/cmd/params"].keys) == ["force_setpoint"]
    assert counts["/omnisurf/cmd/trajectory"] == 1
    # The feedback and the commands of every tick (500 Hz): one message per tick and topic.
    per_tick = (
        "/joint_states",
        "/force_torque_sensor_broadcaster/wrench",
        "/robot/robotnik_base_control/odom",
        "/forward_velocity_controller/commands",
        "/robot/robotnik_base_control/cmd_vel",
    )
    assert [counts[topic] for topic in per_tick] == [ticks] * 5, (counts, ticks)
    # one reading per tick, in tick order (the rate itself is the loop's: its status reports it)
    assert bool(np.all(np.diff(joint_ns) > 0))
    assert metadata["service_recording"] == {
        "ticks": str(ticks),
        "dropped_ticks": "0",
        "failed_ticks": "0",
    }
    assert metadata["recording"]["dropped"] == "0"
    # State (100 Hz), status (10 Hz), events as published.
    assert counts["/omnisurf/state"] >= ticks // 5 // 2
    assert counts["/omnisurf/status"] >= 10
    assert any("parameters changed by console 'rec1'" in e for e in events), events
    assert any(e.endswith("stopped") and e.startswith("controller ") for e in events), events
    # What the run was: robot, target, options, parameters at start, the scenario.
    assert metadata["session"]["robot"] == ROBOT and metadata["session"]["target"] == "sim"
    assert metadata["config"]["state_rate"] == "100.0"
    assert metadata["parameters"]["force_setpoint"] == "25.0"
    assert "pipe" in metadata["scenario_toml"]["text"].lower()
    # The robot description it ran, for a replay to draw (transport.replay.description).
    assert metadata["robot_mjcf"]["text"] == description.MJCF_PATH.read_text()
    assert attachments == ["robot.xml", "scenario.toml"]

    # ROS tooling without ROS: rosbags reads the bare MCAP file, its own types from the schemas.
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as bag:
        by_topic = {c.topic: c.msgcount for c in bag.connections}
        assert by_topic["/omnisurf/cmd/operator"] == SENT and by_topic["/joint_states"] == ticks
        status = [c for c in bag.connections if c.topic == "/omnisurf/status"]
        _, _, raw = next(bag.messages(connections=status))
        decoded_status = bag.deserialize(raw, status[0].msgtype)
        assert (decoded_status.target, decoded_status.robot_fault) == ("sim", "none")
        assert decoded_status.safety_mode == "NORMAL"


def test_no_record_writes_no_file(tmp_path: Path) -> None:
    exe = Path(sys.executable).with_name("omnisurf")
    proc = subprocess.Popen(
        [str(exe), "controller", "--listen", free_tcp_endpoint(), "--robot", ROBOT]
        + ["--no-record", "--record-dir", str(tmp_path / "rec")],
        cwd=tmp_path,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1", "OMNISURF_RUNTIME_DIR": str(tmp_path / "rt")},
    )
    assert proc.stderr is not None
    lines = []
    for line in proc.stderr:  # until the service runs
        lines.append(line)
        if "SIGINT or SIGTERM stops it" in line:
            break
    proc.send_signal(signal.SIGINT)
    rest, _ = proc.communicate(timeout=20.0)
    assert proc.returncode == 0, "".join(lines) + rest
    assert not any("recording to" in line for line in lines)
    assert list(tmp_path.rglob("*.mcap")) == [] and not (tmp_path / "rec").exists()


def test_unwritable_record_dir_is_refused_with_exit_2(tmp_path: Path) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    exe = Path(sys.executable).with_name("omnisurf")
    out = subprocess.run(
        [str(exe), "controller", "--listen", free_tcp_endpoint(), "--robot", ROBOT]
        + ["--record-dir", str(blocker / "rec")],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=60.0,
    )
    assert out.returncode == 2, out.stderr
    assert f"cannot record into {blocker / 'rec'}" in out.stderr
