"""The console link: without a controller, connection state and refusals, never exceptions; with
one, the lease as a capability (its token on every command, ``holding`` only while the controller
agrees, its own E-stop its own to reset, a restarted console waiting for the old lease's
expiry)."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator

import pytest

from console.link import ABSENT, CONNECTED, LOST, STALE_AFTER, ControllerLink
from tests.transport.service.service_rig import ROBOT, Rig, running_rig, wait_for
from transport.wire import codec, keys, operator_messages, qos
from transport.wire import msgtypes as t
from transport.wire.session import free_tcp_endpoint


def test_connection_state_follows_state_freshness() -> None:
    link = ControllerLink("sim", [free_tcp_endpoint()], console_id="test-console")
    assert link.connection() == ABSENT
    link._state_arrival = time.monotonic()
    assert link.connection() == CONNECTED
    assert link.connection(now=time.monotonic() + 2 * STALE_AFTER) == LOST


def test_queries_without_a_controller_time_out_with_a_reason() -> None:
    link = ControllerLink("sim", [free_tcp_endpoint()], console_id="test-console")
    assert not link.lease("acquire").ok  # not opened yet
    link.open()
    try:
        reply = link.mode("estop", timeout=0.3)
        assert not reply.ok and reply.reason
        assert link.fetch_description(timeout=0.3) is None
        assert link.connection() == ABSENT
    finally:
        link.close()


# --- against a real controller service (in-process, real Zenoh loopback, real MuJoCo world) ---


@pytest.fixture
def rig() -> Iterator[Rig]:
    yield from running_rig()


def _wait(what: str, predicate: Callable[[], bool], timeout: float) -> None:
    assert wait_for(predicate, timeout), f"{what}: not within {timeout} s"


def _open(rig: Rig, console_id: str) -> ControllerLink:
    link = ControllerLink(ROBOT, [rig.endpoint], console_id=console_id)
    link.open()
    _wait("connected", lambda: link.connection() == CONNECTED and link.status is not None, 10.0)
    return link


def test_the_link_puts_its_token_on_every_command_and_holds_while_the_controller_agrees(
    rig: Rig,
) -> None:
    link = _open(rig, "c1")  # the rig's own console is named c1 too: a name is only a name
    try:
        assert not link.holding and link.lease_id == ""
        reply = link.lease("acquire")
        assert reply.ok and link.holding and link.lease_id == reply.message.lease_id
        assert link._lease.token == reply.message.lease_token and len(link._lease.token) == 32
        _wait("the status shows the lease", lambda: link.status.lease_id == link.lease_id, 1.0)
        assert link.status.lease_holder == "c1" and link.holding

        # Operator commands reach the loop; the other session named c1 takes nothing.
        for _ in range(25):
            link.send_operator((0.0, 0.0), (0.0, 0.03, 0.0), enable=True)
            time.sleep(0.02)
        _wait("the loop applies it", lambda: link.state.operator_base_command.linear.y == 0.03, 2.0)
        assert not rig.console.lease("renew").accepted
        assert not rig.console.mode("approach").accepted
        assert link.holding

        # Parameters, from the link's own call and from one built without the token.
        assert link.send_parameters({"force_setpoint": 20.0}).ok
        bare = operator_messages.parameter_change_to_msg(
            {"force_setpoint": 21.0}, stamp=time.monotonic(), seq=link._next_seq(), console_id="c1"
        )
        reply = link._query(
            keys.params(ROBOT),
            codec.encode(bare),
            t.PARAMETER_CHANGE,
            t.PARAMETER_REPLY,
            qos.PARAMS,
            2.0,
        )
        assert reply.ok, reply.reason
        seen = link.event_count
        assert link.send_raster()
        assert link.wait_event("trajectory set by console 'c1'", seen, timeout=2.0)

        # Its own E-stop is its own to reset.
        assert link.mode("estop").ok
        _wait("stopped", lambda: link.state.mode == "stopped", 2.0)
        reply = link.mode("reset")
        assert reply.ok, reply.reason
        _wait("idle", lambda: link.state.mode == "idle", 2.0)

        # The controller stops counting the lease (here: it is released behind the link's
        # back): a status stamped later ends ``holding``.
        token = link._lease.token
        assert rig.service.lease.request("release", "c1", token).accepted
        _wait("holding ends", lambda: not link.holding, 2.0)
        assert link.lease_id == "" and any("lease lost" in e for e in link.events)
    finally:
        link.close()


def test_a_restarted_console_waits_for_its_old_lease_to_expire(rig: Rig) -> None:
    first = _open(rig, "op")
    second: ControllerLink | None = None
    try:
        assert first.lease("acquire").ok
        second = _open(rig, "op")  # the same name, a new link: no token
        reply = second.lease("acquire")
        assert not reply.ok and "held by console 'op'" in reply.reason and not second.holding
        assert first.holding
        first._stop.set()  # the old console hangs: no renewals any more
        _wait("the old lease expires", lambda: rig.service.lease.holder() == "", 3.0)
        assert second.lease("acquire").ok and second.holding
        _wait("the old link sees it lost", lambda: not first.holding, 2.0)
    finally:
        first.close()
        if second is not None:
            second.close()
