"""Sessions as MCAP files (profile ``ros2``, ``cdr`` payloads): the writer, the reader (which
also recovers a file a killed process left without its footer), CSV export, repair, and the
metadata a recording carries beside its messages."""

from transport.recording.export import export_csv
from transport.recording.metadata import parameters_metadata, record_mjcf, session_metadata
from transport.recording.reader import (
    RecordingError,
    format_info,
    has_footer,
    iter_messages,
    recording_info,
)
from transport.recording.repair import repair_recording
from transport.recording.writer import RecorderError, SessionRecorder

__all__ = [
    "RecorderError",
    "RecordingError",
    "SessionRecorder",
    "export_csv",
    "format_info",
    "has_footer",
    "iter_messages",
    "parameters_metadata",
    "record_mjcf",
    "recording_info",
    "repair_recording",
    "session_metadata",
]
