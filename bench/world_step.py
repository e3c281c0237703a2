"""The world process's work per control period, alone: what a headless run's world side costs.

A run of a scenario (default: the first 12 s of the pipe) is recorded with the world inline; its
commands are then replayed into a fresh world of the same scenario and seed, which steps through
exactly the same states (checked: the replayed readings equal the logged ones). Each period is
timed in the parts the world process runs: ``write`` (the drive, the brush, the UR servo and the
MuJoCo steps, the contact and the odometry), ``read`` (the reading with the F/T model), ``truth``
(the raw truth for the metrics) and ``kinematics`` (``RobotModel.kinematics_into``: the poses, the
Jacobian and the arm's Gram eigendecomposition).

Prints one JSON line: the per-part median over ``repeats`` replays (the smallest of them: the
machine's speed drifts), the first ``skip_s`` seconds left out. Usage:
``python -m bench.world_step [--seconds S] [--repeats N]``.
"""

from __future__ import annotations

import gc
import json
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from analysis.run_log import RAW_TRUTH_SIZE
from bench import seconds_and_repeats
from controller.configuration import KINEMATICS_SIZE, RobotModel
from controller.robot_io import Command
from sim.headless import run_scenario
from sim.robot import raw_truth_into
from sim.scenario import load_scenario
from sim.world_process import scenario_robot

PIPE = Path(__file__).resolve().parents[1] / "scenarios" / "pipe_brushing.toml"
PARTS = ("write", "read", "truth", "kinematics")


def _replay(scenario: Any, qd: np.ndarray, base: np.ndarray, q_log: np.ndarray) -> np.ndarray:
    """One replay: per period, the seconds of each part, (n, 4)."""
    robot = scenario_robot(scenario)
    model = RobotModel()
    reading, truth, kinematics = np.empty(25), np.empty(RAW_TRUTH_SIZE), np.empty(KINEMATICS_SIZE)
    n = len(qd)
    seconds = np.empty((n, len(PARTS)))
    pending = Command.zero()  # the world steps with the previous command (sim.world_process)
    clock = time.perf_counter
    gc.freeze()
    try:
        for k in range(n):
            t0 = clock()
            robot.write(pending)
            t1 = clock()
            robot.read_into(reading)
            t2 = clock()
            raw_truth_into(robot, truth)
            t3 = clock()
            model.kinematics_into(reading[1:10].copy(), kinematics)
            t4 = clock()
            seconds[k] = (t1 - t0, t2 - t1, t3 - t2, t4 - t3)
            if k + 1 < n and not np.array_equal(reading[4:10], q_log[k + 1]):
                raise AssertionError(f"the replay left the recorded run at period {k + 1}")
            pending = Command(qd_arm=qd[k].copy(), base_velocity=base[k].copy())
    finally:
        gc.unfreeze()
    return seconds


def run(
    seconds: float = 12.0, repeats: int = 3, skip_s: float = 2.0, scenario: Path = PIPE
) -> dict[str, Any]:
    sc = load_scenario(scenario, [f"scenario.duration={seconds}"])
    log = run_scenario(sc, world="inline").log
    qd, base, q_log = log["qd_arm_command"], log["base_command"], log["q_arm"]
    skip = min(int(round(skip_s / sc.controller.dt)), max(len(qd) - 1, 0))
    medians = np.array(
        [np.median(_replay(sc, qd, base, q_log)[skip:], axis=0) for _ in range(repeats)]
    )
    best = medians.min(axis=0) * 1e6
    return {
        "benchmark": "world_step",
        "scenario": sc.name,
        "sim_seconds": seconds,
        "repeats": repeats,
        "periods": len(qd),
        **{f"{part}_p50_us": round(float(v), 2) for part, v in zip(PARTS, best, strict=True)},
        "total_p50_us": round(float(best.sum()), 2),
        "load_average_1min": round(os.getloadavg()[0], 2),
    }


def main() -> None:
    print(json.dumps(run(*seconds_and_repeats())))


if __name__ == "__main__":
    main()
