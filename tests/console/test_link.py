"""The console link without a controller: connection state and refusals, never exceptions."""

from __future__ import annotations

import time

from console.link import ABSENT, CONNECTED, LOST, STALE_AFTER, ControllerLink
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
