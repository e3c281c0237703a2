"""The multi-host deployment of docs/deployment.md on loopback, one console: a hub router with
TLS, user/password authentication and access control, built from the ``deploy/*.json5``
templates with certificates from ``deploy/make_certs.sh`` (``deployment_rig``); real Zenoh
sessions in this process. Several consoles, each its own login, and mutual TLS:
``test_deployment_consoles``."""

from __future__ import annotations

import queue
import shutil
import statistics
import subprocess
import time
from collections.abc import Iterator

import pytest
import zenoh
import zenoh.ext as zext

from tests.transport.service.deployment_rig import (
    ARM_KEY,
    BASE_KEY,
    DEPLOY,
    OPERATOR_KEY,
    PASSWORDS,
    RELAY_ARM,
    RELAY_BASE,
    ROBOT,
    ROBOT_MODE_KEY,
    STATE_KEY,
    Hub,
    collector,
    isolated_or_refused,
    make_certs,
    nothing_arrives,
    open_connected,
    running_router,
    wait_for,
    write_users,
)
from transport.wire import bridge_routes, keys
from transport.wire import msgtypes as t

pytestmark = pytest.mark.skipif(shutil.which("openssl") is None, reason="needs openssl")


@pytest.fixture(scope="module")
def hub(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Hub]:
    certs = make_certs(tmp_path_factory.mktemp("certs"))
    assert not (certs / "ca.srl").exists()
    write_users(certs, ("controller", "console", "bridge", "relay"))
    with running_router(DEPLOY, certs) as running:
        yield running


def test_make_certs_issues_every_node(hub: Hub) -> None:
    for name in ("router", "controller", "console", "bridge", "relay"):
        out = subprocess.run(
            [
                "openssl",
                "verify",
                "-CAfile",
                str(hub.certs / "ca.pem"),
                str(hub.certs / f"{name}.pem"),
            ],
            capture_output=True,
            text=True,
            check=False,
        )
        assert out.returncode == 0, out.stdout + out.stderr
        assert (hub.certs / f"{name}.key").stat().st_mode & 0o077 == 0


def test_only_the_relay_puts_on_robot_command_keys(hub: Hub) -> None:
    sessions: list[zenoh.Session] = []
    try:
        bridge, relay, controller, console = (
            open_connected(hub.config(n)) for n in ("bridge", "relay", "controller", "console")
        )
        sessions += [bridge, relay, controller, console]
        robot_rx = collector(bridge, ARM_KEY, BASE_KEY)
        relay_rx = collector(relay, RELAY_ARM, RELAY_BASE)

        # (a) the relay's arm and base commands reach the robot side.
        arm = relay.declare_publisher(ARM_KEY)
        base = relay.declare_publisher(BASE_KEY)
        assert wait_for(lambda: arm.matching_status.matching and base.matching_status.matching)
        for i in range(3):
            arm.put(f"arm {i}")
            base.put(f"base {i}")
        got = {robot_rx.get(timeout=2.0) for _ in range(6)}
        assert got == {(ARM_KEY, f"arm {i}".encode()) for i in range(3)} | {
            (BASE_KEY, f"base {i}".encode()) for i in range(3)
        }

        # (b) the controller's and the console's puts on the same keys are dropped at the
        # router; the controller's publisher never sees the bridge's subscriber.
        ctl_arm = controller.declare_publisher(ARM_KEY)
        for _ in range(5):
            ctl_arm.put(b"controller arm")
            controller.put(BASE_KEY, b"controller base")
            console.put(ARM_KEY, b"console arm")
            console.put(BASE_KEY, b"console base")
            time.sleep(0.05)
        nothing_arrives(robot_rx)
        assert not ctl_arm.matching_status.matching

        # (c) the controller's commands reach the relay; a console's do not.
        to_relay = controller.declare_publisher(RELAY_ARM)
        assert wait_for(lambda: to_relay.matching_status.matching)
        to_relay.put(b"ctl arm")
        controller.put(RELAY_BASE, b"ctl base")
        assert {relay_rx.get(timeout=2.0) for _ in range(2)} == {
            (RELAY_ARM, b"ctl arm"),
            (RELAY_BASE, b"ctl base"),
        }
        for _ in range(5):
            console.put(RELAY_ARM, b"console arm")
            time.sleep(0.05)
        nothing_arrives(relay_rx)
        assert robot_rx.empty()
    finally:
        for s in reversed(sessions):
            s.close()


def test_console_commands_reach_the_controller(hub: Hub) -> None:
    controller = console = None
    try:
        controller = open_connected(hub.config("controller"))
        console = open_connected(hub.config("console"))
        ctl_rx = collector(controller, keys.commands(ROBOT))
        op = console.declare_publisher(OPERATOR_KEY)
        assert wait_for(lambda: op.matching_status.matching)
        for i in range(3):
            op.put(f"op {i}")
        assert [ctl_rx.get(timeout=2.0) for _ in range(3)] == [
            (OPERATOR_KEY, f"op {i}".encode()) for i in range(3)
        ]
    finally:
        for s in (console, controller):
            if s is not None:
                s.close()


def _history(session: zenoh.Session) -> list[tuple[str, bytes]]:
    """What an advanced subscriber's history query on the robot mode gets (its replies carry
    the sample's own key, outside the queried ``@adv`` space)."""
    replies = session.get(
        f"{ROBOT_MODE_KEY}/@adv/**", accept_replies=zenoh.ReplyKeyExpr.ANY, timeout=1.0
    )
    return [(str(r.ok.key_expr), r.ok.payload.to_bytes()) for r in replies if r.ok is not None]


def test_latched_history_route_tokens_and_relay_token(hub: Hub) -> None:
    sessions: list[zenoh.Session] = []
    try:
        # The bridge's side as zenoh-bridge-ros2dds >= 1.5.1 serves a latched topic: an
        # AdvancedPublisher with a cache and publisher detection (the file turns timestamping
        # on), and a route token carrying the ROS type.
        bridge = open_connected(hub.config("bridge"))
        sessions.append(bridge)
        latched = zext.declare_advanced_publisher(
            bridge, ROBOT_MODE_KEY, cache=zext.CacheConfig(max_samples=1), publisher_detection=True
        )
        latched.put(b"RUNNING")
        route = bridge_routes.token_key(
            str(bridge.info.zid()), bridge_routes.PUBLISHER, ROBOT_MODE_KEY, t.ROBOT_MODE
        )
        tokens = [bridge.liveliness().declare_token(route)]  # a dropped token is undeclared
        time.sleep(0.3)  # the sample is published before anyone subscribes: only history has it

        controller = open_connected(hub.config("controller"))
        console = open_connected(hub.config("console"))
        relay = open_connected(hub.config("relay"))
        sessions += [controller, console, relay]

        # The controller's advanced subscriber gets the cached sample through <key>/@adv/**.
        history: queue.Queue[bytes] = queue.Queue()
        zext.declare_advanced_subscriber(
            controller,
            ROBOT_MODE_KEY,
            lambda s: history.put(s.payload.to_bytes()),
            history=zext.HistoryConfig(detect_late_publishers=True),
        )
        assert history.get(timeout=3.0) == b"RUNNING"
        # The same history query as a plain get: the controller's is answered, a console's
        # is refused at the router.
        assert _history(controller) == [(ROBOT_MODE_KEY, b"RUNNING")]
        assert _history(console) == []

        # The controller reads the bridge's route tokens; the type is the profile's.
        routes = bridge_routes.discover_routes(controller, timeout=2.0)
        assert [(r.kind, r.key, r.ros_type) for r in routes] == [
            (bridge_routes.PUBLISHER, ROBOT_MODE_KEY, t.ROBOT_MODE)
        ]

        # The relay watches the controller's token; the controller sees the relay's, and a
        # controller cannot pass for the relay.
        seen: queue.Queue[str] = queue.Queue()
        relay.liveliness().declare_subscriber(
            keys.alive(ROBOT), lambda s: seen.put(f"{s.kind} {s.key_expr}"), history=True
        )
        tokens.append(controller.liveliness().declare_token(keys.alive(ROBOT)))
        assert seen.get(timeout=2.0) == f"{zenoh.SampleKind.PUT} {keys.alive(ROBOT)}"
        tokens.append(controller.liveliness().declare_token(keys.relay_alive(ROBOT)))
        time.sleep(0.3)
        assert [r for r in console.liveliness().get(keys.relay_alive(ROBOT)) if r.ok] == []
        tokens.append(relay.liveliness().declare_token(keys.relay_alive(ROBOT)))
        assert wait_for(
            lambda: bool([r for r in console.liveliness().get(keys.relay_alive(ROBOT)) if r.ok])
        )
    finally:
        for s in reversed(sessions):
            s.close()


def test_console_receives_state_and_round_trip(hub: Hub) -> None:
    controller = console = None
    try:
        controller = open_connected(hub.config("controller"))
        console = open_connected(hub.config("console"))
        state = controller.declare_publisher(STATE_KEY)
        controller.declare_subscriber(OPERATOR_KEY, lambda s: state.put(s.payload.to_bytes()))
        echoes: queue.Queue[bytes] = queue.Queue()

        def on_sample(sample: zenoh.Sample) -> None:
            if str(sample.key_expr) == STATE_KEY:  # not the console's own operator puts
                echoes.put(sample.payload.to_bytes())

        console.declare_subscriber("omnisurf/**", on_sample)
        op = console.declare_publisher(OPERATOR_KEY)
        assert wait_for(lambda: op.matching_status.matching and state.matching_status.matching)
        rtts = []
        for i in range(200):
            t0 = time.perf_counter()
            op.put(str(i))
            assert echoes.get(timeout=2.0) == str(i).encode()
            rtts.append(time.perf_counter() - t0)
        median_ms = statistics.median(rtts) * 1e3
        print(f"round trip console -> router -> controller -> console: median {median_ms:.3f} ms")
        assert median_ms < 20.0
    finally:
        for s in (console, controller):
            if s is not None:
                s.close()


def test_client_without_or_with_another_ca_cannot_connect(hub: Hub) -> None:
    other = make_certs(hub.certs / "other")
    shutil.copy(other / "ca.pem", hub.certs / "other_ca.pem")
    assert isolated_or_refused(hub.config("console", ca="")) in ("refused", "isolated")
    assert isolated_or_refused(hub.config("console", ca="other_ca")) in ("refused", "isolated")


@pytest.mark.parametrize(
    ("user", "password"), [("console", "wrong"), ("controller", PASSWORDS["console"])]
)
def test_wrong_password_is_rejected(hub: Hub, user: str, password: str) -> None:
    # The templates' client mode: open() raises.
    with pytest.raises(zenoh.ZError):
        zenoh.open(hub.config("console", user=user, password=password)).close()
    # In peer mode open() succeeds and the node sits isolated.
    config = hub.config("console", user=user, password=password)
    config.insert_json5("mode", '"peer"')
    assert isolated_or_refused(config) == "isolated"
