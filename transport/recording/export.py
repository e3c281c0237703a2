"""Exporting a session recording (MCAP, see ``transport.recording.writer``) to CSV: one file per
channel.

Messages are read with the ``mcap`` reader and decoded with ``mcap_ros2``'s decoder (the
schemas embedded in the file), so the export needs none of the project's own types. Each CSV has
a header of flattened field names: ``log_time_s``, then the message's fields depth first, nested
fields joined with ``.`` and array elements as ``name[i]`` (``header.stamp.sec``,
``wrench_contact.force.x``, ``joint_positions[3]``, ``name[0]``).

The header is the union of the channel's fields over the whole file: a variable-length array
(``flags``) has as many columns as its longest value, and a row whose value is shorter leaves the
rest empty.
"""

from __future__ import annotations

import csv
import re
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcap.reader import NonSeekingReader, make_reader

from transport.recording.reader import check_recording, open_recording

Progress = Callable[[int, int], None]
"""``progress(done, total)``: messages exported so far and in the file (0 when unknown)."""


@dataclass
class ChannelExport:
    """What was written for one channel.

    Attributes:
        topic: the channel's topic.
        type: its schema name (``package/msg/Type``).
        path: the CSV file.
        columns: the header.
        rows: data rows written (one per message).
    """

    topic: str
    type: str
    path: Path
    columns: list[str] = field(default_factory=list)
    rows: int = 0


def flatten(obj: Any, prefix: str = "") -> dict[str, Any]:
    """A decoded message as ``{flattened field name: scalar}`` (see the module)."""
    out: dict[str, Any] = {}
    _flatten_into(out, obj, prefix)
    return out


def _flatten_into(out: dict[str, Any], value: Any, name: str) -> None:
    slots = getattr(type(value), "__slots__", None)
    if slots is not None and not isinstance(value, str | bytes):
        for slot in slots:
            _flatten_into(out, getattr(value, slot), f"{name}.{slot}" if name else slot)
    elif isinstance(value, list | tuple | bytes | bytearray) or hasattr(value, "tolist"):
        items = value.tolist() if hasattr(value, "tolist") else value
        if not isinstance(items, list | tuple | bytes | bytearray):
            out[name] = items  # a numpy scalar
            return
        for i, item in enumerate(items):
            _flatten_into(out, item, f"{name}[{i}]")
    elif isinstance(value, float):
        out[name] = repr(value)  # shortest round-trip text
    else:
        out[name] = value


def csv_name(topic: str) -> str:
    """The CSV file name of a topic: ``/omnisurf/state`` -> ``omnisurf_state.csv``."""
    stem = re.sub(r"[^A-Za-z0-9_.-]+", "_", topic.strip("/")) or "root"
    return f"{stem}.csv"


def iter_decoded(path: str | Path) -> Iterator[tuple[str, str, int, Any]]:
    """``(topic, type, log_time_ns, decoded message)`` of every message, in log-time order.

    A file without its footer (the recorder was killed) is read front to back, in the order the
    recorder wrote, up to its last complete record.

    Raises:
        RecordingError: not an MCAP file.
    """
    from mcap_ros2.decoder import DecoderFactory

    check_recording(path)

    factories = [DecoderFactory()]
    with open_recording(path) as f:
        try:
            reader: Any = make_reader(f, decoder_factories=factories)
            if reader.get_summary() is None:
                raise ValueError("no summary")
            items = reader.iter_decoded_messages(log_time_order=True)
        except MemoryError:
            raise
        except Exception:
            f.seek(0)
            reader = NonSeekingReader(f, decoder_factories=factories)
            # log_time_order=False: sorting would buffer the whole file and meet the cut tail
            items = reader.iter_decoded_messages(log_time_order=False)
        try:
            for schema, channel, message, decoded in items:
                yield channel.topic, schema.name if schema else "", message.log_time, decoded
        except MemoryError:
            raise
        except Exception:
            if isinstance(reader, NonSeekingReader):
                return  # the truncated tail of a killed recording
            raise


def message_total(path: str | Path) -> int:
    """Messages in the file's statistics (0 when it has none)."""
    try:
        with open_recording(path) as f:
            summary = make_reader(f).get_summary()
        stats = None if summary is None else summary.statistics
        return 0 if stats is None else stats.message_count
    except Exception:
        return 0


def export_csv(
    path: str | Path,
    out_dir: str | Path,
    topics: list[str] | None = None,
    progress: Progress | None = None,
    progress_every: int = 20_000,
) -> list[ChannelExport]:
    """Writes one CSV per channel of ``path`` into ``out_dir`` (created).

    Rows go to a spool file first (values by column of first appearance); once every message is
    read, the header is known and the CSV is written from the spool in header order.

    Args:
        path: the MCAP recording.
        out_dir: the folder of the CSV files (``csv_name(topic)`` each).
        topics: only these topics; None: every one.
        progress: called every ``progress_every`` messages and once at the end.

    Returns:
        One ``ChannelExport`` per channel written, sorted by topic.
    """
    check_recording(path)  # before anything is created or allocated
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    total = message_total(path) if progress is not None else 0
    wanted = None if topics is None else set(topics)
    channels: dict[str, _Spool] = {}
    done = 0
    try:
        for topic, type_name, log_time, msg in iter_decoded(path):
            if wanted is not None and topic not in wanted:
                continue
            spool = channels.get(topic)
            if spool is None:
                spool = channels[topic] = _Spool(
                    ChannelExport(topic, type_name, out / csv_name(topic))
                )
            spool.add(log_time, flatten(msg))
            done += 1
            if progress is not None and done % progress_every == 0:
                progress(done, total)
        for spool in channels.values():
            spool.write()
    finally:
        for spool in channels.values():
            spool.discard()
    if progress is not None:
        progress(done, total)
    return sorted((s.export for s in channels.values()), key=lambda e: e.topic)


class _Spool:
    """One channel's rows on their way to the CSV: a temporary file of rows by column index."""

    def __init__(self, export: ChannelExport) -> None:
        self.export = export
        self.tmp = export.path.with_name(export.path.name + ".part")
        self.fh = self.tmp.open("w", newline="")
        self.writer = csv.writer(self.fh)
        self.index: dict[str, int] = {}  # column -> position in a spooled row
        self.order: list[str] = []  # columns in header order

    def add(self, log_time: int, row: dict[str, Any]) -> None:
        index = self.index
        if len(row) != len(index) or not row.keys() <= index.keys():
            prev = None
            for key in row:
                if key not in index:
                    index[key] = len(index)
                    at = 0 if prev is None else self.order.index(prev) + 1
                    self.order.insert(at, key)
                prev = key
        values: list[Any] = [""] * len(index)
        for key, value in row.items():
            values[index[key]] = value
        self.writer.writerow([f"{log_time / 1e9:.9f}", *values])
        self.export.rows += 1

    def write(self) -> None:
        self.fh.close()
        self.export.columns = ["log_time_s", *self.order]
        pick = [self.index[c] + 1 for c in self.order]
        with self.tmp.open(newline="") as src, self.export.path.open("w", newline="") as dst:
            w = csv.writer(dst)
            w.writerow(self.export.columns)
            for spooled in csv.reader(src):
                spooled += [""] * (len(self.index) + 1 - len(spooled))
                w.writerow([spooled[0], *(spooled[i] for i in pick)])

    def discard(self) -> None:
        self.fh.close()
        self.tmp.unlink(missing_ok=True)


def stderr_progress(label: str = "export", min_interval_s: float = 0.5) -> Progress:
    """A ``Progress`` printing ``label: done/total (pct)`` on stderr, at most every interval."""
    import sys

    last = [0.0]

    def report(done: int, total: int) -> None:
        now = time.monotonic()
        final = total and done >= total
        if now - last[0] < min_interval_s and not final:
            return
        last[0] = now
        pct = f" ({100 * done / total:.0f} %)" if total else ""
        of = f"/{total}" if total else ""
        print(f"\r{label}: {done}{of} messages{pct}", end="", file=sys.stderr, flush=True)

    return report
