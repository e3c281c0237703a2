"""The deployment with several consoles (``omnisurf deploy-config --console op1 --console op2``),
each with its own login, and with ``--mtls``: each console's commands reach the controller, a
wrong or revoked login and a missing or borrowed certificate are refused (``deployment_rig``)."""

from __future__ import annotations

import os
import shutil
import subprocess
import time
from collections.abc import Iterator, Sequence
from pathlib import Path

import pytest
import zenoh

from tests.transport.service.deployment_rig import (
    CONSOLES,
    DEPLOY,
    NODES,
    OPERATOR_KEY,
    PASSWORDS,
    ROBOT,
    Hub,
    collector,
    connected,
    make_certs,
    nothing_arrives,
    open_connected,
    render_site,
    running_router,
    wait_for,
    write_users,
)
from transport.deploy import Site
from transport.wire import keys
from transport.wire.session import free_tcp_endpoint

pytestmark = pytest.mark.skipif(shutil.which("openssl") is None, reason="needs openssl")


@pytest.fixture(scope="module")
def consoles_configs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``omnisurf deploy-config --console op1 --console op2``'s files."""
    return render_site(tmp_path_factory.mktemp("consoles"), Site(consoles=("op1", "op2")))


@pytest.fixture(scope="module")
def consoles_hub(tmp_path_factory: pytest.TempPathFactory, consoles_configs: Path) -> Iterator[Hub]:
    certs = make_certs(tmp_path_factory.mktemp("consoles_certs"), NODES)
    write_users(certs, NODES)
    with running_router(consoles_configs, certs) as running:
        yield running


@pytest.fixture(scope="module")
def mtls_hub(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Hub]:
    """The same with ``--mtls``."""
    configs = render_site(tmp_path_factory.mktemp("mtls"), Site(consoles=("op1", "op2"), mtls=True))
    certs = make_certs(tmp_path_factory.mktemp("mtls_certs"), NODES)
    write_users(certs, NODES)
    with running_router(configs, certs) as running:
        yield running


def _commands_reach_the_controller(hub: Hub, consoles: Sequence[zenoh.Session]) -> None:
    """Each console's put on ``cmd/operator`` arrives at a controller of ``hub``."""
    controller = open_connected(hub.config("controller"))
    try:
        ctl_rx = collector(controller, keys.commands(ROBOT))
        publishers = [c.declare_publisher(OPERATOR_KEY) for c in consoles]
        assert wait_for(lambda: all(p.matching_status.matching for p in publishers))
        for i, op in enumerate(publishers):
            op.put(f"from console {i}")
            assert ctl_rx.get(timeout=2.0) == (OPERATOR_KEY, f"from console {i}".encode())
    finally:
        controller.close()


def _commands_are_dropped(hub: Hub, console: zenoh.Session) -> None:
    """The console's puts on ``cmd/operator`` never reach a controller of ``hub``."""
    controller = open_connected(hub.config("controller"))
    try:
        ctl_rx = collector(controller, keys.commands(ROBOT))
        op = console.declare_publisher(OPERATOR_KEY)
        for _ in range(5):
            op.put(b"not allowed")
            time.sleep(0.05)
        nothing_arrives(ctl_rx)
        assert not op.matching_status.matching
    finally:
        controller.close()


def test_two_consoles_with_their_own_users_both_reach_the_controller(consoles_hub: Hub) -> None:
    with connected(consoles_hub, *CONSOLES) as consoles:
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
    with connected(consoles_hub, "console-op2") as consoles:
        _commands_reach_the_controller(consoles_hub, consoles)


def test_removing_a_consoles_line_from_users_txt_revokes_that_console_only(
    tmp_path: Path, consoles_configs: Path
) -> None:
    certs = make_certs(tmp_path / "certs", NODES)
    write_users(certs, NODES)
    port = int(free_tcp_endpoint().rsplit(":", 1)[1])
    with running_router(consoles_configs, certs, port) as hub, connected(hub, *CONSOLES):
        pass  # both log in
    # The router reads users.txt when it starts: remove console-op1's line and restart it.
    write_users(certs, [n for n in NODES if n != "console-op1"])
    with running_router(consoles_configs, certs, port) as hub:
        with pytest.raises(zenoh.ZError):
            zenoh.open(hub.config("console-op1")).close()
        with connected(hub, "console-op2") as consoles:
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
    with connected(mtls_hub, *CONSOLES) as consoles:
        _commands_reach_the_controller(mtls_hub, consoles)


def test_with_mtls_a_console_without_a_client_certificate_is_refused(
    mtls_hub: Hub, consoles_hub: Hub
) -> None:
    # The right user and password, but no certificate: the router's TLS handshake fails ...
    with pytest.raises(zenoh.ZError):
        zenoh.open(mtls_hub.config("console-op1", cert="")).close()
    # ... where a router without mutual TLS lets the same client in.
    with connected(consoles_hub, "console-op1", cert=""):
        pass
    with connected(mtls_hub, "console-op2") as consoles:
        _commands_reach_the_controller(mtls_hub, consoles)


def test_with_mtls_a_consoles_certificate_serves_only_its_own_login(mtls_hub: Hub) -> None:
    # console-op2's login with console-op1's certificate: both valid, but no subject pairs
    # them, so the access control lets nothing through.
    with connected(mtls_hub, "console-op2", cert="console-op1") as (console,):
        _commands_are_dropped(mtls_hub, console)
