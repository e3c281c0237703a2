"""The control loop against the Robot protocol (an in-memory ideal robot)."""

from __future__ import annotations

import dataclasses
import threading
import time

import numpy as np
import pytest

from controller.configuration import RobotModel
from controller.loop import ControlLoop
from controller.modes import Mode, Request
from controller.params import ControllerParams
from controller.robot_io import OperatorInput
from controller.tracker import SurfaceTracker
from sim.ideal_plane import SpringPlane


@pytest.fixture(scope="module")
def robot() -> RobotModel:
    return RobotModel()


def holding_the_deadman(loop, world, then=None):
    """An ``on_tick`` that hands the loop a fresh neutral operator input for its next tick (an
    approach is hold-to-run), then calls ``then``; submits the first one at once."""
    seq = [0]

    def submit():
        seq[0] += 1
        loop.submit_operator(OperatorInput(np.zeros(2), np.zeros(3), world.t, seq[0]))

    def on_tick(fb, result):
        submit()
        if then is not None:
            then(fb, result)

    submit()
    return on_tick


def test_lockstep_loop_approaches_and_holds_the_setpoint(robot):
    world = SpringPlane(robot, np.array([-1.0, 0.0, 0.0]))
    loop = ControlLoop(SurfaceTracker(ControllerParams(), robot), world, clock=lambda: world.t)
    loop.submit_request(Request.APPROACH)
    modes = []
    loop.run_lockstep(
        1500, on_tick=holding_the_deadman(loop, world, lambda fb, r: modes.append(r.mode))
    )
    assert Mode.APPROACH in modes and modes[-1] is Mode.TELEOP
    assert world.press_force() == pytest.approx(25.0, abs=0.5)
    assert loop.stats.ticks == 1500


def test_tare_is_refused_in_contact_and_reported_as_an_event(robot):
    world = SpringPlane(robot, np.array([-1.0, 0.0, 0.0]))
    loop = ControlLoop(SurfaceTracker(ControllerParams(), robot), world)
    loop.submit_tare(samples=10)
    events = [e for _ in range(10) for e in loop.tick().events]
    assert any(e.startswith("tare: sensor bias captured over 10 readings") for e in events)
    loop.submit_request(Request.APPROACH)
    loop.run_lockstep(1500, on_tick=holding_the_deadman(loop, world))
    loop.submit_tare(samples=10)
    events = [e for _ in range(10) for e in loop.tick().events]
    assert any("tare refused" in e for e in events)


def test_a_tare_on_a_tool_resting_on_the_surface_is_refused(robot):
    world = SpringPlane(robot, np.array([-1.0, 0.0, 0.0]), gap=-0.003)  # 24 N, mode idle
    loop = ControlLoop(SurfaceTracker(ControllerParams(tare_readings=50), robot), world)
    loop.submit_tare()
    events = [e for _ in range(60) for e in loop.tick().events]
    assert any(e.startswith("tare refused: the tool pressed") for e in events)
    assert not loop.state.bias.any()


def test_an_approach_asked_for_during_the_tare_waits_for_it(robot):
    world = SpringPlane(robot, np.array([-1.0, 0.0, 0.0]))
    loop = ControlLoop(SurfaceTracker(ControllerParams(tare_readings=50), robot), world)
    loop.submit_tare()
    loop.submit_request(Request.APPROACH)
    results = [loop.tick() for _ in range(60)]
    events = [e for r in results for e in r.events]
    captured = next(
        i for i, r in enumerate(results) if any("captured over 50" in e for e in r.events)
    )
    first_approach = next(i for i, r in enumerate(results) if r.mode is Mode.APPROACH)
    assert "approach waits for the tare to finish" in events
    assert first_approach > captured >= 49  # the tare ran to its end, out of contact


def test_a_stop_cancels_an_approach_waiting_for_the_tare(robot):
    world = SpringPlane(robot, np.array([-1.0, 0.0, 0.0]))
    loop = ControlLoop(SurfaceTracker(ControllerParams(tare_readings=50), robot), world)
    loop.submit_tare()
    loop.submit_request(Request.APPROACH)
    loop.tick()
    loop.submit_request(Request.STOP)
    modes = [loop.tick().mode for _ in range(80)]
    assert Mode.APPROACH not in modes


def test_an_approach_waiting_for_a_refused_tare_is_dropped(robot):
    world = SpringPlane(robot, np.array([-1.0, 0.0, 0.0]), gap=-0.003)  # resting: 24 N
    loop = ControlLoop(SurfaceTracker(ControllerParams(tare_readings=50), robot), world)
    loop.submit_tare()
    loop.submit_request(Request.APPROACH)
    results = [loop.tick() for _ in range(120)]
    events = [e for r in results for e in r.events]
    assert "approach dropped: the tare it waited for was refused" in events
    assert all(r.mode is Mode.IDLE for r in results) and not loop.state.bias.any()


def test_a_stop_after_an_approach_in_the_same_tick_drops_it(robot):
    world = SpringPlane(robot, np.array([-1.0, 0.0, 0.0]))
    loop = ControlLoop(SurfaceTracker(ControllerParams(tare_readings=20), robot), world)
    loop.submit_tare()
    loop.tick()
    loop.submit_request(Request.APPROACH)
    loop.submit_request(Request.STOP)
    modes = [loop.tick().mode for _ in range(60)]
    assert Mode.APPROACH not in modes


def test_a_tare_asked_for_during_a_tare_restarts_it(robot):
    world = SpringPlane(robot, np.array([-1.0, 0.0, 0.0]))
    loop = ControlLoop(SurfaceTracker(ControllerParams(tare_readings=30), robot), world)
    loop.submit_tare()
    events = [e for _ in range(20) for e in loop.tick().events]
    loop.submit_tare()
    events += [e for _ in range(29) for e in loop.tick().events]
    assert not any(e.startswith("tare: sensor bias captured") for e in events)  # restarted
    assert any(e.startswith("tare: sensor bias captured over 30") for e in loop.tick().events)


def test_a_touch_during_the_tare_refuses_it(robot):
    world = SpringPlane(robot, np.array([-1.0, 0.0, 0.0]), gap=0.05)
    read = world.read
    ticks = {"n": 0}

    def touched():
        fb = read()
        ticks["n"] += 1
        if 20 <= ticks["n"] < 40:  # 20 readings pressed by 15 N along the tool axis
            push = np.zeros(6)
            R = robot.configuration(fb.q()).R_odom_flange
            push[:3] = R.T @ (R[:, 2] * -15.0)
            return dataclasses.replace(fb, wrench_sensor=fb.wrench_sensor + push)
        return fb

    world.read = touched  # type: ignore[method-assign]
    loop = ControlLoop(SurfaceTracker(ControllerParams(tare_readings=100), robot), world)
    loop.submit_tare()
    events = [e for _ in range(110) for e in loop.tick().events]
    assert any(e.startswith("tare refused: the force changed by") for e in events), events
    assert not loop.state.bias.any()


def test_tare_readings_is_validated_by_name():
    from controller.errors import ParameterError

    for bad in (0, 2.5, True, 10**6):
        with pytest.raises(ParameterError, match="tare_readings"):
            ControllerParams(tare_readings=bad)


def test_tare_averages_the_sensor_noise_out_of_the_bias(robot):
    world = SpringPlane(robot, np.array([-1.0, 0.0, 0.0]), gap=0.05)
    rng = np.random.default_rng(0)
    bias = np.array([3.0, -2.0, 1.0, 0.2, -0.1, 0.05])
    read = world.read

    def noisy():
        fb = read()
        noise = np.concatenate((rng.normal(0, 1.75, 3), rng.normal(0, 0.1, 3)))
        return dataclasses.replace(fb, wrench_sensor=fb.wrench_sensor + bias + noise)

    world.read = noisy  # type: ignore[method-assign]
    loop = ControlLoop(SurfaceTracker(ControllerParams(), robot), world)
    loop.submit_tare(samples=400)
    loop.run_lockstep(401)
    error = loop.state.bias - bias
    # σ/√400: 0.09 N and 0.005 N·m; a single reading would be off by 1.75 N and 0.1 N·m.
    assert np.abs(error[:3]).max() < 0.35 and np.abs(error[3:]).max() < 0.02


def test_realtime_loop_ticks_at_its_period_and_counts_overruns(robot):
    world = SpringPlane(robot, np.array([-1.0, 0.0, 0.0]))
    loop = ControlLoop(SurfaceTracker(ControllerParams(), robot), world)
    stop = threading.Event()
    thread = threading.Thread(target=loop.run_realtime, args=(stop,))
    start = time.monotonic()
    thread.start()
    for i in range(20):
        loop.submit_operator(OperatorInput(np.zeros(2), np.zeros(3), time.monotonic(), i))
        time.sleep(0.025)
    stop.set()
    thread.join(timeout=2.0)
    elapsed = time.monotonic() - start
    expected = elapsed / 0.002
    # 500 Hz against absolute deadlines: ticks plus the periods skipped after overruns account
    # for the wall time, whatever the machine's load; the loop never runs ahead.
    periods = loop.stats.ticks + loop.stats.missed_periods
    assert 0.9 * expected <= periods <= expected + 2
    assert loop.stats.ticks <= expected + 2
    assert loop.stats.overruns <= loop.stats.missed_periods
