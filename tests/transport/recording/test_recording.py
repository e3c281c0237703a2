"""Session recordings: round trip through the independent ``mcap`` reader, recovery of a killed
recorder, and a short headless run."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mcap")
mcap_ros2_decoder = pytest.importorskip("mcap_ros2.decoder")

from mcap.reader import make_reader  # noqa: E402
from mcap.records import Chunk, Message  # noqa: E402
from mcap.stream_reader import StreamReader  # noqa: E402

from transport.recording.reader import recording_info  # noqa: E402
from transport.recording.writer import SessionRecorder  # noqa: E402
from transport.wire import (  # noqa: E402
    codec,  # noqa: E402
    controller_messages,
    ros_messages,
)
from transport.wire import msgtypes as t  # noqa: E402

REPO = Path(__file__).resolve().parents[3]
JOINTS = ("a", "b", "c")


def _decoded(path: Path) -> dict[str, list]:
    out: dict[str, list] = {}
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[mcap_ros2_decoder.DecoderFactory()])
        for _schema, channel, message, decoded in reader.iter_decoded_messages():
            out.setdefault(channel.topic, []).append((message.log_time, decoded))
    return out


def test_round_trip_counts_fields_and_metadata(tmp_path: Path) -> None:
    path = tmp_path / "r.mcap"
    rec = SessionRecorder(path, {"robot": "test-bot", "scenario": "unit"})
    rec.attach("scenario.toml", b"[scenario]\nname = 'unit'\n", "application/toml")
    n = 400
    for i in range(n):
        stamp = i * 0.002
        ns = int(round(stamp * 1e9))
        w = np.arange(6, dtype=float) + i
        rec.record("/wrench", t.WRENCH_STAMPED,
                   ros_messages.wrench_stamped_msg(w, stamp=stamp), ns)  # fmt: skip
        js = ros_messages.joint_state_msg(JOINTS, [i, 2 * i, 3 * i], [0.1, 0.2, 0.3], stamp=stamp)
        rec.record("/joint_states", t.JOINT_STATE, codec.encode(js), ns)  # bytes path
        if i % 100 == 0:
            rec.record(
                "/omnisurf/events",
                t.CONTROLLER_EVENT,
                controller_messages.event_msg(f"e{i}", stamp=stamp),
                ns,
            )
    rec.close()
    assert rec.dropped == 0 and rec.written == 2 * n + 4

    got = _decoded(path)
    assert {k: len(v) for k, v in got.items()} == {
        "/wrench": n, "/joint_states": n, "/omnisurf/events": 4
    }  # fmt: skip
    log_time, w = got["/wrench"][123]
    assert log_time == int(round(123 * 0.002 * 1e9))
    assert [w.wrench.force.x, w.wrench.torque.z] == [123.0, 128.0]
    assert w.header.frame_id == "tool0_controller"
    _, js = got["/joint_states"][7]
    assert list(js.name) == list(JOINTS) and list(js.position) == [7.0, 14.0, 21.0]
    assert [e.text for _, e in got["/omnisurf/events"]] == ["e0", "e100", "e200", "e300"]

    with path.open("rb") as f:
        reader = make_reader(f)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert summary is not None
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
        event_schema = next(s for s in summary.schemas.values() if s.name == t.CONTROLLER_EVENT)
        assert event_schema.data.decode() == t.schema_text(t.CONTROLLER_EVENT)
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        atts = {a.name: a.data for a in reader.iter_attachments()}
    assert meta["session"] == {"robot": "test-bot", "scenario": "unit"}
    assert meta["recording"] == {"written": str(2 * n + 4), "dropped": "0", "failed": "0"}
    assert atts["scenario.toml"].startswith(b"[scenario]")


def test_record_never_blocks_and_counts_drops(tmp_path: Path) -> None:
    rec = SessionRecorder(tmp_path / "d.mcap", {}, queue_size=10)
    rec._poll_s = 1.0  # the writer sleeps: the queue fills
    msg = controller_messages.event_msg("x", stamp=0.0)
    results = [rec.record("/e", t.CONTROLLER_EVENT, msg, i) for i in range(100)]
    rec.close()
    assert results.count(False) == rec.dropped >= 80
    assert rec.written + rec.dropped == 100


def _records(path: Path, emit_chunks: bool = False) -> list:
    """Every record ``StreamReader`` reads before the truncated tail."""
    out = []
    with path.open("rb") as f:
        try:
            for record in StreamReader(f, emit_chunks=emit_chunks).records:
                out.append(record)
        except Exception:  # EndOfFile or a partial record: the tail a kill cut off
            pass
    return out


_KILLED = """
import sys, time
from transport.wire import codec
from transport.wire import msgtypes as t
from transport.recording.writer import SessionRecorder
from transport.wire import ros_messages
from transport.wire import controller_messages
rec = SessionRecorder(sys.argv[1], {"robot": "killed"}, chunk_size=16 * 1024)
for i in range(int(sys.argv[2])):
    js = ros_messages.joint_state_msg(("a", "b", "c"), [i, i, i], [0, 0, 0], stamp=i * 0.002)
    rec.record("/joint_states", t.JOINT_STATE, js, i * 2_000_000)
assert rec.wait_idle()
print("ready", flush=True)
time.sleep(60)
"""


def _record_then_sigkill(path: Path, n: int) -> None:
    """Records n messages in a subprocess, waits until they are written, SIGKILLs it."""
    proc = subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(_KILLED), str(path), str(n)],
        cwd=REPO, stdout=subprocess.PIPE, text=True,
        env={**os.environ, "PYTHONPATH": str(REPO)},
    )  # fmt: skip
    try:
        assert proc.stdout is not None and proc.stdout.readline().strip() == "ready"
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)


def test_killed_recorder_loses_at_most_the_open_chunk(tmp_path: Path) -> None:
    path, n = tmp_path / "k.mcap", 3000
    _record_then_sigkill(path, n)

    with path.open("rb") as f, pytest.raises(Exception):  # noqa: B017 - no footer: refused
        make_reader(f).get_summary()
    chunks = [r for r in _records(path, emit_chunks=True) if isinstance(r, Chunk)]
    seqs = [r.sequence for r in _records(path) if isinstance(r, Message)]
    per_chunk = len(seqs) / max(1, len(chunks))
    assert len(chunks) >= 5
    assert seqs == list(range(1, len(seqs) + 1))  # a prefix, in order
    assert n - len(seqs) <= 1.5 * per_chunk  # only the open chunk is lost
    info = recording_info(path)
    assert not info["complete"] and info["metadata"]["session"] == {"robot": "killed"}
    assert info["channels"][0]["count"] == len(seqs)


def test_headless_run_writes_session_mcap(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from analysis.to_recording import headless_recorder
    from omnisurf_cli.main import app
    from sim.headless import run_scenario, write_outputs
    from sim.scenario import load_scenario

    sc = load_scenario(REPO / "scenarios" / "flat_panel.toml", ["scenario.duration=3"])
    rec = headless_recorder(tmp_path / "spool.mcap", sc)
    result = run_scenario(sc, recorder=rec)
    write_outputs(result, tmp_path / "out", recorder=rec)
    session = tmp_path / "out" / "session.mcap"
    assert session.exists() and not (tmp_path / "spool.mcap").exists()
    assert rec.recorder.dropped == 0

    info = recording_info(session)
    rates = {c["topic"]: c["rate_hz"] for c in info["channels"]}
    for topic in (
        "/omnisurf/state",
        "/omnisurf/cmd/operator",
        "/joint_states",
        "/force_torque_sensor_broadcaster/wrench",
        "/robot/robotnik_base_control/cmd_vel",
        "/robot/robotnik_base_control/odom",
        "/omnisurf/sim/truth",
    ):
        assert rates[topic] == pytest.approx(500.0, rel=0.01), topic
    assert "/omnisurf/events" in rates
    assert info["metadata"]["session"]["scenario"] == sc.name
    assert float(info["metadata"]["parameters"]["force_setpoint"]) == sc.controller.force_setpoint
    assert "scenario.toml" in info["attachments"]

    state = _decoded(session)["/omnisurf/state"]
    assert len(state) == 1500 and [m.tick for _, m in state[:3]] == [0, 1, 2]
    last = state[-1][1]
    assert last.header.stamp.sec * 1e9 + last.header.stamp.nanosec == state[-1][0]
    np.testing.assert_allclose(last.tilt_estimate, result.log["tilt_estimate"][-1], atol=1e-9)
    bc = result.log["base_command"][-1]
    np.testing.assert_allclose([last.base_command.linear.x, last.base_command.angular.z],
                               [bc[0], bc[2]], atol=1e-9)  # fmt: skip

    out = CliRunner().invoke(app, ["recording", "info", str(session)])
    assert out.exit_code == 0, out.output
    assert "/omnisurf/state" in out.output and "500." in out.output


def test_repair_turns_a_killed_recording_into_a_valid_file(tmp_path: Path) -> None:
    from transport.recording.repair import repair_recording

    path, n = tmp_path / "k.mcap", 3000
    _record_then_sigkill(path, n)
    readable = [r for r in _records(path) if isinstance(r, Message)]
    report = repair_recording(path, tmp_path / "fixed.mcap")
    assert report["truncated"] and report["messages"] == len(readable) > 0
    with (tmp_path / "fixed.mcap").open("rb") as f:  # the seeking reader accepts it now
        reader = make_reader(f, decoder_factories=[mcap_ros2_decoder.DecoderFactory()])
        assert reader.get_summary() is not None
        decoded = list(reader.iter_decoded_messages())
    assert len(decoded) == len(readable)
    assert [m.log_time for _, _, m, _ in decoded] == [m.log_time for m in readable]
    assert reader.get_summary().statistics.message_count == len(readable)
