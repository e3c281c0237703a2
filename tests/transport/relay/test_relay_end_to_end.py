"""The whole stack over real Zenoh on loopback: ``omnisurf sim-gateway`` (no arm watchdog, as
the real stack), ``omnisurf relay`` beside it, and ``omnisurf controller --target ros`` brushing in
contact while a console slides the tool and drives the base. SIGKILL of the controller, a
SIGSTOP of it, and a cut of its link to the robot's computer each put zeros on the arm's and the
base's command topics within 60 ms, seen by a subscriber on those topics (the bridge's keys).
Without the relay the same SIGKILL leaves the arm moving: tests/transport/ros_gateway."""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import threading
import time
from typing import Any

import numpy as np
import pytest
import zenoh

from tests.transport.ros_gateway.test_ros_gateway import (
    ROBOT,
    STALE,
    _Console,
    _end,
    _omnisurf,
    _wait,
)
from transport.wire import codec, ros_messages
from transport.wire import msgtypes as t
from transport.wire.geometry import planar_of_twist
from transport.wire.robot_profile import load_profile
from transport.wire.session import free_tcp_endpoint, open_session

STOP_WITHIN = 0.060  # [s]: zeros on both command topics after the controller fails


class _CommandTopics:
    """What reaches the bridge's arm and base command keys: (arrival, |command| max)."""

    def __init__(self, session: zenoh.Session) -> None:
        profile = load_profile()
        self.arm: list[tuple[float, float]] = []
        self.base: list[tuple[float, float]] = []
        self._base_type = profile.base.command_type
        self._subs = [
            session.declare_subscriber(profile.key(profile.arm.command_topic), self._on_arm),
            session.declare_subscriber(profile.key(profile.base.command_topic), self._on_base),
        ]

    def _on_arm(self, sample: Any) -> None:
        msg, reason = codec.decode_safe(sample.payload, t.FLOAT64_MULTI_ARRAY)
        assert msg is not None, reason
        qd = ros_messages.read_float64_multi_array(msg)
        self.arm.append((time.monotonic(), float(np.abs(qd).max())))

    def _on_base(self, sample: Any) -> None:
        msg, reason = codec.decode_safe(sample.payload, self._base_type)
        assert msg is not None, reason
        twist = msg if self._base_type == t.TWIST else msg.twist
        self.base.append((time.monotonic(), float(np.abs(planar_of_twist(twist)).max())))

    @staticmethod
    def first_zero_after(series: list[tuple[float, float]], start: float) -> float:
        """Seconds from ``start`` to the first zero command after it (inf: none)."""
        for when, v in list(series):
            if when >= start and v == 0.0:
                return when - start
        return float("inf")

    @staticmethod
    def moving(series: list[tuple[float, float]], since: float) -> bool:
        recent = [v for when, v in list(series) if when >= since]
        return bool(recent) and min(recent) > 0.0


class _Link:
    """A TCP forwarder standing for the network between the controller's host and the robot's
    computer; ``cut`` drops every connection at once and accepts no new one."""

    def __init__(self, target: str) -> None:
        host, port = target.removeprefix("tcp/").rsplit(":", 1)
        self.target = (host, int(port))
        self.server = socket.create_server(("127.0.0.1", 0))
        self.endpoint = f"tcp/127.0.0.1:{self.server.getsockname()[1]}"
        self.sockets: list[socket.socket] = []
        self.cut_done = threading.Event()
        threading.Thread(target=self._accept, daemon=True).start()

    def _accept(self) -> None:
        while not self.cut_done.is_set():
            try:
                client, _ = self.server.accept()
            except OSError:
                return
            try:
                upstream = socket.create_connection(self.target)
            except OSError:  # the gateway is not listening yet: the controller retries
                client.close()
                continue
            self.sockets += [client, upstream]
            for a, b in ((client, upstream), (upstream, client)):
                threading.Thread(target=self._pipe, args=(a, b), daemon=True).start()

    def _pipe(self, a: socket.socket, b: socket.socket) -> None:
        try:
            while data := a.recv(65536):
                b.sendall(data)
        except OSError:
            pass

    def cut(self) -> None:
        self.cut_done.set()
        self.server.close()
        for s in self.sockets:
            with contextlib.suppress(OSError):
                s.shutdown(socket.SHUT_RDWR)
            s.close()


def _brushing_stack(gw_ep: str, ctl_robot_ep: str) -> tuple[list[Any], str]:
    """The gateway, the relay beside it, and the controller reaching the robot's computer on
    ``ctl_robot_ep``; returns them and the controller's own endpoint (for the console)."""
    gateway = _omnisurf("sim-gateway", "--listen", gw_ep)
    relay = _omnisurf("relay", "--connect", gw_ep, "--robot", ROBOT)
    ctl_ep = free_tcp_endpoint()
    controller = _omnisurf(
        "controller",
        "--target",
        "ros",
        "--robot",
        ROBOT,
        "--connect",
        ctl_robot_ep,
        "--listen",
        ctl_ep,
        *STALE,
        "--no-record",
    )
    return [gateway, relay, controller], ctl_ep


@pytest.mark.parametrize("failure", ["sigkill", "sigstop", "link-cut"])
def test_a_failed_controller_is_stopped_by_the_relay_within_60_ms(failure: str) -> None:
    gw_ep = free_tcp_endpoint()
    link = _Link(gw_ep) if failure == "link-cut" else None
    procs, ctl_ep = _brushing_stack(gw_ep, link.endpoint if link else gw_ep)
    gateway, relay, controller = procs
    sessions: list[zenoh.Session] = []
    console: _Console | None = None
    try:
        sessions.append(open_session(connect=[ctl_ep]))
        sessions.append(open_session(connect=[gw_ep]))
        console = _Console(sessions[0])
        commands = _CommandTopics(sessions[1])
        assert _wait(lambda: console.state() is not None, 90.0), "no controller state"
        assert console.lease().accepted
        console.stream()
        assert console.mode("tare").accepted
        assert _wait(lambda: any("tare: sensor bias" in e for e in console.events), 60.0)
        assert console.mode("approach").accepted
        # in contact, or stopped by a fault (no sooner than the fault); generous for a busy machine
        _wait(lambda: console.state().mode in ("teleop", "stopped"), 120.0)
        assert console.state().mode == "teleop", console.events
        # Brushing: the tool slides and the base drives; the relay forwards non-zero commands.
        console.tool, console.base = (0.02, 0.0), (0.0, 0.06, 0.0)
        assert _wait(lambda: commands.moving(commands.arm, time.monotonic() - 0.1), 60.0)
        assert _wait(lambda: commands.moving(commands.base, time.monotonic() - 0.1), 60.0)
        failed_at = time.monotonic()
        if failure == "sigkill":
            os.killpg(controller.pid, signal.SIGKILL)
        elif failure == "sigstop":
            os.killpg(controller.pid, signal.SIGSTOP)
        else:
            assert link is not None
            link.cut()
        assert _wait(lambda: time.monotonic() - failed_at > 1.5, 3.0)
        arm = commands.first_zero_after(commands.arm, failed_at)
        base = commands.first_zero_after(commands.base, failed_at)
        print(f"{failure}: zeros on the arm after {arm * 1e3:.1f} ms, the base {base * 1e3:.1f} ms")
        assert arm <= STOP_WITHIN, f"arm: {arm * 1e3:.1f} ms"
        assert base <= STOP_WITHIN, f"base: {base * 1e3:.1f} ms"
        # Nothing non-zero after the zeros began.
        late = [v for when, v in commands.arm + commands.base if when > failed_at + STOP_WITHIN]
        assert late and max(late) == 0.0
    finally:
        if console is not None:
            console.stop()
        for s in sessions:
            s.close()
        if failure == "sigstop":
            with contextlib.suppress(ProcessLookupError):
                os.killpg(controller.pid, signal.SIGCONT)
        if link is not None:
            link.cut()
        for proc in (controller, relay, gateway):
            err = _end(proc)
            if err:
                print(err)
