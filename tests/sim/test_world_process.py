"""The world in its own process: the same run as the world stepped inline, bit for bit; a child
that fails is reported with its traceback; nothing is left behind."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from controller.robot_io import Command
from sim.errors import SimError
from sim.headless import run_scenario
from sim.robot import SimRobot
from sim.scenario import load_scenario
from sim.world import build_world
from sim.world_process import DelayedCommands, WorldProcess
from tests import shm

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def test_the_world_process_gives_the_inline_run_bit_for_bit():
    scenario = load_scenario(SCENARIOS / "pipe_brushing.toml", ["scenario.duration=4"], seed=3)
    a = run_scenario(scenario, world="process")
    b = run_scenario(scenario, world="inline")
    assert a.log.rows == b.log.rows == 2000
    for name in a.log.columns:
        np.testing.assert_array_equal(a.log[name], b.log[name], err_msg=name)
    assert a.log.events == b.log.events
    assert any(text.startswith("contact established") for _, text in a.log.events)


@pytest.mark.parametrize("latency", [0, 1, 3])
def test_a_command_acts_latency_periods_after_the_reading_it_answers(latency: int):
    """The UR's latency counts from the reading: the delay of ``DelayedCommands`` is one of its
    periods (0 acts as 1, the least a world stepping with the previous command has)."""
    scenario = load_scenario(
        SCENARIOS / "flat_panel.toml", [f"disturbances.arm.latency_ticks={latency}"]
    )
    world = build_world(
        scenario.surfaces, base_start=scenario.base_start, arm_start=scenario.arm_start
    )
    sim = SimRobot(world, scenario.disturbances, delayed_ticks=1)
    robot = DelayedCommands(sim)
    move = Command(qd_arm=np.array([0.2, 0, 0, 0, 0, 0.0]), base_velocity=np.zeros(3))
    moving = []
    for k in range(5):
        robot.read()
        robot.write(move if k == 0 else Command.zero())  # answers reading k
        moving.append(sim.servo.velocity[0] > 0.0)  # after period k
    first = moving.index(True)
    assert first == max(latency, 1)


def test_a_child_that_fails_is_reported_with_its_traceback_and_cleaned_up():
    with pytest.raises(SimError, match="the world process stopped: exit code 1") as err:
        WorldProcess(object())  # not a scenario: the child cannot build a world from it
    assert "AttributeError" in str(err.value)
    assert "surfaces" in str(err.value)


def test_close_stops_the_child_and_frees_the_mailbox():
    scenario = load_scenario(SCENARIOS / "flat_panel.toml")
    world = WorldProcess(scenario)
    assert world.control_dt == pytest.approx(0.002)
    stamp = world.read().stamp
    world.write(Command.zero())
    assert world.t == pytest.approx(stamp + 0.002)
    before = shm.segments()
    assert MAILBOX in Path(f"/proc/{world._proc.pid}/maps").read_text()
    world.close()
    world.close()  # idempotent
    assert world._proc.returncode == 0
    assert world._mem.closed
    assert shm.segments() <= before  # the mailbox never had a name in /dev/shm


def test_the_blocking_handover_gives_the_same_readings_as_spinning():
    scenario = load_scenario(SCENARIOS / "flat_panel.toml")
    move = Command(qd_arm=np.array([0.0, 0.1, -0.1, 0.0, 0.0, 0.05]), base_velocity=np.zeros(3))
    readings = {}
    for wait in ("spin", "block"):
        with WorldProcess(scenario, wait=wait) as world:
            rows = []
            for _ in range(100):
                fb = world.read()
                rows.append(np.concatenate((fb.q(), fb.wrench_sensor, world.truth())))
                world.write(move)
            readings[wait] = np.array(rows)
    np.testing.assert_array_equal(readings["spin"], readings["block"])
    with pytest.raises(ValueError, match="wait = 'nap' is not allowed"):
        WorldProcess(scenario, wait="nap")


def test_the_headless_bench_times_both_modes_in_one_run():
    from bench.headless_rtf import run

    figures = run(seconds=0.4, repeats=1)
    assert len(figures["rtf_process"]) == len(figures["rtf_inline"]) == 1
    assert figures["rtf_process_median"] > 0 and figures["rtf_inline_median"] > 0
    ratio = figures["rtf_process_median"] / figures["rtf_inline_median"]
    assert figures["process_over_inline"] == pytest.approx(ratio, abs=0.01)


_HOLDER = """
import sys, threading, time
from pathlib import Path
from sim.scenario import load_scenario
from sim.world_process import WorldProcess
scenario = load_scenario(Path("scenarios/flat_panel.toml"))
def build_and_keep():
    # The child dies with the thread that made it (PR_SET_PDEATHSIG): the thread stays.
    world = WorldProcess(scenario, wait=sys.argv[1])
    time.sleep(60)

if sys.argv[2] == "while-building":  # killed as soon as the child has its mailbox
    threading.Thread(target=build_and_keep).start()
    print("started", flush=True)
else:
    world = WorldProcess(scenario, wait=sys.argv[1])
    print(world._proc.pid, flush=True)
time.sleep(60)
"""


MAILBOX = "/memfd:omnisurf-world"  # how the mailbox shows in /proc/<pid>/maps


def _world_child(pid: int) -> tuple[int, list[str]] | None:
    """The world process among pid's children: its pid and command line (None: not yet)."""
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            ppid = int(stat.read_text().rsplit(")", 1)[1].split()[1])
            cmdline = (stat.parent / "cmdline").read_text().split("\0")
        except (FileNotFoundError, ProcessLookupError):
            continue
        if ppid == pid and "sim.world_process" in cmdline:
            return int(stat.parent.name), cmdline
    return None


@pytest.mark.parametrize("when", ["running", "while-building"])
@pytest.mark.parametrize("wait", ["spin", "block"])
def test_a_killed_parent_leaves_neither_the_world_process_nor_its_mailbox(wait: str, when: str):
    import os
    import signal
    import subprocess
    import sys
    import time

    repo = Path(__file__).resolve().parents[2]
    before = shm.segments()
    holder = subprocess.Popen(
        [sys.executable, "-c", _HOLDER, wait, when], cwd=repo, stdout=subprocess.PIPE, text=True
    )
    try:
        assert holder.stdout is not None
        line = holder.stdout.readline().split()
        if when == "running":
            child = int(line[0])
        else:
            deadline = time.monotonic() + 60.0  # its imports, on a loaded machine
            while (found := _world_child(holder.pid)) is None and time.monotonic() < deadline:
                time.sleep(0.005)
            assert found is not None, "the world process did not start"
            child, _cmdline = found
            # Killed once the child has its scenario and its mailbox, most often before it has
            # its world (a flat panel builds in tens of milliseconds).
            maps = Path(f"/proc/{child}/maps")
            while not (mapped := MAILBOX in maps.read_text()) and time.monotonic() < deadline:
                time.sleep(0.005)
            assert mapped, "the world process did not open its mailbox"
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait(timeout=10)

    def gone() -> bool:
        try:
            os.kill(child, 0)
        except ProcessLookupError:
            return True
        # a zombie until its parent is reaped: its state says so (or it is reaped meanwhile)
        try:
            return Path(f"/proc/{child}/stat").read_text().split()[2] == "Z"
        except FileNotFoundError:
            return True

    deadline = time.monotonic() + 20.0
    while time.monotonic() < deadline and not gone():
        time.sleep(0.05)
    outlived = not gone()
    if outlived:
        os.kill(child, signal.SIGKILL)  # leave nothing spinning behind a failed test
    assert not outlived, "the world process outlived its parent"
    left = shm.leaked_since(before)
    assert left == set(), f"left behind in /dev/shm: {left}"


def test_the_world_bench_replays_a_run_into_the_same_states_and_times_each_part():
    from bench.world_step import PARTS, run

    figures = run(seconds=1.0, repeats=1, skip_s=0.2)
    assert figures["periods"] == 500
    parts = [figures[f"{part}_p50_us"] for part in PARTS]
    assert all(p > 0 for p in parts)
    assert figures["total_p50_us"] == pytest.approx(sum(parts), abs=0.05)
