"""Across-process transport figures: a controller service (``omnisurf controller --target sim``)
in its own process, a console-like client in this one, real Zenoh on loopback.

- operator-command-to-applied latency: from the put of an OperatorCommand with a new base value
  to the first controller state showing that value as the operator's base command: the
  command's trip, the wait for the next tick, the wait for the next state (every 10th tick at
  100 Hz, every tick at 500 Hz) and the state's trip back (an upper bound of command → applied);
- operator-command-to-applied latency, precise: every ControllerState carries, for the operator
  input in force, its ``header.stamp`` as the service received it (``operator_sent_stamp``, the
  console's monotonic clock) and the controller's monotonic clock at the first control tick that
  used it (``operator_applied_stamp``, that tick's feedback reading). For each distinct command
  that changed the value, latency = applied − sent: the command's trip plus the wait for the next
  tick, with no state trip and no decimation in it. Assumption: the bench and the service run on
  one machine, so both stamps are the same CLOCK_MONOTONIC (``time.monotonic`` on Linux); across
  machines the figure would carry the clocks' offset;
- the same for every command sent (100 Hz: about 6000 a minute instead of 240 changes, so the
  p99 is not the third-worst of a few hundred), each command that a received state shows as
  applied (a command superseded before a tick took it, or superseded before the next state was
  published, or whose states were all lost, is not counted: ``commands_sent`` −
  ``every_command_samples``; at 100 Hz most of them are counted);
- the achieved state rate; the loop's overruns and tick timing from its status; the session
  recording's drops (the service records as ``omnisurf controller`` does by default, into a
  temporary folder; ``--no-record`` turns it off).

The service runs as ``omnisurf controller`` does by default (state at 100 Hz); ``--state-rate
500`` publishes a state per tick, which adds GIL-holding work to every tick of the service
(docs/performance.md).

Prints one JSON line. Usage: ``python -m bench.transport_latency [--seconds S] [--state-rate HZ]
[--no-record] [-- controller options]``.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from transport.wire import codec, keys, operator_messages, qos
from transport.wire import msgtypes as t
from transport.wire.session import free_tcp_endpoint, open_session

ROBOT = "sim"


def run(
    seconds: float = 60.0,
    toggle_period: float = 0.25,
    state_rate: float = 100.0,
    record: bool = True,
    controller_args: Sequence[str] = (),
) -> dict[str, Any]:
    with tempfile.TemporaryDirectory(prefix="omnisurf-bench-") as folder:
        record_args = ["--record-dir", folder] if record else ["--no-record"]
        figures = _run(seconds, toggle_period, state_rate, [*record_args, *controller_args])
    figures["recording"] = record
    figures["controller_args"] = list(controller_args)
    return figures


def _run(
    seconds: float, toggle_period: float, state_rate: float, controller_args: list[str]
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
            "--state-rate",
            str(state_rate),
            *controller_args,
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    session = open_session(connect=[endpoint])
    # (arrival, operator base v_y, tick, operator_sent_stamp, operator_applied_stamp)
    states: list[tuple[float, float, int, float, float]] = []
    status: list[Any] = []
    lock = threading.Lock()

    def on_state(sample: Any) -> None:
        msg, _ = codec.decode_sample(sample, t.CONTROLLER_STATE)
        if msg is not None:
            with lock:
                states.append(
                    (
                        time.monotonic(),
                        msg.operator_base_command.linear.y,
                        msg.tick,
                        msg.operator_sent_stamp,
                        msg.operator_applied_stamp,
                    )
                )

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
        lease = operator_messages.lease_request_to_msg(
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
        if not replies or replies[0].ok is None:
            raise RuntimeError("no lease reply")
        granted = codec.decode(bytes(replies[0].ok.payload), keys.REPLY_TYPES["lease"])
        if not granted.accepted:
            raise RuntimeError(f"lease refused: {granted.reason}")
        token = granted.lease_token  # every command carries it (the lease is a capability)
        # Stream at 100 Hz; flip the base v_y between two values every toggle_period.
        values = (0.02, -0.02)
        changes: list[tuple[float, float]] = []  # (put time, new value)
        sent_stamps: list[float] = []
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
            msg = operator_messages.operator_command_to_msg(
                (0.0, 0.0),
                (0.0, values[k % 2], 0.0),
                stamp=now,
                seq=seq,
                console_id=console,
                lease_token=token,
            )
            pub.put(codec.encode(msg))
            sent_stamps.append(now)
            time.sleep(0.01)
        with lock:
            got = list(states)
        latencies = []
        for put_time, value in changes[1:]:
            for arrival, vy, *_ in got:
                if arrival >= put_time and abs(vy - value) < 1e-9:
                    latencies.append(arrival - put_time)
                    break
        lat_ms = np.array(latencies) * 1e3
        # Precise: applied − sent of each distinct command that changed the value. Commands are
        # stamped with their put time, so the command of a change is the one stamped put_time
        # (within 1 µs: the stamp travels as sec + nanosec). A change command superseded before
        # any published state showed it (states are decimated) is counted as missed.
        change_stamps = np.array([put_time for put_time, _ in changes[1:]])
        applied: dict[float, float] = {}  # sent stamp -> applied stamp, distinct commands
        for _, _, _, sent, at in got:
            if sent > 0.0 and len(change_stamps) and np.min(np.abs(change_stamps - sent)) < 1e-6:
                applied.setdefault(sent, at)
        applied_ms = np.array([at - sent for sent, at in applied.items()]) * 1e3
        every_ms = _every_command_ms(np.array(sent_stamps), got)
        span = got[-1][0] - got[0][0] if len(got) > 1 else float("nan")
        last = status[-1] if status else None
        return {
            "benchmark": "transport",
            "seconds": seconds,
            "command_to_state_latency_p50_ms": round(float(np.percentile(lat_ms, 50)), 2),
            "command_to_state_latency_p99_ms": round(float(np.percentile(lat_ms, 99)), 2),
            "latency_samples": len(latencies),
            "command_to_applied_latency_p50_ms": _pct(applied_ms, 50),
            "command_to_applied_latency_p99_ms": _pct(applied_ms, 99),
            "command_to_applied_latency_max_ms": _pct(applied_ms, 100),
            "applied_samples": len(applied_ms),
            "applied_changes_missed": len(change_stamps) - len(applied_ms),
            "every_command_to_applied_p50_ms": _pct(every_ms, 50),
            "every_command_to_applied_p99_ms": _pct(every_ms, 99),
            "every_command_to_applied_p999_ms": _pct(every_ms, 99.9),
            "every_command_samples": len(every_ms),
            "commands_sent": len(sent_stamps),
            "applied_clock": "CLOCK_MONOTONIC, bench and service on one machine",
            "state_rate_hz": round((len(got) - 1) / span, 1),
            "state_rate_requested_hz": state_rate,
            "loop_ticks": int(last.ticks) if last else None,
            "loop_overruns": int(last.overruns) if last else None,
            "loop_rate_hz": round(float(last.loop_rate_hz), 1) if last else None,
            "tick_p50_us": round(float(last.tick_p50_us), 1) if last else None,
            "tick_p99_us": round(float(last.tick_p99_us), 1) if last else None,
            "recording_dropped": int(last.recording_dropped) if last else None,
            "load_average_1min": round(os.getloadavg()[0], 2),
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


def _every_command_ms(
    sent: np.ndarray, got: list[tuple[float, float, int, float, float]]
) -> np.ndarray:
    """applied − sent [ms] of every command sent that a received state shows as applied."""
    pairs: dict[float, float] = {}
    for _, _, _, stamp, applied_at in got:
        if stamp > 0.0:
            pairs.setdefault(stamp, applied_at)
    if not pairs or not len(sent):
        return np.zeros(0)
    taken = np.array(sorted(pairs))
    applied = np.array([pairs[s] for s in taken])
    i = np.clip(np.searchsorted(taken, sent - 1e-6), 0, len(taken) - 1)
    seen = np.abs(taken[i] - sent) < 1e-6  # stamps travel as sec + nanosec
    return (applied[i[seen]] - sent[seen]) * 1e3


def _pct(x_ms: np.ndarray, q: float) -> float | None:
    return round(float(np.percentile(x_ms, q)), 3) if len(x_ms) else None


def main() -> None:
    args = sys.argv[1:]
    extra = args[args.index("--") + 1 :] if "--" in args else []
    args = args[: args.index("--")] if "--" in args else args
    seconds = float(args[args.index("--seconds") + 1]) if "--seconds" in args else 60.0
    rate = float(args[args.index("--state-rate") + 1]) if "--state-rate" in args else 100.0
    record = "--no-record" not in args
    print(json.dumps(run(seconds, state_rate=rate, record=record, controller_args=extra)))


if __name__ == "__main__":
    main()
