"""The control loop against the Robot protocol (an in-memory ideal robot)."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from controller.configuration import RobotModel
from controller.loop import ControlLoop
from controller.modes import Mode, Request
from controller.params import ControllerParams
from controller.robot import OperatorInput
from controller.tracker import SurfaceTracker

from sim.ideal_plane import HOME_ARM, SpringPlane


@pytest.fixture(scope="module")
def robot() -> RobotModel:
    return RobotModel()


def test_lockstep_loop_approaches_and_holds_the_setpoint(robot):
    world = SpringPlane(robot, np.array([-1.0, 0.0, 0.0]))
    loop = ControlLoop(SurfaceTracker(ControllerParams(), robot), world, clock=lambda: world.t)
    loop.submit_request(Request.APPROACH)
    modes = []
    loop.run_lockstep(1500, on_tick=lambda fb, r: modes.append(r.mode))
    assert Mode.APPROACH in modes and modes[-1] is Mode.TELEOP
    assert world.press_force() == pytest.approx(25.0, abs=0.5)
    assert loop.stats.ticks == 1500


def test_tare_is_refused_in_contact_and_reported_as_an_event(robot):
    world = SpringPlane(robot, np.array([-1.0, 0.0, 0.0]))
    loop = ControlLoop(SurfaceTracker(ControllerParams(), robot), world)
    loop.submit_tare()
    assert "tare: sensor bias captured" in loop.tick().events
    loop.submit_request(Request.APPROACH)
    loop.run_lockstep(1500)
    loop.submit_tare()
    assert any("tare refused" in e for e in loop.tick().events)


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
    # 500 Hz against absolute deadlines: the count tracks wall time whatever the overruns.
    assert 0.8 * expected <= loop.stats.ticks <= expected + 2
    assert loop.stats.overruns >= 0 and loop.stats.overruns < loop.stats.ticks
