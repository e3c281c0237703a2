"""Reading session recordings (MCAP, see ``transport.recording.writer``) with the ``mcap``
package."""

from __future__ import annotations

import struct
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import zstandard
from mcap.reader import NonSeekingReader, make_reader
from mcap.stream_reader import StreamReader

from transport.wire.errors import TransportError

MAGIC = b"\x89MCAP0\r\n"
_HEADER_OPCODE = 0x01
_CHUNK_OPCODE = 0x06
_CHUNK_INDEX_OPCODE = 0x08
REPAIR_HINT = "run `omnisurf recording repair` on it to recover what it holds"
MAX_CHUNK = 64 << 20  # a chunk's declared uncompressed size, at most [bytes] (ours are 64 KiB)
MAX_RECORD = 256 << 20  # any other record (an attachment, metadata), at most [bytes]
LZ4_MAX_RATIO = 255  # what lz4 can expand to, per byte: its decompressor ignores the declared size


class RecordingError(TransportError, ValueError):
    """A file is not an MCAP recording (bad magic or no Header record)."""


def check_recording(path: str | Path) -> None:
    """Refuses a file that does not start as an MCAP file does (magic, then a Header record), or
    that holds a record over the bounds (``MAX_CHUNK`` uncompressed, ``MAX_RECORD``): every
    record's length is read (and skipped) before any reader allocates for it, so a small file
    claiming a huge chunk (a decompression bomb) is refused instead of taking the memory it
    claims. A file cut short (a killed writer) passes: the readers recover up to the cut.

    Raises:
        RecordingError: what the file starts with instead, or the record over its bound.
        OSError: the file cannot be read.
    """
    with Path(path).open("rb") as f:
        head = f.read(len(MAGIC) + 1)
        if head[: len(MAGIC)] != MAGIC:
            raise RecordingError(
                f"{path}: not an MCAP recording (starts with {head[:8]!r}, not the MCAP magic)"
            )
        if len(head) <= len(MAGIC) or head[len(MAGIC)] != _HEADER_OPCODE:
            raise RecordingError(
                f"{path}: not an MCAP recording (no Header record after the magic)"
            )
        _check_records(f, path)


def _check_records(f: Any, path: str | Path) -> None:
    """Walks the records' headers (opcode, length), reading only a chunk's sizes and where each
    chunk index points: a seeking reader then only ever opens a chunk checked here."""
    f.seek(len(MAGIC))
    end = f.seek(0, 2)
    at = len(MAGIC)
    chunks: set[int] = set()
    indexed: list[int] = []
    while at + 9 <= end:
        f.seek(at)
        opcode, length = struct.unpack("<BQ", f.read(9))
        if opcode == _CHUNK_OPCODE:
            _check_chunk(f, path, at, length)
            chunks.add(at)
        elif length > MAX_RECORD:
            raise RecordingError(
                f"{path}: a record at byte {at} claims {length} bytes: allowed at most "
                f"{MAX_RECORD} ({MAX_RECORD >> 20} MiB) per record"
            )
        elif opcode == _CHUNK_INDEX_OPCODE and length >= 24:
            head = f.read(24)
            if len(head) == 24:  # else cut short: the readers stop there
                indexed.append(struct.unpack_from("<Q", head, 16)[0])
        at += 9 + length
        if at + len(MAGIC) == end:
            break  # the closing magic
    for offset in indexed:
        if offset not in chunks:
            raise RecordingError(
                f"{path}: the summary indexes a chunk at byte {offset}, where none is; "
                f"{REPAIR_HINT}"
            )


def _check_chunk(f: Any, path: str | Path, at: int, length: int) -> None:
    head = f.read(32)
    if len(head) < 32:
        return  # cut short: the readers stop there
    (uncompressed,) = struct.unpack_from("<Q", head, 16)
    (name_len,) = struct.unpack_from("<I", head, 28)
    name = f.read(min(name_len, 16))
    compression = name.decode(errors="replace")
    if uncompressed > MAX_CHUNK:
        raise RecordingError(
            f"{path}: a chunk at byte {at} claims {uncompressed} bytes uncompressed: allowed at "
            f"most {MAX_CHUNK} ({MAX_CHUNK >> 20} MiB) per chunk"
        )
    if compression == "lz4" and length * LZ4_MAX_RATIO > MAX_CHUNK:
        raise RecordingError(
            f"{path}: an lz4 chunk at byte {at} of {length} bytes could expand past "
            f"{MAX_CHUNK >> 20} MiB: allowed lz4 chunks of at most {MAX_CHUNK // LZ4_MAX_RATIO} "
            "bytes (zstd chunks are bounded by their declared size)"
        )
    if compression == "zstd" and name_len == 4:
        # zstd allocates what its frame header says, whatever the chunk declared.
        f.read(8)  # the records' length
        frame = f.read(18)  # a zstd frame header is at most 18 bytes
        try:
            size = zstandard.frame_content_size(frame)
        except zstandard.ZstdError as exc:
            raise RecordingError(
                f"{path}: the chunk at byte {at} holds no zstd frame ({exc}); {REPAIR_HINT}"
            ) from None
        if size > min(uncompressed, MAX_CHUNK):
            raise RecordingError(
                f"{path}: the chunk at byte {at} decompresses to {size} bytes, more than the "
                f"{uncompressed} it declares (allowed at most {MAX_CHUNK}); {REPAIR_HINT}"
            )


class _Bounded:
    """A file as the ``mcap`` readers see it: a read longer than any record the checks allow is
    refused before anything is allocated for it (a damaged length field would otherwise make
    ``read`` reserve that many bytes), and none reaches past the end of the file."""

    def __init__(self, f: Any, path: str | Path) -> None:
        self._f, self._path = f, path
        self._end = f.seek(0, 2)
        f.seek(0)

    def read(self, n: int = -1) -> bytes:
        left = self._end - self._f.tell()
        if n is None or n < 0:
            n = left
        if n > MAX_RECORD + 64:
            raise RecordingError(
                f"{self._path}: a read of {n} bytes: allowed at most {MAX_RECORD} per record "
                f"(a damaged length field); {REPAIR_HINT}"
            )
        return self._f.read(max(0, min(n, left)))

    def __getattr__(self, name: str) -> Any:
        return getattr(self._f, name)

    def __enter__(self) -> _Bounded:
        return self

    def __exit__(self, *exc: object) -> None:
        self._f.close()


def open_recording(path: str | Path) -> Any:
    """The file, bounded for the ``mcap`` readers (``_Bounded``); the caller closes it."""
    return _Bounded(Path(path).open("rb"), path)


def has_footer(path: str | Path) -> bool:
    """Whether the file ends with its summary and footer (False: the writer was killed)."""
    try:
        with open_recording(path) as f:
            return make_reader(f).get_summary() is not None
    except Exception:
        return False


def killed_note(path: str | Path) -> str:
    """The note the tools print when reading a file without its footer."""
    return f"{path}: no footer (its writer was killed): read up to the cut; {REPAIR_HINT}"


def recording_info(path: str | Path) -> dict[str, Any]:
    """A summary of a recording: duration, channels with counts and rates, metadata.

    Reads the summary section when the file has one; a file without its footer (the process was
    killed) is scanned with ``StreamReader`` instead (``complete`` is then False).

    Raises:
        RecordingError: not an MCAP file.

    Returns:
        ``{"path", "complete", "profile", "start_ns", "end_ns", "duration_s", "message_count",
        "channels": [{"topic", "type", "encoding", "count", "rate_hz"}], "metadata": {name:
        {key: value}}, "attachments": [name]}``; a rate is count / duration [Hz].
    """
    path = Path(path)
    check_recording(path)
    try:
        info = _from_summary(path)
    except MemoryError:
        raise
    except Exception:  # no footer / summary: recover what is complete
        info = _from_stream(path)
    duration = max(0, info["end_ns"] - info["start_ns"]) / 1e9
    info["duration_s"] = duration
    for ch in info["channels"]:
        ch["rate_hz"] = ch["count"] / duration if duration > 0 else 0.0
    info["channels"].sort(key=lambda c: c["topic"])
    info["path"] = str(path)
    return info


def iter_messages(
    path: str | Path, topics: Sequence[str], start_ns: int | None = None
) -> Iterator[tuple[str, str, int, bytes]]:
    """``(topic, type, log_time_ns, data)`` of ``topics`` in log-time order, from ``start_ns``.

    A file without its footer (the recorder was killed) is read in file order (which is the
    order the recorder wrote) up to its last complete chunk.

    Raises:
        RecordingError: not an MCAP file.
    """
    check_recording(path)
    with open_recording(path) as f:
        try:
            reader: Any = make_reader(f)
            summary = reader.get_summary()
            if summary is None:
                raise ValueError("no summary")
            items = reader.iter_messages(list(topics), starting_at=start_ns, log_time_order=True)
        except MemoryError:
            raise
        except Exception:
            f.seek(0)
            reader = NonSeekingReader(f)
            # log_time_order=False: sorting would buffer the whole file and meet the cut tail
            items = reader.iter_messages(list(topics), log_time_order=False)
        try:
            for schema, channel, message in items:
                if start_ns is not None and message.log_time < start_ns:
                    continue
                yield channel.topic, schema.name if schema else "", message.log_time, message.data
        except MemoryError:
            raise
        except RecordingError:
            raise
        except Exception as exc:
            if isinstance(reader, NonSeekingReader):
                return  # the truncated tail of a killed recording
            raise RecordingError(f"{path}: damaged recording ({exc}); {REPAIR_HINT}") from exc


def _from_summary(path: Path) -> dict[str, Any]:
    with open_recording(path) as f:
        reader = make_reader(f)
        header = reader.get_header()
        summary = reader.get_summary()
        if summary is None or summary.statistics is None:
            raise ValueError("no summary")
        stats = summary.statistics
        channels = [
            {
                "topic": ch.topic,
                "type": summary.schemas[ch.schema_id].name
                if ch.schema_id in summary.schemas
                else "",
                "encoding": ch.message_encoding,
                "count": stats.channel_message_counts.get(cid, 0),
            }
            for cid, ch in summary.channels.items()
        ]
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        attachments = [a.name for a in summary.attachment_indexes]
    return {
        "complete": True,
        "profile": header.profile,
        "start_ns": stats.message_start_time,
        "end_ns": stats.message_end_time,
        "message_count": stats.message_count,
        "channels": channels,
        "metadata": metadata,
        "attachments": attachments,
    }


def _from_stream(path: Path) -> dict[str, Any]:
    from mcap.records import Attachment, Channel, Header, Message, Metadata, Schema

    profile = ""
    schemas: dict[int, str] = {}
    channels: dict[int, dict[str, Any]] = {}
    metadata: dict[str, dict[str, str]] = {}
    attachments: list[str] = []
    start, end, total = 0, 0, 0
    with open_recording(path) as f:
        try:
            for record in StreamReader(f).records:
                if isinstance(record, Message):
                    ch = channels.get(record.channel_id)
                    if ch is not None:
                        ch["count"] += 1
                    start = record.log_time if total == 0 else min(start, record.log_time)
                    end = max(end, record.log_time)
                    total += 1
                elif isinstance(record, Channel):
                    channels[record.id] = {
                        "topic": record.topic,
                        "type": schemas.get(record.schema_id, ""),
                        "encoding": record.message_encoding,
                        "count": 0,
                    }
                elif isinstance(record, Schema):
                    schemas[record.id] = record.name
                elif isinstance(record, Metadata):
                    metadata[record.name] = dict(record.metadata)
                elif isinstance(record, Attachment):
                    attachments.append(record.name)
                elif isinstance(record, Header):
                    profile = record.profile
        except MemoryError:
            raise
        except Exception:  # truncated in the middle of a record: keep what was read
            pass
    return {
        "complete": False,
        "profile": profile,
        "start_ns": start,
        "end_ns": end,
        "message_count": total,
        "channels": list(channels.values()),
        "metadata": metadata,
        "attachments": attachments,
    }


def format_info(info: dict[str, Any]) -> str:
    """The text ``omnisurf recording info`` prints."""
    lines = [
        f"file:      {info['path']}{'' if info['complete'] else '  (no footer: recovered)'}",
        f"profile:   {info['profile']}",
        f"duration:  {info['duration_s']:.3f} s",
        f"messages:  {info['message_count']}",
        "channels:",
    ]
    for ch in info["channels"]:
        lines.append(
            f"  {ch['topic']:<42} {ch['type']:<36} {ch['count']:>8}  {ch['rate_hz']:8.1f} Hz"
        )
    for name, data in info["metadata"].items():
        lines.append(f"metadata {name}:")
        for key, value in data.items():
            text = value if len(value) <= 80 else value[:77] + "..."
            lines.append(f"  {key}: {text}")
    if info["attachments"]:
        lines.append(f"attachments: {', '.join(info['attachments'])}")
    return "\n".join(lines)
