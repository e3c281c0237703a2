"""The mecanum base as it really follows a velocity command: lag, acceleration limit, roller
vibration that grows with speed, wheel slip that odometry does not see, floor sway.

Pure state update, one call per physics step; ``sim.robot`` applies the result to MuJoCo's base
velocity actuators and integrates the odometry.
"""

from __future__ import annotations

import math

import numpy as np

from sim.disturbances import BaseProfile
from sim.noise import NormalStream


class BaseDrive:
    """Attributes after ``step`` (base frame, (3,) each): ``wheel_velocity`` (the wheels' motion
    the drive produces), ``true_velocity`` (the chassis velocity target it gives the world) and
    ``slip_velocity`` (wheel motion lost to slip: the encoders count it, the chassis never moves
    by it, so odometry = true chassis motion + slip_velocity drifts from the truth)."""

    def __init__(self, profile: BaseProfile | None, rng: np.random.Generator, dt: float):
        self.profile = profile
        self.rng = rng
        self.normal = NormalStream(rng)
        self.dt = dt
        self.wheel_velocity = np.zeros(3)
        self.true_velocity = np.zeros(3)
        self.slip_velocity = np.zeros(3)
        self._vib = [0.0, 0.0, 0.0]
        self._slip = profile.slip if profile else 0.0
        self._t = 0.0
        if profile is not None:  # per-step constants
            self._k = dt / (profile.lag + dt)
            self._step = profile.acceleration_limit * dt
            self._slip_sigma = profile.slip_noise * math.sqrt(dt)
            self._a = min(1.0, 2.0 * math.pi * profile.vibration_hz * dt)
            self._vib_norm = math.sqrt(2.0 / self._a)

    def step(self, command: np.ndarray) -> np.ndarray:
        """Advances by dt toward ``command`` (v_x, v_y, ω in base_link); returns true velocity."""
        p, dt = self.profile, self.dt
        self._t += dt
        if p is None:
            self.wheel_velocity = command.copy()
            self.true_velocity = command.copy()
            return self.true_velocity
        # Drive: first-order lag, then the drive's acceleration limit (plain floats: 3 DOF).
        k, step = self._k, self._step
        wheel = self.wheel_velocity.tolist()
        cmd = command.tolist()
        for i in range(3):
            desired = wheel[i] + (cmd[i] - wheel[i]) * k
            wheel[i] = min(max(desired, wheel[i] - step), wheel[i] + step)
        # Slip: a slowly varying fraction of the wheel motion is lost.
        z = self.normal.take(4).tolist()
        self._slip += (p.slip - self._slip) * dt + self._slip_sigma * z[3]
        self._slip = min(max(self._slip, 0.0), 0.3)
        # Roller vibration: band-limited noise around vibration_hz, σ proportional to speed.
        speed = math.hypot(wheel[0], wheel[1])
        a = self._a
        vib = self._vib = [v + a * (z[i] - v) for i, v in enumerate(self._vib)]
        gain = p.vibration * speed * self._vib_norm
        slip = self._slip
        self.wheel_velocity = np.array(wheel)
        self.slip_velocity = np.array([w * slip for w in wheel])
        true = [
            wheel[0] * (1.0 - slip) + vib[0] * gain,
            wheel[1] * (1.0 - slip) + vib[1] * gain,
            wheel[2] * (1.0 - slip) + vib[2] * gain * 0.5,
        ]
        if p.floor_unevenness > 0.0:
            # Sway from an uneven floor: tilting about the wheels moves the deck sideways.
            phase = 2.0 * math.pi * self._t
            true[1] += p.floor_unevenness * speed * 2.0 * math.pi * math.cos(phase * 1.3)
        self.true_velocity = np.array(true)
        return self.true_velocity
