"""The tare's rules (``controller.tare.Tare``): the mean of N readings against the tool's weight,
refused near the surface or when the readings press like a contact."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from controller.configuration import RobotModel
from controller.errors import TareRefused
from controller.modes import NEAR_SURFACE, Mode, ModeState, Request
from controller.params import ControllerParams
from controller.robot_io import Feedback
from controller.tare import Tare, with_bias
from controller.tracker_state import TrackerState
from controller.wrench import tool_gravity_wrench


@pytest.fixture(scope="module")
def robot() -> RobotModel:
    return RobotModel()


def home_feedback(robot: RobotModel, extra: np.ndarray) -> Feedback:
    """A reading with the tool tilted: the tool's weight at that orientation plus ``extra``."""
    q_arm = np.array([0.3, -1.2, 1.5, -1.9, -1.2, 0.4])
    fb = Feedback(0.0, q_arm, np.zeros(6), np.zeros(3), np.zeros(3), np.zeros(6))
    R = robot.configuration(fb.q()).R_odom_flange
    return dataclasses.replace(fb, wrench_sensor=tool_gravity_wrench(R, robot.tool) + extra)


def in_mode(mode: Mode) -> TrackerState:
    return TrackerState(modes=ModeState(mode=mode))


def test_the_bias_is_the_mean_of_n_readings_each_against_the_tools_weight(robot):
    tare = Tare(robot, ControllerParams())
    rng = np.random.default_rng(0)
    biases = rng.normal(0.0, 2.0, (7, 6))
    state, events = TrackerState(), []
    tare.start(7)
    for i, b in enumerate(biases):
        assert tare.running and not state.bias.any()  # nothing until the last reading
        state = tare.collect(state, home_feedback(robot, b), events)
        assert tare.running is (i < 6)
    np.testing.assert_allclose(state.bias, biases.mean(axis=0), atol=1e-12)
    assert len(events) == 1 and events[0].startswith("tare: sensor bias captured over 7")


def test_a_tare_averages_the_parameters_tare_readings_by_default(robot):
    params = ControllerParams()
    assert params.tare_readings == 1000
    tare, events, state = Tare(robot, params), [], TrackerState()
    fb = home_feedback(robot, np.full(6, 0.5))
    tare.start(None)
    for _ in range(999):
        state = tare.collect(state, fb, events)
    assert tare.running and not events
    state = tare.collect(state, fb, events)
    assert not tare.running and events[0].startswith("tare: sensor bias captured over 1000")
    np.testing.assert_allclose(state.bias, 0.5, atol=1e-12)


@pytest.mark.parametrize("mode", sorted(NEAR_SURFACE))
def test_a_tare_is_refused_near_the_surface(robot, mode):
    tare = Tare(robot, ControllerParams())
    fb = home_feedback(robot, np.zeros(6))
    with pytest.raises(TareRefused, match="in contact"):
        tare.reading_bias(in_mode(mode), fb)
    events: list[str] = []
    tare.start(5)
    state = in_mode(mode)
    assert tare.collect(state, fb, events) is state  # left as it was
    assert not tare.running and events == ["tare refused: the tool is in contact; retract first"]


@pytest.mark.parametrize("mode", [Mode.IDLE, Mode.RETRACT, Mode.STOPPED])
def test_a_tare_runs_away_from_the_surface(robot, mode):
    bias = np.array([2.0, -1.0, 3.5, 0.1, -0.05, 0.02])
    got = Tare(robot, ControllerParams()).reading_bias(in_mode(mode), home_feedback(robot, bias))
    np.testing.assert_allclose(got, bias, atol=1e-12)


def test_readings_that_press_like_a_contact_refuse_the_tare(robot):
    tare = Tare(robot, ControllerParams())  # contact_force 5 N
    tare.check_press(np.array([0.5, -0.3, 1.0]))  # noise: accepted
    with pytest.raises(TareRefused, match="pressed 6.0 N on average"):
        tare.check_press(np.full(10, 6.0))
    with pytest.raises(TareRefused, match="changed by"):
        tare.check_press(np.array([0.0] * 9 + [12.0]))


def test_an_approach_waits_for_the_tare_and_a_refusal_drops_it(robot):
    tare, events = Tare(robot, ControllerParams()), []
    tare.start(2)
    assert tare.gate((Request.APPROACH,), events) == ()
    assert events == ["approach waits for the tare to finish"]
    tare.collect(in_mode(Mode.TELEOP), home_feedback(robot, np.zeros(6)), events)
    assert "approach dropped: the tare it waited for was refused" in events
    assert tare.gate((), events) == () and not tare.taring


def test_held_approaches_go_once_the_tare_is_done_and_a_stop_drops_them(robot):
    tare, events, fb = Tare(robot, ControllerParams()), [], home_feedback(robot, np.zeros(6))
    tare.hold()
    assert tare.taring and tare.gate((Request.APPROACH,), events) == ()
    tare.start(1)
    tare.collect(TrackerState(), fb, events)
    assert tare.gate((), events) == (Request.APPROACH,)
    tare.start(1)
    assert tare.gate((Request.APPROACH, Request.STOP), events) == (Request.STOP,)
    tare.collect(TrackerState(), fb, events)
    assert tare.gate((), events) == ()


def test_a_new_bias_restarts_the_filters_and_the_drift_observer():
    state = TrackerState(press_filtered=3.0, torque_xy=(1.0, 2.0, 3.0, 4.0))
    state = state._replace(drift=state.drift._replace(b_x=0.3))
    out = with_bias(state, [1.0, 2.0, 3.0, 0.0, 0.0, 0.0])
    assert out.bias.dtype == float and list(out.bias) == [1.0, 2.0, 3.0, 0.0, 0.0, 0.0]
    assert out.press_filtered == 0.0 and out.torque_xy == (0.0,) * 4 and out.drift.b_x == 0.0
