"""The hub router of docs/deployment.md on loopback, for the deployment tests: certificates from
``deploy/make_certs.sh``, the router and client configs from the ``deploy/*.json5`` templates (or
``omnisurf deploy-config``'s output), real Zenoh sessions in the test's process."""

from __future__ import annotations

import contextlib
import json
import os
import queue
import subprocess
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

import pytest
import zenoh

from tests.waits import holds_within
from transport.deploy import Site, render, write_files
from transport.wire import keys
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


def make_certs(certs: Path, nodes: Sequence[str] | None = None) -> Path:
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


def write_users(certs: Path, users: Sequence[str]) -> None:
    (certs / "users.txt").write_text("".join(f"{u}:{PASSWORDS[u]}\n" for u in users))


def render_site(out: Path, site: Site) -> Path:
    """``omnisurf deploy-config`` for the shipped profile and ``site`` into ``out``."""
    write_files(render(PROFILE, site), out)
    return out


@contextlib.contextmanager
def running_router(configs: Path, certs: Path, port: int | None = None) -> Iterator[Hub]:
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


def wait_for(predicate: Callable[[], bool], timeout: float = 5.0) -> bool:
    """Whether ``predicate`` holds within ``timeout`` [s] (polled every 10 ms)."""
    return holds_within(predicate, timeout, 0.01)


def open_connected(config: zenoh.Config) -> zenoh.Session:
    session = zenoh.open(config)
    if not wait_for(lambda: bool(list(session.info.routers_zid())), 5.0):
        session.close()
        raise AssertionError("the session did not reach the router")
    return session


def isolated_or_refused(config: zenoh.Config) -> str:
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


def collector(session: zenoh.Session, *key_exprs: str) -> queue.Queue[tuple[str, bytes]]:
    rx: queue.Queue[tuple[str, bytes]] = queue.Queue()
    for key in key_exprs:
        session.declare_subscriber(key, lambda s: rx.put((str(s.key_expr), s.payload.to_bytes())))
    return rx


def nothing_arrives(rx: queue.Queue[tuple[str, bytes]], timeout: float = 1.0) -> None:
    with pytest.raises(queue.Empty):
        rx.get(timeout=timeout)


@contextlib.contextmanager
def connected(hub: Hub, *nodes: str, **overrides: str) -> Iterator[list[zenoh.Session]]:
    sessions: list[zenoh.Session] = []
    try:
        for node in nodes:
            sessions.append(open_connected(hub.config(node, **overrides)))
        yield sessions
    finally:
        for s in reversed(sessions):
            s.close()
