"""The wrist F/T sensor model: MuJoCo's flange wrench with the UR5e sensor's noise, bias, bandwidth.

MuJoCo's force/torque sensors at tool0 give the force the parent (wrist_3) exerts on the tool;
the reading reported here is its negative, the wrench the outside applies to the tool, as
``controller.wrench`` defines it (the tool's own weight included).
"""

from __future__ import annotations

import math

import numpy as np

from sim.disturbances import FtSensorProfile
from sim.noise import NormalStream


class FtSensor:
    """Turns the true flange wrench into a sensor reading, one sample per control period."""

    def __init__(self, profile: FtSensorProfile | None, rng: np.random.Generator, dt: float):
        self.profile = profile
        self.rng = rng
        self.dt = dt
        self._state: list[float] | None = None
        if profile is None:
            self._bias = [0.0] * 6
            self.alpha = 1.0
        else:
            bound = np.array([profile.bias_force] * 3 + [profile.bias_torque] * 3)
            self._bias = rng.uniform(-bound, bound).tolist()
            self._drift_step = profile.drift_force * math.sqrt(dt)
            self._noise_scale = [profile.noise_force] * 3 + [profile.noise_torque] * 3
            self.normal = NormalStream(rng)
            tau = 1.0 / (2.0 * math.pi * profile.bandwidth_hz)
            self.alpha = dt / (dt + tau)

    def read(self, wrench_true: np.ndarray) -> list[float]:
        """A reading (6 floats) from the true external wrench on the tool (6,), in tool0."""
        # Six axes: plain floats beat numpy's per-call cost (the same operations, in order).
        true = wrench_true.tolist()
        if self._state is None:
            self._state = true
        alpha = self.alpha
        state = self._state = [s + alpha * (w - s) for s, w in zip(self._state, true, strict=True)]
        p = self.profile
        if p is None:
            return list(state)
        z = self.normal.floats(9)
        drift = self._drift_step
        bias = self._bias
        for i in range(3):
            bias[i] += z[6 + i] * drift
        scale = self._noise_scale
        return [state[i] + bias[i] + z[i] * scale[i] for i in range(6)]
