"""The fixed-rate control loop: the clock and the I/O around the pure law.

``ControlLoop.tick`` reads the robot, steps the tracker and writes the command. Two ways to run:

- lockstep (``run_lockstep``): tick as fast as possible; a lockstep robot advances its world by
  one control period in ``write`` (deterministic simulation, faster than real time);
- wall clock (``run_realtime``): one tick per period against absolute deadlines of a monotonic
  clock, counting overruns (a tick that ends after its deadline) instead of drifting.

Operator input, requests, trajectories and parameter changes may come from other threads
(a transport's callbacks); they are queued under a lock and taken at the start of a tick.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from controller.errors import ControllerError
from controller.modes import Request
from controller.params import ControllerParams
from controller.robot_io import Feedback, OperatorInput, Robot
from controller.tare import Tare
from controller.tracker import StepResult, SurfaceTracker, TrackerState
from controller.trajectory import Trajectory


@dataclass
class LoopStats:
    """Timing of the loop so far.

    Attributes:
        ticks: ticks run.
        overruns: ticks that ended after their deadline (wall-clock mode).
        missed_periods: periods skipped after overruns (the loop never bursts to catch up).
        worst_lateness: largest overrun [s].
        tick_seconds: compute time of the recent ticks [s] (a ring of the last 10 000).
    """

    ticks: int = 0
    overruns: int = 0
    missed_periods: int = 0
    worst_lateness: float = 0.0
    tick_seconds: np.ndarray = field(default_factory=lambda: np.zeros(10_000))

    def record(self, seconds: float) -> None:
        self.tick_seconds[self.ticks % len(self.tick_seconds)] = seconds
        self.ticks += 1

    def percentiles_us(self) -> dict[str, float]:
        n = min(self.ticks, len(self.tick_seconds))
        if n == 0:
            return {"tick_p50_us": 0.0, "tick_p99_us": 0.0, "tick_max_us": 0.0}
        x = self.tick_seconds[:n] * 1e6
        return {
            "tick_p50_us": float(np.percentile(x, 50)),
            "tick_p99_us": float(np.percentile(x, 99)),
            "tick_max_us": float(x.max()),
        }


TickCallback = Callable[[Feedback, StepResult], None]


class ControlLoop:
    """Runs a SurfaceTracker against a Robot."""

    def __init__(
        self,
        tracker: SurfaceTracker,
        robot: Robot,
        state: TrackerState | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.tracker = tracker
        self.robot = robot
        self.state = state or TrackerState()
        self.clock = clock
        self.stats = LoopStats()
        self.last: StepResult | None = None
        self.last_feedback: Feedback | None = None
        self._lock = threading.Lock()
        self._operator: OperatorInput | None = None
        self._requests: list[Request] = []
        self._pending: list[Callable[[TrackerState, Feedback], TrackerState]] = []
        self._events: list[str] = []
        self._tare = Tare(tracker.robot, tracker.params)
        self._tare_request: tuple[int | None] | None = None  # (samples,) asked for, not started

    # --- inputs, thread-safe ------------------------------------------------------------------

    def submit_operator(self, operator: OperatorInput) -> None:
        with self._lock:
            self._operator = operator

    def submit_request(self, request: Request) -> None:
        with self._lock:
            self._requests.append(request)

    def submit_trajectory(self, trajectory: Trajectory | None) -> None:
        with self._lock:
            self._pending.append(lambda s, fb: self.tracker.set_trajectory(s, trajectory))

    def submit_params(self, params: ControllerParams) -> None:
        """Swaps the law's parameters at the next tick (already validated by construction)."""

        def apply(s: TrackerState, fb: Feedback) -> TrackerState:
            self.tracker = self.tracker.with_params(params)
            self._tare.params = params
            return s

        with self._lock:
            self._pending.append(apply)

    def submit_tare(self, samples: int | None = None) -> None:
        """Captures the F/T bias over ``samples`` ticks from the next one (None: the parameters'
        ``tare_readings``); ``controller.tare`` states the rules (approaches asked for meanwhile
        wait, refusals, restarts)."""
        count = None if samples is None else max(1, int(samples))
        with self._lock:
            self._tare_request = (count,)

    def hold_approach(self) -> None:
        """Holds approaches from now until the next tare completes (a tare about to be asked
        for, e.g. once the robot's own sensor is zeroed)."""
        with self._lock:
            self._tare.hold()

    @property
    def taring(self) -> bool:
        return self._tare.taring

    # --- running ------------------------------------------------------------------------------

    def tick(self) -> StepResult:
        """One period: read, step, write. Returns what was commanded and why."""
        start = time.perf_counter()
        with self._lock:
            operator, self._operator = self._operator, None
            requests, self._requests = tuple(self._requests), []
            pending, self._pending = self._pending, []
            tare_request, self._tare_request = self._tare_request, None
        feedback = self.robot.read()
        state = self.state
        for change in pending:
            state = change(state, feedback)
        if tare_request is not None:
            self._tare.start(tare_request[0])
        requests = self._tare.gate(requests, self._events)
        if self._tare.running:
            state = self._tare.collect(state, feedback, self._events)
        state, result = self.tracker.step(state, feedback, operator, requests)
        self.robot.write(result.command)
        self.state = state
        if self._events:
            result = _with_events(result, tuple(self._events))
            self._events = []
        self.last, self.last_feedback = result, feedback
        self.stats.record(time.perf_counter() - start)
        return result

    def run_lockstep(self, ticks: int, on_tick: TickCallback | None = None) -> None:
        """Runs ``ticks`` periods back to back (the robot's write advances its world)."""
        for _ in range(ticks):
            result = self.tick()
            if on_tick is not None:
                on_tick(self.last_feedback, result)  # type: ignore[arg-type]

    def run_realtime(
        self,
        stop: threading.Event,
        on_tick: TickCallback | None = None,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        """Runs one tick per control period until ``stop`` is set, against absolute deadlines.

        A tick that ends after its deadline counts as an overrun; the next deadline is then
        moved to the next period boundary after now, so the loop never bursts to catch up.
        """
        period = self.tracker.params.dt
        deadline = self.clock() + period  # when this tick must be done and the next one starts
        while not stop.is_set():
            result = self.tick()
            if on_tick is not None:
                on_tick(self.last_feedback, result)  # type: ignore[arg-type]
            now = self.clock()
            if now > deadline:
                self.stats.overruns += 1
                self.stats.worst_lateness = max(self.stats.worst_lateness, now - deadline)
                skipped = int((now - deadline) / period) + 1
                self.stats.missed_periods += skipped
                deadline += period * skipped
            sleep(max(deadline - self.clock(), 0.0))
            period = self.tracker.params.dt
            deadline += period


def _with_events(result: StepResult, extra: tuple[str, ...]) -> StepResult:
    return StepResult(
        command=result.command,
        mode=result.mode,
        fault=result.fault,
        events=result.events + extra,
        diagnostics=result.diagnostics,
    )


__all__ = ["ControlLoop", "ControllerError", "LoopStats"]
