"""Damaged recordings: a SIGKILLed recorder's file reads back up to its cut (iteration, CSV
export, ``omnisurf plot``), repair copies records exactly once with their times, and a file that
is not MCAP is refused with a clear message."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

pytest.importorskip("mcap")
mcap_ros2_decoder = pytest.importorskip("mcap_ros2.decoder")

from mcap.reader import make_reader  # noqa: E402
from mcap.records import Message  # noqa: E402
from typer.testing import CliRunner  # noqa: E402

from omnisurf_cli.main import app  # noqa: E402
from tests.transport.recording.test_recording import REPO, _record_then_sigkill, _records  # noqa: E402
from transport.recording.export import export_csv  # noqa: E402
from transport.recording.reader import RecordingError, iter_messages  # noqa: E402
from transport.recording.repair import repair_recording  # noqa: E402
from transport.recording.writer import SessionRecorder  # noqa: E402
from transport.wire import controller_messages, ros_messages  # noqa: E402
from transport.wire import msgtypes as t  # noqa: E402


@pytest.fixture(scope="module")
def killed(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[Message]]:
    """A recording whose writer was SIGKILLed after 3000 messages; its readable messages."""
    path = tmp_path_factory.mktemp("killed") / "k.mcap"
    _record_then_sigkill(path, 3000)
    return path, [r for r in _records(path) if isinstance(r, Message)]


def test_killed_recording_iterates_every_complete_message(
    killed: tuple[Path, list[Message]],
) -> None:
    path, readable = killed
    got = list(iter_messages(path, ["/joint_states"]))
    assert len(readable) >= 2000 and len(got) == len(readable)
    assert [g[2] for g in got] == [m.log_time for m in readable]
    start = readable[100].log_time
    assert len(list(iter_messages(path, ["/joint_states"], start))) == len(readable) - 100


def test_killed_recording_exports_every_complete_message(
    killed: tuple[Path, list[Message]], tmp_path: Path
) -> None:
    path, readable = killed
    (ex,) = export_csv(path, tmp_path / "csv")
    assert ex.topic == "/joint_states" and ex.rows == len(readable)
    out = CliRunner().invoke(app, ["recording", "export", str(path), "--csv", str(tmp_path / "c")])
    assert out.exit_code == 0, out.output
    assert f"{len(readable)} rows" in out.output and "omnisurf recording repair" in out.output


_KILLED_RUN = """
import sys, time
from pathlib import Path
from sim.headless import run_scenario
from sim.scenario import load_scenario
from analysis.to_recording import headless_recorder
sc = load_scenario(Path("scenarios/flat_panel.toml"), ["scenario.duration=0.6"])
rec = headless_recorder(sys.argv[1], sc)
rec.recorder._writer._chunk_size = 16 * 1024  # small chunks: little is lost at the cut
run_scenario(sc, recorder=rec)
rec.flush()  # the ticks go to the file (a run hands them over when it stops)
assert rec.recorder.wait_idle()
print("ready", flush=True)
time.sleep(60)
"""


def test_plot_of_a_killed_headless_run_reads_what_is_there(tmp_path: Path) -> None:
    path = tmp_path / "session.mcap.part"
    proc = subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(_KILLED_RUN), str(path)],
        cwd=REPO, stdout=subprocess.PIPE, text=True,
        env={**os.environ, "PYTHONPATH": str(REPO)},
    )  # fmt: skip
    try:
        assert proc.stdout is not None and proc.stdout.readline().strip() == "ready"
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    states = list(iter_messages(path, ["/omnisurf/state"]))
    assert len(states) >= 100  # of 300 ticks: all but the open chunk
    out = CliRunner().invoke(app, ["plot", str(path), "--out", str(tmp_path / "plot")])
    assert out.exit_code == 0, out.output
    assert (tmp_path / "plot" / "metrics.json").exists()
    assert "omnisurf recording repair" in out.output


def _complete(path: Path) -> Path:
    rec = SessionRecorder(path, {"robot": "r"})
    rec.attach("a.txt", b"hello", "text/plain", log_time_ns=7_000)
    for i in range(50):
        rec.record(
            "/e",
            t.CONTROLLER_EVENT,
            controller_messages.event_msg(f"e{i}", stamp=i * 0.01),
            i * 10**7,
        )
        rec.record("/w", t.WRENCH_STAMPED, ros_messages.wrench_stamped_msg([i] * 6, stamp=0.0), i)
    rec.close()
    return path


def test_repair_of_a_complete_file_copies_each_record_once(tmp_path: Path) -> None:
    src = _complete(tmp_path / "c.mcap")
    report = repair_recording(src, tmp_path / "r.mcap")
    assert not report["truncated"]
    assert (report["schemas"], report["channels"], report["messages"]) == (2, 2, 100)
    with (tmp_path / "r.mcap").open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    assert sorted(c.topic for c in summary.channels.values()) == ["/e", "/w"]
    assert len(summary.schemas) == 2 and summary.statistics.message_count == 100


def test_repair_keeps_attachment_log_and_create_times(tmp_path: Path) -> None:
    src = _complete(tmp_path / "c.mcap")
    repair_recording(src, tmp_path / "r.mcap")
    with src.open("rb") as f:
        (before,) = list(make_reader(f).iter_attachments())
    with (tmp_path / "r.mcap").open("rb") as f:
        (after,) = list(make_reader(f).iter_attachments())
    assert before.log_time == after.log_time == 7_000
    assert after.create_time == before.create_time > 10**18  # wall clock [ns]
    assert after.data == b"hello"


@pytest.mark.parametrize(
    ("command", "options"),
    [
        (["recording", "info"], []),
        (["recording", "export"], ["--csv", "{tmp}/csv"]),
        (["recording", "repair"], ["--out", "{tmp}/fixed.mcap"]),
        (["plot"], ["--out", "{tmp}/plot"]),
        (["replay"], ["--listen", "{endpoint}", "--wait", "0"]),
    ],
    ids=["info", "export", "repair", "plot", "replay"],
)
def test_a_file_that_is_not_mcap_is_refused(
    tmp_path: Path, command: list[str], options: list[str]
) -> None:
    from transport.wire.session import free_tcp_endpoint

    junk = tmp_path / "junk.mcap"
    junk.write_bytes(os.urandom(5000))
    endpoint = free_tcp_endpoint()
    opts = [o.format(tmp=tmp_path, endpoint=endpoint) for o in options]
    out = CliRunner().invoke(app, [*command, str(junk), *opts])
    assert out.exit_code == 2, out.output
    assert "not an MCAP recording" in out.output
    assert not (tmp_path / "fixed.mcap").exists()


def test_repair_refuses_a_file_without_a_header(tmp_path: Path) -> None:
    bad = tmp_path / "magic_only.mcap"
    bad.write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 100)
    with pytest.raises(RecordingError, match="no Header"):
        repair_recording(bad, tmp_path / "out.mcap")
