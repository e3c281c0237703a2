"""Replay control over real Zenoh on loopback: pause stops the states, play resumes where it
paused, seek jumps, speed scales the timing; the status stream says where the replay is; and
the replay's clock arithmetic on its own."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("mcap")

from tests.transport.recording.recorded_run import record_headless_run
from transport.recording.reader import recording_info  # noqa: E402
from transport.replay.client import ReplayControlClient  # noqa: E402
from transport.replay.clock import ReplayClock, ReplayClockError  # noqa: E402
from transport.replay.control import ReplayControlServer  # noqa: E402
from transport.replay.player import Replayer  # noqa: E402
from transport.wire import codec, keys  # noqa: E402
from transport.wire import msgtypes as t  # noqa: E402
from transport.wire.session import free_tcp_endpoint, open_session  # noqa: E402

REPO = Path(__file__).resolve().parents[3]
ROBOT = "replayctl"


# --- the clock ------------------------------------------------------------------------------


def test_clock_pause_speed_and_seek_keep_the_position_continuous() -> None:
    c = ReplayClock.start(10.0, now=100.0, position=1.0)
    assert c.position(102.0) == pytest.approx(3.0)
    c.pause(102.0)
    assert c.position(150.0) == pytest.approx(3.0) and c.due(4.0) == float("inf")
    c.play(150.0)
    assert c.position(151.0) == pytest.approx(4.0)
    c.set_speed(2.0, 151.0)
    assert c.position(152.0) == pytest.approx(6.0)
    assert c.due(8.0) == pytest.approx(153.0)
    assert c.seek(42.0, 153.0) == 10.0 and c.seeks == 1  # clipped to the recording
    assert c.seek(-1.0, 153.0) == 0.0 and c.anchor == 0.0
    for bad in (0.0, -1.0, 21.0, float("nan")):
        with pytest.raises(ReplayClockError, match="allowed 0.05 to 20"):
            c.set_speed(bad, 154.0)
    with pytest.raises(ReplayClockError):
        c.seek(float("inf"), 154.0)


# --- over Zenoh -----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def session_mcap(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return record_headless_run(tmp_path_factory.mktemp("ctl"), 3.0)[0]


class Rig:
    """A replayer (own session, own thread) and this test's session joined to it, watching the
    state, the replay status and every key."""

    def __init__(self, path: Path, **options: Any) -> None:
        self.origin_ns = int(recording_info(path)["start_ns"])
        endpoint = free_tcp_endpoint()
        self.replayer_session = open_session(listen=[endpoint])
        self.session = open_session(connect=[endpoint])
        self.lock = threading.Lock()
        self.states: list[tuple[float, float]] = []  # (arrival [s], position [s])
        self.statuses: list[Any] = []
        self.keys_seen: set[str] = set()
        self.subs = [
            self.session.declare_subscriber(keys.state(ROBOT, keys.REPLAY_ROOT), self._on_state),
            self.session.declare_subscriber(keys.replay_status(ROBOT), self._on_status),
            self.session.declare_subscriber("**", self._on_any),
        ]
        self.replayer = Replayer(path, self.replayer_session, robot=ROBOT, hold=True, **options)
        self.server = ReplayControlServer(self.replayer_session, ROBOT, self.replayer)
        self.client = ReplayControlClient(self.session, ROBOT, console_id="test")
        self.thread = threading.Thread(
            target=self.replayer.run, kwargs={"wait_subscriber_s": 10.0}, daemon=True
        )
        self.thread.start()

    def _on_state(self, sample: Any) -> None:
        msg = codec.decode(bytes(sample.payload), t.CONTROLLER_STATE)
        ns = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        with self.lock:
            self.states.append((time.perf_counter(), (ns - self.origin_ns) / 1e9))

    def _on_status(self, sample: Any) -> None:
        msg, reason = codec.decode_sample(sample, t.REPLAY_STATUS)
        assert msg is not None, reason
        with self.lock:
            self.statuses.append(msg)

    def _on_any(self, sample: Any) -> None:
        with self.lock:
            self.keys_seen.add(str(sample.key_expr))

    def count(self) -> int:
        with self.lock:
            return len(self.states)

    def states_since(self, k: int) -> list[tuple[float, float]]:
        with self.lock:
            return list(self.states[k:])

    def wait(self, what: str, pred: Callable[[], bool], timeout: float = 15.0) -> None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if pred():
                return
            time.sleep(0.01)
        pytest.fail(f"timed out waiting for {what}")

    def close(self) -> None:
        self.replayer.stop()
        self.thread.join(timeout=5.0)
        self.server.close()
        for sub in self.subs:
            sub.undeclare()
        self.session.close()
        self.replayer_session.close()


@pytest.fixture
def rig(session_mcap: Path) -> Iterator[Rig]:
    r = Rig(session_mcap, speed=0.5)
    yield r
    r.close()


def test_pause_stops_the_states_and_play_resumes_where_it_paused(rig: Rig) -> None:
    rig.wait("50 states", lambda: rig.count() >= 50)
    reply = rig.client.send("pause")
    assert reply.ok, reply.reason
    assert reply.status.paused and not reply.status.ended
    paused_at = reply.status.position
    rig.wait("a paused status", lambda: bool(rig.statuses) and rig.statuses[-1].paused)
    # Nothing past the pause arrives (samples in flight when it was answered may: they are of
    # before it). The wait only gives a wrong sample the chance to show: a busy machine makes
    # it pass sooner, never fail.
    time.sleep(0.6)  # at speed 0.5 that would be 150 states
    assert max(p for _, p in rig.states_since(0)) <= paused_at + 0.004

    def after_pause() -> list[float]:
        return sorted(p for _, p in rig.states_since(0) if p > paused_at + 0.004)

    assert rig.client.send("play").ok
    rig.wait("states again", lambda: len(after_pause()) >= 20)
    assert after_pause()[0] <= paused_at + 0.014  # continues at the next state, no jump


def test_seek_jumps_the_position_playing_and_paused(rig: Rig) -> None:
    rig.wait("10 states", lambda: rig.count() >= 10)
    k = rig.count()
    reply = rig.client.send("seek", 2.0)
    assert reply.ok, reply.reason
    assert reply.status.position == pytest.approx(2.0, abs=0.01)
    rig.wait("states after the seek", lambda: any(p >= 2.0 for _, p in rig.states_since(k)))
    after = [p for _, p in rig.states_since(k) if p >= 1.0]
    assert 2.0 <= after[0] <= 2.02  # the first state from the new position on

    assert rig.client.send("pause").ok
    time.sleep(0.1)
    k = rig.count()
    reply = rig.client.send("seek", 1.0)  # paused: one state shows where, nothing more
    assert reply.ok and reply.status.paused
    rig.wait("the state at the seek", lambda: rig.count() > k)
    time.sleep(0.3)
    shown = [p for _, p in rig.states_since(k)]
    assert len(shown) == 1 and 1.0 <= shown[0] <= 1.002
    rig.wait("a status at 1 s", lambda: abs(rig.statuses[-1].position - 1.0) < 1e-6)


def test_speed_scales_the_timing(rig: Rig) -> None:
    def wall_per_recorded_second(speed: float) -> float:
        reply = rig.client.send("speed", speed)
        assert reply.ok and reply.status.speed == speed
        k = rig.count()
        rig.wait(f"states at speed {speed}", lambda: rig.count() >= k + int(250 / speed))
        arrival, position = np.array(rig.states_since(k)[5:]).T  # after the change settled
        return float(np.polyfit(position, arrival, 1)[0])

    rig.wait("the first state", lambda: rig.count() > 0)
    slow, fast = wall_per_recorded_second(0.5), wall_per_recorded_second(2.0)
    print(f"\nwall seconds per recorded second: speed 0.5 -> {slow:.3f}, speed 2 -> {fast:.3f}")
    assert slow == pytest.approx(2.0, rel=0.2)
    assert fast == pytest.approx(0.5, rel=0.2)


def test_status_names_the_file_and_bad_requests_are_refused(rig: Rig, session_mcap: Path) -> None:
    rig.wait("a status", lambda: bool(rig.statuses))
    status = rig.statuses[-1]
    assert status.file_name == "session.mcap" and status.speed == 0.5
    assert status.duration == pytest.approx(recording_info(session_mcap)["duration_s"])
    for action, value, reason in (
        ("speed", 0.0, "allowed 0.05 to 20"),
        ("speed", 50.0, "allowed 0.05 to 20"),
        ("rewind", 0.0, "allowed play, pause, speed, seek, status"),
        ("seek", float("nan"), "allowed a finite number"),
    ):
        reply = rig.client.send(action, value)
        assert not reply.ok and reason in reply.reason, (action, reply.reason)
    assert rig.client.send("status").status.speed == 0.5  # nothing changed

    rig.wait("states", lambda: rig.count() > 10)
    with rig.lock:
        seen = set(rig.keys_seen)
    root = keys.REPLAY_ROOT
    assert seen <= {keys.state(ROBOT, root), keys.events(ROBOT, root), keys.replay_status(ROBOT)}


def test_hold_pauses_at_the_end_and_play_starts_over(session_mcap: Path) -> None:
    r = Rig(session_mcap, speed=20.0, start_s=2.5)
    try:
        r.wait("the end", lambda: bool(r.statuses) and r.statuses[-1].ended)
        end = r.statuses[-1]
        assert end.paused and end.position == pytest.approx(end.duration)
        k = r.count()
        assert r.client.send("play").ok
        r.wait("states from the start", lambda: any(p < 0.5 for _, p in r.states_since(k)))
    finally:
        r.close()
