"""The multi-host deployment of docs/deployment.md on loopback: a hub router with TLS,
user/password authentication and access control, built from the ``deploy/*.json5`` templates
(and from ``omnisurf deploy-config --console ... [--mtls]``'s output) with certificates from
``deploy/make_certs.sh``; real Zenoh sessions in this process."""

from __future__ import annotations

import contextlib
import json
import os
import queue
import shutil
import statistics
import subprocess
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

import pytest
import zenoh
import zenoh.ext as zext

from transport.deploy import Site, render, write_files
from transport.wire import bridge_routes, keys
from transport.wire import msgtypes as t
from transport.wire.robot_profile import load_profile
from transport.wire.session import free_tcp_endpoint

ROOT = Path(__file__).resolve().parents[3]
DEPLOY = ROOT / "deploy"
TEMPLATE_DIR = "/etc/omnisurf/zenoh"
TEMPLATE_HUB = "robot-hub.lan:7447"
PROFILE = load_profile()  # the shipped profile deploy/*.json5 are generated from
ROBOT = PROFILE.name
ARM_KEY = PROFILE.key(PROFILE.arm.command_topic)
BASE_KEY = PROFILE.key(PROFILE.base.command_topic)
ROBOT_MODE_KEY = PROFILE.key(PROFILE.arm.robot_mode_topic)
RELAY_ARM = keys.relay_arm(ROBOT)
RELAY_BASE = keys.relay_base(ROBOT)
OPERATOR_KEY = keys.operator(ROBOT)
STATE_KEY = keys.state(ROBOT)
PASSWORDS = {
    "controller": "ctl-secret",
    "console": "con-secret",
    "bridge": "brg-secret",
    "relay": "rly-secret",
    "console-op1": "op1-secret",
    "console-op2": "op2-secret",
}
CONSOLES = ("console-op1", "console-op2")  # omnisurf deploy-config --console op1 --console op2
NODES = ("controller", "bridge", "relay", *CONSOLES)  # make_certs.sh's NODES for them

pytestmark = pytest.mark.skipif(shutil.which("openssl") is None, reason="needs openssl")


class Hub:
    """The running router and what a client config needs.

    Attributes:
        configs: the directory of the generated files (``deploy/`` or a rendered one).
        certs: the directory make_certs.sh filled.
        port: the router's TLS port on 127.0.0.1.
        router: the router session.
    """

    def __init__(self, configs: Path, certs: Path, port: int, router: zenoh.Session) -> None:
        self.configs = configs
        self.certs = certs
        self.port = port
        self.router = router

    def config(
        self,
        node: str,
        *,
        user: str | None = None,
        password: str | None = None,
        ca: str = "ca",
        cert: str | None = None,
    ) -> zenoh.Config:
        """A client config from ``<configs>/<node>.json5``.

        Args:
            node: ``controller``, ``console`` (or ``console-<name>``), ``bridge`` or ``relay``.
            user: the login (default: the node's own).
            password: the password (default: the right one of ``user``).
            ca: the CA file stem in ``certs`` (``""``: no CA certificate at all).
            cert: None: the file's client certificate (if any); ``""``: none; a node name:
                that node's certificate instead.
        """
        text = (self.configs / f"{node}.json5").read_text()
        text = text.replace(TEMPLATE_HUB, f"localhost:{self.port}")
        text = text.replace(TEMPLATE_DIR, str(self.certs))
        user = user or node
        text = text.replace(f'user: "{node}"', f'user: "{user}"')
        text = text.replace(f"CHANGE-ME-{node}", password or PASSWORDS[user])
        if ca != "ca":
            text = text.replace(f"{self.certs}/ca.pem", f"{self.certs}/{ca}.pem" if ca else "")
        config = zenoh.Config.from_json5(text)
        if not ca:
            config.insert_json5("transport/link/tls", "{}")
        if cert is not None:
            tls: dict[str, object] = {"root_ca_certificate": f"{self.certs}/ca.pem"}
            if cert:
                tls |= {
                    "enable_mtls": True,
                    "connect_private_key": f"{self.certs}/{cert}.key",
                    "connect_certificate": f"{self.certs}/{cert}.pem",
                }
            config.insert_json5("transport/link/tls", json.dumps(tls))
        return config


def _make_certs(certs: Path, nodes: Sequence[str] | None = None) -> Path:
    """``deploy/make_certs.sh certs`` (with ``NODES`` when given)."""
    env = dict(os.environ, NODES=" ".join(nodes)) if nodes else None
    subprocess.run(
        [str(DEPLOY / "make_certs.sh"), str(certs)],
        check=True,
        capture_output=True,
        timeout=30,
        env=env,
    )
    return certs


def _write_users(certs: Path, users: Sequence[str]) -> None:
    (certs / "users.txt").write_text("".join(f"{u}:{PASSWORDS[u]}\n" for u in users))


def _render(out: Path, site: Site) -> Path:
    """``omnisurf deploy-config`` for the shipped profile and ``site`` into ``out``."""
    write_files(render(PROFILE, site), out)
    return out


@contextlib.contextmanager
def _router(configs: Path, certs: Path, port: int | None = None) -> Iterator[Hub]:
    """The router of ``<configs>/router.json5`` on 127.0.0.1 (``port``, else a free one)."""
    port = port or int(free_tcp_endpoint().rsplit(":", 1)[1])
    text = (configs / "router.json5").read_text()
    text = text.replace("tls/0.0.0.0:7447", f"tls/127.0.0.1:{port}")
    text = text.replace(TEMPLATE_DIR, str(certs))
    router = zenoh.open(zenoh.Config.from_json5(text))
    try:
        yield Hub(configs, certs, port, router)
    finally:
        router.close()


@pytest.fixture(scope="module")
def hub(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Hub]:
    certs = _make_certs(tmp_path_factory.mktemp("certs"))
    assert not (certs / "ca.srl").exists()
    _write_users(certs, ("controller", "console", "bridge", "relay"))
    with _router(DEPLOY, certs) as running:
        yield running


@pytest.fixture(scope="module")
def consoles_configs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``omnisurf deploy-config --console op1 --console op2``'s files."""
    return _render(tmp_path_factory.mktemp("consoles"), Site(consoles=("op1", "op2")))


@pytest.fixture(scope="module")
def consoles_hub(tmp_path_factory: pytest.TempPathFactory, consoles_configs: Path) -> Iterator[Hub]:
    certs = _make_certs(tmp_path_factory.mktemp("consoles_certs"), NODES)
    _write_users(certs, NODES)
    with _router(consoles_configs, certs) as running:
        yield running


@pytest.fixture(scope="module")
def mtls_hub(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Hub]:
    """The same with ``--mtls``."""
    configs = _render(tmp_path_factory.mktemp("mtls"), Site(consoles=("op1", "op2"), mtls=True))
    certs = _make_certs(tmp_path_factory.mktemp("mtls_certs"), NODES)
    _write_users(certs, NODES)
    with _router(configs, certs) as running:
        yield running


def _wait(predicate: Callable[[], bool], timeout: float = 5.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.01)
    return predicate()


def _open_connected(config: zenoh.Config) -> zenoh.Session:
    session = zenoh.open(config)
    if not _wait(lambda: bool(list(session.info.routers_zid())), 5.0):
        session.close()
        raise AssertionError("the session did not reach the router")
    return session


def _isolated_or_refused(config: zenoh.Config) -> str:
    """``"refused"`` when open() raises, ``"isolated"`` when it opens without a router."""
    try:
        session = zenoh.open(config)
    except zenoh.ZError:
        return "refused"
    try:
        time.sleep(1.0)
        routers = list(session.info.routers_zid())
        peers = list(session.info.peers_zid())
        return "isolated" if not routers and not peers else f"connected {routers} {peers}"
    finally:
        session.close()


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


def _collector(session: zenoh.Session, *key_exprs: str) -> queue.Queue[tuple[str, bytes]]:
    rx: queue.Queue[tuple[str, bytes]] = queue.Queue()
    for key in key_exprs:
        session.declare_subscriber(key, lambda s: rx.put((str(s.key_expr), s.payload.to_bytes())))
    return rx


def _nothing_arrives(rx: queue.Queue[tuple[str, bytes]], timeout: float = 1.0) -> None:
    with pytest.raises(queue.Empty):
        rx.get(timeout=timeout)


def test_only_the_relay_puts_on_robot_command_keys(hub: Hub) -> None:
    sessions: list[zenoh.Session] = []
    try:
        bridge, relay, controller, console = (
            _open_connected(hub.config(n)) for n in ("bridge", "relay", "controller", "console")
        )
        sessions += [bridge, relay, controller, console]
        robot_rx = _collector(bridge, ARM_KEY, BASE_KEY)
        relay_rx = _collector(relay, RELAY_ARM, RELAY_BASE)

        # (a) the relay's arm and base commands reach the robot side.
        arm = relay.declare_publisher(ARM_KEY)
        base = relay.declare_publisher(BASE_KEY)
        assert _wait(lambda: arm.matching_status.matching and base.matching_status.matching)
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
        _nothing_arrives(robot_rx)
        assert not ctl_arm.matching_status.matching

        # (c) the controller's commands reach the relay; a console's do not.
        to_relay = controller.declare_publisher(RELAY_ARM)
        assert _wait(lambda: to_relay.matching_status.matching)
        to_relay.put(b"ctl arm")
        controller.put(RELAY_BASE, b"ctl base")
        assert {relay_rx.get(timeout=2.0) for _ in range(2)} == {
            (RELAY_ARM, b"ctl arm"),
            (RELAY_BASE, b"ctl base"),
        }
        for _ in range(5):
            console.put(RELAY_ARM, b"console arm")
            time.sleep(0.05)
        _nothing_arrives(relay_rx)
        assert robot_rx.empty()
    finally:
        for s in reversed(sessions):
            s.close()


def test_console_commands_reach_the_controller(hub: Hub) -> None:
    controller = console = None
    try:
        controller = _open_connected(hub.config("controller"))
        console = _open_connected(hub.config("console"))
        ctl_rx = _collector(controller, keys.commands(ROBOT))
        op = console.declare_publisher(OPERATOR_KEY)
        assert _wait(lambda: op.matching_status.matching)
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
        bridge = _open_connected(hub.config("bridge"))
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

        controller = _open_connected(hub.config("controller"))
        console = _open_connected(hub.config("console"))
        relay = _open_connected(hub.config("relay"))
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
        assert _wait(
            lambda: bool([r for r in console.liveliness().get(keys.relay_alive(ROBOT)) if r.ok])
        )
    finally:
        for s in reversed(sessions):
            s.close()


def test_console_receives_state_and_round_trip(hub: Hub) -> None:
    controller = console = None
    try:
        controller = _open_connected(hub.config("controller"))
        console = _open_connected(hub.config("console"))
        state = controller.declare_publisher(STATE_KEY)
        controller.declare_subscriber(OPERATOR_KEY, lambda s: state.put(s.payload.to_bytes()))
        echoes: queue.Queue[bytes] = queue.Queue()

        def on_sample(sample: zenoh.Sample) -> None:
            if str(sample.key_expr) == STATE_KEY:  # not the console's own operator puts
                echoes.put(sample.payload.to_bytes())

        console.declare_subscriber("omnisurf/**", on_sample)
        op = console.declare_publisher(OPERATOR_KEY)
        assert _wait(lambda: op.matching_status.matching and state.matching_status.matching)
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
    other = _make_certs(hub.certs / "other")
    shutil.copy(other / "ca.pem", hub.certs / "other_ca.pem")
    assert _isolated_or_refused(hub.config("console", ca="")) in ("refused", "isolated")
    assert _isolated_or_refused(hub.config("console", ca="other_ca")) in ("refused", "isolated")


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
    assert _isolated_or_refused(config) == "isolated"


def _commands_reach_the_controller(hub: Hub, consoles: Sequence[zenoh.Session]) -> None:
    """Each console's put on ``cmd/operator`` arrives at a controller of ``hub``."""
    controller = _open_connected(hub.config("controller"))
    try:
        ctl_rx = _collector(controller, keys.commands(ROBOT))
        publishers = [c.declare_publisher(OPERATOR_KEY) for c in consoles]
        assert _wait(lambda: all(p.matching_status.matching for p in publishers))
        for i, op in enumerate(publishers):
            op.put(f"from console {i}")
            assert ctl_rx.get(timeout=2.0) == (OPERATOR_KEY, f"from console {i}".encode())
    finally:
        controller.close()


def _commands_are_dropped(hub: Hub, console: zenoh.Session) -> None:
    """The console's puts on ``cmd/operator`` never reach a controller of ``hub``."""
    controller = _open_connected(hub.config("controller"))
    try:
        ctl_rx = _collector(controller, keys.commands(ROBOT))
        op = console.declare_publisher(OPERATOR_KEY)
        for _ in range(5):
            op.put(b"not allowed")
            time.sleep(0.05)
        _nothing_arrives(ctl_rx)
        assert not op.matching_status.matching
    finally:
        controller.close()


@contextlib.contextmanager
def _connected(hub: Hub, *nodes: str, **overrides: str) -> Iterator[list[zenoh.Session]]:
    sessions: list[zenoh.Session] = []
    try:
        for node in nodes:
            sessions.append(_open_connected(hub.config(node, **overrides)))
        yield sessions
    finally:
        for s in reversed(sessions):
            s.close()


def test_two_consoles_with_their_own_users_both_reach_the_controller(consoles_hub: Hub) -> None:
    with _connected(consoles_hub, *CONSOLES) as consoles:
        _commands_reach_the_controller(consoles_hub, consoles)
    # The shared user of the single-console files is not one of them.
    with pytest.raises(zenoh.ZError):
        zenoh.open(consoles_hub.config("console-op1", user="console", password="x")).close()


def test_a_wrong_password_for_one_console_is_refused_while_the_other_connects(
    consoles_hub: Hub,
) -> None:
    for wrong in ("wrong", PASSWORDS["console-op2"]):  # a guess, or the other console's
        with pytest.raises(zenoh.ZError):
            zenoh.open(consoles_hub.config("console-op1", password=wrong)).close()
    with _connected(consoles_hub, "console-op2") as consoles:
        _commands_reach_the_controller(consoles_hub, consoles)


def test_removing_a_consoles_line_from_users_txt_revokes_that_console_only(
    tmp_path: Path, consoles_configs: Path
) -> None:
    certs = _make_certs(tmp_path / "certs", NODES)
    _write_users(certs, NODES)
    port = int(free_tcp_endpoint().rsplit(":", 1)[1])
    with _router(consoles_configs, certs, port) as hub, _connected(hub, *CONSOLES):
        pass  # both log in
    # The router reads users.txt when it starts: remove console-op1's line and restart it.
    _write_users(certs, [n for n in NODES if n != "console-op1"])
    with _router(consoles_configs, certs, port) as hub:
        with pytest.raises(zenoh.ZError):
            zenoh.open(hub.config("console-op1")).close()
        with _connected(hub, "console-op2") as consoles:
            _commands_reach_the_controller(hub, consoles)


def test_make_certs_issues_a_certificate_per_console(mtls_hub: Hub) -> None:
    for node in NODES:
        out = subprocess.run(
            ["openssl", "x509", "-noout", "-subject", "-in", str(mtls_hub.certs / f"{node}.pem")],
            capture_output=True,
            text=True,
            check=True,
        )
        assert out.stdout.replace(" ", "").strip() == f"subject=CN={node}"
    assert not (mtls_hub.certs / "console.pem").exists()  # NODES replaces the default list
    bad = subprocess.run(
        [str(DEPLOY / "make_certs.sh"), str(mtls_hub.certs / "never")],
        capture_output=True,
        text=True,
        timeout=30,
        env=dict(os.environ, NODES="controller op/1"),
        check=False,
    )
    assert bad.returncode == 2
    assert "'op/1'" in bad.stderr
    assert not (mtls_hub.certs / "never").exists()


def test_with_mtls_consoles_showing_their_certificates_reach_the_controller(
    mtls_hub: Hub,
) -> None:
    with _connected(mtls_hub, *CONSOLES) as consoles:
        _commands_reach_the_controller(mtls_hub, consoles)


def test_with_mtls_a_console_without_a_client_certificate_is_refused(
    mtls_hub: Hub, consoles_hub: Hub
) -> None:
    # The right user and password, but no certificate: the router's TLS handshake fails ...
    with pytest.raises(zenoh.ZError):
        zenoh.open(mtls_hub.config("console-op1", cert="")).close()
    # ... where a router without mutual TLS lets the same client in.
    with _connected(consoles_hub, "console-op1", cert=""):
        pass
    with _connected(mtls_hub, "console-op2") as consoles:
        _commands_reach_the_controller(mtls_hub, consoles)


def test_with_mtls_a_consoles_certificate_serves_only_its_own_login(mtls_hub: Hub) -> None:
    # console-op2's login with console-op1's certificate: both valid, but no subject pairs
    # them, so the access control lets nothing through.
    with _connected(mtls_hub, "console-op2", cert="console-op1") as (console,):
        _commands_are_dropped(mtls_hub, console)
