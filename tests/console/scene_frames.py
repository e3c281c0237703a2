"""What a browser's viser client was sent: the scene messages read off its websocket.

viser's frames (viser.infra._infra._message_producer): 8 bytes decompressed size, 8 bytes
compressed size (little-endian), a zstd-compressed msgpack ``{"messages": [...], ...}``, then
raw binary buffers. Each message is a dict with its ``type`` (``BoxMessage``,
``SetPositionMessage``, ...) and, for scene nodes, its ``name``.
"""

from __future__ import annotations

import threading
from collections import Counter
from typing import Any

import msgspec
import zstandard


def decode_frame(frame: bytes) -> list[dict[str, Any]]:
    """The messages of one server -> browser websocket frame."""
    size = int.from_bytes(frame[0:8], "little")
    compressed = int.from_bytes(frame[8:16], "little")
    inner = zstandard.ZstdDecompressor().decompress(frame[16 : 16 + compressed], size)
    return list(msgspec.msgpack.decode(inner)["messages"])


class SceneFrames:
    """Counts, per scene node name, the messages a page's viser client received.

    Attach before the page loads: ``SceneFrames().attach(page)``.
    """

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.by_name: dict[str, Counter[str]] = {}  # node name -> message type -> count

    def attach(self, page: Any) -> SceneFrames:
        page.on("websocket", lambda ws: ws.on("framereceived", self._on_frame))
        return self

    def names(self, prefix: str, message_type: str | None = None) -> list[str]:
        """Node names under ``prefix`` that received a message (of ``message_type``)."""
        with self.lock:
            return sorted(
                name
                for name, types in self.by_name.items()
                if name.startswith(prefix) and (message_type is None or types[message_type])
            )

    def _on_frame(self, payload: str | bytes) -> None:
        if isinstance(payload, str):
            return
        for msg in decode_frame(payload):
            name = msg.get("name")
            if isinstance(name, str):
                with self.lock:
                    self.by_name.setdefault(name, Counter())[str(msg.get("type"))] += 1
