"""How often the feedback staleness rule would trip on a healthy robot stream, per threshold.

``omnisurf sim-gateway`` (the MuJoCo world at 500 Hz behind the bridge's keys) runs in its own
process; this process runs the real control loop on ``RosRobot`` in wall-clock mode (IDLE, zero
commands) with staleness checks off, and after every tick notes, for joint states and wrench,
how long ago the newest sample arrived (controller clock) and how many consecutive reads saw no
new one. For each candidate (time threshold, tick count) pair it counts the ticks where the rule
"older than T *and* no new sample for N reads" would have fired: each is a false trip, since the
stream never stopped. It also prints the longest silences seen.

Prints one JSON line. Usage: ``python -m bench.feedback_staleness [seconds]``.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
from typing import Any

import numpy as np

from controller.configuration import RobotModel
from controller.params import ControllerParams
from controller.tracker import SurfaceTracker
from transport.ros_gateway.loop import RosControlLoop
from transport.ros_gateway.robot import RosRobot, RosRobotConfig
from transport.wire.session import free_tcp_endpoint, open_session

CANDIDATES = [(0.010, 5), (0.020, 5), (0.030, 10), (0.050, 10), (0.100, 25)]
ODOM_CANDIDATES = [(0.100, 0), (0.100, 25), (0.200, 50)]  # odometry comes at 100 Hz


def run(seconds: float = 60.0) -> dict[str, Any]:
    endpoint = free_tcp_endpoint()
    gateway = subprocess.Popen(
        [sys.executable, "-m", "omnisurf_cli.main", "sim-gateway", "--listen", endpoint],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    session = open_session(connect=[endpoint])
    off = RosRobotConfig(stale_after=1e9, odom_stale_after=1e9)  # never trips: we judge
    robot = RosRobot(session, off)
    # (age [s], idle reads) of joint states, wrench, odometry per tick
    rows: list[tuple[float, int, float, int, float, int]] = []
    try:
        if not robot.wait_ready(20.0):
            raise RuntimeError("the simulated robot did not come up within 20 s")
        loop = RosControlLoop(SurfaceTracker(ControllerParams(), RobotModel()), robot)
        joints, wrench, odom = robot._joints, robot._wrench, robot._odom  # a bench looks inside

        def on_tick(feedback: Any, _result: Any) -> None:
            now = feedback.stamp
            rows.append(
                (
                    *(now - joints.arrived, joints.idle_reads),
                    *(now - wrench.arrived, wrench.idle_reads),
                    *(now - odom.arrived, odom.idle_reads),
                )
            )

        stop = threading.Event()
        threading.Timer(seconds, stop.set).start()
        sys.setswitchinterval(0.0005)  # as omnisurf controller does
        loop.run_realtime(stop, on_tick)
        stats = loop.stats
    finally:
        robot.close()
        session.close()
        gateway.send_signal(signal.SIGINT)
        try:
            gateway.wait(timeout=10)
        except subprocess.TimeoutExpired:
            gateway.kill()
    a = np.array(rows)
    age = np.maximum(a[:, 0], a[:, 2]) * 1e3  # the older stream [ms]
    trips, odom_trips = {}, {}
    for limit, ticks in CANDIDATES:
        fired = _fired(a[:, 0], a[:, 1], limit, ticks) | _fired(a[:, 2], a[:, 3], limit, ticks)
        trips[f"{limit * 1e3:.0f}ms_{ticks}ticks"] = _starts(fired)
    for limit, ticks in ODOM_CANDIDATES:
        odom_trips[f"{limit * 1e3:.0f}ms_{ticks}ticks"] = _starts(
            _fired(a[:, 4], a[:, 5], limit, ticks)
        )
    return {
        "benchmark": "feedback_staleness",
        "seconds": seconds,
        "ticks": len(rows),
        "loop_overruns": stats.overruns,
        "load_average_1min": round(os.getloadavg()[0], 2),
        "age_p50_ms": round(float(np.percentile(age, 50)), 2),
        "age_p99_ms": round(float(np.percentile(age, 99)), 2),
        "age_p999_ms": round(float(np.percentile(age, 99.9)), 2),
        "age_max_ms": round(float(age.max()), 2),
        "idle_reads_max": int(max(a[:, 1].max(), a[:, 3].max())),
        "odom_age_max_ms": round(float(a[:, 4].max() * 1e3), 2),
        "false_trips": trips,
        "odom_false_trips": odom_trips,
    }


def _fired(age: np.ndarray, idle: np.ndarray, limit: float, ticks: int) -> np.ndarray:
    return (age > limit) & (idle >= ticks)


def _starts(fired: np.ndarray) -> int:
    """One trip per silence: ticks that fire after a tick that did not."""
    return int(np.count_nonzero(fired[1:] & ~fired[:-1]) + int(fired[0]))


def main() -> None:
    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 60.0
    print(json.dumps(run(seconds)))


if __name__ == "__main__":
    main()
