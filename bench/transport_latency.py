"""Across-process transport figures: a controller service (``omnisurf controller --target sim``)
in its own process, a console-like client in this one, real Zenoh on loopback.

- operator-command-to-applied latency: from the put of an OperatorCommand with a new base value
  to the first controller state showing that value as the operator's base command. The service
  runs with its state at 500 Hz here (``--state-rate 500``), one state per control tick, so the
  figure is the command's trip, the wait for the next tick and the state's trip back (an upper
  bound of command → applied);
- the achieved state rate; the loop's overruns and tick timing from its status.

Prints one JSON line.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import threading
import time
from typing import Any

import numpy as np

from transport import codec, keys, qos
from transport import msgtypes as t
from transport.session import free_tcp_endpoint, open_session

ROBOT = "sim"


def run(
    seconds: float = 60.0, toggle_period: float = 0.25, state_rate: float = 500.0
) -> dict[str, Any]:
    endpoint = free_tcp_endpoint()
    service = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "omnisurf_cli.main",
            "controller",
            "--target",
            "sim",
            "--listen",
            endpoint,
            "--robot",
            ROBOT,
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    session = open_session(connect=[endpoint])
    states: list[tuple[float, float, int]] = []  # (arrival, operator base v_y, tick)
    status: list[Any] = []
    lock = threading.Lock()

    def on_state(sample: Any) -> None:
        msg, _ = codec.decode_sample(sample, t.CONTROLLER_STATE)
        if msg is not None:
            with lock:
                states.append((time.monotonic(), msg.operator_base_command.linear.y, msg.tick))

    def on_status(sample: Any) -> None:
        msg, _ = codec.decode_sample(sample, t.CONTROLLER_STATUS)
        if msg is not None:
            status.append(msg)

    try:
        session.declare_subscriber(keys.state(ROBOT), on_state)
        session.declare_subscriber(keys.status(ROBOT), on_status)
        pub = session.declare_publisher(
            keys.operator(ROBOT),
            encoding=codec.encoding_of(t.OPERATOR_COMMAND),
            **qos.OPERATOR.publisher_options(),
        )
        deadline = time.monotonic() + 20.0
        # matching_status is an object (always truthy): read .matching (FACTS.md)
        while not (states and status and getattr(pub.matching_status, "matching", False)):
            if time.monotonic() > deadline:
                raise RuntimeError("the controller did not come up within 20 s")
            time.sleep(0.01)
        console = "bench"
        lease = codec.lease_request_to_msg(
            "acquire", stamp=time.monotonic(), seq=0, console_id=console
        )
        replies = list(
            session.get(
                keys.lease(ROBOT),
                payload=codec.encode(lease),
                encoding=codec.encoding_of(lease.__msgtype__),
                timeout=2.0,
            )
        )
        if not replies:
            raise RuntimeError("no lease reply")
        # Stream at 100 Hz; flip the base v_y between two values every toggle_period.
        values = (0.02, -0.02)
        changes: list[tuple[float, float]] = []  # (put time, new value)
        seq, k, start = 0, 0, time.monotonic()
        next_toggle = start
        status.clear()
        with lock:
            states.clear()
        while time.monotonic() - start < seconds:
            now = time.monotonic()
            if now >= next_toggle:
                k += 1
                next_toggle += toggle_period
                changes.append((now, values[k % 2]))
            seq += 1
            msg = codec.operator_command_to_msg(
                (0.0, 0.0), (0.0, values[k % 2], 0.0), stamp=now, seq=seq, console_id=console
            )
            pub.put(codec.encode(msg))
            time.sleep(0.01)
        with lock:
            got = list(states)
        latencies = []
        for put_time, value in changes[1:]:
            for arrival, vy, _ in got:
                if arrival >= put_time and abs(vy - value) < 1e-9:
                    latencies.append(arrival - put_time)
                    break
        lat_ms = np.array(latencies) * 1e3
        span = got[-1][0] - got[0][0] if len(got) > 1 else float("nan")
        last = status[-1] if status else None
        return {
            "benchmark": "transport",
            "seconds": seconds,
            "command_to_state_latency_p50_ms": round(float(np.percentile(lat_ms, 50)), 2),
            "command_to_state_latency_p99_ms": round(float(np.percentile(lat_ms, 99)), 2),
            "latency_samples": len(latencies),
            "state_rate_hz": round((len(got) - 1) / span, 1),
            "state_rate_requested_hz": state_rate,
            "loop_ticks": int(last.ticks) if last else None,
            "loop_overruns": int(last.overruns) if last else None,
            "loop_rate_hz": round(float(last.loop_rate_hz), 1) if last else None,
            "tick_p50_us": round(float(last.tick_p50_us), 1) if last else None,
            "tick_p99_us": round(float(last.tick_p99_us), 1) if last else None,
            "target_latency_p99_ms": 5.0,
            "target_state_rate_hz": 50.0,
        }
    finally:
        session.close()
        service.send_signal(signal.SIGINT)
        try:
            service.wait(timeout=10)
        except subprocess.TimeoutExpired:
            service.kill()


def main() -> None:
    print(json.dumps(run()))


if __name__ == "__main__":
    main()
