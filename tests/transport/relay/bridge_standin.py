"""The bridge stand-in of the relay's tests (run as ``python -m``): a Zenoh session that listens,
as zenoh-bridge-ros2dds does, and writes one JSON line to stdout for every sample on the
profile's arm and base command keys and the relay's events, stamped with its arrival
(``time.monotonic``, the same clock as the test's), and one when the relay's token appears.

It is a process of its own, at the priority the rig gives it, so that the arrival stamps are
those of a listener that is scheduled when a sample comes, as the bridge on the robot's computer
is: in the test's own process, beside two busy processes, a sample waited up to 50 ms for the
test's interpreter, which made a 50 ms stop look like 0 or 95 ms."""

from __future__ import annotations

import argparse
import json
import sys
import threading
import time
from pathlib import Path
from typing import Any

import zenoh

from transport.wire import codec, keys
from transport.wire import msgtypes as t
from transport.wire.robot_profile import load_profile
from transport.wire.session import open_session


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--listen", required=True)
    p.add_argument("--robot-profile", type=Path, default=None)
    a = p.parse_args()
    profile = load_profile(a.robot_profile)
    lock = threading.Lock()

    def emit(kind: str, now: float, value: Any) -> None:
        line = json.dumps({"k": kind, "t": now, "v": value})
        with lock:
            sys.stdout.write(line + "\n")
            sys.stdout.flush()

    def on_arm(sample: Any) -> None:
        now = time.monotonic()
        msg = codec.decode(sample.payload.to_bytes(), t.FLOAT64_MULTI_ARRAY)
        emit("arm", now, [float(v) for v in msg.data])

    def on_base(sample: Any) -> None:
        now = time.monotonic()
        msg = codec.decode(sample.payload.to_bytes(), profile.base.command_type)
        tw = msg.twist if profile.base.stamped else msg
        emit("base", now, [tw.linear.x, tw.linear.y, tw.angular.z])

    def on_event(sample: Any) -> None:
        now = time.monotonic()
        msg = codec.decode(sample.payload.to_bytes(), t.CONTROLLER_EVENT)
        emit("event", now, [msg.level, msg.text])

    def on_token(sample: Any) -> None:
        if sample.kind == zenoh.SampleKind.PUT:
            emit("relay_alive", time.monotonic(), None)

    session = open_session(listen=[a.listen])
    session.declare_subscriber(profile.key(profile.arm.command_topic), on_arm)
    session.declare_subscriber(profile.key(profile.base.command_topic), on_base)
    session.declare_subscriber(keys.relay_events(profile.name), on_event)
    session.liveliness().declare_subscriber(keys.relay_alive(profile.name), on_token, history=True)
    emit("ready", time.monotonic(), None)
    sys.stdin.read()  # until the test closes our stdin (or dies)
    session.close()


if __name__ == "__main__":
    main()
