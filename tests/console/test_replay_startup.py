"""Before a console knows whether a replay is shown, nothing leaves on the command keys; with no
replay answering, commands come back on."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
import viser

from console.link import ControllerLink
from console.replay_panel import ReplayPanel
from transport.wire.session import free_tcp_endpoint

ROBOT = "replaystart"


@pytest.fixture
def server() -> Iterator[viser.ViserServer]:
    s = viser.ViserServer(host="127.0.0.1", port=int(free_tcp_endpoint().rsplit(":", 1)[1]))
    yield s
    s.stop()


def test_commands_stay_off_until_the_replay_check_and_come_back_without_a_replay(server):
    link = ControllerLink(ROBOT, [free_tcp_endpoint()])  # nothing listens there: no replay
    panel = ReplayPanel(server, link, [])
    link.commands_off = "checking whether a replay is shown"  # as ConsoleApp.run does
    link.open()
    try:
        reply = link.mode("approach")  # a click in the window between open and the check
        assert not reply.ok and reply.reason == "checking whether a replay is shown"
        panel.open(timeout=0.3)
        assert link.commands_off == ""
        assert not panel.active
    finally:
        panel.close()
        link.close()


def test_an_estop_is_sent_even_while_a_replay_turns_commands_off(server):
    """No message may keep a stop from being sent: with commands off (a replay status, from any
    peer), approach is refused locally but an estop goes out (here it times out: no controller
    listens, which is the proof it was sent)."""
    link = ControllerLink(ROBOT, [free_tcp_endpoint()])
    panel = ReplayPanel(server, link, [])
    link.open()
    try:
        link.commands_off = "a replay is shown"
        refused = link.mode("approach")
        assert not refused.ok and refused.reason == "a replay is shown"
        sent = link.mode("estop", timeout=0.3)
        assert not sent.ok and sent.reason != "a replay is shown"
    finally:
        panel.close()
        link.close()
