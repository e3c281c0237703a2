"""Recorder errors: a message that cannot be encoded is counted and skipped while the rest is
written and the file finished; a write error is fatal, and what comes after it is counted."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("mcap")

from mcap.reader import make_reader  # noqa: E402

from transport.recording.reader import recording_info  # noqa: E402
from transport.recording.writer import RecorderError, SessionRecorder  # noqa: E402
from transport.wire import (
    controller_messages,
)
from transport.wire import msgtypes as t  # noqa: E402


def test_unencodable_message_is_counted_and_the_rest_written(tmp_path: Path) -> None:
    path = tmp_path / "e.mcap"
    rec = SessionRecorder(path, {"robot": "r"})
    for i in range(20):
        payload = object() if i == 5 else controller_messages.event_msg(f"e{i}", stamp=0.0)
        rec.record("/e", t.CONTROLLER_EVENT, payload, i)
    rec.record("/u", "nope/msg/Unknown", controller_messages.event_msg("u", stamp=0.0), 20)
    rec.record("/e", t.CONTROLLER_EVENT, controller_messages.event_msg("last", stamp=0.0), 21)
    rec.close()
    assert (rec.written, rec.failed, rec.dropped) == (20, 2, 0)
    assert rec.last_failure is not None and "/u" in rec.last_failure
    with path.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()  # the footer was written
        assert summary is not None and summary.statistics.message_count == 20
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    assert meta["recording"] == {"written": "20", "dropped": "0", "failed": "2"}


def test_write_error_counts_what_follows_and_close_reports_it() -> None:
    dev_full = Path("/dev/full")  # every write to it fails with ENOSPC
    if not dev_full.exists():
        pytest.skip("no /dev/full")
    rec = SessionRecorder(dev_full, {"robot": "r"})
    msg = controller_messages.event_msg("x", stamp=0.0)
    for i in range(10):
        rec.record("/e", t.CONTROLLER_EVENT, msg, i)
    assert rec.wait_idle()
    for i in range(5):
        rec.record("/e", t.CONTROLLER_EVENT, msg, 10 + i)
    assert rec.wait_idle()
    with pytest.raises(RecorderError, match="No space left"):
        rec.close()
    assert rec.written + rec.dropped == 15 and rec.dropped >= 5


def _feedback(stamp: float, n_joints: int = 6) -> Any:
    from controller.robot_io import Feedback

    z = np.zeros
    return Feedback(stamp, z(n_joints), z(n_joints), z(3), z(3), z(6))


def test_service_recording_skips_a_bad_tick_and_records_the_rest(tmp_path: Path) -> None:
    from controller.params import ControllerParams
    from controller.robot_io import Command
    from transport.service.recording import ServiceRecording

    rec = ServiceRecording(tmp_path / "s.mcap", robot="r", target="sim", params=ControllerParams())
    for i in range(30):
        rec.tick(_feedback(i * 0.002, n_joints=5 if i == 10 else 6), Command.zero())
    rec.close()
    assert (rec.ticks, rec.failed) == (29, 1) and rec.last_failure is not None
    info = recording_info(rec.path)
    assert info["complete"]
    counts = {c["topic"]: c["count"] for c in info["channels"]}
    assert counts["/joint_states"] == counts["/robot/robotnik_base_control/cmd_vel"] == 29
    meta = info["metadata"]["service_recording"]
    assert (meta["ticks"], meta["failed_ticks"]) == ("29", "1")


def test_service_recording_close_finishes_the_file_when_converting_raises(
    tmp_path: Path,
) -> None:
    from controller.params import ControllerParams
    from transport.service.recording import ServiceRecording

    rec = ServiceRecording(tmp_path / "s.mcap", robot="r", target="sim", params=ControllerParams())

    def broken() -> None:
        raise RuntimeError("converter broke")

    rec._convert = broken  # type: ignore[method-assign]
    with pytest.raises(RuntimeError, match="converter broke"):
        rec.close()
    assert recording_info(rec.path)["complete"]  # the footer was written all the same
