"""The mecanum base as it really follows a velocity command: lag, acceleration limit, roller
vibration that grows with speed, wheel slip that odometry does not see, floor sway.

Pure state update, one call per physics step; ``sim.robot`` applies the result to MuJoCo's base
velocity actuators and integrates the odometry.
"""

from __future__ import annotations

import math

import numpy as np

from controller.scalar import clamp
from sim.disturbances import BaseProfile
from sim.noise import NormalStream


class BaseDrive:
    """``step`` gives, in the base frame, the true velocity (the chassis velocity target the
    drive gives the world) and the slip velocity (wheel motion lost to slip: the encoders count
    it, the chassis never moves by it, so odometry = true chassis motion + slip drifts from the
    truth). Three axes: the state lives as plain floats (numpy's per-call cost would dominate)."""

    def __init__(self, profile: BaseProfile | None, rng: np.random.Generator, dt: float):
        self.profile = profile
        self.rng = rng
        self.normal = NormalStream(rng)
        self.dt = dt
        self._wheel = [0.0, 0.0, 0.0]  # the wheels' motion the drive produces
        self._slip_velocity = [0.0, 0.0, 0.0]
        self._vib = [0.0, 0.0, 0.0]
        self._slip = profile.slip if profile else 0.0
        self._t = 0.0
        if profile is not None:  # per-step constants
            self._k = dt / (profile.lag + dt)
            self._step = profile.acceleration_limit * dt
            self._slip_sigma = profile.slip_noise * math.sqrt(dt)
            self._a = min(1.0, 2.0 * math.pi * profile.vibration_hz * dt)
            self._vib_norm = math.sqrt(2.0 / self._a)

    def step(self, command: list[float]) -> tuple[list[float], list[float]]:
        """Advances by dt toward ``command`` (v_x, v_y, ω in base_link); returns the true
        velocity and the slip velocity (3 floats each)."""
        p, dt = self.profile, self.dt
        self._t += dt
        if p is None:
            self._wheel = list(command)
            return list(command), self._slip_velocity
        # Drive: first-order lag, then the drive's acceleration limit.
        k, step = self._k, self._step
        wheel = self._wheel
        for i in range(3):
            w = wheel[i]
            wheel[i] = clamp(w + (command[i] - w) * k, w - step, w + step)
        # Slip: a slowly varying fraction of the wheel motion is lost.
        z = self.normal.floats(4)
        self._slip += (p.slip - self._slip) * dt + self._slip_sigma * z[3]
        self._slip = clamp(self._slip, 0.0, 0.3)
        # Roller vibration: band-limited noise around vibration_hz, σ proportional to speed.
        speed = math.hypot(wheel[0], wheel[1])
        a = self._a
        vib = self._vib = [v + a * (z[i] - v) for i, v in enumerate(self._vib)]
        gain = p.vibration * speed * self._vib_norm
        slip = self._slip
        self._slip_velocity = [w * slip for w in wheel]
        true = [
            wheel[0] * (1.0 - slip) + vib[0] * gain,
            wheel[1] * (1.0 - slip) + vib[1] * gain,
            wheel[2] * (1.0 - slip) + vib[2] * gain * 0.5,
        ]
        if p.floor_unevenness > 0.0:
            # Sway from an uneven floor: tilting about the wheels moves the deck sideways.
            phase = 2.0 * math.pi * self._t
            true[1] += p.floor_unevenness * speed * 2.0 * math.pi * math.cos(phase * 1.3)
        return true, self._slip_velocity
