"""Repair of a recording whose writer was killed: every complete record before the cut is
copied into a new, valid MCAP file (with its summary and footer), so seeking readers, Foxglove
and ``ros2 bag`` open it again."""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path
from typing import Any

from mcap.records import Attachment, Channel, DataEnd, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from transport.recording.reader import RecordingError, check_recording, open_recording


def repair_recording(src: str | Path, dst: str | Path, force: bool = False) -> dict[str, Any]:
    """Copies the readable part of ``src`` into a valid MCAP file ``dst``; never touches ``src``.

    The copy goes to a new temporary file beside ``dst`` and replaces ``dst`` only once it is
    finished, so a failure leaves neither a half-written ``dst`` nor a changed ``src``.

    Args:
        src: the damaged recording.
        dst: the repaired file.
        force: replace an existing ``dst`` (never ``src`` itself, nor a link to it).

    Returns:
        What was recovered: messages, channels, schemas, metadata, attachments, and whether the
        source ended cleanly (``truncated`` False means it had its footer and nothing was lost).

    Raises:
        RecordingError: ``src`` is not an MCAP file, ``dst`` is ``src`` (the same file, a hard
            or symbolic link to it), or ``dst`` exists and ``force`` is False; nothing is written.
    """
    src, dst = Path(src), Path(dst)
    if dst.exists() and os.path.samefile(src, dst):
        raise RecordingError(
            f"repair writes a new file: output {dst} is the input {src} (the same file or a link "
            "to it)"
        )
    if dst.exists() and not force:
        raise RecordingError(f"output {dst} exists: allowed a new file, or --force to replace it")
    check_recording(src)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{dst.name}.", suffix=".part", dir=dst.parent)
    tmp = Path(tmp_name)
    try:
        with os.fdopen(fd, "wb") as out:
            report = _copy(src, out)
        os.replace(tmp, dst)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise
    return {"source": str(src), "output": str(dst), **report}


def _copy(src: Path, out: Any) -> dict[str, Any]:
    """Copies every complete record of ``src`` into the open file ``out``."""
    counts = {"messages": 0, "channels": 0, "schemas": 0, "metadata": 0, "attachments": 0}
    truncated = False
    schema_ids: dict[int, int] = {}
    channel_ids: dict[int, int] = {}
    profile = "ros2"
    with open_recording(src) as f:
        writer = Writer(out, compression=CompressionType.ZSTD, chunk_size=64 * 1024)
        started = False
        records = StreamReader(f).records
        while True:
            try:
                record = next(records)
            except StopIteration:
                break
            except MemoryError:
                raise
            except Exception:  # the partial record or chunk where the process was killed
                truncated = True
                break
            if not started:
                profile = getattr(record, "profile", profile)
                writer.start(profile=profile, library="omnisurf recording repair")
                started = True
            if isinstance(record, DataEnd | Footer):
                break  # the summary section repeats the schemas and channels: not data
            if isinstance(record, Schema):
                if record.id in schema_ids:
                    continue  # a record repeated (as the summary section does)
                schema_ids[record.id] = writer.register_schema(
                    record.name, record.encoding, record.data
                )
                counts["schemas"] += 1
            elif isinstance(record, Channel):
                if record.id in channel_ids:
                    continue
                channel_ids[record.id] = writer.register_channel(
                    record.topic,
                    record.message_encoding,
                    schema_ids.get(record.schema_id, 0),
                    dict(record.metadata),
                )
                counts["channels"] += 1
            elif isinstance(record, Message) and record.channel_id in channel_ids:
                writer.add_message(
                    channel_ids[record.channel_id],
                    record.log_time,
                    record.data,
                    record.publish_time,
                    record.sequence,
                )
                counts["messages"] += 1
            elif isinstance(record, Metadata):
                writer.add_metadata(record.name, dict(record.metadata))
                counts["metadata"] += 1
            elif isinstance(record, Attachment):
                writer.add_attachment(
                    record.create_time, record.log_time, record.name, record.media_type,
                    record.data,
                )  # fmt: skip
                counts["attachments"] += 1
        if not started:
            writer.start(profile=profile, library="omnisurf recording repair")
        writer.finish()
    return {"truncated": truncated, **counts}
