"""Real-time factor of a headless run, the world in its own process against the world stepped
inline, measured in the same run.

Cuts of a scenario (default: the first 12 s of the pipe) run alternately with ``world="process"``
and ``world="inline"``, ``repeats`` times each, recording off (the recording is written after
the loop). A virtual machine's speed drifts from one minute to the next, often by half: the
per-mode median and the ratio of the two within this run say more than any single figure.

Prints one JSON line. Usage: ``python -m bench.headless_rtf [--seconds S] [--repeats N]``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from bench import seconds_and_repeats
from sim.headless import run_scenario
from sim.scenario import load_scenario

PIPE = Path(__file__).resolve().parents[1] / "scenarios" / "pipe_brushing.toml"


def run(seconds: float = 12.0, repeats: int = 3, scenario: Path = PIPE) -> dict[str, Any]:
    sc = load_scenario(scenario, [f"scenario.duration={seconds}"])
    rtf: dict[str, list[float]] = {"process": [], "inline": []}
    tick_p50: dict[str, list[float]] = {"process": [], "inline": []}
    for _ in range(repeats):
        for world in rtf:
            result = run_scenario(sc, world=world)
            rtf[world].append(round(sc.duration / result.wall_seconds, 2))
            tick_p50[world].append(round(result.tick_percentiles_us["tick_p50_us"], 1))
    process, inline = np.median(rtf["process"]), np.median(rtf["inline"])
    return {
        "benchmark": "headless_rtf",
        "scenario": sc.name,
        "sim_seconds": seconds,
        "repeats": repeats,
        "rtf_process": rtf["process"],
        "rtf_inline": rtf["inline"],
        "rtf_process_median": round(float(process), 2),
        "rtf_inline_median": round(float(inline), 2),
        "process_over_inline": round(float(process / inline), 2),
        "tick_p50_us_process": tick_p50["process"],
        "tick_p50_us_inline": tick_p50["inline"],
        "load_average_1min": round(os.getloadavg()[0], 2),
        "target_rtf": 15.0,
    }


def main() -> None:
    print(json.dumps(run(*seconds_and_repeats())))


if __name__ == "__main__":
    main()
