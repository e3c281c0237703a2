"""The operator's authority cannot be borrowed: another Zenoh session using the holder's display
name (the one the status broadcasts), with any seq up to 2^64 − 1, any or no token, gets nothing,
and the holder keeps control with its commands flowing into the loop; a latched E-stop is reset
only by the console that pressed it (in-process service on real Zenoh loopback, real MuJoCo
world)."""

from __future__ import annotations

import secrets
import time

from tests.transport.service.service_rig import Console, Rig, wait_for
from transport.service.lease import Lease
from transport.wire import codec, keys, operator_messages, qos
from transport.wire import msgtypes as t

UINT64_MAX = 2**64 - 1


def _borrowed(intruder: Console, holder_token: str) -> list[str]:
    """Everything a second session can try under the holder's name; the reasons it got."""
    reasons: list[str] = []
    wrong = secrets.token_hex(16)  # the right shape, not the lease's
    for token in ("", wrong):
        intruder.token = token
        # Operator commands, the largest seq first: none may reach the holder's order.
        for seq in (UINT64_MAX, UINT64_MAX - 1, 1, 10**9):
            msg = operator_messages.operator_command_to_msg(
                (0.05, 0.0),
                (0.5, 0.0, 0.0),
                stamp=time.monotonic(),
                seq=seq,
                console_id=intruder.id,
                lease_token=token,
            )
            intruder.pub.put(codec.encode(msg))
        for action in ("renew", "release", "acquire"):
            reply = intruder.lease(action)
            assert not reply.accepted, (action, token != "", reply)
            assert reply.lease_token == "", action
            reasons.append(reply.reason)
            intruder.token = token  # lease() forgets a refused token: keep trying it
        for request in ("approach", "reset", "stop", "teleop", "tare"):
            reply = intruder.mode(request)
            assert not reply.accepted, (request, reply)
            reasons.append(reply.reason)
        reply = intruder.params({"force_setpoint": 20.0})
        assert not reply.accepted
        reasons.append(reply.reason)
        intruder.trajectory()
    assert all(holder_token not in r for r in reasons)
    return reasons


def test_the_holders_name_borrows_nothing_and_its_commands_keep_flowing(rig: Rig) -> None:
    c1 = rig.console
    reply = c1.lease("acquire")
    assert reply.accepted and reply.holder == "c1"
    assert len(reply.lease_token) == 32 and reply.lease_id and reply.lease_id != reply.lease_token
    token, lease_id = c1.token, reply.lease_id
    c1.stream((0.0, 0.02, 0.0))
    assert wait_for(lambda: c1.state().operator_base_command.linear.y == 0.02, 2.0)
    assert wait_for(lambda: c1.status[-1].lease_id == lease_id, 1.0)
    st = c1.status[-1]
    assert st.lease_holder == "c1" and token not in (st.lease_holder, st.lease_id)
    before = rig.service.status.refusals()

    intruder = rig.open_console("c1")  # a second session, the holder's broadcast name
    reasons = _borrowed(intruder, token)
    assert all("does not hold the lease" in r for r in reasons), reasons
    assert all("held by console 'c1'" in r for r in reasons), reasons
    end = time.monotonic()

    # The holder kept the lease: the same lease id, its renewals and parameters accepted ...
    assert rig.service.lease.lease_id() == lease_id
    assert wait_for(lambda: c1.status[-1].lease_id == lease_id, 1.0)
    assert c1.lease("renew").accepted and c1.token == token
    assert c1.params({"force_setpoint": 20.0}).accepted
    # ... and its commands keep reaching the loop: newer stamps applied, its own base command.
    assert wait_for(lambda: c1.state().operator_sent_stamp > end + 0.2, 2.0)
    assert c1.state().operator_base_command.linear.y == 0.02
    assert c1.state().mode == "idle"
    after = rig.service.status.refusals()
    # The operator commands refused by the lease; not one counted against the holder's order.
    # The stream keeps the newest sample only (qos.OPERATOR, a RingChannel(1)): of each burst of
    # four a loaded reader may see just the last, so at least one refusal per burst.
    refused = before.get("lease", 0) + 2
    assert wait_for(lambda: rig.service.status.refusals().get("lease", 0) >= refused, 2.0)
    assert after.get("sequence", 0) == before.get("sequence", 0)
    assert wait_for(
        lambda: sum("trajectory refused: console 'c1' does not hold" in e for e in c1.events) >= 2,
        2.0,
    )
    assert not any("trajectory set" in e for e in c1.events)
    assert all(token not in e for e in c1.events)


def test_a_console_restarted_without_its_token_waits_for_the_expiry(rig: Rig) -> None:
    c1 = rig.console
    assert c1.lease("acquire").accepted
    c1.stream((0.0, 0.0, 0.0))
    restarted = rig.open_console("c1")  # the same name, a new process: no token
    reply = restarted.lease("acquire")
    assert not reply.accepted and "held by console 'c1'" in reply.reason
    c1.stop_stream()  # the old process goes silent
    assert wait_for(lambda: rig.service.lease.holder() == "", 2.5)
    reply = restarted.lease("acquire")
    assert reply.accepted and reply.lease_token and restarted.token == reply.lease_token
    # The old token belongs to a lease that is gone.
    c1.send((0.0, 0.0, 0.0))
    assert not c1.lease("renew").accepted


def test_only_the_console_that_pressed_the_estop_resets_it(rig: Rig) -> None:
    c1 = rig.console
    assert c1.lease("acquire").accepted
    c1.stream((0.0, 0.0, 0.0))
    c2 = rig.open_console("c2")
    reply = c2.mode("estop")  # anyone may stop, without the lease
    assert reply.accepted
    assert wait_for(lambda: c1.state().mode == "stopped", 1.0)

    # The holder did not press it: refused, the robot stays stopped.
    reply = c1.mode("reset")
    assert not reply.accepted and "did not press" in reply.reason, reply
    assert "E-stop by console 'c2'" in reply.reason and "omnisurf reset --robot" in reply.reason
    # A session naming itself c2, with a secret of its own, takes the lease: still not its stop.
    c1.stream((0.0, 0.0, 0.0))
    intruder = rig.open_console("c2")
    assert not intruder.mode("reset").accepted  # no token
    c1.stop_stream()
    assert c1.lease("release").accepted
    assert intruder.lease("acquire").accepted
    reply = intruder.mode("reset")
    assert not reply.accepted and "did not press" in reply.reason
    assert intruder.lease("release").accepted
    time.sleep(0.1)
    assert c1.state().mode == "stopped"

    # The presser, taking the lease, resets it.
    reply = c2.mode("reset")
    assert not reply.accepted and "does not hold the lease" in reply.reason  # lease first
    assert c2.lease("acquire").accepted
    reply = c2.mode("reset")
    assert reply.accepted and reply.reason == "", reply
    assert wait_for(lambda: c1.state().mode == "idle", 1.0)
    assert c1.state().fault == "none"

    # Two pressers: each withdraws its own press; the last one resets.
    c2.stream((0.0, 0.0, 0.0))
    assert c1.mode("estop").accepted and c2.mode("estop").accepted
    assert wait_for(lambda: c1.state().mode == "stopped", 1.0)
    reply = c2.mode("reset")
    assert not reply.accepted and "withdrawn" in reply.reason and "'c1'" in reply.reason
    c2.stop_stream()
    assert c2.lease("release").accepted
    assert c1.lease("acquire").accepted
    assert c1.mode("reset").accepted
    assert wait_for(lambda: c1.state().mode == "idle", 1.0)


def test_a_lease_token_is_never_in_a_status_event_or_refusal(rig: Rig) -> None:
    c1 = rig.console
    assert c1.lease("acquire").accepted
    token = c1.token
    c1.stream((0.0, 0.0, 0.0))
    c2 = rig.open_console("c2")
    msg = operator_messages.trajectory_request_msg(
        "raster", 9.0, stamp=time.monotonic(), seq=1, console_id="c1", lease_token=token[:-1]
    )
    c2.session.put(
        keys.trajectory("svc"),
        codec.encode(msg),
        encoding=codec.encoding_of(t.TRAJECTORY_REQUEST),
        **qos.TRAJECTORY.put_options(),
    )
    assert wait_for(lambda: any("trajectory refused" in e for e in c1.events), 2.0)
    n = len(c1.status)
    assert wait_for(lambda: len(c1.status) >= n + 3, 2.0)
    for st in c1.status[n:]:
        assert token not in (st.lease_holder, st.lease_id, st.controller_id)
    assert all(token not in e and token[:-1] not in e for e in c1.events)


def test_the_lease_alone_compares_tokens_never_names() -> None:
    lease = Lease(1.0, clock=lambda: 0.0)
    granted = lease.request("acquire", "op", console_secret="s" * 16, now=0.0)
    assert granted.accepted and granted.holder == "op" and len(granted.token) == 32
    assert lease.holder_secret(now=0.1) == "s" * 16
    for token in ("", "op", granted.token[:-1] + "x", granted.token.upper()):
        reason, lease_id = lease.check(token, "op", now=0.2)
        assert reason and lease_id == "" and granted.token not in reason
        assert not lease.request("renew", "op", token, now=0.2).accepted
        assert not lease.request("release", "op", token, now=0.2).accepted
        assert not lease.request("acquire", "op", token, now=0.2).accepted
    assert lease.check(granted.token, "anyone", now=0.3) == ("", granted.lease_id)
    again = lease.request("acquire", "op", granted.token, now=0.4)  # the holder keeps its lease
    assert again.token == granted.token and again.lease_id == granted.lease_id
    assert lease.request("release", "op", granted.token, now=0.5).accepted
    fresh = lease.request("acquire", "op", now=0.6)
    assert fresh.token != granted.token and fresh.lease_id != granted.lease_id
