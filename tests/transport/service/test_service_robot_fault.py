"""A robot fault as the status shows it: the controller service on ``RosRobot`` against the
simulated robot behind the bridge's keys (``SimGateway``), all over real Zenoh on loopback.

The wrench stream stops: the status names ``feedback_stale`` and the wrench key, the base and
arm commands that keep arriving are explicit zeros, the loop is E-stopped; the fault stays in the
status until a reset, and a reset is refused while the stream is still silent: from the console
that held the lease when it latched, and on the controller's host (``omnisurf reset``)."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import zenoh

from controller.configuration import RobotModel
from controller.params import ControllerParams
from controller.tracker import SurfaceTracker
from sim.gateway import SimGateway
from sim.scenario import load_scenario
from sim.service_target import DEFAULT_SCENARIO
from tests.transport.service.service_rig import REPO, ROBOT, Console, wait_for
from transport.ros_gateway.loop import RosControlLoop
from transport.ros_gateway.robot import RosRobot, RosRobotConfig
from transport.service.controller_service import ControllerService
from transport.wire import codec, ros_messages
from transport.wire import msgtypes as t
from transport.wire.geometry import planar_of_twist
from transport.wire.session import free_tcp_endpoint, open_session

# The simulated robot shares this process and the loaded 2-core machine: the run allows 250 ms /
# 100 ticks of silence (test_ros_gateway.py says why) so only the silenced stream trips.
TOLERANT = RosRobotConfig(stale_after=0.25, stale_ticks=100, odom_stale_after=1.0)


class _Commands:
    """What reaches the robot's command keys: (arrival, values) per key."""

    def __init__(self, session: zenoh.Session, gateway: SimGateway) -> None:
        self.base: list[tuple[float, np.ndarray]] = []
        self.arm: list[tuple[float, np.ndarray]] = []
        self._lock = threading.Lock()
        session.declare_subscriber(gateway.keys["base_command"], self._on_base)
        session.declare_subscriber(gateway.keys["arm_command"], self._on_arm)

    def _on_base(self, sample: Any) -> None:
        msg, _ = codec.decode_safe(sample.payload, t.TWIST)  # the shipped profile's base type
        if msg is not None:
            with self._lock:
                self.base.append((time.monotonic(), planar_of_twist(msg)))

    def _on_arm(self, sample: Any) -> None:
        msg, _ = codec.decode_safe(sample.payload, t.FLOAT64_MULTI_ARRAY)
        if msg is not None:
            with self._lock:
                self.arm.append((time.monotonic(), ros_messages.read_float64_multi_array(msg)))

    def since(self, start: float) -> tuple[list[np.ndarray], list[np.ndarray]]:
        with self._lock:
            base = [v for when, v in self.base if when >= start]
            arm = [v for when, v in self.arm if when >= start]
        return base, arm


@dataclass
class _RosRig:
    gateway: SimGateway
    robot: RosRobot
    service: ControllerService
    console: Console
    commands: _Commands
    runtime_dir: Path


@pytest.fixture
def ros_rig(tmp_path: Path) -> Iterator[_RosRig]:
    gw_ep, ctl_ep = free_tcp_endpoint(), free_tcp_endpoint()
    sessions = [open_session(listen=[gw_ep], timestamping=True)]  # the latched publishers
    gateway = SimGateway(load_scenario(DEFAULT_SCENARIO), sessions[0])
    robot: RosRobot | None = None
    service: ControllerService | None = None
    console: Console | None = None
    try:
        gateway.start()
        sessions.append(open_session(connect=[gw_ep], listen=[ctl_ep]))
        robot = RosRobot(sessions[1], TOLERANT)
        assert robot.wait_ready(10.0), "the simulated robot never became ready"
        loop = RosControlLoop(SurfaceTracker(ControllerParams(), RobotModel()), robot)
        runtime_dir = tmp_path / "rt"
        service = ControllerService(loop, sessions[1], ROBOT, target="ros", runtime_dir=runtime_dir)
        robot.on_fault, robot.on_clear = service.on_robot_fault, service.on_robot_clear
        service.start()
        sessions.append(open_session(connect=[ctl_ep]))
        commands = _Commands(sessions[-1], gateway)
        sessions.append(open_session(connect=[ctl_ep]))
        console = Console(sessions[-1], "c1")
        assert console.ready()
        yield _RosRig(gateway, robot, service, console, commands, runtime_dir)
    finally:
        if console is not None:
            console.stop_stream()
        if service is not None:
            service.stop(retract_timeout=0.0)
        if robot is not None:
            robot.close()
        gateway.stop()
        for s in reversed(sessions):
            s.close()


def _status(c: Console) -> Any:
    return c.status[-1]


def test_stopped_wrench_shows_feedback_stale_until_reset_and_zeroes_commands(
    ros_rig: _RosRig,
) -> None:
    rig, c = ros_rig, ros_rig.console
    assert wait_for(lambda: _status(c).safety_mode == "NORMAL", 2.0)
    st = _status(c)
    assert (st.robot_fault, st.robot_fault_reason) == ("none", "")
    assert (st.target, st.robot_mode, st.speed_scaling) == ("ros", "RUNNING", 1.0)
    # The operator drives the base: the robot receives a non-zero base command.
    assert c.lease("acquire").accepted
    c.stream((0.0, 0.03, 0.0))
    assert wait_for(lambda: rig.gateway.base_command[1] > 0.01, 3.0), rig.commands.base[-3:]
    assert _status(c).robot_fault == "none", _status(c).robot_fault_reason

    rig.gateway.silenced.add("wrench")
    assert wait_for(lambda: _status(c).robot_fault == "feedback_stale", 2.0), c.events
    st = _status(c)
    assert "force_torque_sensor_broadcaster/wrench" in st.robot_fault_reason, st
    assert rig.robot.fault is not None and rig.robot.fault.kind == "feedback_stale"
    assert wait_for(lambda: c.state().mode == "stopped", 1.0), c.events
    assert any(e.startswith("robot fault (feedback_stale): wrench") for e in c.events), c.events
    # Commands keep arriving, as explicit zeros: the base at 100 Hz, the arm at 500 Hz.
    start = time.monotonic()
    time.sleep(0.3)
    base, arm = rig.commands.since(start)
    assert len(base) >= 10 and len(arm) >= 50, (len(base), len(arm))
    assert all(not v.any() for v in base) and all(not v.any() for v in arm)
    assert rig.gateway.base_command.tolist() == [0.0, 0.0, 0.0]

    # A reset while the wrench is still silent is refused and keeps the fault.
    reply = c.mode("reset")
    assert not reply.accepted and "still holds" in reply.reason, reply
    assert c.state().mode == "stopped"

    # The stream comes back: the command hold clears (the loop commands zero), yet the status
    # keeps the fault until the operator resets.
    rig.gateway.silenced.clear()
    assert wait_for(lambda: rig.robot.fault is None, 2.0)
    n = len(c.status)
    assert wait_for(lambda: len(c.status) >= n + 2, 2.0)
    assert _status(c).robot_fault == "feedback_stale"
    assert c.mode("reset").accepted
    assert wait_for(lambda: _status(c).robot_fault == "none", 2.0)
    assert _status(c).robot_fault_reason == ""
    assert wait_for(lambda: c.state().mode == "idle", 1.0), c.events


def test_sim_target_status_reports_normal_running_full_speed(rig: Any) -> None:
    st = rig.console.status[-1]
    assert (st.target, st.robot_fault, st.robot_fault_reason) == ("sim", "none", "")
    assert (st.safety_mode, st.robot_mode) == ("NORMAL", "RUNNING")
    assert st.speed_scaling == 1.0 and not math.isnan(st.speed_scaling)


def _omnisurf_reset(runtime_dir: Path, *args: str) -> subprocess.CompletedProcess[str]:
    exe = Path(sys.executable).with_name("omnisurf")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "omnisurf_cli.main"]
    return subprocess.run(
        [*cmd, "reset", "--robot", ROBOT, *args],
        cwd=REPO,
        env={**os.environ, "OMNISURF_RUNTIME_DIR": str(runtime_dir)},
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_omnisurf_reset_refuses_while_the_robot_fault_holds_then_resets(
    ros_rig: _RosRig,
) -> None:
    rig, c = ros_rig, ros_rig.console
    assert wait_for(lambda: _status(c).safety_mode == "NORMAL", 2.0)
    rig.gateway.silenced.add("wrench")  # nobody holds the lease: the stop is the host's
    assert wait_for(lambda: c.state().mode == "stopped", 3.0), c.events
    assert c.lease("acquire").accepted
    reply = c.mode("reset")
    assert not reply.accepted and "the controller's host only" in reply.reason, reply

    done = _omnisurf_reset(rig.runtime_dir, "--yes")
    assert done.returncode == 1, (done.stdout, done.stderr)
    assert "robot fault (feedback_stale)" in done.stdout, done.stdout
    assert "refused: reset refused: the robot fault still holds" in done.stderr, done.stderr
    assert c.state().mode == "stopped"

    rig.gateway.silenced.clear()
    assert wait_for(lambda: rig.robot.fault is None, 2.0)
    done = _omnisurf_reset(rig.runtime_dir, "--yes")
    assert done.returncode == 0, (done.stdout, done.stderr)
    assert "reset" in done.stdout
    assert wait_for(lambda: c.state().mode == "idle", 1.0), c.events
    assert wait_for(lambda: _status(c).robot_fault == "none", 2.0)
