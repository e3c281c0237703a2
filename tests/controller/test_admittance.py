"""Normal-axis admittance (eq. 9) on a spring contact."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from controller.admittance import AdmittanceParams, admittance_step


def simulate(params: AdmittanceParams, stiffness: float, setpoint: float, seconds: float = 2.0):
    """Ideal tool tracking on a spring surface at z = 0: F = k max(z, 0)."""
    dt, z, z_dot = 0.002, 0.0, 0.0
    forces = []
    for _ in range(int(seconds / dt)):
        force = stiffness * max(z, 0.0)
        z_dot = admittance_step(z_dot, force, setpoint, params, dt)
        z += z_dot * dt
        forces.append(force)
    return np.array(forces)


@pytest.mark.parametrize(
    ("mass", "damping", "stiffness"),
    [(0.7, 70.0, 8000.0), (2.0, 100.0, 8000.0), (0.5, 50.0, 20000.0)],
)
def test_admittance_converges_to_the_setpoint_within_the_predicted_overshoot(
    mass, damping, stiffness
):
    params = AdmittanceParams(mass=mass, damping=damping)
    forces = simulate(params, stiffness, 25.0)
    assert forces[-1] == pytest.approx(25.0, abs=0.05)
    # Second-order system M z'' + B z' + k z = F_d: ζ = B / (2 sqrt(k M)).
    zeta = damping / (2.0 * math.sqrt(stiffness * mass))
    predicted = math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2)) if zeta < 1 else 0.0
    overshoot = forces.max() / 25.0 - 1.0
    assert overshoot <= predicted + 0.02


def test_admittance_backs_out_when_pressing_too_hard():
    params = AdmittanceParams()
    assert admittance_step(0.0, 40.0, 25.0, params, 0.002) < 0.0
    assert admittance_step(0.0, 10.0, 25.0, params, 0.002) > 0.0
    assert admittance_step(0.0, 25.0, 25.0, params, 0.002) == 0.0


@given(st.floats(-1.0, 1.0), st.floats(-100.0, 100.0), st.floats(0.0, 50.0))
def test_admittance_speed_never_exceeds_its_bound(z_dot, force, setpoint):
    params = AdmittanceParams()
    assert abs(admittance_step(z_dot, force, setpoint, params, 0.002)) <= params.max_speed
