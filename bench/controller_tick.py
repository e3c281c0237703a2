"""Times the surface tracker's full ``step()`` at 9 DOF, in contact, with the operator moving.

Two measurements of the same ticks: ``closed_loop_*`` times ``step()`` while an ideal robot on a
spring plane runs between ticks (its work evicts caches, as a real loop's I/O would);
``tick_*`` replays the recorded feedback and operator inputs to the law back to back, the cost of
the law alone. Also the pinocchio-only part (forward kinematics and the contact Jacobian, the
calls ``Configuration`` makes) and its share of the tick. Prints one JSON line.
"""

from __future__ import annotations

import gc
import json
import os
import time

import numpy as np
import pinocchio as pin

from controller.configuration import RobotModel
from controller.modes import Mode, Request
from controller.params import ControllerParams
from controller.robot_io import Feedback, OperatorInput
from controller.tracker import SurfaceTracker, TrackerState
from sim.ideal_plane import SpringPlane


def run(ticks: int = 20_000, warmup: int = 2_000, pin_cpu: bool = False) -> dict[str, object]:
    """Runs the benchmark; ``pin_cpu`` keeps the process on one core (as a real-time control
    loop on an isolated core would be): it removes migrations from the tail on an idle machine
    and makes the tail far worse when other work shares that core."""
    cpu = None
    if pin_cpu and hasattr(os, "sched_setaffinity"):
        cpu = max(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {cpu})
    robot = RobotModel()
    tracker = SurfaceTracker(ControllerParams(), robot)
    world = SpringPlane(robot, np.array([-1.0, 0.0, 0.0]))
    state = TrackerState()
    requests: tuple[Request, ...] = (Request.APPROACH,)
    seq = 0
    # Reach contact first (not timed). An approach is hold-to-run: the operator's input (zero
    # velocities, the deadman held) stays fresh all the way.
    for _ in range(5_000):
        seq += 1
        hold = OperatorInput(np.zeros(2), np.zeros(3), world.t, seq)
        state, result = tracker.step(state, world.read(), hold, requests)
        requests = ()
        world.write(result.command)
        if result.mode is Mode.TELEOP:
            break
    tick_s = np.empty(ticks)
    pin_s = np.empty(ticks)
    recorded: list[tuple[Feedback, OperatorInput]] = []
    start_state = state
    model, data, frame = robot.model, robot.data, robot.contact_frame
    gc.disable()
    try:
        for i in range(warmup + ticks):
            seq += 1
            phase = (i // 1000) % 2
            op = OperatorInput(
                np.array([0.03 if phase else -0.03, 0.02]),
                np.array([0.05 if phase else -0.05, 0.05, 0.02]),
                world.t,
                seq,
            )
            fb = world.read()
            t0 = time.perf_counter()
            state, result = tracker.step(state, fb, op)
            t1 = time.perf_counter()
            q = fb.q()
            t2 = time.perf_counter()
            pin.computeJointJacobians(model, data, q)
            pin.updateFramePlacements(model, data)
            pin.getFrameJacobian(model, data, frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            t3 = time.perf_counter()
            world.write(result.command)
            if i >= warmup:
                tick_s[i - warmup] = t1 - t0
                pin_s[i - warmup] = t3 - t2
            else:
                start_state = state
            if i >= warmup - 1:
                recorded.append((fb, op))
        # Replay: the same inputs, the law alone, back to back.
        replay_s = np.empty(ticks)
        state = start_state
        for k, (fb, op) in enumerate(recorded[1 : ticks + 1]):
            t0 = time.perf_counter()
            state, result = tracker.step(state, fb, op)
            replay_s[k] = time.perf_counter() - t0
    finally:
        gc.enable()
    closed_us, tick_us, pin_us = tick_s * 1e6, replay_s * 1e6, pin_s * 1e6
    return {
        "benchmark": "controller_tick",
        "dof": 9,
        "ticks": ticks,
        "tick_p50_us": round(float(np.percentile(tick_us, 50)), 1),
        "tick_p99_us": round(float(np.percentile(tick_us, 99)), 1),
        "tick_max_us": round(float(tick_us.max()), 1),
        "closed_loop_tick_p50_us": round(float(np.percentile(closed_us, 50)), 1),
        "closed_loop_tick_p99_us": round(float(np.percentile(closed_us, 99)), 1),
        "pinocchio_p50_us": round(float(np.percentile(pin_us, 50)), 2),
        "pinocchio_share_p50": round(
            float(np.percentile(pin_us, 50) / np.percentile(tick_us, 50)), 3
        ),
        "target_p99_us": 200.0,
        "pinned_cpu": cpu,
        "final_mode": str(result.mode),
    }


def main() -> None:
    print(json.dumps(run()))


if __name__ == "__main__":
    main()
