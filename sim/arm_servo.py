"""The UR's speedj servo: joint speed commands integrated into a position reference under the
joint speed and acceleration limits, with a latency of whole control periods. The world's
position actuators then track the reference (the UR's internal position loop)."""

from __future__ import annotations

from collections import deque

import numpy as np


class SpeedjServo:
    """The reference and its speed live as plain floats (six joints: numpy's per-call cost
    would dominate); ``reference`` and ``velocity`` give them as arrays."""

    def __init__(
        self,
        q0: np.ndarray,
        speed_limit: np.ndarray,
        acceleration_limit: float,
        latency_ticks: int,
    ) -> None:
        self._reference: list[float] = np.asarray(q0, dtype=float).tolist()
        self._velocity = [0.0] * 6
        self.speed_limit = speed_limit
        self._limit = np.asarray(speed_limit, dtype=float).tolist()
        self.acceleration_limit = acceleration_limit
        self._queue: deque[list[float]] = deque([[0.0] * 6] * latency_ticks)

    @property
    def reference(self) -> np.ndarray:
        """The position reference [rad] (6,)."""
        return np.array(self._reference)

    @property
    def velocity(self) -> np.ndarray:
        """The reference's speed [rad/s] (6,)."""
        return np.array(self._velocity)

    def command(self, qd: np.ndarray) -> None:
        """Queues one control period's speed command [rad/s] (6,)."""
        self._queue.append(np.asarray(qd, dtype=float).tolist())

    def next_command(self) -> list[float]:
        """The command that takes effect this control period (6 floats)."""
        return self._queue.popleft() if self._queue else list(self._velocity)

    def step(self, qd_target: list[float], dt: float) -> list[float]:
        """Integrates the reference by dt toward ``qd_target`` (6 floats); returns the
        reference (6 floats)."""
        step = self.acceleration_limit * dt
        velocity = self._velocity
        reference = self._reference
        limits = self._limit
        for i in range(6):
            # The speed change, then the joint speed limit: controller.scalar.clamp written
            # out, its two calls a joint costing more than the comparisons.
            x, lo, hi = qd_target[i], velocity[i] - step, velocity[i] + step
            x = lo if lo > x else x
            x = hi if hi < x else x
            lo, hi = -limits[i], limits[i]
            x = lo if lo > x else x
            v = velocity[i] = hi if hi < x else x
            reference[i] += v * dt
        return reference
