"""The UR speedj servo model: latency, acceleration and speed limits, the integrated reference."""

from __future__ import annotations

import numpy as np
import pytest

from sim.arm_servo import SpeedjServo

LIMIT = np.array([3.0, 3.0, 3.0, 3.2, 3.2, 3.2])


def test_the_reference_integrates_the_speed_under_the_acceleration_and_speed_limits():
    servo = SpeedjServo(np.zeros(6), LIMIT, acceleration_limit=10.0, latency_ticks=0)
    target = [5.0, -5.0, 0.5, 0.0, 3.2, -1.0]  # beyond the limit on joints 0 and 1
    dt = 0.001
    reference = np.zeros(6)
    speeds = []
    for _ in range(600):
        reference = np.array(servo.step(target, dt))
        speeds.append(servo.velocity)
    speeds = np.array(speeds)
    # Never faster than 10 rad/s² from one step to the next, never beyond the joint limits.
    assert np.abs(np.diff(speeds, axis=0)).max() <= 10.0 * dt + 1e-12
    assert (np.abs(speeds) <= LIMIT + 1e-12).all()
    # The speed settles on the target, clipped to the limit, and the reference is its integral.
    np.testing.assert_allclose(speeds[-1], np.clip(target, -LIMIT, LIMIT))
    np.testing.assert_allclose(reference, speeds.sum(axis=0) * dt, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(servo.reference, reference)


@pytest.mark.parametrize("latency", [0, 2])
def test_a_command_takes_effect_after_the_latency(latency: int):
    servo = SpeedjServo(np.zeros(6), LIMIT, acceleration_limit=10.0, latency_ticks=latency)
    applied = []
    for k in range(4):
        servo.command(np.full(6, float(k + 1)))
        applied.append(servo.next_command()[0])
    assert applied == [0.0] * latency + [float(k + 1) for k in range(4 - latency)]
