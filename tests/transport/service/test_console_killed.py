"""A console process killed with SIGKILL while it drives the base: the controller's deadman
stops the robot, and the service keeps running."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from tests.transport.service.service_rig import (
    REPO,
    ROBOT,
    Rig,
    assert_alive,
    base_command_of,
    wait_for,
)

CONSOLE_SCRIPT = textwrap.dedent(
    """
    import sys, time
    from transport.wire import codec, keys, operator_messages, qos
    from transport.wire import msgtypes as t
    from transport.wire.session import open_session

    endpoint, robot, cid = sys.argv[1:4]
    s = open_session(connect=[endpoint])

    def query(key, msg, reply_type):
        for _ in range(200):
            replies = list(s.get(key, payload=codec.encode(msg),
                                 encoding=codec.encoding_of(msg.__msgtype__), timeout=2.0))
            if replies:
                reply, reason = codec.decode_sample(replies[0].ok, reply_type)
                assert reply is not None and reply.accepted, (reason, reply)
                return reply
            time.sleep(0.02)
        raise SystemExit("no reply on " + key)

    pub = s.declare_publisher(keys.operator(robot),
                              encoding=codec.encoding_of(t.OPERATOR_COMMAND),
                              **qos.OPERATOR.publisher_options())
    seq = 0

    def send(base):
        global seq
        seq += 1
        msg = operator_messages.operator_command_to_msg(
            (0.0, 0.0), base, stamp=time.monotonic(), seq=seq, console_id=cid, lease_token=token)
        pub.put(codec.encode(msg))

    token = query(keys.lease(robot), operator_messages.lease_request_to_msg(
        "acquire", stamp=time.monotonic(), seq=0, console_id=cid), t.LEASE_REPLY).lease_token
    query(keys.mode(robot), operator_messages.mode_request_to_msg(
        "tare", stamp=time.monotonic(), seq=1, console_id=cid, lease_token=token), t.MODE_REPLY)
    next_t = time.monotonic()
    for _ in range(20):  # 0.4 s of zeros while the tare averages
        send((0.0, 0.0, 0.0))
        next_t += 0.02
        time.sleep(max(0.0, next_t - time.monotonic()))
    query(keys.mode(robot), operator_messages.mode_request_to_msg(
        "approach", stamp=time.monotonic(), seq=2, console_id=cid, lease_token=token), t.MODE_REPLY)
    print("streaming", flush=True)
    while True:  # 50 Hz until killed
        send((0.0, 0.05, 0.0))
        next_t += 0.02
        time.sleep(max(0.0, next_t - time.monotonic()))
    """
)


@pytest.fixture
def console_script(tmp_path: Path) -> Iterator[Path]:
    path = tmp_path / "kill_me_console.py"
    path.write_text(CONSOLE_SCRIPT)
    yield path


def test_a_killed_console_process_stops_the_base_within_the_deadman(
    rig: Rig, console_script: Path
) -> None:
    c = rig.console  # the watcher: its own session, never takes the lease
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]),
    }
    proc = subprocess.Popen(
        [sys.executable, str(console_script), rig.endpoint, ROBOT, "killme"],
        cwd=REPO,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        moving = lambda: (  # noqa: E731
            c.state().mode == "teleop" and c.state().base_command.linear.y > 0.04
        )
        if not wait_for(moving, 20.0):
            proc.kill()
            out, err = proc.communicate(timeout=5.0)
            pytest.fail(f"the console never moved the base: {out} {err} {c.events[-5:]}")
        assert c.status[-1].lease_holder == "killme"
        assert proc.poll() is None
        proc.send_signal(signal.SIGKILL)
        killed = time.monotonic()
        proc.wait(timeout=5.0)

        stopped = lambda: np.abs(base_command_of(c.state())).max() < 1e-3  # noqa: E731
        assert wait_for(stopped, 1.5)
        arrival = next(
            a for a, m in list(c.states) if a >= killed and np.abs(base_command_of(m)).max() < 1e-3
        )
        stop_time = arrival - killed
        after = [(a, m) for a, m in list(c.states) if a >= killed]
        peak = max(np.abs(base_command_of(m)).max() for _, m in after)
        print(f"base command below 1e-3 {stop_time:.3f} s after SIGKILL (peak {peak:.4f} m/s)")
        assert stop_time < 1.0
        assert peak <= 0.05 + 1e-3  # it only ramps down
        # The deadman stopped it, in teleop; 1 s after the last input (``operator_lost_after``)
        # the controller may also have retracted, on a loaded machine before this looks.
        s = next(m for a, m in after if np.abs(base_command_of(m)).max() < 1e-3)
        assert s.mode == "teleop" and "stale_input" in s.flags
        assert np.allclose(s.joint_velocity_command[:3], 0.0, atol=1e-3)
        assert_alive(rig, c)
        later = [m for a, m in list(c.states) if a >= arrival]
        assert all(np.abs(base_command_of(m)).max() < 1e-3 for m in later)  # stays stopped
        assert {m.mode for m in later} <= {"teleop", "retract"}
        if any(m.mode == "retract" for m in later):
            assert any("operator lost" in text for text in list(c.events)), c.events[-5:]
        assert wait_for(lambda: c.status[-1].lease_holder == "", 1.5)  # silent holder: expired
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
