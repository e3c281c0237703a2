"""The MuJoCo world in a process of its own, stepping while the control law computes.

A lockstep run is a chain: read, compute, step, read, ... On two cores the world and the law can
overlap if the world steps with the command of the previous period while the law computes the
next one: the command computed from the reading at t_k drives the world over [t_k+1, t_k+2],
one control period of computation latency, as on a real robot whose controller sends its command
after it has read the state. ``DelayedCommands`` is that timing in one process;
``WorldProcess`` runs the world in a child process with exactly the same sequence of steps and
readings, so the two give the same run, bit for bit (``tests/sim/test_world_process.py``).

The two processes meet in a small shared-memory mailbox (an anonymous ``memfd``: no name in
``/dev/shm``, so it goes with its processes however they die): the law posts a command, the world
steps with it and posts the reading that follows as soon as it has it, in one of two slots
(reading k in slot k mod 2: the world writes reading k + 2 only after the command that answers
reading k, so the slot the law reads is never being written). While waiting, each side spins
(yielding its core: a handover costs microseconds) or, for a loop paced in real time, sleeps on
a pipe.
"""

from __future__ import annotations

import ctypes
import gc
import mmap
import os
import pickle
import signal
import subprocess
import sys
import traceback
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from analysis.run_log import RAW_TRUTH_SIZE
from controller.configuration import KINEMATICS_SIZE, Configuration, RobotModel
from controller.robot_io import Command, Feedback
from sim.errors import SimError
from sim.robot import SimRobot, raw_truth_into
from sim.world import build_world

# Mailbox layout (float64 slots), each part on cache lines of its own. Two command slots:
# [seq (command k, answering reading k: k + 1), qd_arm(6), base(3)], command k in slot k mod 2
# (the law may post command k + 1 before the world has taken command k).
_CMD_AT = (0, 16)
_STOP = 32  # 1: the law's side closes the mailbox
_DT = 33  # the world's control period [s], set by the child
_ERROR = 34  # 1: the world process failed (its traceback on stderr)
# A reading slot: [seq (reading k: k + 1), stamp, base_pose(3), q_arm(6) (together: q),
# qd_arm(6), base_velocity(3), wrench(6), raw truth (25, analysis.run_log.raw_truth_into),
# kinematics (KINEMATICS_SIZE, RobotModel.kinematics_into)]; two of them, 8-slot aligned.
_READING = 25
_TRUTH = 1 + _READING  # offsets within a slot
_KIN = _TRUTH + 25
_SLOT = _KIN + KINEMATICS_SIZE
_SLOT_AT = (40, 40 + (_SLOT + 7) // 8 * 8)
_SLOTS = _SLOT_AT[1] + _SLOT
WAITS = ("spin", "block")
_CHECK_EVERY = 4096  # spins between checks that the other process still runs
PR_SET_PDEATHSIG = 1  # linux/prctl.h


def scenario_robot(scenario: Any) -> Any:
    """The ``sim.robot.SimRobot`` of a scenario (world, start, disturbances, control period),
    for a world whose commands come one period late (``delayed_ticks=1``)."""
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
    cycle of latency); ``truth`` is the raw truth after the last step, flat
    (``analysis.run_log.raw_truth_into``)."""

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
        v = np.empty(KINEMATICS_SIZE)
        self._model.kinematics_into(q, v)
        cfg = Configuration.from_vector(q, v)
        return replace(fb, kinematics=cfg)

    def write(self, command: Command) -> None:
        self.robot.write(self._pending)
        self._pending = command

    def truth(self) -> np.ndarray:
        return raw_truth_into(self.robot, np.empty(RAW_TRUTH_SIZE))

    def close(self) -> None:
        pass


def _dies_with_this_thread() -> Callable[[], None] | None:
    """A ``preexec_fn`` by which the kernel SIGKILLs the child when the calling thread ends
    (``PR_SET_PDEATHSIG``), set between fork and exec: a parent killed while the child still
    imports or builds its world, or later, takes it along at once, with no interpreter shutdown
    to wait for (seconds on a busy machine). A parent gone before the call is caught by its pid.
    None where there is no ``prctl``: the child's own checks on its parent remain."""
    try:
        prctl = ctypes.CDLL(None, use_errno=True).prctl  # resolved here, not in the forked child
    except (OSError, AttributeError):
        return None
    parent = os.getpid()

    def die_with_parent() -> None:
        if prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) != 0 or os.getppid() != parent:
            os._exit(1)

    return die_with_parent


class WorldProcess:
    """``DelayedCommands`` on a world stepped by a child process, which also runs the forward
    kinematics of each reading (attached as ``Feedback.kinematics``).

    Args:
        scenario: the ``sim.scenario.Scenario`` whose world, start and disturbances to build
            (``scenario_robot``).
        mjcf_path: the robot description of the law's ``RobotModel`` (None: the default one).
        wait: ``spin``: each side spins (yielding its core) while it waits, the fastest
            handover, for lockstep runs that keep both cores busy; ``block``: each side sleeps
            on a pipe until the other posts (tens of µs to wake), for a loop paced in real
            time that must leave the cores to others between its ticks.

    The child dies with the thread that creates this object (``PR_SET_PDEATHSIG``): create it
    on a thread that lives as long as the world is needed (the one that steps it).

    Raises:
        SimError: the world could not be built, or the child stopped (its traceback included).
    """

    def __init__(
        self, scenario: Any, mjcf_path: str | Path | None = None, wait: str = "spin"
    ) -> None:
        if wait not in WAITS:
            raise ValueError(f"wait = {wait!r} is not allowed: one of {', '.join(WAITS)}")
        self._block = wait == "block"
        # Pipes of the blocking handover: a byte says "posted" (the child's exit closes its end).
        cmd_r, self._cmd_w = os.pipe()
        self._fb_r, fb_w = os.pipe()
        self._mem_fd = os.memfd_create("omnisurf-world")
        os.ftruncate(self._mem_fd, _SLOTS * 8)  # zero-filled
        self._mem = mmap.mmap(self._mem_fd, _SLOTS * 8)
        self._box = np.ndarray((_SLOTS,), dtype=np.float64, buffer=self._mem)
        # A child of its own (not multiprocessing's spawn, which re-imports the caller's main).
        argv = [sys.executable, "-m", "sim.world_process", str(self._mem_fd), wait, str(cmd_r)]
        self._proc = subprocess.Popen(
            [*argv, str(fb_w), str(os.getpid())],
            stdin=subprocess.PIPE,
            stderr=subprocess.PIPE,
            cwd=str(Path(__file__).resolve().parents[1]),
            pass_fds=(cmd_r, fb_w, self._mem_fd),
            preexec_fn=_dies_with_this_thread(),
        )
        os.close(cmd_r)
        os.close(fb_w)
        assert self._proc.stdin is not None
        self._proc.stdin.write(pickle.dumps((scenario, mjcf_path)))
        self._proc.stdin.close()
        self._k = 0  # readings taken
        self._fresh = False
        self._closed = False
        try:
            self._next_reading()
        except BaseException:
            self.close()
            raise
        self.control_dt = float(self._box[_DT])

    @property
    def t(self) -> float:
        self._next_reading()
        return self._t

    def read(self) -> Feedback:
        self._next_reading()
        return self._feedback

    def write(self, command: Command) -> None:
        """Posts the command answering the last reading (returns at once)."""
        box, k = self._box, self._k - 1  # command k answers reading k, the last one taken
        at = _CMD_AT[k % 2]
        box[at + 1 : at + 7] = command.qd_arm
        box[at + 7 : at + 10] = command.base_velocity
        box[at] = k + 1
        if self._block:
            os.write(self._cmd_w, b"\x01")
        self._fresh = False

    def truth(self) -> np.ndarray:
        """The raw truth after the last step, flat (``analysis.run_log.raw_truth_into``)."""
        self._next_reading()
        return self._truth

    def close(self) -> None:
        """Stops the child and frees the mailbox (idempotent)."""
        if self._closed:
            return
        self._closed = True
        self._box[_STOP] = 1.0
        os.close(self._cmd_w)  # wakes a blocked child: end of file
        try:
            self._proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._proc.wait()
        if self._proc.stderr is not None:
            self._proc.stderr.close()
        os.close(self._fb_r)
        del self._box
        self._mem.close()
        os.close(self._mem_fd)

    def __enter__(self) -> WorldProcess:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _next_reading(self) -> None:
        """Takes the reading that follows the last command, once (waits for it if need be)."""
        if self._fresh:
            return
        box = self._box
        want = self._k + 1
        at = _SLOT_AT[self._k % 2]
        if self._block and not os.read(self._fb_r, 1):  # the child's end closed: it stopped
            raise SimError(f"the world process stopped: {self._child_error()}")
        spins = 0
        while box[at] != want:
            spins += 1
            if spins % _CHECK_EVERY == 0 and (box[_ERROR] or self._proc.poll() is not None):
                raise SimError(f"the world process stopped: {self._child_error()}")
            os.sched_yield()
        v = box[at : at + _SLOT].copy()
        self._k = want
        self._fresh = True
        self._t = float(v[1])
        self._feedback = Feedback(
            stamp=self._t,
            q_arm=v[5:11],
            qd_arm=v[11:17],
            base_pose=v[2:5],
            base_velocity=v[17:20],
            wrench_sensor=v[20:26],
            kinematics=Configuration.from_vector(v[2:11], v[_KIN:_SLOT]),
        )
        self._truth = v[_TRUTH:_KIN]

    def _child_error(self) -> str:
        try:
            code = self._proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            code = self._proc.wait()
        assert self._proc.stderr is not None
        err = self._proc.stderr.read().decode(errors="replace").strip()
        return f"exit code {code}" + (f"\n{err}" if err else "")


def _world_main(
    mem_fd: int,
    wait: str,
    cmd_r: int,
    fb_w: int,
    parent: int,
    scenario: Any,
    mjcf_path: str | Path | None,
) -> None:
    """The child: builds the world, posts reading 0, then per command: step, read, post.

    Ctrl-C and SIGTERM reach the whole process group: the child leaves them to its parent,
    which may still need the world (a service retracts the tool on SIGINT), and stops when the
    parent closes the mailbox or goes away: ``parent`` is the pid that started it, so a parent
    gone before the child first looks (re-parented: another pid) is seen too."""
    block = wait == "block"
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    mem = mmap.mmap(mem_fd, _SLOTS * 8)
    box = np.ndarray((_SLOTS,), dtype=np.float64, buffer=mem)
    try:
        robot = scenario_robot(scenario)
        model = RobotModel(mjcf_path)
        box[_DT] = robot.control_dt
        staged = np.empty(_SLOT)
        reading = staged[1:_TRUTH]
        truth = staged[_TRUTH:_KIN]
        kinematics = staged[_KIN:_SLOT]

        def post(k: int) -> None:
            """Posts reading k (the world's state now) in slot k mod 2."""
            robot.read_into(reading)
            raw_truth_into(robot, truth)
            model.kinematics_into(staged[2:11].copy(), kinematics)
            at = _SLOT_AT[k % 2]
            box[at + 1 : at + _SLOT] = staged[1:]
            box[at] = k + 1
            if block:
                os.write(fb_w, b"\x01")

        post(0)
        gc.freeze()  # the world's objects live through the run: the collector leaves them be
        robot.write(Command.zero())  # period 0 runs before any command answers a reading
        post(1)
        k = 0  # the command awaited answers reading k
        while True:
            at = _CMD_AT[k % 2]
            # One byte per command, posted after it: then the command is there.
            if block and (not os.read(cmd_r, 1) or box[_STOP]):
                return  # closed, or the law's process is gone
            spins = 0
            while box[at] != k + 1:
                if box[_STOP]:
                    return
                spins += 1
                if spins % _CHECK_EVERY == 0 and os.getppid() != parent:
                    return  # the law's process is gone
                os.sched_yield()
            if box[_STOP]:
                return
            cmd = box[at + 1 : at + 10].copy()
            robot.write(Command(qd_arm=cmd[:6], base_velocity=cmd[6:9]))  # period k + 1
            k += 1
            post(k + 1)
    except BaseException:
        traceback.print_exc()
        box[_ERROR] = 1.0
        raise SystemExit(1) from None
    finally:
        box = np.empty(0)  # lets go of the shared block (post's closure holds this name)
        mem.close()


if __name__ == "__main__":
    mem_fd, wait = int(sys.argv[1]), sys.argv[2]
    cmd_r, fb_w, parent = (int(a) for a in sys.argv[3:6])
    _world_main(mem_fd, wait, cmd_r, fb_w, parent, *pickle.loads(sys.stdin.buffer.read()))
