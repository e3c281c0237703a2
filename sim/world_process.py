"""The MuJoCo world in a process of its own, stepping while the control law computes.

A lockstep run is a chain: read, compute, step, read, ... On two cores the world and the law can
overlap if the world steps with the command of the previous period while the law computes the
next one: the command computed from the reading at t_k drives the world over [t_k+1, t_k+2],
one control period of computation latency, as on a real robot whose controller sends its command
after it has read the state. ``DelayedCommands`` is that timing in one process;
``WorldProcess`` runs the world in a child process with exactly the same sequence of steps and
readings, so the two give the same run, bit for bit (``tests/sim/test_world_process.py``).

The two processes meet in a small shared-memory mailbox: the law posts a command and waits for
the next reading, the world posts a reading once it has the command it needs. Each side spins
(yielding its core) while it waits, so a handover costs microseconds, not a wake-up.
"""

from __future__ import annotations

import gc
import os
import pickle
import subprocess
import sys
import traceback
from dataclasses import replace
from multiprocessing import resource_tracker, shared_memory
from pathlib import Path
from typing import Any

import numpy as np

from controller.configuration import Configuration, RobotModel
from controller.robot import Command, Feedback
from sim.errors import SimError

# Mailbox layout (float64 slots). The command and the reading live on separate cache lines.
_CMD_SEQ, _CMD, _STOP = 0, 1, 10  # command k posted: seq k + 1; 9 values: qd_arm(6), base(3)
_DT = 11  # the world's control period [s], set by the child
_FB_SEQ = 16  # reading k posted: seq k + 1
_FB = 17  # stamp, q_arm(6), qd_arm(6), base_pose(3), base_velocity(3), wrench(6): 25
_TRUTH = _FB + 25  # raw truth, sim.run_log.raw_truth_vector (25)
_KIN = _TRUTH + 25  # the reading's kinematics, Configuration.as_vector (86)
_ERROR = _KIN + 86  # 1: the world process failed (its traceback on stderr)
_SLOTS = _ERROR + 1
_CHECK_EVERY = 4096  # spins between checks that the other process still runs


def scenario_robot(scenario: Any) -> Any:
    """The ``sim.robot.SimRobot`` of a scenario (world, start, disturbances, control period),
    for a world whose commands come one period late (``delayed_ticks=1``)."""
    from sim.robot import SimRobot
    from sim.world import build_world

    world = build_world(
        scenario.surfaces,
        timestep=scenario.timestep,
        base_start=scenario.base_start,
        arm_start=scenario.arm_start,
    )
    return SimRobot(
        world, scenario.disturbances, control_dt=scenario.controller.dt, delayed_ticks=1
    )


class DelayedCommands:
    """A robot whose commands take effect one control period late: ``write`` steps the world
    with the previous command (zero at the first period) and keeps this one for the next.

    Wraps a ``sim.robot.SimRobot`` built with ``delayed_ticks=1`` (that period is the UR's
    cycle of latency); ``truth`` is the raw truth after the last step
    (``sim.run_log.raw_truth``)."""

    def __init__(self, robot: Any, kinematics: RobotModel | None = None) -> None:
        self.robot = robot
        self.control_dt = robot.control_dt
        self._pending = Command.zero()
        self._model = kinematics

    @property
    def t(self) -> float:
        return float(self.robot.t)

    def read(self) -> Feedback:
        """The world's reading; with ``kinematics`` (a ``RobotModel``), its forward kinematics
        attached as ``WorldProcess`` attaches them."""
        fb = self.robot.read()
        if self._model is None:
            return fb
        q = fb.q()
        cfg = Configuration.from_vector(q, self._model.configuration(q).as_vector())
        return replace(fb, kinematics=cfg)

    def write(self, command: Command) -> None:
        self.robot.write(self._pending)
        self._pending = command

    def truth(self) -> np.ndarray:
        from sim.run_log import raw_truth, raw_truth_vector

        return raw_truth_vector(raw_truth(self.robot))

    def close(self) -> None:
        pass


class WorldProcess:
    """``DelayedCommands`` on a world stepped by a child process, which also runs the forward
    kinematics of each reading (attached as ``Feedback.kinematics``).

    Args:
        scenario: the ``sim.scenario.Scenario`` whose world, start and disturbances to build
            (``scenario_robot``).
        mjcf_path: the robot description of the law's ``RobotModel`` (None: the default one).

    Raises:
        SimError: the world could not be built, or the child stopped (its traceback included).
    """

    def __init__(self, scenario: Any, mjcf_path: str | Path | None = None) -> None:
        self._shm = shared_memory.SharedMemory(create=True, size=_SLOTS * 8)
        self._box = np.ndarray((_SLOTS,), dtype=np.float64, buffer=self._shm.buf)
        self._box[:] = 0.0
        # A child of its own (not multiprocessing's spawn, which re-imports the caller's main).
        self._proc = subprocess.Popen(
            [sys.executable, "-m", "sim.world_process", self._shm.name],
            stdin=subprocess.PIPE,
            stderr=subprocess.PIPE,
            cwd=str(Path(__file__).resolve().parents[1]),
        )
        assert self._proc.stdin is not None
        self._proc.stdin.write(pickle.dumps((scenario, mjcf_path)))
        self._proc.stdin.close()
        self._k = 0  # readings received
        self._closed = False
        try:
            self._receive()
        except BaseException:
            self.close()
            raise
        self.control_dt = float(self._control_dt)

    @property
    def t(self) -> float:
        return self._t

    def read(self) -> Feedback:
        return self._feedback

    def write(self, command: Command) -> None:
        box = self._box
        box[_CMD : _CMD + 6] = command.qd_arm
        box[_CMD + 6 : _CMD + 9] = command.base_velocity
        box[_CMD_SEQ] = self._k  # command k - 1 (the reading it answered is k - 1)
        self._receive()

    def truth(self) -> np.ndarray:
        """The raw truth after the last step, flat (``sim.run_log.raw_truth_vector``)."""
        return self._truth

    def close(self) -> None:
        """Stops the child and frees the mailbox (idempotent)."""
        if self._closed:
            return
        self._closed = True
        self._box[_STOP] = 1.0
        try:
            self._proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._proc.wait()
        if self._proc.stderr is not None:
            self._proc.stderr.close()
        del self._box
        self._shm.close()
        self._shm.unlink()

    def __enter__(self) -> WorldProcess:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _receive(self) -> None:
        box = self._box
        want = self._k + 1
        spins = 0
        while box[_FB_SEQ] != want:
            spins += 1
            if spins % _CHECK_EVERY == 0 and (box[_ERROR] or self._proc.poll() is not None):
                raise SimError(f"the world process stopped: {self._child_error()}")
            os.sched_yield()
        self._k = want
        v = box[_FB:_ERROR].copy()
        self._t = float(v[0])
        self._control_dt = box[_DT]
        base_pose, q_arm = v[13:16], v[1:7]
        self._feedback = Feedback(
            stamp=float(v[0]),
            q_arm=q_arm,
            qd_arm=v[7:13],
            base_pose=base_pose,
            base_velocity=v[16:19],
            wrench_sensor=v[19:25],
            kinematics=Configuration.from_vector(
                np.concatenate((base_pose, q_arm)), v[_KIN - _FB : _ERROR - _FB]
            ),
        )
        self._truth = v[25 : _KIN - _FB]

    def _child_error(self) -> str:
        try:
            code = self._proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            code = self._proc.wait()
        assert self._proc.stderr is not None
        err = self._proc.stderr.read().decode(errors="replace").strip()
        return f"exit code {code}" + (f"\n{err}" if err else "")


def _world_main(shm_name: str, scenario: Any, mjcf_path: str | Path | None) -> None:
    """The child: builds the world, posts reading 0, then per command: step, read, post."""
    shm = shared_memory.SharedMemory(name=shm_name)
    # The parent owns the block: the child's resource tracker must not unlink it at exit.
    resource_tracker.unregister(shm._name, "shared_memory")  # type: ignore[attr-defined]
    box = np.ndarray((_SLOTS,), dtype=np.float64, buffer=shm.buf)
    try:
        from sim.run_log import raw_truth, raw_truth_vector

        robot = scenario_robot(scenario)
        model = RobotModel(mjcf_path)
        box[_DT] = robot.control_dt
        staged = np.empty(_ERROR - _FB)

        def stage() -> None:
            fb = robot.read()
            staged[0] = fb.stamp
            staged[1:7] = fb.q_arm
            staged[7:13] = fb.qd_arm
            staged[13:16] = fb.base_pose
            staged[16:19] = fb.base_velocity
            staged[19:25] = fb.wrench_sensor
            staged[25 : _KIN - _FB] = raw_truth_vector(raw_truth(robot))
            staged[_KIN - _FB :] = model.configuration(fb.q()).as_vector()

        stage()
        gc.freeze()  # the world's objects live through the run: the collector leaves them be
        box[_FB:_ERROR] = staged
        box[_FB_SEQ] = 1.0
        pending = Command.zero()
        k = 0  # readings posted so far, minus one
        parent = os.getppid()
        while True:
            robot.write(pending)
            stage()
            spins = 0
            while box[_CMD_SEQ] != k + 1:
                if box[_STOP]:
                    return
                spins += 1
                if spins % _CHECK_EVERY == 0 and os.getppid() != parent:
                    return  # the law's process is gone
                os.sched_yield()
            if box[_STOP]:
                return
            cmd = box[_CMD : _CMD + 9].copy()
            pending = Command(qd_arm=cmd[:6], base_velocity=cmd[6:9])
            box[_FB:_ERROR] = staged
            k += 1
            box[_FB_SEQ] = k + 1
    except BaseException:
        traceback.print_exc()
        box[_ERROR] = 1.0
        raise SystemExit(1) from None
    finally:
        del box
        shm.close()


if __name__ == "__main__":
    _world_main(sys.argv[1], *pickle.loads(sys.stdin.buffer.read()))
