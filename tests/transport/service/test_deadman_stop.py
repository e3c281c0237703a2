"""The deadman through the real service on loopback: the operator's last sample, then silence.

The base and tool commands of the state stream are zero within ``operator_timeout + 0.5 s`` of
the last sample (the controller's bound, ``controller.deadman.STOP_WITHIN``); an approach is
hold-to-run; in contact, silence past ``operator_lost_after`` retracts the tool. The rig runs in
this process, so the states' stamps (the controller's monotonic clock) and the console's put
times are on one clock.
"""

from __future__ import annotations

import threading
import time
from typing import Any

import numpy as np

from analysis.run_log import unpack_raw_truth
from controller.deadman import STOP_WITHIN
from tests.transport.service.service_rig import (
    ROBOT,
    Console,
    Rig,
    base_command_of,
    into_contact,
    wait_for,
)
from transport.wire import codec, keys, operator_messages
from transport.wire import msgtypes as t
from transport.wire.geometry import seconds

TOOL = (0.03, 0.0)  # along the pipe's circumference [m/s]
BASE = (0.0, 0.05, 0.0)  # along the pipe [m/s]


class ToolAndBaseStream:
    """The console's operator stream at 50 Hz with a tool velocity too (the rig's own stream
    sends the base only); ``stop`` returns when its last sample was put."""

    def __init__(self, c: Console) -> None:
        self.c, self.last_put = c, 0.0
        self._halt = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        c = self.c
        while not self._halt.wait(0.02):
            c.seq += 1
            put = time.monotonic()
            msg = operator_messages.operator_command_to_msg(
                TOOL, BASE, stamp=put, seq=c.seq, console_id=c.id
            )
            if hasattr(msg, "lease_token"):
                msg.lease_token = c.token
            c.pub.put(codec.encode(msg))
            self.last_put = put

    def stop(self) -> float:
        self._halt.set()
        self._thread.join()
        return self.last_put


def stamped_states(c: Console, after: float) -> list[tuple[float, Any]]:
    """(the controller's stamp [s], state) of the states stamped after ``after``."""
    states = [(seconds(m.header.stamp), m) for _, m in list(c.states)]
    return [(s, m) for s, m in states if s > after]


def tool_command_of(s: Any) -> np.ndarray:
    """The tool's tangential command (x, y) [m/s] of a ControllerState."""
    return np.array((s.tool_twist.linear.x, s.tool_twist.linear.y))


def test_silence_zeroes_the_base_and_tool_commands_within_the_timeout_and_half_a_second(
    rig: Rig,
) -> None:
    c, params = rig.console, rig.target.loop.tracker.params
    into_contact(c)
    c.stop_stream()
    stream = ToolAndBaseStream(c)
    moving = lambda: (  # noqa: E731
        abs(c.state().base_command.linear.y - BASE[1]) < 1e-3
        and abs(c.state().tool_twist.linear.x - TOOL[0]) < 1e-3
    )
    try:
        assert wait_for(moving, 30.0), (c.state().mode, c.events[-5:])
    finally:
        last = stream.stop()
    deadline = last + params.operator_timeout + STOP_WITHIN
    assert wait_for(lambda: bool(stamped_states(c, deadline + 0.2)), 30.0)
    after = stamped_states(c, last)
    zero_at = next(s for s, m in after if not base_command_of(m).any())
    print(f"base and tool commands zero {zero_at - last:.3f} s after the last operator sample")
    for stamp, m in after:
        if stamp >= deadline:
            assert not base_command_of(m).any(), (stamp - last, base_command_of(m))
            assert not tool_command_of(m).any(), (stamp - last, tool_command_of(m))
            assert not np.asarray(m.joint_velocity_command[:3]).any()
    stale = [m for s, m in after if "stale_input" in m.flags]
    assert stale and all(m.mode == "teleop" for m in stale if seconds(m.header.stamp) < deadline)


def test_silence_in_contact_past_operator_lost_after_retracts_the_tool(rig: Rig) -> None:
    c, params = rig.console, rig.target.loop.tracker.params
    into_contact(c)
    c.stream(BASE)
    assert wait_for(lambda: abs(c.state().base_command.linear.y - BASE[1]) < 1e-3, 3.0)
    last = c.stop_stream()
    assert wait_for(lambda: c.state().mode == "retract", params.operator_lost_after + 2.0), (
        c.state().mode,
        c.events[-5:],
    )
    after = stamped_states(c, last)
    retract_at = next(s for s, m in after if m.mode == "retract")
    pressing = [m for s, m in after if s < last + params.operator_lost_after - 0.05]
    print(f"retract {retract_at - last:.3f} s after the last operator sample")
    assert pressing and all(m.mode == "teleop" and m.press_force > 5.0 for m in pressing)
    assert last + params.operator_lost_after < retract_at < last + params.operator_lost_after + 0.2
    assert wait_for(lambda: any("operator lost" in e and "retract" in e for e in c.events), 1.0)
    assert wait_for(lambda: any("retracted; idle" in e for e in c.events), 5.0), c.events[-5:]
    assert wait_for(lambda: c.state().mode == "idle", 1.0)
    assert unpack_raw_truth(rig.target.sim.truth())["pad_surface"] < 0  # off every surface


def test_an_approach_pauses_without_the_operator_and_is_given_up(rig: Rig) -> None:
    c, params = rig.console, rig.target.loop.tracker.params
    assert c.lease("acquire").accepted
    assert c.mode("tare").accepted
    c.stream((0.0, 0.0, 0.0))
    assert wait_for(lambda: any("tare: sensor bias" in e for e in c.events), 5.0), c.events
    assert c.mode("approach").accepted
    assert wait_for(lambda: c.state().mode == "approach", 2.0)
    last = c.stop_stream()
    assert wait_for(lambda: c.state().mode == "idle", params.operator_lost_after + 2.0)
    after = stamped_states(c, last + params.operator_timeout)
    paused = [m for s, m in after if m.mode == "approach"]
    assert paused and all(m.tool_twist.linear.z == 0.0 for m in paused)
    assert wait_for(lambda: any("approach given up: operator lost" in e for e in c.events), 1.0)


def test_a_safety_limit_sent_inside_a_table_is_refused_as_start_only(rig: Rig) -> None:
    """``contact = { force_limit = 30.0 }`` is one TOML value under the key ``contact``: it sets
    ``contact.force_limit`` all the same, so it is refused like the dotted key."""
    c = rig.console
    assert c.lease("acquire").accepted
    before = rig.target.loop.tracker.params
    for key, table, locked in (
        ("contact", "{ force_limit = 30.0 }", "contact.force_limit"),
        ("stop", "{ deceleration = 4.0 }", "stop.deceleration"),
        ("base", "{ max_velocity = [0.1, 0.1, 0.1] }", "base.max_velocity"),
    ):
        msg = operator_messages.parameter_change_to_msg(
            {key: 0.0}, stamp=time.monotonic(), seq=0, console_id=c.id
        )
        msg.values_toml = [table]
        if hasattr(msg, "lease_token"):
            msg.lease_token = c.token
        reply = c.query(keys.params(ROBOT), msg, t.PARAMETER_REPLY)
        assert not reply.accepted and "set at start only" in reply.reason, reply.reason
        assert locked in reply.reason, reply.reason
    assert rig.target.loop.tracker.params == before
