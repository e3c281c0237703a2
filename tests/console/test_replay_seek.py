"""A console forgets its plots, trace and coverage when a replay's position jumps, and reads
"replay paused" instead of "lost" while a paused replay sends no state: the jump rule on its
own, the panel on a real viser server, and a console app joined to a real replay over Zenoh."""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pytest
import viser

from console.link import ABSENT, CONNECTED, LOST, ControllerLink
from console.replay_panel import ENDED, PAUSED, ReplayPanel
from console.replay_seek import JUMPED, LATE, MOVED, StatusPoint, classify
from tests.transport.recording.recorded_run import record_headless_run
from tests.waits import wait_until
from transport.wire import keys
from transport.wire import msgtypes as t
from transport.wire.geometry import header
from transport.wire.msgtypes import msg_class
from transport.wire.session import free_tcp_endpoint

REPO = Path(__file__).resolve().parents[2]
ROBOT = "replayseek"


# --- the jump rule ------------------------------------------------------------------------------


def _p(position: float, stamp: float, speed: float = 1.0, paused: bool = False) -> StatusPoint:
    return StatusPoint(position, speed, paused, stamp, "a.mcap")


@pytest.mark.parametrize(
    ("last", "new", "verdict"),
    [
        (None, _p(2.0, 10.0), MOVED),  # the first status
        (_p(2.0, 10.0), _p(2.2, 10.2), MOVED),  # playing at 1x: 0.2 s in 0.2 s
        (_p(2.0, 10.0, speed=4.0), _p(2.8, 10.2, speed=4.0), MOVED),  # 4x
        (_p(2.0, 10.0, speed=0.25), _p(2.8, 10.2, speed=4.0), MOVED),  # sped up in between
        (_p(2.0, 10.0), _p(2.0, 12.0, paused=True), MOVED),  # paused
        (_p(2.0, 10.0), _p(1.5, 10.2), JUMPED),  # seek back while playing
        (_p(2.0, 10.0, paused=True), _p(1.9, 12.0, paused=True), JUMPED),  # seek back, paused
        (_p(2.0, 10.0), _p(4.0, 10.2), JUMPED),  # seek forward beyond 0.2 s of playing
        (_p(2.0, 10.0, paused=True), _p(2.4, 12.0, paused=True), JUMPED),  # paused seek forward
        (_p(2.0, 10.0, paused=True), _p(2.1, 12.0, paused=True), MOVED),  # within the slack
        (_p(3.0, 10.0, paused=True), _p(0.0, 10.3), JUMPED),  # play after the end starts over
        (_p(2.0, 10.0), _p(1.99995, 10.0), MOVED),  # rounding
        (_p(2.2, 10.2), _p(2.0, 10.0), LATE),  # built before the newest, arrived after it
        (_p(2.0, 10.0), StatusPoint(2.0, 1.0, False, 10.2, "b.mcap"), JUMPED),  # another file
        (_p(2.0, 10.0), _p(2.1, 3.0), MOVED),  # another replayer's clock: not late
    ],
)
def test_a_jump_is_a_step_back_or_further_forward_than_playing(
    last: StatusPoint | None, new: StatusPoint, verdict: str
) -> None:
    assert classify(last, new) == verdict


# --- the panel (a real viser server, a link without a session) ----------------------------------


def _status(position: float, stamp: float, paused: bool = False, ended: bool = False) -> Any:
    return msg_class(t.REPLAY_STATUS)(
        header=header(stamp),
        file_name="a.mcap",
        position=position,
        duration=3.0,
        speed=1.0,
        paused=paused,
        ended=ended,
    )


def _state(stamp: float, tick: int = 0) -> Any:
    sec = math.floor(stamp)
    ns = round((stamp - sec) * 1e9)
    return SimpleNamespace(
        tick=tick, header=SimpleNamespace(stamp=SimpleNamespace(sec=sec, nanosec=ns))
    )


@pytest.fixture(scope="module")
def server() -> Iterator[viser.ViserServer]:
    s = viser.ViserServer(host="127.0.0.1", port=int(free_tcp_endpoint().rsplit(":", 1)[1]))
    yield s
    s.stop()


def test_panel_rewinds_once_per_jump_and_on_an_older_state(server: viser.ViserServer) -> None:
    link = ControllerLink(ROBOT, [], root=keys.REPLAY_ROOT)
    panel = ReplayPanel(server, link, [])
    panel._observe(_status(1.0, 100.0))
    panel.update()
    assert panel.active
    assert not panel.take_rewind(_state(50.0))  # the first state
    panel._observe(_status(1.2, 100.2))
    assert not panel.take_rewind(_state(50.2))  # played on
    panel._observe(_status(0.4, 100.3))  # seek back
    assert panel.take_rewind(_state(50.2))  # the jump, before any new state
    assert not panel.take_rewind(_state(50.2))  # once
    assert panel.take_rewind(_state(49.4))  # an older state: one in flight came first
    assert not panel.take_rewind(_state(49.5))
    panel._observe(_status(0.3, 100.25))  # late: built before the seek's status
    assert not panel.take_rewind(_state(49.6)) and panel.status.position == 0.4


def test_connection_reads_replay_paused_while_a_fresh_status_says_so(
    server: viser.ViserServer,
) -> None:
    link = ControllerLink(ROBOT, [], root=keys.REPLAY_ROOT)
    panel = ReplayPanel(server, link, [])
    now = time.monotonic()
    assert link.connection(now) == ABSENT  # no state, no replay
    panel._observe(_status(1.0, 100.0, paused=True))
    assert link.connection(now) == PAUSED  # joined a paused replay: no state yet
    link._state_arrival = now
    assert link.connection(now + 0.1) == CONNECTED
    assert link.connection(now + 1.0) == PAUSED  # states stopped: paused, not lost
    panel._observe(_status(3.0, 100.1, paused=False, ended=True))
    assert link.connection(now + 1.0) == ENDED
    panel._observe(_status(2.0, 100.2))  # playing, yet no state: lost
    assert link.connection(now + 1.0) == LOST
    panel._observe(_status(2.0, 100.3, paused=True))
    assert link.connection(time.monotonic() + 2.0) == LOST  # the status went stale too


# --- a console app joined to a replay over real Zenoh -------------------------------------------


@pytest.fixture(scope="module")
def in_contact(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """6 s of flat_panel at 50 Hz state: teleoperated brushing in contact from about 3.3 s."""
    return record_headless_run(tmp_path_factory.mktemp("seek"), 6.0, state_every=10)[0]


def _wait(what: str, pred: Callable[[], bool], timeout: float = 20.0) -> None:
    wait_until(what, pred, timeout, poll=0.02)


def test_console_forgets_plots_trace_and_coverage_after_a_seek_back(in_contact: Path) -> None:
    from console.app import ConsoleApp
    from controller.description import MJCF_PATH
    from controller.params import from_dict
    from transport.replay.client import ReplayControlClient
    from transport.replay.control import ReplayControlServer
    from transport.replay.description import DescriptionServer, recorded_description
    from transport.replay.player import Replayer
    from transport.wire.session import open_session

    endpoint = free_tcp_endpoint()
    session = open_session(listen=[endpoint])
    replayer = Replayer(in_contact, session, robot=ROBOT, start_s=3.5, paused=True, hold=True)
    control = ReplayControlServer(session, ROBOT, replayer)
    description = DescriptionServer(
        session,
        ROBOT,
        recorded_description(replayer.info, fallback_mjcf=MJCF_PATH, read_params=from_dict),
    )
    player = threading.Thread(target=replayer.run, kwargs={"wait_subscriber_s": 10.0})
    port = int(free_tcp_endpoint().rsplit(":", 1)[1])
    app = ConsoleApp([endpoint], ROBOT, port=port, gamepad=None, replay=True)
    stop = threading.Event()
    runner = threading.Thread(target=app.run, args=(stop,), name="console-app")
    runner.start()
    player.start()
    force, trace, coverage, scene = (
        app.plot.force.history,
        app.trace.history,
        app.coverage.map,
        app.view,
    )
    try:
        # Another console's control: this one learns of the seek from the status stream only.
        _wait("the console's session", lambda: app.link._session is not None)
        client = ReplayControlClient(app.link._session, ROBOT, console_id="other")
        _wait("the surfaces", lambda: bool(app.trace.shapes))
        assert client.send("play").ok
        _wait("a trace and coverage", lambda: len(trace) > 60 and len(coverage) > 0)
        assert client.send("pause").ok
        _wait("replay paused", lambda: app.link.connection() == PAUSED)
        before = (len(force), len(trace), len(coverage), len(scene._trace))
        newest = max(s[0] for s in list(force._samples))
        assert client.send("seek", 3.6).ok  # paused: one state from 3.6 s is shown
        _wait(
            "the state at 3.6 s alone in the force plot and the scene trace",
            lambda: len(force) == 1 and force._samples[-1][0] < newest and len(scene._trace) == 1,
        )
        after = (len(force), len(trace), len(coverage), len(scene._trace))
        print(f"\nforce, trace, coverage cells, scene trace: before {before}, after {after}")
        assert before[1] > 60 and before[2] > 0 and before[3] > 60
        assert after[1] <= 1 and after[2] == 0
        _wait("replay paused after the shown state", lambda: app.link.connection() == PAUSED)

        assert client.send("play").ok
        _wait("a trace again", lambda: len(trace) > 20)
        assert all(s[0] < newest for s in list(force._samples))  # none from before the seek
        _wait("connected", lambda: app.link.connection() == CONNECTED)
    finally:
        stop.set()
        runner.join(10.0)
        replayer.stop()
        player.join(5.0)
        description.close()
        control.close()
        session.close()
