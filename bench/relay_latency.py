"""Command-to-bridge-key latency through the safety relay against the direct path, in one run.

The relay (``omnisurf relay``) runs in its own process, connected to a stand-in bridge (a Zenoh
session in this process that listens, as zenoh-bridge-ros2dds does). This process is also the
controller: it declares the controller's liveliness token and, every period, puts one arm command
on ``omnisurf/<robot>/relay/arm`` (the relay path: controller -> relay -> bridge key) and, half a
period later, one straight on the arm's bridge key from a session connected to the bridge (the
direct path, as the controller did before the relay). Each command carries its path and a
sequence number in its joint speeds (small enough that the relay's clamping leaves them alone);
the bridge stand-in timestamps its arrival. Latency = arrival - put, both ``time.monotonic`` of
this process. Base commands go through the relay at 100 Hz so it keeps forwarding.

Prints one JSON line: p50/p99/max of both paths [us], the relay's extra latency (p50 and p99 of
relay minus the same of direct), the counts (lost = put but never seen) and the relay's own
summary line (its watchdog's latest wake-up). Never pass/fail.

Usage: ``python -m bench.relay_latency [--seconds S] [--rate HZ]``.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import zenoh

from transport.wire import codec, keys, qos, ros_messages
from transport.wire import msgtypes as t
from transport.wire.geometry import planar_twist
from transport.wire.robot_profile import load_profile
from transport.wire.session import free_tcp_endpoint, open_session

PATHS = {1.0: "relay", 2.0: "direct"}
SEQ_SCALE = 1e-5  # joint speed per sequence number [rad/s]: 300000 commands stay under 3.14
WARMUP = 1.0  # [s] after the relay's first forward


def _percentiles(lat: list[float]) -> dict[str, float]:
    us = np.asarray(lat) * 1e6
    if us.size == 0:
        return {"p50_us": float("nan"), "p99_us": float("nan"), "max_us": float("nan")}
    return {
        "p50_us": round(float(np.percentile(us, 50)), 1),
        "p99_us": round(float(np.percentile(us, 99)), 1),
        "max_us": round(float(us.max()), 1),
    }


def run(seconds: float = 20.0, rate: float = 500.0) -> dict[str, Any]:
    """Measures both paths for ``seconds`` at ``rate`` [Hz] each (see the module)."""
    profile = load_profile()
    robot = profile.name
    arm_key = profile.key(profile.arm.command_topic)
    bridge_ep, relay_ep = free_tcp_endpoint(), free_tcp_endpoint()
    sent: dict[str, dict[int, tuple[float, bool]]] = {"relay": {}, "direct": {}}
    lat: dict[str, list[float]] = {"relay": [], "direct": []}
    put_measured = {"relay": 0, "direct": 0}
    first = threading.Event()
    measuring = threading.Event()

    def on_arm(sample: Any) -> None:
        now = time.monotonic()
        msg, _ = codec.decode_safe(sample.payload, t.FLOAT64_MULTI_ARRAY)
        if msg is None or len(msg.data) != 6:
            return
        path = PATHS.get(float(msg.data[0]))
        if path is None:  # the relay's zeros
            return
        if path == "relay":
            first.set()
        put = sent[path].get(round(float(msg.data[1]) / SEQ_SCALE))
        if put is not None and put[1]:  # put while measuring
            lat[path].append(now - put[0])

    bridge = open_session(listen=[bridge_ep])
    log = Path(tempfile.mkstemp(prefix="relay-bench-", suffix=".log")[1])
    relay = None
    sessions = [bridge]
    try:
        bridge.declare_subscriber(arm_key, on_arm)
        relay_up = threading.Event()
        bridge.liveliness().declare_subscriber(
            keys.relay_alive(robot),
            lambda s: relay_up.set() if s.kind == zenoh.SampleKind.PUT else None,
            history=True,
        )
        with log.open("wb") as err:
            relay = subprocess.Popen(
                [sys.executable, "-m", "omnisurf_cli.main", "relay", "--connect", bridge_ep]
                + ["--listen", relay_ep],
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
                stderr=err,
                start_new_session=True,
            )
        if not relay_up.wait(60.0):
            raise RuntimeError(f"no relay token in 60 s:\n{log.read_text()}")
        controller = open_session(connect=[relay_ep])
        sessions.append(controller)
        direct = open_session(connect=[bridge_ep])
        sessions.append(direct)
        token = controller.liveliness().declare_token(keys.alive(robot))  # kept: dropped undeclares
        opts = qos.ROBOT_COMMAND.publisher_options()
        arm_enc = codec.encoding_of(t.FLOAT64_MULTI_ARRAY)
        pubs = {
            "relay": controller.declare_publisher(keys.relay_arm(robot), encoding=arm_enc, **opts),
            "direct": direct.declare_publisher(arm_key, **opts),
        }
        base_pub = controller.declare_publisher(
            keys.relay_base(robot), encoding=codec.encoding_of(t.TWIST), **opts
        )
        base = codec.encode(planar_twist((0.0, 0.0, 0.01)))
        period = 1.0 / rate
        seq = 0
        start = next_t = time.monotonic()
        measure_from = end = float("inf")
        while time.monotonic() < end:
            if first.is_set() and measure_from == float("inf"):
                measure_from = time.monotonic() + WARMUP
                end = measure_from + seconds
            if time.monotonic() >= measure_from:
                measuring.set()
            if measure_from == float("inf") and time.monotonic() - start > 60.0:
                raise RuntimeError(f"the relay forwarded nothing in 60 s:\n{log.read_text()}")
            for marker, path in PATHS.items():
                seq += 1
                payload = codec.encode(
                    ros_messages.float64_multi_array_msg([marker, seq * SEQ_SCALE, 0, 0, 0, 0])
                )
                _sleep_until(next_t)
                in_window = measuring.is_set()
                sent[path][seq] = (time.monotonic(), in_window)
                pubs[path].put(payload)
                put_measured[path] += in_window
                if path == "relay" and seq % 10 == 1:
                    base_pub.put(base)
                next_t += period / 2
            if time.monotonic() - next_t > period:  # late: no burst
                next_t = time.monotonic()
        time.sleep(0.2)  # the last ones in flight
        measuring.clear()
        token.undeclare()
    finally:
        if relay is not None:
            os.killpg(relay.pid, signal.SIGTERM)
            try:
                relay.wait(10.0)
            except subprocess.TimeoutExpired:
                os.killpg(relay.pid, signal.SIGKILL)
                relay.wait()
        for s in reversed(sessions):
            s.close()
    lines = log.read_text(errors="replace").splitlines()
    log.unlink(missing_ok=True)
    summary = next((line for line in reversed(lines) if "relay stopped" in line), "")
    out: dict[str, Any] = {"seconds": seconds, "rate_hz": rate}
    for path in ("relay", "direct"):
        n = len(lat[path])
        out[path] = {**_percentiles(lat[path]), "samples": n, "lost": put_measured[path] - n}
    out["relay_minus_direct_p50_us"] = round(out["relay"]["p50_us"] - out["direct"]["p50_us"], 1)
    out["relay_minus_direct_p99_us"] = round(out["relay"]["p99_us"] - out["direct"]["p99_us"], 1)
    out["relay_summary"] = summary
    return out


def _sleep_until(deadline: float) -> None:
    delay = deadline - time.monotonic()
    if delay > 0:
        time.sleep(delay)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seconds", type=float, default=20.0)
    p.add_argument("--rate", type=float, default=500.0)
    a = p.parse_args()
    print(json.dumps(run(seconds=a.seconds, rate=a.rate)))


if __name__ == "__main__":
    main()
