"""The simulated gateway against ``RosRobot``, each on its own Zenoh session over loopback in
this process: the route tokens and the type check (a base of another type than the profile's:
refused, not one byte on a command key), the latched status read whichever side starts first,
the External Control program, the safety relay, and how a base command of the wrong type is
read by the simulated robot (as a DDS subscriber of its own type would)."""

from __future__ import annotations

import struct
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pytest
import zenoh

from controller.robot_io import Command
from sim.gateway import GatewayConfig, SimGateway
from sim.scenario import load_scenario
from sim.service_target import DEFAULT_SCENARIO
from tests.waits import holds_within
from transport.ros_gateway.robot import RosRobot, RosRobotConfig
from transport.wire import codec, keys, ros_messages
from transport.wire import msgtypes as t
from transport.wire.bridge_routes import discover_routes
from transport.wire.geometry import planar_twist
from transport.wire.robot_profile import load_profile
from transport.wire.session import free_tcp_endpoint, open_session

# This process runs the 500 Hz world and the robot's reads on a loaded 2-core machine: a
# tolerant staleness rule, so only what a test changes trips (test_ros_gateway.py says why).
TOLERANT = {"stale_after": 0.25, "stale_ticks": 100, "odom_stale_after": 1.0}
ROBOT = "gwsim"


@dataclass
class _Bytes:
    """Every sample put on some keys, counted with its size, whatever it holds."""

    counts: dict[str, int] = field(default_factory=dict)
    lock: threading.Lock = field(default_factory=threading.Lock)

    def watch(self, session: zenoh.Session, key: str) -> Any:
        def on(sample: Any) -> None:
            with self.lock:
                self.counts[key] = self.counts.get(key, 0) + len(sample.payload.to_bytes())

        return session.declare_subscriber(key, on)

    def total(self) -> int:
        with self.lock:
            return sum(self.counts.values())


@dataclass
class _Rig:
    """Peers without a router: each session meets the gateway's, not the others, so whatever
    watches the controller's puts or stands in for the relay uses the gateway's session."""

    endpoint: str
    sessions: list[zenoh.Session] = field(default_factory=list)
    gateways: list[SimGateway] = field(default_factory=list)
    robots: list[RosRobot] = field(default_factory=list)

    def gateway(self, config: GatewayConfig | None = None) -> SimGateway:
        session = open_session(listen=[self.endpoint], timestamping=True)
        self.sessions.append(session)
        gw = SimGateway(load_scenario(DEFAULT_SCENARIO), session, config)
        self.gateways.append(gw)
        gw.start()
        return gw

    def session(self) -> zenoh.Session:
        session = open_session(connect=[self.endpoint])
        self.sessions.append(session)
        return session

    def robot(self, config: RosRobotConfig | None = None) -> RosRobot:
        cfg = config or RosRobotConfig.from_profile(load_profile(), **TOLERANT)
        robot = RosRobot(self.session(), cfg)
        self.robots.append(robot)
        return robot


@pytest.fixture
def rig() -> Iterator[_Rig]:
    r = _Rig(free_tcp_endpoint())
    try:
        yield r
    finally:
        for robot in r.robots:
            robot.close()
        for gw in r.gateways:
            gw.stop()
        for s in reversed(r.sessions):
            s.close()


def _put_once(session: zenoh.Session, key: str, payload: bytes) -> None:
    pub = session.declare_publisher(key)
    assert holds_within(lambda: pub.matching_status.matching, 5.0), key
    pub.put(payload)


def _drive(robot: RosRobot, until: Callable[[], bool], timeout: float, qd: float = 0.0) -> bool:
    """The loop's side: read and write every 2 ms until ``until`` (or ``timeout`` [s])."""
    command = Command(qd_arm=np.full(6, qd), base_velocity=np.array([0.0, qd, 0.0]))
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        robot.read()
        robot.write(command)
        if until():
            return True
        time.sleep(0.002)
    return until()


def test_the_gateway_declares_every_route_with_its_type(rig: _Rig) -> None:
    gw = rig.gateway()
    profile = load_profile()
    session = rig.session()
    zid = str(rig.sessions[0].info.zid())
    assert holds_within(lambda: len(discover_routes(session, timeout=1.0)) >= 10, 10.0)
    routes = {(r.kind, r.key): r.ros_type for r in discover_routes(session, timeout=1.0)}
    for topic, typ in profile.published_types().items():
        assert routes[("MP", profile.key(topic))] == typ, topic
    for topic, typ in profile.commanded_types().items():
        assert routes[("MS", profile.key(topic))] == typ, topic
    assert routes[("SS", gw.keys["zero_ftsensor"])] == "std_srvs/srv/Trigger"
    assert all(r.zenoh_id == zid for r in discover_routes(session, timeout=1.0))
    assert gw.keys["base_command"] == "robot/robotnik_base_control/cmd_vel_unstamped"


@pytest.mark.parametrize(
    ("gateway_type", "profile_stamped"),
    [(t.TWIST_STAMPED, False), (t.TWIST, True)],
    ids=["robot-stamped-profile-twist", "robot-twist-profile-stamped"],
)
def test_a_base_of_another_type_is_refused_and_not_one_byte_is_sent(
    rig: _Rig, gateway_type: str, profile_stamped: bool
) -> None:
    gw = rig.gateway(GatewayConfig(base_type=gateway_type))
    watcher = _Bytes()
    session = rig.sessions[0]  # the robot's side: what the controller puts reaches it
    profile = load_profile()
    command_keys = [gw.keys["arm_command"], gw.keys["base_command"]]
    command_keys += [keys.relay_arm(ROBOT), keys.relay_base(ROBOT)]
    subs = [watcher.watch(session, k) for k in command_keys]
    cfg = RosRobotConfig.from_profile(profile, base_stamped=profile_stamped, **TOLERANT)
    robot = rig.robot(cfg)
    assert not robot.wait_ready(5.0)
    assert _drive(robot, lambda: False, 1.0, qd=0.2) is False  # the loop keeps commanding
    fault = robot.fault
    assert fault is not None and fault.kind == "bridge_route", fault
    want = t.TWIST_STAMPED if profile_stamped else t.TWIST
    assert fault.reason == (
        f"refusing to command: {gw.keys['base_command']}: the robot has {gateway_type}, the "
        f"profile says {want}"
    )
    assert not robot.ready and robot.report.fault == fault
    robot.close()
    time.sleep(0.2)  # samples in flight, if any had been put, arrive within this
    assert watcher.total() == 0, watcher.counts
    assert gw.received == {}
    del subs


def test_latched_status_is_read_when_the_controller_joins_after_the_gateway(rig: _Rig) -> None:
    gw = rig.gateway()
    gw.set_safety_mode(1)  # unchanged: nothing put
    # The modes were put half a second ago or more.
    assert holds_within(lambda: gw.periods > 250, 10.0)
    robot = rig.robot()
    assert robot.wait_ready(10.0), robot.waiting_for
    assert (robot.robot_mode, robot.safety_mode) == ((7, "RUNNING"), (1, "NORMAL"))
    assert robot.program_running is True
    assert robot.health().robot_mode == "RUNNING"


def test_latched_status_is_read_when_the_gateway_starts_after_the_controller(rig: _Rig) -> None:
    robot = rig.robot()
    assert not robot.wait_ready(0.5)
    assert robot.waiting_for.startswith("bridge_route: no route: "), robot.waiting_for
    assert robot.fault is None  # routes missing: a wait, not a refusal
    rig.gateway()
    assert robot.wait_ready(15.0), robot.waiting_for
    assert (robot.robot_mode, robot.safety_mode, robot.program_running) == (
        (7, "RUNNING"),
        (1, "NORMAL"),
        True,
    )


def test_program_not_running_is_not_ready_then_a_fault(rig: _Rig) -> None:
    gw = rig.gateway()
    gw.set_program_running(False)
    robot = rig.robot()
    assert not robot.wait_ready(3.0)
    assert robot.program_running is False and robot.fault is None
    assert robot.waiting_for == (
        "robot_program: the External Control program is not running "
        "(io_and_status_controller/robot_program_running false): start it on the pendant"
    )
    gw.set_program_running(True)
    assert robot.wait_ready(5.0), robot.waiting_for
    gw.set_program_running(False)
    assert _drive(robot, lambda: robot.fault is not None, 5.0)
    assert robot.fault is not None and robot.fault.kind == "robot_program"
    assert "External Control program is not running" in robot.fault.reason
    assert gw.arm_command.tolist() == [0.0] * 6  # the UR executes nothing without it


def test_the_relay_is_required_and_takes_every_command(rig: _Rig) -> None:
    gw = rig.gateway()
    session = rig.sessions[0]  # the robot's side, where the relay runs
    watcher = _Bytes()
    subs = [watcher.watch(session, k) for k in (gw.keys["arm_command"], gw.keys["base_command"])]
    relay_arm: list[np.ndarray] = []

    def on_relay_arm(sample: Any) -> None:
        msg, _ = codec.decode_sample(sample, t.FLOAT64_MULTI_ARRAY)
        if msg is not None:
            relay_arm.append(ros_messages.read_float64_multi_array(msg))

    subs.append(session.declare_subscriber(keys.relay_arm(ROBOT), on_relay_arm))
    cfg = RosRobotConfig.from_profile(load_profile(), relay_robot=ROBOT, **TOLERANT)
    robot = rig.robot(cfg)
    assert robot.command_keys == (keys.relay_arm(ROBOT), keys.relay_base(ROBOT))
    assert not robot.wait_ready(2.0)
    assert robot.waiting_for.startswith(
        f"relay: no safety relay: no liveliness token on {keys.relay_alive(ROBOT)}"
    ), robot.waiting_for
    token = session.liveliness().declare_token(keys.relay_alive(ROBOT))
    assert robot.wait_ready(5.0), robot.waiting_for
    assert _drive(robot, lambda: bool(relay_arm) and relay_arm[-1][0] == 0.1, 3.0, qd=0.1)
    token.undeclare()
    assert _drive(robot, lambda: robot.fault is not None, 5.0, qd=0.1)
    assert robot.fault is not None and robot.fault.kind == "relay"
    assert _drive(robot, lambda: relay_arm[-1].tolist() == [0.0] * 6, 2.0, qd=0.1)
    assert watcher.total() == 0, watcher.counts  # the bridge's keys: the relay's alone
    del subs


def test_a_twist_stamped_sent_to_a_twist_base_is_read_as_wrong_numbers(rig: _Rig) -> None:
    gw = rig.gateway()  # the shipped profile: the base takes a Twist
    session = rig.session()
    pub = session.declare_publisher(gw.keys["base_command"])
    assert holds_within(lambda: pub.matching_status.matching, 5.0)
    data = codec.encode(
        ros_messages.twist_stamped_msg(np.array([0.3, 0.2, 0.5]), stamp=time.time())
    )
    pub.put(data)  # meant as (0.3, 0.2, 0.5)
    # A DDS Twist reader takes the first six doubles: the stamp, then the frame_id's length
    # and first letters as v_y (5e180: the base controller's 1 m/s limit, sideways), then the
    # stamped twist's linear part (ω = its linear.z = 0).
    linear_x, linear_y = struct.unpack_from("<2d", data, 4)
    (angular_z,) = struct.unpack_from("<d", data, 4 + 40)
    assert linear_y > 1e100 and angular_z == 0.0
    limit = load_profile().base.linear_limit
    applied = [linear_x, limit, angular_z]
    assert holds_within(lambda: gw.received.get(gw.keys["base_command"], 0) == 1, 5.0)
    assert holds_within(lambda: gw.base_command.tolist() == applied, 1.5), (
        gw.base_command,
        applied,
    )
    assert gw.refused == 0
    # The reverse: a Twist to a TwistStamped base does not decode and is dropped.
    gw2_rig = _Rig(free_tcp_endpoint())
    try:
        gw2 = gw2_rig.gateway(GatewayConfig(base_type=t.TWIST_STAMPED))
        pub2 = gw2_rig.session().declare_publisher(gw2.keys["base_command"])
        assert holds_within(lambda: pub2.matching_status.matching, 5.0)
        pub2.put(codec.encode(planar_twist([0.1, 0.0, 0.0])))
        assert holds_within(lambda: gw2.refused == 1, 5.0)
        assert gw2.base_command.tolist() == [0.0, 0.0, 0.0]
    finally:
        for g in gw2_rig.gateways:
            g.stop()
        for s in reversed(gw2_rig.sessions):
            s.close()


def test_the_arm_holds_its_last_command_unless_a_bench_watchdog_is_asked_for(rig: _Rig) -> None:
    held = rig.gateway()  # as the real robot: no arm watchdog
    bench_rig = _Rig(free_tcp_endpoint())
    try:
        bench = bench_rig.gateway(GatewayConfig(arm_watchdog=0.1))
        command = codec.encode(ros_messages.float64_multi_array_msg(np.full(6, 0.05)))
        # One command each, then silence (a controller that died).
        _put_once(rig.session(), held.keys["arm_command"], command)
        _put_once(bench_rig.session(), bench.keys["arm_command"], command)
        assert holds_within(lambda: bool(held.arm_command.any() and bench.arm_command.any()), 5.0)
        assert holds_within(lambda: not bench.arm_command.any(), 2.0)  # the bench's watchdog
        assert not holds_within(lambda: not held.arm_command.any(), 1.5)  # held, on and on
        assert held.arm_command.tolist() == [0.05] * 6
    finally:
        for g in bench_rig.gateways:
            g.stop()
        for s in reversed(bench_rig.sessions):
            s.close()
