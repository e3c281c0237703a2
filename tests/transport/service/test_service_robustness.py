"""The controller service against hostile and broken input, over real Zenoh on loopback with the
real MuJoCo world: junk on every key it subscribes to or answers, bad operator commands from the
lease holder in contact (a console killed mid-stream: test_console_killed.py)."""

from __future__ import annotations

import logging
import math
import time
from typing import Any

import numpy as np
import pytest
import zenoh

from controller.raster import RasterParams
from tests.transport.service.service_rig import (
    ROBOT,
    Rig,
    assert_alive,
    base_command_of,
    into_contact,
    states_since,
    wait_for,
)
from transport.service import operator_requests
from transport.wire import codec, keys, operator_messages, qos
from transport.wire import msgtypes as t
from transport.wire.geometry import header
from transport.wire.msgtypes import msg_class
from transport.wire.validate import max_size

INTRUDER = "intruder"
N_RANDOM = 50  # random payloads per key


# --- helpers --------------------------------------------------------------------------------


def _junk(rng: np.random.Generator, valid: bytes, n: int = N_RANDOM) -> list[bytes]:
    """``n`` random payloads: pure noise, a CDR header then noise, and bit-flipped ``valid``."""
    out: list[bytes] = []
    for i in range(n):
        noise = rng.integers(0, 256, int(rng.integers(0, 700)), dtype=np.uint8).tobytes()
        if i % 3 == 0:
            out.append(noise)
        elif i % 3 == 1:
            out.append(codec.CDR_LE_HEADER + noise)
        else:
            flipped = bytearray(valid)
            for _ in range(int(rng.integers(1, 4))):
                pos = int(rng.integers(4, len(flipped)))  # keep the header: reach the decoder
                flipped[pos] ^= 1 << int(rng.integers(0, 8))
            out.append(bytes(flipped))
    return out


def _truncated(valid: bytes) -> list[bytes]:
    return [valid[:0], valid[:3], valid[:4], valid[: len(valid) // 2], valid[:-1]]


def _oversized(valid: bytes, type_name: str) -> bytes:
    """A valid payload followed by zeros, one byte past the type's size limit."""
    return valid + bytes(max_size(type_name) + 1 - len(valid))


def _operator(
    seq: int,
    base: tuple[float, float, float],
    console: str,
    tool: tuple[float, float] = (0, 0),
    token: str = "",
) -> Any:
    """An OperatorCommand (the builder passes NaN and inf through: only the receiver checks)."""
    return operator_messages.operator_command_to_msg(
        tool, base, stamp=time.monotonic(), seq=seq, console_id=console, lease_token=token
    )


def _get(session: zenoh.Session, key: str, payload: bytes, encoding: str | None) -> list[Any]:
    """Every reply (ok or error) to one query; [] when none came within 2 s."""
    opts: dict[str, Any] = {"payload": payload, "timeout": 2.0}
    if encoding is not None:
        opts["encoding"] = encoding
    return list(session.get(key, **opts))


def _reply_of(replies: list[Any], reply_type: str) -> Any:
    assert len(replies) == 1, f"{len(replies)} replies"
    assert replies[0].ok is not None, f"error reply: {replies[0].err}"
    msg, reason = codec.decode_sample(replies[0].ok, reply_type)
    assert msg is not None, reason
    return msg


def _no_service_errors(caplog: pytest.LogCaptureFixture) -> None:
    bad = [
        r.getMessage()
        for r in caplog.records
        if r.levelno >= logging.WARNING and r.name.startswith(("transport", "controller"))
    ]
    assert not bad, bad


def _refused(rig: Rig) -> dict[str, int]:
    return rig.service.status.refusals()


# --- 1. junk on every key -------------------------------------------------------------------


def test_junk_on_every_key_is_refused_counted_and_harmless(
    rig: Rig, caplog: pytest.LogCaptureFixture
) -> None:
    caplog.set_level(logging.WARNING)
    c = rig.console
    s = c.session
    rng = np.random.default_rng(20240607)
    assert c.lease("acquire").accepted
    c.stream((0.0, 0.0, 0.0))  # the holder keeps the lease through all of it
    assert wait_for(lambda: c.status[-1].lease_holder == "c1", 1.0)
    params_before = c.description().params_toml
    start = time.monotonic()
    now = time.monotonic()

    # Valid messages of each key, from a console without the lease.
    op_valid = codec.encode(_operator(1, (0.5, 0.0, 0.0), INTRUDER))
    mode_valid = codec.encode(
        operator_messages.mode_request_to_msg("approach", stamp=now, seq=1, console_id=INTRUDER)
    )
    lease_valid = codec.encode(
        operator_messages.lease_request_to_msg("acquire", stamp=now, seq=0, console_id=INTRUDER)
    )
    params_valid = codec.encode(
        operator_messages.parameter_change_to_msg(
            {"force_setpoint": 20.0}, stamp=now, seq=0, console_id=INTRUDER
        )
    )
    traj = RasterParams(width=0.2, step_over=0.03, passes=4, speed=0.05)
    traj_valid = codec.encode(
        operator_requests.trajectory_request_to_msg(traj, stamp=now, seq=0, console_id=INTRUDER)
    )
    enc = codec.encoding_of

    # --- cmd/operator (subscriber) ---
    pub = s.declare_publisher(
        keys.operator(ROBOT), congestion_control=zenoh.CongestionControl.BLOCK
    )
    before = _refused(rig)
    sent: list[tuple[bytes, str | None]] = [(p, None) for p in _junk(rng, op_valid)]
    sent += [(p, enc(t.OPERATOR_COMMAND)) for p in _truncated(op_valid)]
    sent += [(_oversized(op_valid, t.OPERATOR_COMMAND), enc(t.OPERATOR_COMMAND))]
    sent += [(mode_valid, enc(t.MODE_REQUEST)), (lease_valid, None)]  # the wrong type
    for payload, encoding in sent:
        if encoding is None:
            pub.put(payload)
        else:
            s.put(keys.operator(ROBOT), payload, encoding=encoding)
        time.sleep(0.001)
    n_op = len(sent)
    total = lambda: sum(_refused(rig).values()) - sum(before.values())  # noqa: E731
    assert wait_for(lambda: total() == n_op, 3.0), (total(), n_op, _refused(rig))
    op_counts = {k: v - before.get(k, 0) for k, v in _refused(rig).items()}
    assert op_counts.get("decode", 0) >= n_op - 20  # bit flips may decode: then "lease"
    assert set(op_counts) <= {"decode", "lease"}, op_counts
    _, reasons = rig.service.gate.snapshot()
    assert reasons["decode"]
    pub.undeclare()

    # --- queryables: cmd/mode, cmd/params, cmd/lease answer every query with a refusal ---
    answered: dict[str, int] = {}
    queried = {
        "mode": (mode_valid, t.MODE_REQUEST, t.MODE_REPLY, lease_valid, t.LEASE_REQUEST),
        "params": (params_valid, t.PARAMETER_CHANGE, t.PARAMETER_REPLY, mode_valid, t.MODE_REQUEST),
        "lease": (lease_valid, t.LEASE_REQUEST, t.LEASE_REPLY, params_valid, t.PARAMETER_CHANGE),
    }
    for name, (valid, req_type, reply_type, wrong, wrong_type) in queried.items():
        key = getattr(keys, name)(ROBOT)
        cases: list[tuple[bytes, str | None, str]] = [(p, None, "") for p in _junk(rng, valid)]
        cases += [(p, enc(req_type), req_type) for p in _truncated(valid)]
        cases += [(_oversized(valid, req_type), enc(req_type), f"at most {max_size(req_type)}")]
        cases += [(wrong, enc(wrong_type), "wrong type"), (valid, enc(req_type), "console")]
        for payload, encoding, words in cases:
            reply = _reply_of(_get(s, key, payload, encoding), reply_type)
            assert not reply.accepted and reply.reason, (name, reply)
            assert words.lower() in reply.reason.lower(), (name, words, reply.reason)
            if name == "mode":
                assert reply.mode == "idle"
            if name == "lease":
                assert reply.holder == "c1"
        answered[name] = len(cases)

    # The holder's own bad parameter values: refused with the reason, nothing changes.
    for bad, words in (
        ({"force_setpoint": math.nan}, "force_setpoint"),
        ({"force_setpoint": math.inf}, "force_setpoint"),
        ({"force_setpoint": 1e6}, "force_setpoint"),
        ({"operator_timeout": 1e9}, "operator_timeout"),
        ({"admittance": 1.0}, "admittance"),
        ({"dt": 0.001}, "dt"),
    ):
        reply = c.params(bad)
        assert not reply.accepted and words in reply.reason, (bad, reply.reason)
    # Values that are not TOML, keys that are not dotted names: refused at decode.
    for keys_, values in ((["force_setpoint"], ["1 2"]), (["Force-Setpoint"], ["20.0"])):
        msg = msg_class(t.PARAMETER_CHANGE)(
            header=header(time.monotonic()),
            seq=0,
            keys=keys_,
            values_toml=values,
            console_id="c1",
            lease_token=c.token,
        )
        reply = _reply_of(_get(s, keys.params(ROBOT), codec.encode(msg), None), t.PARAMETER_REPLY)
        assert not reply.accepted and reply.reason
    # An unknown mode request from the holder.
    msg = operator_messages.mode_request_to_msg(
        "approach", stamp=time.monotonic(), seq=99, console_id="c1"
    )
    msg.request = "fly"
    reply = _reply_of(_get(s, keys.mode(ROBOT), codec.encode(msg), None), t.MODE_REPLY)
    assert not reply.accepted and "request = 'fly'" in reply.reason and reply.mode == "idle"

    # --- description: answers any payload with the description ---
    desc_cases = _junk(rng, mode_valid) + _truncated(mode_valid) + [mode_valid]
    desc_cases.append(bytes(max_size(t.ROBOT_DESCRIPTION) + 1))
    for payload in desc_cases:
        d = _reply_of(_get(s, keys.description(ROBOT), payload, None), t.ROBOT_DESCRIPTION)
        assert d.robot == ROBOT and "<mujoco" in d.mjcf
    answered["description"] = len(desc_cases)
    assert d.params_toml == params_before

    # --- cmd/trajectory (subscriber): every refusal is a warn event ---
    n_events = len(c.events)
    bad_trajectories: list[tuple[bytes, str | None]] = [(p, None) for p in _junk(rng, traj_valid)]
    bad_trajectories += [(p, enc(t.TRAJECTORY_REQUEST)) for p in _truncated(traj_valid)]
    bad_trajectories += [(_oversized(traj_valid, t.TRAJECTORY_REQUEST), None)]
    bad_trajectories += [(mode_valid, enc(t.MODE_REQUEST)), (traj_valid, None)]  # not holder
    for speed, passes in ((math.nan, 4), (math.inf, 4), (1e6, 4), (0.05, 0), (-0.05, 4)):
        msg = operator_requests.trajectory_request_to_msg(
            traj, stamp=time.monotonic(), seq=0, console_id="c1"
        )
        msg.speed, msg.passes, msg.lease_token = speed, passes, c.token
        bad_trajectories.append((codec.encode(msg), None))  # the holder's absurd ones
    for payload, encoding in bad_trajectories:
        opts = {} if encoding is None else {"encoding": encoding}
        s.put(keys.trajectory(ROBOT), payload, **opts, **qos.TRAJECTORY.put_options())
        time.sleep(0.001)

    def refusals() -> list[str]:
        new = c.events[n_events:]
        return [e for e in new if "trajectory refused" in e or "(console 'c1')" in e]

    assert wait_for(lambda: len(refusals()) == len(bad_trajectories), 3.0), (
        len(refusals()),
        len(bad_trajectories),
        c.events[n_events:][-5:],
    )
    assert not any("trajectory set" in e for e in c.events)

    # --- the robot stayed safe, the service runs on ---
    states = states_since(c, start)
    assert len(states) >= 10  # the whole barrage takes under a second
    assert {m.mode for m in states} == {"idle"}, {m.mode for m in states}
    assert max(np.abs(base_command_of(m)).max() for m in states) == 0.0
    assert all(m.fault == "none" for m in states)
    assert c.description().params_toml == params_before
    assert c.status[-1].lease_holder == "c1"
    hz = assert_alive(rig, c)
    assert wait_for(lambda: c.status[-1].operator_refused == sum(_refused(rig).values()), 1.0)
    assert wait_for(lambda: any("operator commands refused (decode)" in e for e in c.events), 2.0)
    _no_service_errors(caplog)
    print(
        f"operator refusals {op_counts} of {n_op} sent; queries answered with a refusal "
        f"{answered}; trajectory refusals {len(refusals())}; status operator_refused "
        f"{c.status[-1].operator_refused}; state {hz:.0f} Hz afterwards"
    )


# --- 1b. bad operator commands from the lease holder, in contact ------------------------------


def test_bad_operator_commands_from_the_holder_are_refused_in_teleop(
    rig: Rig, caplog: pytest.LogCaptureFixture
) -> None:
    caplog.set_level(logging.WARNING)
    c = rig.console
    into_contact(c)  # lease held, in teleop, streaming a zero base command
    c.stop_stream()  # from here this thread numbers c1's commands itself
    before = _refused(rig)
    start = time.monotonic()
    absurd: list[tuple[tuple[float, float, float], tuple[float, float]]] = []
    for v in (math.nan, math.inf, -math.inf, 1e6, -1e6, 1e300):
        absurd += [((v, 0.0, 0.0), (0.0, 0.0)), ((0.0, v, 0.0), (0.0, 0.0))]
        absurd += [((0.0, 0.0, v), (0.0, 0.0)), ((0.0, 0.0, 0.0), (v, 0.0))]
    # One publisher that never drops (the console's own drops under load would turn a "replay"
    # into a first delivery): the valid and the bad commands arrive in the order sent.
    pub = c.session.declare_publisher(
        keys.operator(ROBOT),
        encoding=codec.encoding_of(t.OPERATOR_COMMAND),
        congestion_control=zenoh.CongestionControl.BLOCK,
    )
    n_seq = 0
    for i, (base, tool) in enumerate(absurd):
        c.seq += 1  # valid: keeps the input fresh and the lease held
        pub.put(codec.encode(_operator(c.seq, (0.0, 0.0, 0.0), "c1", token=c.token)))
        pub.put(codec.encode(_operator(c.seq + 1000 + i, base, "c1", tool, c.token)))
        replay = (c.seq, c.seq - 3, 0)[i % 3]  # repeated, reordered, a restarted console
        pub.put(codec.encode(_operator(replay, (0.5, 0.0, 0.0), "c1", (0.05, 0.0), c.token)))
        n_seq += 1
        time.sleep(0.02)
    pub.undeclare()
    n_bad = len(absurd)
    diff = lambda: {k: v - before.get(k, 0) for k, v in _refused(rig).items()}  # noqa: E731
    expected = {"decode": n_bad, "sequence": n_seq}
    assert wait_for(lambda: {k: v for k, v in diff().items() if v} == expected, 2.0), diff()
    _, reasons = rig.service.gate.snapshot()
    assert "not after" in reasons["sequence"] and "replayed" in reasons["sequence"]

    c.stream((0.0, 0.0, 0.0))
    time.sleep(0.2)
    states = states_since(c, start)
    assert {m.mode for m in states} == {"teleop"}, {m.mode for m in states}
    for m in states:
        base = base_command_of(m)
        assert np.isfinite(base).all() and np.abs(base).max() < 1e-3, base
        op = m.operator_base_command
        assert (op.linear.x, op.linear.y, op.angular.z) == (0.0, 0.0, 0.0)
        assert np.isfinite(np.asarray(m.joint_velocity_command)).all()
        assert abs(m.tool_twist.linear.x) < 0.02 and abs(m.tool_twist.linear.y) < 0.02
    assert wait_for(lambda: c.status[-1].operator_refused == sum(_refused(rig).values()), 1.0)
    assert_alive(rig, c)
    # ... and still obeys the holder.
    c.stream((0.0, 0.05, 0.0))
    assert wait_for(lambda: abs(c.state().base_command.linear.y - 0.05) < 0.003, 1.5)
    c.stream((0.0, 0.0, 0.0))
    _no_service_errors(caplog)
    print(f"refused from the holder in teleop: {diff()}")
