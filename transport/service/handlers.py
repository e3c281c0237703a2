"""What the controller service does with each incoming sample and query (Zenoh callbacks).

Every handler decodes with ``decode_safe`` (nothing from the network is trusted), checks the
lease by the command's ``lease_token`` (``transport.service.lease``; its ``console_id`` is only a
name to show), then hands the command to the loop's thread-safe ``submit_*`` methods; none waits
on the loop. Queries always get exactly one reply; a refusal says why and never holds a secret.
E-stop is accepted from any console, with or without the lease, and even while the service is
shutting down; its presser is remembered (``transport.service.stop_latch``), and a reset is the
service's decision (``ServiceContext.reset``): the presser, holding the lease, once the cause is
gone.

What is recorded is the bytes as received with every lease token and console secret in them
starred out (same length, so the CDR stays valid): a recording read while the controller runs
must not lend anyone the lease.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from controller.errors import ParameterError
from controller.loop import ControlLoop
from controller.modes import Mode, Request
from controller.params import ControllerParams, start_only_keys, with_overrides
from transport.service import operator_requests
from transport.service.lease import Lease
from transport.service.operator_gate import OperatorGate
from transport.service.stop_latch import StopLatch
from transport.wire import codec, controller_messages, keys, operator_messages, qos
from transport.wire import msgtypes as t
from transport.wire.errors import CodecError
from transport.wire.operator_messages import TARE
from transport.wire.params_toml import params_to_toml

log = logging.getLogger(__name__)

Emit = Callable[[str, str | None], None]  # (event text, level or None)


@dataclass
class ServiceContext:
    """What the handlers share with the service.

    Attributes:
        loop: the control loop commands go to.
        robot: the robot name of the keys.
        lease: who may command.
        gate: order, clock and refusal counts of operator commands.
        emit: publishes a ControllerEvent.
        mode: the mode of the last tick.
        stopping: true once the service is shutting down (only E-stop is still obeyed).
        stops: the presses of the latched stop.
        reset: a reset request from the lease holder, (its console secret, its display name):
            "" when the stop is reset (the loop is told), else why not (another console pressed
            it, the force is still over the limit, the robot fault still holds ...).
        record: told of each command that decoded, (``operator``, ``mode``, ``params`` or
            ``trajectory``, its bytes as received, secrets starred out), or None (not
            recording).
    """

    loop: ControlLoop
    robot: str
    lease: Lease
    gate: OperatorGate
    emit: Emit
    mode: Callable[[], Mode]
    stopping: Callable[[], bool]
    stops: StopLatch = field(default_factory=StopLatch)
    reset: Callable[[str, str], str] = lambda secret, who: ""
    record: Callable[[str, bytes], None] | None = None


class CommandHandlers:
    """The Zenoh callbacks of the command keys and the description queryable."""

    def __init__(self, ctx: ServiceContext, mjcf: str, scenario_toml: str) -> None:
        self.ctx = ctx
        self.mjcf = mjcf
        self.scenario_toml = scenario_toml
        self._params = ctx.loop.tracker.params
        self._params_lock = threading.Lock()

    @property
    def params(self) -> ControllerParams:
        """The parameters in force (or taking effect at the next tick)."""
        return self._params

    # --- samples ------------------------------------------------------------------------------

    def on_operator(self, sample: Any) -> None:
        """``cmd/operator``: checked, mapped onto the controller clock, handed to the loop."""
        ctx = self.ctx
        now = ctx.loop.clock()
        msg, reason = codec.decode_sample(sample, t.OPERATOR_COMMAND)
        if msg is not None and ctx.record is not None:
            ctx.record("operator", redacted(sample.payload.to_bytes(), msg.lease_token))
        if msg is None:
            ctx.gate.refuse("decode", reason)
        elif ctx.stopping():
            ctx.gate.refuse("shutdown", "the controller is shutting down")
        else:
            reason, lease_id = ctx.lease.check(msg.lease_token, msg.console_id, now)
            if reason:  # never reaches the gate: the lease's order and clock stay the holder's
                ctx.gate.refuse("lease", reason)
                return
            op, _ = ctx.gate.admit(msg, now, lease_id)
            if op is not None:
                ctx.loop.submit_operator(op)

    def on_trajectory(self, sample: Any) -> None:
        """``cmd/trajectory``: a put, so refusals come back as warn events."""
        ctx = self.ctx
        msg, reason = codec.decode_sample(sample, t.TRAJECTORY_REQUEST)
        if msg is not None and ctx.record is not None:
            ctx.record("trajectory", redacted(sample.payload.to_bytes(), msg.lease_token))
        if msg is None:
            ctx.emit(f"trajectory refused: {reason}", "warn")
            return
        if reason := self._refusal(msg):
            ctx.emit(f"trajectory refused: {reason}", "warn")
            return
        try:
            trajectory = operator_requests.msg_to_trajectory(msg)
        except CodecError as exc:
            ctx.emit(f"{exc} (console {msg.console_id!r})", "warn")
            return
        ctx.loop.submit_trajectory(trajectory)
        ctx.emit(f"trajectory set by console {msg.console_id!r}: {msg.kind}", "info")

    # --- queries ------------------------------------------------------------------------------

    def on_mode(self, query: Any) -> None:
        """``cmd/mode``: ModeRequest -> ModeReply (accepted: queued for the next tick)."""
        ctx = self.ctx
        msg, reason = codec.decode_safe(query.payload, t.MODE_REQUEST, query.encoding)
        self._record("mode", msg, query)
        accepted = False
        if msg is not None:
            request = operator_requests.msg_to_request(msg)
            if request is Request.ESTOP:
                # Remembered before the loop can stop: the reset must find its presser.
                ctx.stops.press(
                    f"E-stop by console {msg.console_id!r}", msg.console_secret, msg.console_id
                )
                ctx.loop.submit_request(Request.ESTOP)
                if not ctx.lease.holds(msg.lease_token):
                    ctx.emit(f"E-stop requested by console {msg.console_id!r}", "fault")
                accepted = True
            elif not (reason := self._refusal(msg)):
                if request == TARE:
                    ctx.loop.submit_tare()
                    accepted = True
                elif request is Request.RESET:
                    reason = ctx.reset(msg.console_secret, msg.console_id)
                    accepted = not reason  # the service told the loop, or why not
                else:
                    ctx.loop.submit_request(request)
                    accepted = True
        seq = int(msg.seq) if msg is not None else 0
        reply = operator_messages.mode_reply(seq, accepted, reason, str(ctx.mode()))
        _reply(query, self._key("mode"), reply, t.MODE_REPLY, qos.MODE)

    def on_params(self, query: Any) -> None:
        """``cmd/params``: ParameterChange -> ParameterReply; all or nothing."""
        msg, reason = codec.decode_safe(query.payload, t.PARAMETER_CHANGE, query.encoding)
        self._record("params", msg, query)
        if msg is not None and not (reason := self._refusal(msg)):
            reason = self._change_params(msg)
        reply = operator_messages.parameter_reply(not reason, reason)
        _reply(query, self._key("params"), reply, t.PARAMETER_REPLY, qos.PARAMS)

    def on_lease(self, query: Any) -> None:
        """``cmd/lease``: LeaseRequest -> LeaseReply."""
        ctx = self.ctx
        msg, reason = codec.decode_safe(query.payload, t.LEASE_REQUEST, query.encoding)
        if msg is None:
            holder, lease_id = ctx.lease.public()
            reply = operator_messages.lease_reply(
                False, reason, holder, lease_id=lease_id, stamp=ctx.loop.clock()
            )
        else:
            # A new lease has a new id: the gate starts its order and clock over by itself.
            decision = ctx.lease.request(
                msg.action, msg.console_id, msg.lease_token, msg.console_secret
            )
            reply = operator_messages.lease_reply(
                decision.accepted,
                decision.reason,
                decision.holder,
                lease_token=decision.token,
                lease_id=decision.lease_id,
                stamp=ctx.loop.clock(),  # after the decision: a later status shows it
            )
        _reply(query, self._key("lease"), reply, t.LEASE_REPLY, qos.LEASE)

    def on_description(self, query: Any) -> None:
        """``description``: the MJCF, the scenario and the parameters in force (any payload)."""
        reply = controller_messages.description_msg(
            stamp=self.ctx.loop.clock(),
            robot=self.ctx.robot,
            mjcf=self.mjcf,
            scenario_toml=self.scenario_toml,
            params_toml=params_to_toml(self._params),
        )
        _reply(query, self._key("description"), reply, t.ROBOT_DESCRIPTION, qos.DESCRIPTION)

    # --- helpers ------------------------------------------------------------------------------

    def _record(self, key: str, msg: Any, query: Any) -> None:
        if msg is not None and self.ctx.record is not None:
            secret = getattr(msg, "console_secret", "")
            self.ctx.record(key, redacted(query.payload.to_bytes(), msg.lease_token, secret))

    def _refusal(self, msg: Any) -> str:
        """ "" when the command's token is the lease's (renewed), else why not."""
        if self.ctx.stopping():
            return "the controller is shutting down: only E-stop is accepted"
        return self.ctx.lease.use(msg.lease_token, msg.console_id)

    def _change_params(self, msg: Any) -> str:
        try:
            overrides = operator_messages.msg_to_overrides(msg)
        except CodecError as exc:
            return str(exc)
        if locked := start_only_keys(overrides):
            return (
                f"{', '.join(locked)}: set at start only (a safety limit or the robot's period: "
                "the controller's --config or its scenario), never while it runs"
            )
        with self._params_lock:
            try:
                params = with_overrides(self._params, overrides)
            except (ParameterError, ValueError, TypeError) as exc:
                return str(exc)
            self._params = params
            self.ctx.loop.submit_params(params)
        changed = ", ".join(f"{k} = {v}" for k, v in zip(msg.keys, msg.values_toml, strict=True))
        self.ctx.emit(f"parameters changed by console {msg.console_id!r}: {changed}", "info")
        return ""

    def _key(self, name: str) -> str:
        return str(getattr(keys, name)(self.ctx.robot))


MIN_REDACTED = 16  # shorter strings are no secret of ours (tokens have 32, secrets >= 16)


def redacted(data: bytes, *secrets: str) -> bytes:
    """``data`` with each of ``secrets`` (of at least ``MIN_REDACTED`` characters) replaced by as
    many ``*``: the same length, so the CDR still decodes, with nothing left to borrow."""
    for secret in secrets:
        if len(secret) >= MIN_REDACTED:
            raw = secret.encode("utf-8")
            data = data.replace(raw, b"*" * len(raw))
    return data


def _reply(query: Any, key: str, reply: Any, type_name: str, stream: qos.StreamQos) -> None:
    """Answers on the queryable's own key (a query's key may hold wildcards)."""
    try:
        query.reply(
            key,
            codec.encode(reply),
            encoding=codec.encoding_of(type_name),
            **stream.reply_options(),
        )
    except Exception as exc:  # the querier left, the session closes: nothing to answer to
        log.warning("controller service: reply on %s failed: %s", key, exc)
