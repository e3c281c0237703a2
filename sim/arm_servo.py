"""The UR's speedj servo: joint speed commands integrated into a position reference under the
joint speed and acceleration limits, with a latency of whole control periods. The world's
position actuators then track the reference (the UR's internal position loop)."""

from __future__ import annotations

from collections import deque

import numpy as np


class SpeedjServo:
    def __init__(
        self,
        q0: np.ndarray,
        speed_limit: np.ndarray,
        acceleration_limit: float,
        latency_ticks: int,
    ) -> None:
        self.reference = q0.astype(float).copy()
        self.velocity = np.zeros(6)
        self.speed_limit = speed_limit
        self._limit = np.asarray(speed_limit, dtype=float).tolist()
        self.acceleration_limit = acceleration_limit
        self._queue: deque[np.ndarray] = deque([np.zeros(6)] * latency_ticks)

    def command(self, qd: np.ndarray) -> None:
        """Queues one control period's speed command [rad/s] (6,)."""
        self._queue.append(np.asarray(qd, dtype=float).copy())

    def next_command(self) -> np.ndarray:
        """The command that takes effect this control period."""
        return self._queue.popleft() if self._queue else self.velocity

    def step(self, qd_target: np.ndarray, dt: float) -> np.ndarray:
        """Integrates the reference by dt toward ``qd_target``; returns the reference (6,)."""
        step = self.acceleration_limit * dt
        velocity = []  # six joints: plain floats beat numpy's per-call cost
        for q, v, limit in zip(
            qd_target.tolist(), self.velocity.tolist(), self._limit, strict=True
        ):
            x = min(max(q, v - step), v + step)
            velocity.append(min(max(x, -limit), limit))
        self.velocity = np.array(velocity)
        self.reference = self.reference + self.velocity * dt
        return self.reference
