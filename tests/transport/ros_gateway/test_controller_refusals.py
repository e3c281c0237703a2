"""``omnisurf controller --target ros`` as a process against the simulated gateway in this
process (its session is the robot's side, so every byte the controller puts on a robot key
arrives here): a profile whose base type differs from the robot's makes it refuse with the
route, both types and exit 2, not one byte on a command key; without ``--no-relay`` it waits for
the safety relay's token and then commands the relay's keys only."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
import zenoh

from sim.gateway import GatewayConfig, SimGateway
from sim.scenario import load_scenario
from sim.service_target import DEFAULT_SCENARIO
from tests.waits import holds_within
from transport.wire import keys
from transport.wire.robot_profile import DEFAULT_PROFILE, load_profile
from transport.wire.session import free_tcp_endpoint, open_session

REPO = Path(__file__).resolve().parents[3]
DEADLINE_S = 120.0  # start-up on a loaded machine: imports (pinocchio, Zenoh) and the session


def _wait(predicate: Callable[[], bool], timeout: float) -> bool:
    return holds_within(predicate, timeout, 0.01)


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


class _Controller:
    """The controller process in its own process group, its stderr read line by line."""

    def __init__(self, cwd: Path, *args: str) -> None:
        self.lines: list[str] = []
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "omnisurf_cli.main", "controller", "--target", "ros", *args],
            cwd=cwd,
            env={**os.environ, "PYTHONUNBUFFERED": "1", "PYTHONPATH": str(REPO)},
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=True,
        )
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.proc.stderr is not None
        for line in self.proc.stderr:
            self.lines.append(line.rstrip("\n"))

    def said(self, text: str) -> bool:
        return any(text in line for line in self.lines)

    def tail(self) -> str:
        return "\n".join(self.lines[-40:])

    def end(self) -> None:
        """Kills what is left of its group and waits until none of it runs."""
        if _group_alive(self.proc.pid):
            os.killpg(self.proc.pid, signal.SIGKILL)
        self.proc.wait(timeout=30.0)
        self._reader.join(timeout=10.0)
        assert _wait(lambda: not _group_alive(self.proc.pid), 30.0), "its group is still running"
        assert self.proc.stderr is not None
        self.proc.stderr.close()


class _Robot:
    """The simulated gateway on a listening session, and every byte put on the robot's keys."""

    def __init__(self, base_type: str | None = None) -> None:
        self.endpoint = free_tcp_endpoint()
        self.session = open_session(listen=[self.endpoint], timestamping=True)
        self.gateway = SimGateway(
            load_scenario(DEFAULT_SCENARIO), self.session, GatewayConfig(base_type=base_type)
        )
        self.bytes: dict[str, int] = {}
        self._lock = threading.Lock()
        self._subs: list[Any] = []

    def watch(self, *watched: str) -> None:
        for key in watched:
            self._subs.append(self.session.declare_subscriber(key, self._counter(key)))

    def _counter(self, key: str) -> Callable[[Any], None]:
        def on(sample: Any) -> None:
            with self._lock:
                self.bytes[key] = self.bytes.get(key, 0) + len(sample.payload.to_bytes())

        return on

    def got(self, key: str) -> int:
        with self._lock:
            return self.bytes.get(key, 0)

    def close(self) -> None:
        self.gateway.stop()
        self.session.close()


@pytest.fixture
def sim_robot() -> Iterator[_Robot]:
    robot = _Robot()
    try:
        yield robot
    finally:
        robot.close()


def test_a_profile_whose_base_type_differs_is_refused_without_a_byte_sent(
    tmp_path: Path, sim_robot: _Robot
) -> None:
    robot = sim_robot  # its base takes a Twist, as the shipped profile says
    gw = robot.gateway
    robot.watch(gw.keys["arm_command"], gw.keys["base_command"])
    gw.start()
    profile = tmp_path / "stamped.toml"
    profile.write_text(DEFAULT_PROFILE.read_text().replace("stamped = false", "stamped = true"))
    assert load_profile(profile).base.stamped
    ctl = _Controller(
        tmp_path,
        "--robot-profile",
        str(profile),
        "--no-relay",
        "--connect",
        robot.endpoint,
        "--no-record",
    )
    try:
        assert _wait(lambda: ctl.proc.poll() is not None, DEADLINE_S), ctl.tail()
        assert ctl.proc.returncode == 2, ctl.tail()
        key = gw.keys["base_command"]
        expected = (
            f"error: bridge_route: refusing to command: {key}: the robot has "
            "geometry_msgs/msg/Twist, the profile says geometry_msgs/msg/TwistStamped; nothing "
            "was sent"
        )
        assert _wait(lambda: ctl.said(expected), 10.0), ctl.tail()
        assert ctl.said("warning: --no-relay"), ctl.tail()
    finally:
        ctl.end()
    assert robot.bytes == {} and gw.received == {}, (robot.bytes, gw.received)


def test_without_no_relay_it_waits_for_the_relay_then_commands_the_relay_only(
    tmp_path: Path, sim_robot: _Robot
) -> None:
    robot = sim_robot
    gw = robot.gateway
    name = load_profile().name  # the default robot name on --target ros, as the relay's
    robot.watch(gw.keys["arm_command"], gw.keys["base_command"], keys.relay_arm(name))
    gw.start()
    ctl = _Controller(tmp_path, "--connect", robot.endpoint, "--no-record")
    token: zenoh.LivelinessToken | None = None
    try:
        waiting = (
            f"not ready: relay: no safety relay: no liveliness token on {keys.relay_alive(name)}"
        )
        assert _wait(lambda: ctl.said(waiting), DEADLINE_S), ctl.tail()
        assert not ctl.said("--no-relay:")  # no warning: the relay is used
        token = robot.session.liveliness().declare_token(keys.relay_alive(name))
        started = f"robot {name!r}, target ros"
        assert _wait(lambda: ctl.said(started), 30.0), ctl.tail()
        assert ctl.said(f"relay {keys.relay_alive(name)}"), ctl.tail()
        assert _wait(lambda: robot.got(keys.relay_arm(name)) > 0, 10.0), ctl.tail()
        os.killpg(ctl.proc.pid, signal.SIGTERM)
        assert _wait(lambda: ctl.proc.poll() is not None, 30.0), ctl.tail()
        assert ctl.proc.returncode == 0, ctl.tail()
    finally:
        if token is not None:
            token.undeclare()
        ctl.end()
    bridge = robot.got(gw.keys["arm_command"]) + robot.got(gw.keys["base_command"])
    assert bridge == 0 and gw.received == {}, (robot.bytes, gw.received)
