"""The replay test's listener (run as ``python -m``): a Zenoh session that listens, as a console
or a bridge would, and writes a JSON line to stdout for every state on ``--state-key`` (its
arrival, ``time.monotonic``, and its header stamp [ns]) and for each new key it sees.

A process of its own, at the priority the test gives it: in the test's own process, beside a
browser test on the other worker, whole tenths of a second of samples waited for the test's
interpreter, and a replay at its speed read 3-5 % off."""

from __future__ import annotations

import argparse
import json
import sys
import threading
import time
from typing import Any

from transport.wire import codec
from transport.wire import msgtypes as t
from transport.wire.session import open_session


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--listen", required=True)
    p.add_argument("--state-key", required=True)
    a = p.parse_args()
    lock = threading.Lock()
    seen: set[str] = set()

    def emit(record: dict[str, Any]) -> None:
        with lock:
            sys.stdout.write(json.dumps(record) + "\n")
            sys.stdout.flush()

    def on_state(sample: Any) -> None:
        now = time.monotonic()
        msg = codec.decode(bytes(sample.payload), t.CONTROLLER_STATE)
        ok = str(sample.encoding) == codec.encoding_of(t.CONTROLLER_STATE)
        stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        emit({"k": "state", "t": now, "stamp": stamp, "encoding_ok": ok})

    def on_any(sample: Any) -> None:
        key = str(sample.key_expr)
        with lock:
            new = key not in seen
            seen.add(key)
        if new:
            emit({"k": "key", "key": key})

    session = open_session(listen=[a.listen])
    session.declare_subscriber(a.state_key, on_state)
    session.declare_subscriber("**", on_any)
    emit({"k": "ready"})
    sys.stdin.read()  # until the test closes our stdin (or dies)
    session.close()


if __name__ == "__main__":
    main()
