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
        self.state: np.ndarray | None = None
        if profile is None:
            self.bias = np.zeros(6)
            self.alpha = 1.0
        else:
            bound = np.array([profile.bias_force] * 3 + [profile.bias_torque] * 3)
            self.bias = rng.uniform(-bound, bound)
            self._noise_scale = np.array([profile.noise_force] * 3 + [profile.noise_torque] * 3)
            self._noise_scale_list = self._noise_scale.tolist()
            self.normal = NormalStream(rng)
            tau = 1.0 / (2.0 * math.pi * profile.bandwidth_hz)
            self.alpha = dt / (dt + tau)

    def read(self, wrench_true: np.ndarray) -> np.ndarray:
        """A reading (6,) from the true external wrench on the tool (6,), in tool0."""
        if self.state is None:
            self.state = wrench_true.copy()
        # Six axes: plain floats beat numpy's per-call cost (the same operations, in order).
        alpha = self.alpha
        state = [
            s + alpha * (w - s)
            for s, w in zip(self.state.tolist(), wrench_true.tolist(), strict=True)
        ]
        self.state = np.array(state)
        p = self.profile
        if p is None:
            return self.state.copy()
        z = self.normal.take(9).tolist()
        drift = p.drift_force * math.sqrt(self.dt)
        bias = self.bias.tolist()
        for i in range(3):
            bias[i] += z[6 + i] * drift
        self.bias = np.array(bias)
        scale = self._noise_scale_list
        return np.array([state[i] + bias[i] + z[i] * scale[i] for i in range(6)])
