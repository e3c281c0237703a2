"""The mode state machine: idle → approach → in contact (teleoperated ⇄ automatic) → retract.

Pure: ``advance`` maps (state, what happened this tick) to the next state and the events it
raised. Faults and their reactions:

- force above ``force_limit`` (any mode) → protective retract, then ``STOPPED`` (latched);
- contact lost (the force below ``loss_force``, and not back to ``contact_force`` since) for
  longer than ``contact_loss_timeout`` → event, then re-approach or hold;
- E-stop → ``STOPPED`` at once (latched until reset);
- the operator lost (no operator input for ``operator_lost_after``, counted from the last sample
  or from the last mode change a request made, whichever is later) → an approach is given up
  (``IDLE``), a contact (teleop, auto, hold) is left (``RETRACT``); the retract runs on;
- stale operator input (shorter than that) and near-singularity are flags of the tracker, not
  modes: the tool and base commands stop at the deadman's deceleration and an approach pauses
  (``controller.deadman``) / the arm blocks while the base stays the operator's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from enum import StrEnum

from controller.description import FT_FORCE_RANGE
from controller.errors import ParameterError


class Mode(StrEnum):
    IDLE = "idle"
    APPROACH = "approach"
    TELEOP = "teleop"  # in contact, operator drives tool x, y
    AUTO = "auto"  # in contact, a coverage trajectory drives tool x, y
    HOLD = "hold"  # contact lost and holding still, waiting for the operator
    RETRACT = "retract"
    STOPPED = "stopped"  # after a fault or E-stop; needs a reset


IN_CONTACT = frozenset({Mode.TELEOP, Mode.AUTO})
# Modes with the tool at (or coming to) the surface: the base is shaped against the normal, and
# neither a tare nor a zeroing of the sensor may run (the reading holds a contact force).
NEAR_SURFACE = frozenset({Mode.APPROACH, Mode.TELEOP, Mode.AUTO, Mode.HOLD})


class Fault(StrEnum):
    NONE = "none"
    FORCE_LIMIT = "force_limit"
    ESTOP = "estop"


class Request(StrEnum):
    """What an operator (or a script) can ask for."""

    APPROACH = "approach"
    RETRACT = "retract"
    STOP = "stop"
    TELEOP = "teleop"
    AUTO = "auto"
    ESTOP = "estop"
    RESET = "reset"


@dataclass(frozen=True, slots=True)
class ContactParams:
    """Attributes:
    contact_force: pressing force that ends the approach [N].
    contact_debounce: the force must stay above contact_force this long [s].
    loss_force: below this pressing force the contact counts as lost [N].
    contact_loss_timeout: a loss longer than this raises the contact-lost reaction [s].
    loss_reaction: "reapproach" or "hold".
    force_limit: pressing force that triggers a protective retract [N]; at most the F/T
        sensor's range (``description.FT_FORCE_RANGE``), beyond which a reading means nothing.
        The default keeps the sensor's 4 N accuracy below the range, so that a sensor reading
        at its end still trips it.
    approach_speed: along the tool axis [m/s].
    approach_max_distance: approach gives up after this travel [m].
    retract_speed: [m/s].
    retract_distance: [m].
    """

    contact_force: float = 5.0
    contact_debounce: float = 0.01
    loss_force: float = 1.0
    contact_loss_timeout: float = 0.3
    loss_reaction: str = "reapproach"
    force_limit: float = 45.0
    approach_speed: float = 0.02
    approach_max_distance: float = 0.3
    retract_speed: float = 0.05
    retract_distance: float = 0.08

    def __post_init__(self) -> None:
        if not 0.5 <= self.contact_force <= 50.0:
            raise ParameterError(
                f"contact.contact_force = {self.contact_force} N: allowed [0.5, 50]"
            )
        if not 0.0 <= self.contact_debounce <= 1.0:
            raise ParameterError(
                f"contact.contact_debounce = {self.contact_debounce} s: allowed [0, 1]"
            )
        if not 0.0 <= self.loss_force < self.contact_force:
            raise ParameterError(
                f"contact.loss_force = {self.loss_force} N: allowed [0, contact_force)"
            )
        if not 0.0 < self.contact_loss_timeout <= 10.0:
            raise ParameterError(
                f"contact.contact_loss_timeout = {self.contact_loss_timeout} s: allowed (0, 10]"
            )
        if self.loss_reaction not in ("reapproach", "hold"):
            raise ParameterError(
                f"contact.loss_reaction = {self.loss_reaction!r}: allowed 'reapproach', 'hold'"
            )
        if not self.contact_force < self.force_limit <= FT_FORCE_RANGE:
            raise ParameterError(
                f"contact.force_limit = {self.force_limit} N: allowed (contact_force ="
                f" {self.contact_force}, {FT_FORCE_RANGE}] (the UR5e's F/T sensor's range)"
            )
        for name in ("approach_speed", "retract_speed"):
            v = getattr(self, name)
            if not 0.0 < v <= 0.2:
                raise ParameterError(f"contact.{name} = {v} m/s: allowed (0, 0.2]")
        for name in ("approach_max_distance", "retract_distance"):
            v = getattr(self, name)
            if not 0.0 < v <= 1.0:
                raise ParameterError(f"contact.{name} = {v} m: allowed (0, 1]")


@dataclass(frozen=True, slots=True)
class ModeState:
    """Attributes:
    mode: current mode.
    fault: latched fault (NONE unless STOPPED or retracting after a fault).
    contact_mode: TELEOP or AUTO, entered when contact is (re)established.
    travelled: tool travel along its axis since approach/retract began [m].
    loss_since: time the pressing force fell below loss_force [s], or None; cleared when it
        is back at contact_force.
    contact_since: time the pressing force rose above contact_force while approaching, or None.
    contact_losses: count of contact-lost reactions so far.
    requested: time a request of the operator last changed the mode [s] (−inf: none yet); a
        sign of the operator's presence, as the operator's samples are.
    """

    mode: Mode = Mode.IDLE
    fault: Fault = Fault.NONE
    contact_mode: Mode = Mode.TELEOP
    travelled: float = 0.0
    loss_since: float | None = None
    contact_since: float | None = None
    contact_losses: int = 0
    requested: float = -math.inf


def advance(
    state: ModeState,
    requests: tuple[Request, ...],
    press_force: float,
    t: float,
    axial_step: float,
    trajectory_done: bool,
    params: ContactParams,
    operator_stamp: float = -math.inf,
    operator_lost_after: float = math.inf,
) -> tuple[ModeState, tuple[str, ...]]:
    """One tick of the state machine.

    Args:
        state: the state before this tick.
        requests: operator requests received since the last tick, oldest first.
        press_force: measured pressing force [N].
        t: time [s].
        axial_step: |tool travel along its axis| during the last tick [m].
        trajectory_done: the automatic trajectory reached its end.
        params: thresholds and speeds.
        operator_stamp: stamp of the operator's last sample, on the clock of ``t`` [s].
        operator_lost_after: silence after which the operator counts as lost [s]; counted from
            the later of ``operator_stamp`` and the last mode change a request made, so that an
            approach asked for before the operator holds the deadman waits that long for it.

    Returns:
        (next state, events as human-readable strings).
    """
    events: list[str] = []
    s = state
    for request in requests:
        s = _on_request(s, request, events)
    if s.mode is not state.mode:
        s = replace(s, requested=t)

    mode = s.mode
    if press_force > params.force_limit and mode not in (Mode.STOPPED, Mode.RETRACT):
        events.append(
            f"fault force_limit: pressing {press_force:.1f} N > limit {params.force_limit:.1f} N;"
            " protective retract"
        )
        return replace(s, mode=Mode.RETRACT, fault=Fault.FORCE_LIMIT, travelled=0.0), tuple(events)

    silent = t - max(operator_stamp, s.requested)
    if silent > operator_lost_after and mode in _LEFT_WHEN_LOST:
        if mode is Mode.APPROACH:
            events.append(
                f"approach given up: operator lost (no input for over {operator_lost_after:g} s);"
                " idle"
            )
            s = replace(s, mode=Mode.IDLE, contact_since=None)
        else:
            events.append(
                f"operator lost (no input for over {operator_lost_after:g} s) in mode {mode};"
                " retract"
            )
            s = replace(s, mode=Mode.RETRACT, travelled=0.0, loss_since=None)
        return s, tuple(events)

    if mode is Mode.APPROACH:
        s = replace(s, travelled=s.travelled + axial_step)
        if press_force >= params.contact_force:
            since = t if s.contact_since is None else s.contact_since
            if t - since >= params.contact_debounce - 1e-9:
                events.append(f"contact established at {press_force:.1f} N; mode {s.contact_mode}")
                s = replace(s, mode=s.contact_mode, loss_since=None, contact_since=None)
            elif s.contact_since is None:
                s = replace(s, contact_since=since)
        elif s.contact_since is not None:
            s = replace(s, contact_since=None)
        if s.mode is Mode.APPROACH and s.travelled > params.approach_max_distance:
            events.append(
                f"approach found no contact within {params.approach_max_distance:.2f} m; idle"
            )
            s = replace(s, mode=Mode.IDLE)
    elif mode in IN_CONTACT:
        if mode is Mode.AUTO and trajectory_done:
            events.append("trajectory finished; mode teleop")
            s = replace(s, mode=Mode.TELEOP, contact_mode=Mode.TELEOP)
        if press_force < params.loss_force:
            since = t if s.loss_since is None else s.loss_since
            s = replace(s, loss_since=since)
            if t - since > params.contact_loss_timeout:
                nxt = Mode.APPROACH if params.loss_reaction == "reapproach" else Mode.HOLD
                events.append(f"contact lost for {t - since:.2f} s; {params.loss_reaction}")
                s = replace(
                    s,
                    mode=nxt,
                    contact_mode=s.mode,
                    travelled=0.0,
                    loss_since=None,
                    contact_losses=s.contact_losses + 1,
                )
        elif s.loss_since is not None and press_force >= params.contact_force:
            # Hysteresis: a loss ends where a contact is made, at contact_force. Ending it at
            # loss_force instead lets sensor noise (about 1 N RMS on a UR5e) crossing that
            # line restart the clock for ever, and the tool goes on looking off the surface.
            s = replace(s, loss_since=None)
    elif mode is Mode.RETRACT:
        s = replace(s, travelled=s.travelled + axial_step)
        if s.travelled >= params.retract_distance:
            if s.fault is Fault.NONE:
                events.append("retracted; idle")
                s = replace(s, mode=Mode.IDLE)
            else:
                events.append(f"retracted after fault {s.fault}; stopped until reset")
                s = replace(s, mode=Mode.STOPPED)
    return s, tuple(events)


# What the operator's loss ends: the approach (given up) and every mode at the surface (left).
_LEFT_WHEN_LOST = frozenset({Mode.APPROACH, Mode.TELEOP, Mode.AUTO, Mode.HOLD})


def _on_request(s: ModeState, request: Request, events: list[str]) -> ModeState:
    mode = s.mode
    if request is Request.ESTOP:
        events.append("E-STOP: all motion stopped; reset to continue")
        return replace(s, mode=Mode.STOPPED, fault=Fault.ESTOP)
    if request is Request.RESET:
        if mode is Mode.STOPPED:
            events.append(f"reset from {s.fault}; idle")
            return replace(s, mode=Mode.IDLE, fault=Fault.NONE)
        return s
    if mode is Mode.STOPPED or (mode is Mode.RETRACT and s.fault is not Fault.NONE):
        events.append(f"request {request} refused: stopped after {s.fault}; reset first")
        return s
    if request is Request.APPROACH:
        if mode in (Mode.IDLE, Mode.HOLD):
            events.append("approach")
            return replace(s, mode=Mode.APPROACH, travelled=0.0)
        events.append(f"request approach ignored in mode {mode}")
        return s
    if request in (Request.RETRACT, Request.STOP):
        if (
            mode in IN_CONTACT
            or mode is Mode.HOLD
            or (mode is Mode.APPROACH and request is Request.RETRACT)
        ):
            events.append("retract")
            return replace(s, mode=Mode.RETRACT, travelled=0.0, loss_since=None)
        if mode is Mode.APPROACH:
            events.append("approach stopped; idle")
            return replace(s, mode=Mode.IDLE)
        return s
    # TELEOP / AUTO
    wanted = Mode.TELEOP if request is Request.TELEOP else Mode.AUTO
    if mode in IN_CONTACT:
        if mode is not wanted:
            events.append(f"mode {wanted}")
        return replace(s, mode=wanted, contact_mode=wanted)
    return replace(s, contact_mode=wanted)
