"""``ControllerState.operator_sent_stamp`` / ``operator_applied_stamp``: the console stamp of the
operator input in force and the controller clock of the first tick that used it (in-process
service on real Zenoh loopback; console and service share CLOCK_MONOTONIC)."""

from __future__ import annotations

import time

from tests.transport.service.service_rig import Rig, wait_for


def test_applied_stamp_follows_the_streamed_commands(rig: Rig) -> None:
    c = rig.console
    s = c.state()
    assert s.operator_sent_stamp == 0.0 and s.operator_applied_stamp == 0.0  # none applied yet
    assert c.lease("acquire").accepted
    start = time.monotonic()
    c.stream((0.0, 0.0, 0.0))  # 50 Hz, each command stamped with time.monotonic() at its put
    assert wait_for(lambda: c.state().operator_sent_stamp >= start, 2.0)
    n = len(c.states)

    def pairs_now() -> set[tuple[float, float]]:
        return {
            (m.operator_sent_stamp, m.operator_applied_stamp)
            for _, m in c.states[n:]
            if m.operator_sent_stamp > 0.0
        }

    # The fields advance: distinct commands, sent and applied both increasing (about 50 a
    # second; a busy machine may take longer to show 20).
    assert wait_for(lambda: len(pairs_now()) >= 20, 60.0), pairs_now()
    last_put = c.stop_stream()
    seen = [m for _, m in c.states[n:] if m.operator_sent_stamp > 0.0]
    pairs = sorted({(m.operator_sent_stamp, m.operator_applied_stamp) for m in seen})
    sent = [p[0] for p in pairs]
    applied = [p[1] for p in pairs]
    assert applied == sorted(applied) and len(set(applied)) == len(applied)
    assert start <= sent[0] and sent[-1] <= last_put
    lat = [a - s for s, a in pairs]
    print(f"command -> applied: max {max(lat) * 1e3:.2f} ms over {len(lat)} commands")
    # Applied after it was sent, on the same clock (a stamp of another clock would be hours
    # off); how soon is a benchmark's figure (bench/), not a test's.
    assert all(0.0 <= x < 1.0 for x in lat), lat
    # Each state's pair is one command: the applied tick is at or before the state's own tick.
    for m in seen:
        assert m.operator_applied_stamp <= m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 + 1e-9
