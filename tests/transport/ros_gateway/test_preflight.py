"""``omnisurf preflight`` against the simulated gateway: every check passes on a healthy robot
(the F/T zeroed through its service, the relay's token present), and each fault fails its own
item by name: a silenced stream, the External Control program off, a base of another type.
Nothing is ever put on a command key."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from typing import Any

import pytest

from sim.gateway import GatewayConfig, SimGateway
from sim.scenario import load_scenario
from sim.service_target import DEFAULT_SCENARIO
from transport.ros_gateway.preflight import failures, format_table, run_preflight
from transport.wire import keys
from transport.wire import msgtypes as t
from transport.wire.robot_profile import load_profile
from transport.wire.session import free_tcp_endpoint, open_session

ROBOT = "preflight"
SETTLED = 1000  # gateway periods (2 s)


class _Robot:
    """The simulated gateway as the bridge's router, a relay's token, and a watcher of every
    command key."""

    def __init__(self, config: GatewayConfig | None = None) -> None:
        self.endpoint = free_tcp_endpoint()
        self.gw_session = open_session(listen=[self.endpoint], mode="router", timestamping=True)
        self.gateway = SimGateway(load_scenario(DEFAULT_SCENARIO), self.gw_session, config)
        self.gateway.start()
        self.relay = open_session(connect=[self.endpoint], mode="client")
        self.token = self.relay.liveliness().declare_token(keys.relay_alive(ROBOT))
        self.session = open_session(connect=[self.endpoint], mode="client")
        profile = load_profile()
        self.commands: list[str] = []
        self._lock = threading.Lock()
        self._subs = [
            self.gw_session.declare_subscriber(key, self._on_command)
            for key in (
                profile.key(profile.arm.command_topic),
                profile.key(profile.base.command_topic),
                keys.relay_arm(ROBOT),
                keys.relay_base(ROBOT),
            )
        ]

    def _on_command(self, sample: Any) -> None:
        with self._lock:
            self.commands.append(str(sample.key_expr))

    def preflight(self) -> list[Any]:
        # At rest, as before a real preflight: the simulated arm settles in its first second.
        deadline = time.monotonic() + 30.0
        while self.gateway.periods < SETTLED and time.monotonic() < deadline:
            time.sleep(0.01)
        assert self.gateway.periods >= SETTLED, "the gateway does not step"
        checks = run_preflight(self.session, load_profile(), ROBOT, listen=1.0, zero_ft=True)
        print(format_table(checks))
        return checks

    def close(self) -> None:
        self.token.undeclare()
        for s in self._subs:
            s.undeclare()
        self.session.close()
        self.relay.close()
        self.gateway.stop()
        self.gw_session.close()


@pytest.fixture
def robots() -> Iterator[list[_Robot]]:
    made: list[_Robot] = []
    try:
        yield made
    finally:
        for r in made:
            r.close()


def _failed(checks: list[Any]) -> list[str]:
    return [c.item for c in failures(checks)]


def test_preflight_passes_on_a_healthy_robot_and_commands_nothing(robots: list[_Robot]) -> None:
    robots.append(robot := _Robot())
    checks = robot.preflight()
    assert _failed(checks) == []
    items = {c.item: c for c in checks}
    assert items["program"].ok and items["relay"].ok and items["F/T at rest"].ok
    assert items["F/T zeroed"].ok
    assert robot.commands == []


def test_a_silenced_stream_fails_its_item(robots: list[_Robot]) -> None:
    robots.append(robot := _Robot())
    robot.gateway.silenced.add("wrench")
    failed = _failed(robot.preflight())
    profile = load_profile()
    assert f"stream {profile.arm.wrench_topic}" in failed
    assert f"stream {profile.arm.joint_states_topic}" not in failed


def test_the_program_off_fails_the_program_item(robots: list[_Robot]) -> None:
    robots.append(robot := _Robot())
    robot.gateway.set_program_running(False)
    checks = robot.preflight()
    assert "program" in _failed(checks)
    assert (
        "External Control program is not running" in {c.item: c for c in checks}["program"].detail
    )


def test_a_base_of_another_type_fails_its_type_item(robots: list[_Robot]) -> None:
    robots.append(robot := _Robot(GatewayConfig(base_type=t.TWIST_STAMPED)))
    checks = robot.preflight()
    profile = load_profile()
    item = f"type {profile.base.command_topic}"
    assert _failed(checks) == [item]
    detail = {c.item: c for c in checks}[item].detail
    assert "the robot has geometry_msgs/msg/TwistStamped" in detail
    assert "the profile says geometry_msgs/msg/Twist" in detail
    assert robot.commands == []


def test_no_relay_fails_the_relay_item(robots: list[_Robot]) -> None:
    robots.append(robot := _Robot())
    robot.token.undeclare()
    robot.token = robot.relay.liveliness().declare_token("omnisurf/elsewhere/relay/alive")
    assert "relay" in _failed(robot.preflight())


def test_the_command_exits_1_naming_the_failure(robots: list[_Robot]) -> None:
    import subprocess
    import sys

    robots.append(robot := _Robot())
    robot.gateway.set_program_running(False)
    done = subprocess.run(
        [sys.executable, "-m", "omnisurf_cli.main", "preflight", "--connect", robot.endpoint,
         "--robot", ROBOT, "--zero-ft", "--listen-s", "1"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert done.returncode == 1, done.stdout + done.stderr
    assert "program" in done.stdout and "FAIL" in done.stdout
    assert "check(s) failed: program" in done.stderr
