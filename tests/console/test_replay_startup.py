"""A console joins a replay only when asked: joined, its commands are off from the start (an
E-stop still goes out); a live robot's console never listens to a replay's keys, so a
``ReplayStatus`` from any peer, on the live robot's keys or the replay's, changes nothing."""

from __future__ import annotations

import time
from collections.abc import Iterator

import pytest
import viser

from console.app import ConsoleApp
from console.link import ControllerLink
from console.replay_panel import ReplayPanel
from tests.transport.service.service_rig import ROBOT as RIG_ROBOT
from tests.transport.service.service_rig import running_rig, wait_for
from transport.wire import codec, keys
from transport.wire import msgtypes as t
from transport.wire.geometry import header
from transport.wire.msgtypes import msg_class
from transport.wire.session import free_tcp_endpoint

ROBOT = "replaystart"


@pytest.fixture
def server() -> Iterator[viser.ViserServer]:
    s = viser.ViserServer(host="127.0.0.1", port=int(free_tcp_endpoint().rsplit(":", 1)[1]))
    yield s
    s.stop()


def test_a_replay_console_refuses_commands_from_the_start_but_sends_an_estop(server):
    link = ControllerLink(ROBOT, [free_tcp_endpoint()], root=keys.REPLAY_ROOT)
    panel = ReplayPanel(server, link, [])
    link.open()
    try:
        refused = link.mode("approach")  # before any status: a replay console never commands
        assert not refused.ok and "commands are off" in refused.reason
        # No state of the console keeps a stop from being sent (here it times out: no
        # controller listens under the replay's keys, which is the proof it was sent).
        sent = link.mode("estop", timeout=0.3)
        assert not sent.ok and "commands are off" not in sent.reason
        panel.open(timeout=0.3)
        assert link.commands_off
    finally:
        panel.close()
        link.close()


def test_a_replay_status_on_a_live_robots_keys_leaves_the_estop_working() -> None:
    """Any peer (here the controller's own session, which the console is connected to) puts
    ``ReplayStatus`` on the live robot's keys and on the replay's: the console's commands stay
    on, its E-STOP enabled, and the E-STOP's request stops the controller."""
    rigs = running_rig()
    rig = next(rigs)
    port = int(free_tcp_endpoint().rsplit(":", 1)[1])
    app = ConsoleApp([rig.endpoint], RIG_ROBOT, port=port, gamepad=None)
    try:
        assert app.replay is None
        app.link.open()
        assert wait_for(lambda: app.link.state is not None, 30.0), "no state reached the console"
        status = msg_class(t.REPLAY_STATUS)(
            header=header(time.monotonic()), file_name="x.mcap", position=1.0, duration=3.0,
            speed=1.0, paused=False, ended=False,
        )  # fmt: skip
        payload, encoding = codec.encode(status), codec.encoding_of(t.REPLAY_STATUS)
        peer = rig.sessions[0]
        live_key = f"{keys.robot_prefix(RIG_ROBOT)}/replay/status"
        for _ in range(20):
            peer.put(live_key, payload, encoding=encoding)
            peer.put(keys.replay_status(RIG_ROBOT), payload, encoding=encoding)
            time.sleep(0.05)  # statuses over a second, as a replay's 5 Hz would be
        assert app.link.commands_off == ""
        assert not app.controls.estop.disabled and not app.controls.approach.disabled
        app.controls._mode("estop")  # what the E-STOP button's click does
        assert app.controls.last_result.startswith("estop: accepted"), app.controls.last_result
        assert wait_for(lambda: rig.console.state().mode == "stopped", 30.0)
    finally:
        app.link.close()
        app.server.stop()
        rigs.close()
