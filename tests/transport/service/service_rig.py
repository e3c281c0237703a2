"""A controller service in this process (real MuJoCo world in wall-clock time, real Zenoh on
loopback) and a console client that talks to it: shared by the service tests."""

from __future__ import annotations

import os
import secrets
import shutil
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import zenoh

from controller.raster import RasterParams
from sim.service_target import DEFAULT_SCENARIO, SimTarget, build_sim_target
from tests.waits import holds_within
from transport.service import operator_requests
from transport.service.controller_service import ControllerService
from transport.wire import codec, keys, operator_messages, qos
from transport.wire import msgtypes as t
from transport.wire.session import free_tcp_endpoint, open_session

ROBOT = "svc"
REPO = Path(__file__).resolve().parents[3]


def wait_for(predicate: Callable[[], bool], timeout: float) -> bool:
    """Whether ``predicate`` holds within ``timeout`` [s] (polled every 5 ms)."""
    return holds_within(predicate, timeout, 0.005)


class Console:
    """A test console: queries, a 50 Hz operator stream and subscriptions to what comes back.

    It keeps the lease token its acquire got (``token``) and puts it on every command, and has
    its own console secret (``secret``) for its E-stops, resets and acquires, as
    ``console.link.ControllerLink`` does."""

    def __init__(self, session: zenoh.Session, console_id: str) -> None:
        self.session, self.id = session, console_id
        self.token = ""
        self.secret = secrets.token_hex(16)
        self.states: list[tuple[float, Any]] = []
        self.status: list[Any] = []
        self.events: list[str] = []
        self.seq = 0
        self.base = (0.0, 0.0, 0.0)
        self.last_put = 0.0
        self._stream: threading.Thread | None = None
        self._halt = threading.Event()
        s = session
        s.declare_subscriber(keys.state(ROBOT), lambda x: self._got(x, t.CONTROLLER_STATE))
        s.declare_subscriber(keys.status(ROBOT), lambda x: self._got(x, t.CONTROLLER_STATUS))
        s.declare_subscriber(keys.events(ROBOT), lambda x: self._got(x, t.CONTROLLER_EVENT))
        self.pub = s.declare_publisher(
            keys.operator(ROBOT),
            encoding=codec.encoding_of(t.OPERATOR_COMMAND),
            **qos.OPERATOR.publisher_options(),
        )

    def _got(self, sample: Any, type_name: str) -> None:
        msg, reason = codec.decode_sample(sample, type_name)
        assert msg is not None, reason
        if type_name == t.CONTROLLER_STATE:
            self.states.append((time.monotonic(), msg))
        elif type_name == t.CONTROLLER_STATUS:
            self.status.append(msg)
        else:
            self.events.append(msg.text)

    def ready(self) -> bool:
        """Waits until state and status arrive and the controller hears the operator key."""
        return wait_for(
            lambda: bool(self.states and self.status and self.pub.matching_status.matching), 5.0
        )

    def state(self) -> Any:
        return self.states[-1][1] if self.states else None

    def query(self, key: str, msg: Any, reply_type: str) -> Any:
        for _ in range(100):  # a queryable's declaration may still be on its way
            replies = list(
                self.session.get(
                    key,
                    payload=codec.encode(msg),
                    encoding=codec.encoding_of(msg.__msgtype__),
                    timeout=2.0,
                )
            )
            if replies:
                reply, reason = codec.decode_sample(replies[0].ok, reply_type)
                assert reply is not None, reason
                return reply
            time.sleep(0.02)
        raise AssertionError(f"no reply on {key}")

    def lease(self, action: str) -> Any:
        msg = operator_messages.lease_request_to_msg(
            action,
            stamp=time.monotonic(),
            seq=0,
            console_id=self.id,
            lease_token=self.token,
            console_secret=self.secret if action == "acquire" else "",
        )
        reply = self.query(keys.lease(ROBOT), msg, t.LEASE_REPLY)
        if reply.accepted and action == "acquire":
            self.token = reply.lease_token
        elif action == "release" or not reply.accepted:
            self.token = ""
        return reply

    def mode(self, request: str) -> Any:
        self.seq += 1
        msg = operator_messages.mode_request_to_msg(
            request,
            stamp=time.monotonic(),
            seq=self.seq,
            console_id=self.id,
            lease_token=self.token,
            console_secret=self.secret if request in ("estop", "reset") else "",
        )
        return self.query(keys.mode(ROBOT), msg, t.MODE_REPLY)

    def params(self, overrides: dict[str, Any]) -> Any:
        msg = operator_messages.parameter_change_to_msg(
            overrides, stamp=time.monotonic(), seq=0, console_id=self.id, lease_token=self.token
        )
        return self.query(keys.params(ROBOT), msg, t.PARAMETER_REPLY)

    def description(self) -> Any:
        for _ in range(100):
            replies = list(self.session.get(keys.description(ROBOT), timeout=2.0))
            if replies:
                return codec.decode_sample(replies[0].ok, t.ROBOT_DESCRIPTION)[0]
            time.sleep(0.02)
        raise AssertionError("no description reply")

    def trajectory(self) -> None:
        params = RasterParams(width=0.2, step_over=0.03, passes=4, speed=0.05)
        msg = operator_requests.trajectory_request_to_msg(
            params, stamp=time.monotonic(), seq=0, console_id=self.id
        )
        msg.lease_token = self.token
        self.session.put(
            keys.trajectory(ROBOT),
            codec.encode(msg),
            encoding=codec.encoding_of(t.TRAJECTORY_REQUEST),
            **qos.TRAJECTORY.put_options(),
        )

    def send(self, base: tuple[float, float, float]) -> None:
        self.seq += 1
        self.last_put = time.monotonic()
        msg = operator_messages.operator_command_to_msg(
            (0.0, 0.0),
            base,
            stamp=self.last_put,
            seq=self.seq,
            console_id=self.id,
            lease_token=self.token,
        )
        self.pub.put(codec.encode(msg))

    def stream(self, base: tuple[float, float, float]) -> None:
        """Sends ``base`` at 50 Hz from now on (until ``stop_stream``)."""
        self.base = base
        if self._stream is None:
            self._halt.clear()
            self._stream = threading.Thread(target=self._run, daemon=True)
            self._stream.start()

    def _run(self) -> None:
        while not self._halt.wait(0.02):
            self.send(self.base)

    def stop_stream(self) -> float:
        """Stops the stream; returns when its last command was put."""
        self._halt.set()
        if self._stream is not None:
            self._stream.join()
            self._stream = None
        return self.last_put


@dataclass
class Rig:
    target: SimTarget
    service: ControllerService
    console: Console
    endpoint: str
    sessions: list[zenoh.Session] = field(default_factory=list)
    consoles: list[Console] = field(default_factory=list)
    runtime_dir: Path = field(default_factory=Path)  # of the local control socket

    def open_console(self, console_id: str) -> Console:
        session = open_session(connect=[self.endpoint])
        self.sessions.append(session)
        console = Console(session, console_id)
        self.consoles.append(console)
        assert console.ready()
        return console


def running_rig() -> Iterator[Rig]:
    """The service and a first console "c1"; stops and closes everything afterwards. The
    service's local control socket is in a directory of its own (``Rig.runtime_dir``), so test
    runs side by side never share one."""
    endpoint = free_tcp_endpoint()
    target = build_sim_target(DEFAULT_SCENARIO)
    sessions = [open_session(listen=[endpoint])]
    service = None
    consoles: list[Console] = []
    runtime_dir = Path(tempfile.mkdtemp(prefix="omnisurf-rig-"))
    try:
        sessions.append(open_session(connect=[endpoint]))
        service = ControllerService(
            target.loop,
            sessions[0],
            ROBOT,
            mjcf=target.mjcf,
            scenario_toml=target.scenario_toml,
            runtime_dir=runtime_dir,
        )
        service.start()
        console = Console(sessions[1], "c1")
        consoles.append(console)
        rig = Rig(target, service, console, endpoint, sessions, consoles, runtime_dir)
        assert console.ready()
        yield rig
    finally:
        for c in consoles:
            c.stop_stream()
        if service is not None:
            service.stop(retract_timeout=0.0)
        for s in reversed(sessions):
            s.close()
        target.close()
        shutil.rmtree(runtime_dir, ignore_errors=True)


def into_contact(c: Console) -> int:
    """Lease, tare, approach; returns the approach's length in loop ticks, from the first state in
    approach to the first in teleop: the controller's own time, which a busy machine stretches
    in wall-clock seconds but not in ticks (the world steps one period per tick)."""
    assert c.lease("acquire").accepted
    assert c.mode("tare").accepted
    c.stream((0.0, 0.0, 0.0))  # keeps the lease while the tare averages (2 s)
    assert wait_for(lambda: any("tare: sensor bias" in e for e in c.events), 60.0), c.events
    reply = c.mode("approach")
    assert reply.accepted and reply.reason == "" and reply.mode == "idle"
    # In contact, or stopped by a fault: no longer to wait then.
    wait_for(lambda: c.state().mode in ("teleop", "stopped"), 120.0)
    assert c.state().mode == "teleop", c.events
    states = [m for _, m in list(c.states)]
    start = next(m.tick for m in states if m.mode == "approach")
    return int(next(m.tick for m in states if m.mode == "teleop") - start)


def base_command_of(s: Any) -> np.ndarray:
    """The base command sent, (v_x, v_y, ω), of a ControllerState."""
    b = s.base_command
    return np.array((b.linear.x, b.linear.y, b.angular.z))


def states_since(c: Console, since: float) -> list[Any]:
    """The states that arrived at or after ``since`` (monotonic clock)."""
    return [m for arrival, m in list(c.states) if arrival >= since]


def assert_alive(rig: Rig, c: Console) -> float:
    """The service still runs: state at >= 40 Hz over 1.5 s, the loop ticking, nothing failed.

    On an overloaded machine the 500 Hz loop itself may fall behind (its rate is in the status);
    then the state must still keep up with every 10th tick (>= 90 % of loop rate / 10)."""
    n_states, ticks = len(c.states), c.status[-1].ticks
    time.sleep(1.5)
    hz = (len(c.states) - n_states) / 1.5
    loop_hz = (c.status[-1].ticks - ticks) / 1.5
    if os.environ.get("ROBUST_DEBUG"):
        print(f"DEBUG state {hz:.1f} Hz, loop {loop_hz:.0f} Hz, overruns {c.status[-1].overruns}")
    assert loop_hz > 200.0, f"the loop ticks at {loop_hz:.0f} Hz"
    assert hz >= min(40.0, 0.9 * loop_hz / rig.service.state_decimation), (
        f"state at {hz:.1f} Hz after the abuse (loop {loop_hz:.0f} Hz)"
    )
    assert not rig.service.failed.is_set() and rig.service.loop_error is None
    return hz
