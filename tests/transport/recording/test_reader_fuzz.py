"""A property-based fuzz of the recording reader: any mutation of a valid recording gives either
a result or a RecordingError, never another exception, within a bounded memory."""

from __future__ import annotations

import resource
import tracemalloc
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from transport.recording.reader import RecordingError, iter_messages, recording_info
from transport.recording.writer import SessionRecorder
from transport.wire import msgtypes as t
from transport.wire import ros_messages

MEMORY = 64 << 20  # [bytes]: the most the reader may allocate for one small hostile file
_VALID: bytes | None = None


def _valid(tmp: Path) -> bytes:
    global _VALID
    if _VALID is None:
        rec = SessionRecorder(tmp / "valid.mcap", {"robot": "fuzz"}, chunk_size=4096)
        for i in range(120):
            js = ros_messages.joint_state_msg(("a", "b"), [i, i], [0, 0], stamp=i * 0.002)
            rec.record("/joint_states", t.JOINT_STATE, js, i * 2_000_000)
        rec.close()
        _VALID = (tmp / "valid.mcap").read_bytes()
    return _VALID


mutation = st.lists(
    st.tuples(st.integers(min_value=0, max_value=1 << 20), st.integers(0, 255)),
    min_size=1,
    max_size=8,
)


@settings(
    max_examples=150,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(edits=mutation, cut=st.one_of(st.none(), st.integers(min_value=0, max_value=1 << 20)))
def test_a_mutated_recording_reads_or_is_refused(tmp_path: Path, edits, cut) -> None:  # noqa: ANN001
    data = bytearray(_valid(tmp_path))
    for at, value in edits:
        data[at % len(data)] = value
    if cut is not None:
        data = data[: cut % (len(data) + 1)]
    path = tmp_path / "mutated.mcap"
    path.write_bytes(bytes(data))
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    tracemalloc.start()
    try:
        try:
            info = recording_info(path)
            assert info["message_count"] >= 0
            for _ in iter_messages(path, ["/joint_states"]):
                pass
        except RecordingError as exc:
            assert str(exc)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < MEMORY, f"the reader took {peak >> 20} MiB for a {len(data)} byte file"
    assert (soft, hard) == resource.getrlimit(resource.RLIMIT_AS)
