"""The wrench chain: tool gravity compensation, transfer to the contact point."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from controller import description
from controller.wrench import contact_wrench, tool_gravity_wrench

TOOL = description.tool_inertial()


def random_rotations(n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    return [pin.exp3(rng.normal(size=3)) for _ in range(n)]


def test_tool_weight_alone_reads_as_no_external_wrench_at_any_orientation():
    for R in random_rotations(50):
        reading = tool_gravity_wrench(R, TOOL)
        out = contact_wrench(reading, np.zeros(6), R, np.eye(3), TOOL)
        np.testing.assert_allclose(out.wrench_contact, 0.0, atol=1e-12)
        assert np.linalg.norm(reading[:3]) == pytest.approx(TOOL.mass * 9.81)


def test_a_force_at_the_compressed_pad_tip_is_recovered_with_no_moment_and_a_positive_press():
    R = random_rotations(1, seed=1)[0]
    f_contact = np.array([1.5, -2.0, -25.0])  # the surface pushes the tool back along −z
    # The pad yields 25 N / 8 kN/m = 3.1 mm: it touches that much closer to the flange.
    touch = TOOL.contact_tool0 - np.array([0.0, 0.0, 25.0 / TOOL.pad_stiffness])
    # What the sensor sees at tool0: the force, its moment about tool0, and the tool's weight.
    reading = np.concatenate((f_contact, np.cross(touch, f_contact)))
    reading = reading + tool_gravity_wrench(R, TOOL) + np.array([0.3, -0.2, 1.0, 0.01, 0.0, 0.02])
    bias = np.array([0.3, -0.2, 1.0, 0.01, 0.0, 0.02])
    out = contact_wrench(reading, bias, R, np.eye(3), TOOL)
    np.testing.assert_allclose(out.wrench_contact[:3], f_contact, atol=1e-12)
    np.testing.assert_allclose(out.wrench_contact[3:], 0.0, atol=1e-12)
    assert out.press_force == pytest.approx(25.0)
