"""The mode state machine and its fault reactions."""

from __future__ import annotations

import numpy as np
import pytest

from controller.description import FT_FORCE_RANGE
from controller.errors import ParameterError
from controller.modes import ContactParams, Fault, Mode, ModeState, Request, advance

P = ContactParams()


def run(state, *, requests=(), press=0.0, t=0.0, step=0.0, done=False):
    return advance(state, tuple(requests), press, t, step, done, P)


def test_approach_ends_in_contact_when_the_force_crosses_the_threshold():
    s, ev = run(ModeState(), requests=[Request.APPROACH])
    assert s.mode is Mode.APPROACH and ev == ("approach",)
    s, _ = run(s, press=4.9, step=0.001)
    assert s.mode is Mode.APPROACH and s.travelled == pytest.approx(0.001)
    s, ev = run(s, press=5.1, t=1.0)
    assert s.mode is Mode.APPROACH and ev == ()  # debounced: one reading is not a contact
    s, ev = run(s, press=5.2, t=1.0 + P.contact_debounce)
    assert s.mode is Mode.TELEOP and "contact established" in ev[0]


def test_a_force_blip_shorter_than_the_debounce_is_not_a_contact():
    s = ModeState(mode=Mode.APPROACH)
    s, _ = run(s, press=8.0, t=1.0)
    s, _ = run(s, press=2.0, t=1.0 + P.contact_debounce / 2)
    s, _ = run(s, press=8.0, t=1.0 + P.contact_debounce)
    assert s.mode is Mode.APPROACH


def test_approach_gives_up_after_its_maximum_travel():
    s = ModeState(mode=Mode.APPROACH, travelled=P.approach_max_distance)
    s, ev = run(s, step=0.001)
    assert s.mode is Mode.IDLE and "no contact" in ev[0]


def test_teleop_and_auto_switch_either_way_in_contact():
    s = ModeState(mode=Mode.TELEOP)
    s, _ = run(s, requests=[Request.AUTO], press=25.0)
    assert s.mode is Mode.AUTO
    s, _ = run(s, requests=[Request.TELEOP], press=25.0)
    assert s.mode is Mode.TELEOP


def test_auto_requested_before_contact_is_entered_on_contact():
    s, _ = run(ModeState(), requests=[Request.AUTO, Request.APPROACH])
    s, _ = run(s, press=6.0, t=0.0)
    s, _ = run(s, press=6.0, t=P.contact_debounce)
    assert s.mode is Mode.AUTO


def test_finished_trajectory_returns_to_teleop():
    s, ev = run(ModeState(mode=Mode.AUTO, contact_mode=Mode.AUTO), press=25.0, done=True)
    assert s.mode is Mode.TELEOP and "trajectory finished" in ev[0]


def test_force_above_limit_retracts_then_stops_latched_until_reset():
    s, ev = run(ModeState(mode=Mode.TELEOP), press=P.force_limit + 1.0)
    assert s.mode is Mode.RETRACT and s.fault is Fault.FORCE_LIMIT and "force_limit" in ev[0]
    s, ev = run(s, requests=[Request.APPROACH], step=P.retract_distance)
    assert "refused" in ev[0]
    assert s.mode is Mode.STOPPED and s.fault is Fault.FORCE_LIMIT
    s, _ = run(s, requests=[Request.APPROACH])
    assert s.mode is Mode.STOPPED
    s, _ = run(s, requests=[Request.RESET])
    assert s.mode is Mode.IDLE and s.fault is Fault.NONE


@pytest.mark.parametrize(
    ("reaction", "after"), [("reapproach", Mode.APPROACH), ("hold", Mode.HOLD)]
)
def test_contact_lost_longer_than_the_timeout_triggers_the_chosen_reaction(reaction, after):
    params = ContactParams(loss_reaction=reaction)
    s = ModeState(mode=Mode.TELEOP)
    s, _ = advance(s, (), 0.2, 1.0, 0.0, False, params)
    assert s.mode is Mode.TELEOP and s.loss_since == 1.0
    s, _ = advance(s, (), 0.2, 1.0 + params.contact_loss_timeout * 0.9, 0.0, False, params)
    assert s.mode is Mode.TELEOP
    s, ev = advance(s, (), 0.2, 1.0 + params.contact_loss_timeout * 1.1, 0.0, False, params)
    assert s.mode is after and s.contact_losses == 1 and "contact lost" in ev[0]


def test_short_contact_dips_are_forgiven():
    s = ModeState(mode=Mode.TELEOP)
    s, _ = run(s, press=0.2, t=1.0)
    s, _ = run(s, press=20.0, t=1.1)
    assert s.loss_since is None and s.mode is Mode.TELEOP


def test_a_loss_ends_only_when_the_force_is_back_at_the_contact_force():
    """Noise about zero crosses loss_force often; only a real contact ends the loss."""
    params = ContactParams()
    rng = np.random.default_rng(4)
    s = ModeState(mode=Mode.AUTO)
    events: list[str] = []
    t = 1.0
    while t < 1.0 + 2 * params.contact_loss_timeout and s.mode is Mode.AUTO:
        press = float(np.clip(rng.normal(0.2, 1.0), -3.0, 0.9 * params.contact_force))
        s, ev = advance(s, (), press, t, 0.0, False, params)
        events += ev
        t += 0.002
    assert s.mode is Mode.APPROACH and s.contact_losses == 1, events
    assert t - 1.0 == pytest.approx(params.contact_loss_timeout, abs=0.01)
    s = ModeState(mode=Mode.AUTO)
    s, _ = advance(s, (), 0.2, 1.0, 0.0, False, params)
    s, _ = advance(s, (), params.contact_force, 1.1, 0.0, False, params)
    assert s.loss_since is None and s.mode is Mode.AUTO


def test_estop_stops_from_any_mode_at_once():
    for mode in Mode:
        s, ev = run(ModeState(mode=mode), requests=[Request.ESTOP], press=25.0)
        assert s.mode is Mode.STOPPED and s.fault is Fault.ESTOP and "E-STOP" in ev[0]


def test_stop_retracts_in_contact_and_retract_ends_idle():
    s, _ = run(ModeState(mode=Mode.AUTO), requests=[Request.STOP], press=25.0)
    assert s.mode is Mode.RETRACT
    s, ev = run(s, step=P.retract_distance)
    assert s.mode is Mode.IDLE and ev == ("retracted; idle",)


def test_contact_parameters_are_validated_with_their_names():
    with pytest.raises(ParameterError, match="contact.loss_reaction"):
        ContactParams(loss_reaction="panic")
    with pytest.raises(ParameterError, match="contact.force_limit"):
        ContactParams(force_limit=3.0)


def test_the_force_limit_may_not_exceed_the_ft_sensors_range():
    assert FT_FORCE_RANGE == 50.0  # the UR5e's wrist sensor
    assert ContactParams(force_limit=FT_FORCE_RANGE).force_limit == 50.0
    assert P.force_limit < FT_FORCE_RANGE  # the default keeps a margin below the range
    with pytest.raises(ParameterError, match=r"contact.force_limit = 50.5 N: allowed .*50.0\]"):
        ContactParams(force_limit=50.5)


def lost(state, *, t, stamp, press=0.0, requests=()):
    """One tick with the operator's last sample at ``stamp`` and the default 1 s loss."""
    return advance(state, tuple(requests), press, t, 0.0, False, P, stamp, 1.0)


@pytest.mark.parametrize("mode", [Mode.TELEOP, Mode.AUTO, Mode.HOLD])
def test_the_operator_lost_in_contact_retracts(mode):
    s = ModeState(mode=mode, contact_mode=Mode.TELEOP)
    s, ev = lost(s, t=11.0, stamp=10.0, press=25.0)  # exactly 1 s: not yet
    assert s.mode is mode and ev == ()
    s, ev = lost(s, t=11.002, stamp=10.0, press=25.0)
    assert s.mode is Mode.RETRACT and s.fault is Fault.NONE and s.travelled == 0.0
    assert ev == (f"operator lost (no input for over 1 s) in mode {mode}; retract",)
    s, ev = lost(s, t=11.004, stamp=10.0)  # the retract runs on without the operator
    assert s.mode is Mode.RETRACT and ev == ()


def test_the_operator_lost_gives_an_approach_up():
    s = ModeState(mode=Mode.APPROACH, travelled=0.01)
    s, ev = lost(s, t=11.002, stamp=10.0, press=6.0)
    assert s.mode is Mode.IDLE and s.contact_since is None
    assert ev == ("approach given up: operator lost (no input for over 1 s); idle",)


def test_an_approach_asked_for_without_the_operator_waits_for_the_operator_from_the_request():
    """The console's Approach button before the deadman is held: the request is the operator's
    last sign of life, so the (paused) approach waits operator_lost_after from it."""
    s, ev = lost(ModeState(), t=50.0, stamp=10.0, requests=[Request.APPROACH])
    assert s.mode is Mode.APPROACH and s.requested == 50.0 and ev == ("approach",)
    s, _ = lost(s, t=50.9, stamp=10.0)
    assert s.mode is Mode.APPROACH
    s, ev = lost(s, t=51.1, stamp=10.0)
    assert s.mode is Mode.IDLE and "operator lost" in ev[0]


def test_a_fresh_operator_keeps_every_mode():
    for mode in (Mode.APPROACH, Mode.TELEOP, Mode.AUTO, Mode.HOLD, Mode.IDLE):
        press = 0.0 if mode is Mode.APPROACH else 25.0
        s, ev = lost(ModeState(mode=mode), t=100.0, stamp=99.5, press=press)
        assert s.mode is mode and ev == ()
    s, _ = lost(ModeState(), t=100.0, stamp=-1e9)  # idle: nothing to leave
    assert s.mode is Mode.IDLE
