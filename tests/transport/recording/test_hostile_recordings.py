"""Hostile recordings: a decompression bomb, a truncated file, random bytes and a huge record
length each end every recording command with exit 2 and a clear message, within a 400 MB
address space; ``repair`` never touches its input and refuses an existing output."""

from __future__ import annotations

import hashlib
import os
import resource
import struct
import subprocess
from pathlib import Path

import numpy as np
import pytest

from tests.limited import omnisurf_limited
from transport.recording.reader import MAX_CHUNK, RecordingError, check_recording, recording_info
from transport.recording.writer import SessionRecorder
from transport.wire import msgtypes as t
from transport.wire import ros_messages

ADDRESS_SPACE = 400 << 20  # [bytes]: the limit the commands run under


def _recording(path: Path, n: int = 400) -> Path:
    rec = SessionRecorder(path, {"robot": "hostile"}, chunk_size=16 * 1024)
    for i in range(n):
        js = ros_messages.joint_state_msg(("a", "b"), [i, i], [0, 0], stamp=i * 0.002)
        rec.record("/joint_states", t.JOINT_STATE, js, i * 2_000_000)
    rec.close()
    return path


def _first_chunk(data: bytes) -> int:
    at = 8
    while at + 9 <= len(data):
        opcode, length = struct.unpack_from("<BQ", data, at)
        if opcode == 0x06:
            return at
        at += 9 + length
    raise AssertionError("no chunk")


def _bomb(tmp: Path) -> Path:
    data = bytearray(_recording(tmp / "good.mcap").read_bytes())
    at = _first_chunk(data)
    struct.pack_into("<Q", data, at + 9 + 16, 1 << 30)  # claims 1 GiB uncompressed
    out = tmp / "bomb.mcap"
    out.write_bytes(bytes(data))
    return out


def _huge_record(tmp: Path) -> Path:
    data = bytearray(_recording(tmp / "good2.mcap").read_bytes())
    at = _first_chunk(data)
    struct.pack_into("<BQ", data, at, 0x05, 1 << 40)  # an attachment-sized record: 1 TiB
    out = tmp / "huge.mcap"
    out.write_bytes(bytes(data))
    return out


def _truncated(tmp: Path) -> Path:
    data = _recording(tmp / "good3.mcap").read_bytes()
    out = tmp / "truncated.mcap"
    out.write_bytes(data[: len(data) // 2])
    return out


def _random(tmp: Path) -> Path:
    out = tmp / "random.mcap"
    out.write_bytes(np.random.default_rng(7).bytes(64 * 1024))
    return out


def test_the_bomb_and_the_huge_record_are_refused_naming_the_bound(tmp_path: Path) -> None:
    with pytest.raises(RecordingError, match=f"allowed at most {MAX_CHUNK}"):
        check_recording(_bomb(tmp_path))
    with pytest.raises(RecordingError, match="claims 1099511627776 bytes: allowed at most"):
        recording_info(_huge_record(tmp_path))
    info = recording_info(_truncated(tmp_path))  # a cut file is still read up to the cut
    assert not info["complete"] and info["message_count"] > 0


def _omnisurf(*args: str) -> subprocess.CompletedProcess[str]:
    return omnisurf_limited(resource.RLIMIT_AS, ADDRESS_SPACE, *args)


@pytest.mark.parametrize("make", [_bomb, _huge_record, _random])
def test_every_recording_command_exits_2_with_a_message_under_400_mb(
    tmp_path: Path, make: object
) -> None:
    bad = make(tmp_path)  # type: ignore[operator]
    commands = [
        ("recording", "info", str(bad)),
        ("recording", "export", str(bad), "--csv", str(tmp_path / "csv")),
        ("recording", "repair", str(bad), "--out", str(tmp_path / "repaired.mcap")),
        ("plot", str(bad), "--out", str(tmp_path / "plots")),
        ("replay", str(bad), "--listen", "tcp/127.0.0.1:0", "--wait", "0"),
    ]
    for command in commands:
        done = _omnisurf(*command)
        assert done.returncode == 2, (command, done.stdout[-500:], done.stderr[-2000:])
        assert "error:" in done.stderr and "Traceback" not in done.stderr, (command, done.stderr)
    assert not (tmp_path / "repaired.mcap").exists()
    assert not (tmp_path / "csv").exists()


def test_the_truncated_file_is_read_up_to_the_cut_by_info_and_repaired(tmp_path: Path) -> None:
    cut = _truncated(tmp_path)
    info = _omnisurf("recording", "info", str(cut))
    assert info.returncode == 0 and "no footer" in info.stdout + info.stderr
    repaired = tmp_path / "fixed.mcap"
    done = _omnisurf("recording", "repair", str(cut), "--out", str(repaired))
    assert done.returncode == 0, done.stderr
    assert recording_info(repaired)["complete"]


def test_repair_never_touches_its_input_and_refuses_an_existing_output(tmp_path: Path) -> None:
    src = _truncated(tmp_path)
    digest = hashlib.sha256(src.read_bytes()).hexdigest()
    link = tmp_path / "link.mcap"
    os.link(src, link)
    done = _omnisurf("recording", "repair", str(src), "--out", str(link))
    assert done.returncode == 2 and "is the input" in done.stderr
    done = _omnisurf("recording", "repair", str(src), "--out", str(link), "--force")
    assert done.returncode == 2 and "is the input" in done.stderr
    assert hashlib.sha256(src.read_bytes()).hexdigest() == digest
    other = tmp_path / "other.mcap"
    other.write_bytes(b"keep me")
    done = _omnisurf("recording", "repair", str(src), "--out", str(other))
    assert done.returncode == 2 and "exists" in done.stderr and other.read_bytes() == b"keep me"
    done = _omnisurf("recording", "repair", str(src), "--out", str(other), "--force")
    assert done.returncode == 0, done.stderr
    assert recording_info(other)["complete"]
    assert hashlib.sha256(src.read_bytes()).hexdigest() == digest
    assert [p.name for p in tmp_path.iterdir() if p.name.endswith(".part")] == []
