"""Session recording: every message of a run into one MCAP file (profile ``ros2``).

Channels carry ``ros2msg`` schemas (``transport.wire.msgtypes.schema_text``, the project's own
``.msg`` types embedded), ``cdr`` payloads (``transport.wire.codec.encode``) and the metadata
rosbag2 writes on each channel (``transport.recording.channel_metadata``: the offered QoS
profiles, reliable and transient-local for latched topics, and the RIHS01 type hash), so
Foxglove, ``ros2 bag`` (MCAP storage) and ``mcap`` read the file as any ROS 2 recording.

``SessionRecorder.record`` never blocks the control loop: it puts the message on a bounded queue
and a background thread encodes and writes it; when the queue is full the message is dropped and
counted. Chunks are small (64 KiB) so that a process killed before ``close`` loses at most the
open chunk: ``mcap.stream_reader.StreamReader`` recovers every complete one.
"""

from __future__ import annotations

import collections
import contextlib
import threading
import time
from collections.abc import Callable, Collection, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from mcap.writer import CompressionType, Writer

from transport.recording.channel_metadata import channel_metadata
from transport.wire.codec import (
    encode,
)
from transport.wire.errors import TransportError
from transport.wire.msgtypes import schema_text

if TYPE_CHECKING:
    pass

PROFILE = "ros2"
SCHEMA_ENCODING = "ros2msg"
MESSAGE_ENCODING = "cdr"
LIBRARY = "omnisurf-recorder"


_COMPRESSION = {
    "zstd": CompressionType.ZSTD,
    "lz4": CompressionType.LZ4,
    "none": CompressionType.NONE,
}


class RecorderError(TransportError, RuntimeError):
    """The recorder could not write its file (raised by ``close``)."""


class SessionRecorder:
    """Writes one MCAP recording from a background thread.

    Args:
        path: the file to write (its folder is created).
        metadata: session facts (robot, start time, version, scenario, ...) written as the MCAP
            metadata record ``session``; values are strings.
        chunk_size: uncompressed bytes per chunk; a killed process loses at most one chunk.
        compression: ``zstd``, ``lz4`` or ``none``.
        queue_size: messages the queue holds before ``record`` drops.
        latched_topics: topics recorded as latched (reliable, transient-local) besides the UR
            driver's status topics, which always are (``channel_metadata.is_latched``).

    Attributes:
        path: the file.
        dropped: messages dropped because the queue was full.
        failed: messages that could not be encoded (a wrong field, an unknown type); the others
            are written on.
        last_failure: what the last failed message was, or None.
        written: messages written so far.
    """

    def __init__(
        self,
        path: str | Path,
        metadata: Mapping[str, str],
        chunk_size: int = 64 * 1024,
        compression: str = "zstd",
        queue_size: int = 50_000,
        latched_topics: Collection[str] = (),
    ) -> None:
        if compression not in _COMPRESSION:
            raise ValueError(f"compression {compression!r}: allowed {', '.join(_COMPRESSION)}")
        self.path = Path(path)
        self._latched = frozenset(latched_topics)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.dropped = 0
        self.failed = 0
        self.last_failure: str | None = None
        self.written = 0
        # A deque, not a queue.Queue: append is atomic and wakes nobody (a Queue's notify per
        # message multiplied the cost per tick); the writer polls every ``poll_s``.
        self._queue: collections.deque[Any] = collections.deque()
        self._queue_size = int(queue_size)
        self._poll_s = 0.01
        self._stop = threading.Event()
        self._busy = False
        self._drop_lock = threading.Lock()
        self._closed = False
        self._error: BaseException | None = None
        # Called once, from the writer thread, with why, at the first write error (a full disk,
        # a file-size limit): the session goes on unrecorded from there, and must say so.
        self.on_error: Callable[[str], None] | None = None
        self._file = self.path.open("wb")
        self._writer = Writer(
            self._file, chunk_size=chunk_size, compression=_COMPRESSION[compression]
        )
        self._writer.start(profile=PROFILE, library=LIBRARY)
        self._writer.add_metadata("session", {str(k): str(v) for k, v in metadata.items()})
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._sequence: dict[int, int] = {}
        self._thread = threading.Thread(target=self._run, name="session-recorder", daemon=True)
        self._thread.start()

    # --- producer side (any thread, never blocks) ------------------------------------------------

    def record(self, topic: str, type_name: str, msg_or_bytes: Any, log_time_ns: int) -> bool:
        """Queues one message; returns False when it was dropped (queue full or closed).

        Args:
            topic: the channel, e.g. ``/omnisurf/state``.
            type_name: the ROS 2 type, ``package/msg/Type``.
            msg_or_bytes: a message object of the type store, or its CDR bytes.
            log_time_ns: when it was logged [ns] (simulated time in a headless run).
        """
        if self._closed or len(self._queue) >= self._queue_size:
            self._count_drop()
            return False
        self._queue.append(("msg", topic, type_name, msg_or_bytes, int(log_time_ns)))
        return True

    @property
    def closed(self) -> bool:
        return self._closed

    @property
    def error(self) -> str:
        """The first write error (a full disk, a file-size limit), "" while writing works."""
        return "" if self._error is None else f"{self.path}: {self._error}"

    def record_blocking(
        self, topic: str, type_name: str, msg_or_bytes: Any, log_time_ns: int
    ) -> None:
        """Queues one message, waiting while the queue is full (a batch written at once, e.g.
        a headless run's ticks, is never dropped)."""
        while len(self._queue) >= self._queue_size and not self._closed:
            time.sleep(0.001)
        self._queue.append(("msg", topic, type_name, msg_or_bytes, int(log_time_ns)))

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """Queues a metadata record (never dropped)."""
        self._queue.append(("metadata", name, {str(k): str(v) for k, v in data.items()}))

    def attach(self, name: str, data: bytes, media_type: str, log_time_ns: int = 0) -> None:
        """Queues an attachment, e.g. the scenario TOML (never dropped)."""
        self._queue.append(("attachment", name, bytes(data), media_type, int(log_time_ns)))

    def close(self) -> None:
        """Writes what is queued, the recorder's counts (metadata ``recording``) and the footer.

        After a write error the footer is still attempted, so that what reached the file stays
        readable by seeking readers when the error has passed (a full disk freed meanwhile).

        Raises:
            RecorderError: writing failed (the file may lack its footer).
        """
        if self._closed:
            return
        self._closed = True
        self._stop.set()
        self._thread.join()
        counts = {"written": self.written, "dropped": self.dropped, "failed": self.failed}
        try:
            self._writer.add_metadata("recording", {k: str(v) for k, v in counts.items()})
            self._writer.finish()
        except Exception as exc:
            self._error = self._error or exc
        try:
            self._file.close()
        except OSError as exc:  # the buffer's last flush
            self._error = self._error or exc
        if self._error is not None:
            raise RecorderError(f"{self.path}: recording failed: {self._error}") from self._error

    def wait_idle(self, timeout: float = 10.0) -> bool:
        """Waits until the queue is empty and its messages are handed to the file (tests)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if not self._queue and not self._busy:
                return True
            time.sleep(0.005)
        return False

    def __enter__(self) -> SessionRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _count_drop(self) -> None:
        with self._drop_lock:
            self.dropped += 1

    # --- writer thread ---------------------------------------------------------------------------

    def _run(self) -> None:
        while True:
            stopping = self._stop.wait(self._poll_s)
            self._drain()
            if stopping:
                self._drain()  # what came in while the flag was read
                return

    def _drain(self) -> None:
        q = self._queue
        while q:
            self._busy = True
            item = q.popleft()
            if self._error is not None:
                if item[0] == "msg":
                    self._count_drop()  # the file cannot take it: counted, close() says why
                continue
            try:
                self._write(item)
            except BaseException as exc:  # I/O: the file is broken from here on
                self._failed_with(exc)
        if self._busy and self._error is None:
            try:
                self._file.flush()  # completed chunks reach the OS: a kill keeps them
            except BaseException as exc:
                self._failed_with(exc)
        self._busy = False

    def _failed_with(self, exc: BaseException) -> None:
        self._error = exc
        if self.on_error is not None:
            # the callback's own failure must not stop the writer thread
            with contextlib.suppress(Exception):
                self.on_error(f"{self.path}: {exc}")

    def _write(self, item: tuple[Any, ...]) -> None:
        kind = item[0]
        if kind == "msg":
            _, topic, type_name, payload, log_time = item
            try:
                data = payload if isinstance(payload, bytes | bytearray) else encode(payload)
                channel = self._channel(topic, type_name)
            except Exception as exc:  # this message only (CodecError, unknown type): skip it
                self.failed += 1
                self.last_failure = f"{topic} ({type_name}): {exc}"
                return
            seq = self._sequence[channel] = self._sequence[channel] + 1
            self._writer.add_message(channel, log_time, bytes(data), log_time, seq)
            self.written += 1
        elif kind == "metadata":
            self._writer.add_metadata(item[1], item[2])
        elif kind == "attachment":
            _, name, data, media_type, log_time = item
            self._writer.add_attachment(time.time_ns(), log_time, name, media_type, data)

    def _channel(self, topic: str, type_name: str) -> int:
        channel = self._channels.get(topic)
        if channel is not None:
            return channel
        schema = self._schemas.get(type_name)
        if schema is None:
            schema = self._writer.register_schema(
                type_name, SCHEMA_ENCODING, schema_text(type_name).encode()
            )
            self._schemas[type_name] = schema
        metadata = channel_metadata(topic, type_name, self._latched)
        channel = self._writer.register_channel(topic, MESSAGE_ENCODING, schema, metadata)
        self._channels[topic] = channel
        self._sequence[channel] = 0
        return channel


# --- a session of the controller ---------------------------------------------------------------
