"""The controller service's simulated target: a scenario's MuJoCo world driven in wall-clock time.

Pacing happens once, in ``ControlLoop.run_realtime`` (absolute deadlines of the monotonic clock,
overruns counted). The world steps in a process of its own (``sim.world_process.WorldProcess``,
blocking handover): each ``write`` hands the command over and returns at once, the world steps
with it while this process sleeps until the next tick, and the next ``read`` finds the reading
waiting; so the loop thread holds the GIL for the law only (not for the physics) and the Zenoh
callbacks and publishers get it sooner. As in a headless run, a command acts one period after
the reading it answers.

Clocks: ``SimRobot`` stamps its feedback with simulated time (0 at start), while the tracker
compares operator stamps with feedback stamps to detect stale input. ``WallClockRobot`` re-stamps
each reading with the controller's monotonic clock, so operator stamps (mapped onto that clock
by ``transport.service.operator_gate``), feedback, state and events share one clock, as
docs/protocol.md says. Simulated time still advances by exactly one period per tick, so an
overrun slows the simulated world down instead of making it jump.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from controller import description
from controller.configuration import RobotModel
from controller.loop import ControlLoop
from controller.params import load_params_file
from controller.robot_io import Command, Feedback, Robot
from controller.tracker import SurfaceTracker
from sim.scenario import Scenario, load_scenario
from sim.world_process import WorldProcess

DEFAULT_SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "pipe_brushing.toml"


class WallClockRobot:
    """A ``Robot`` whose feedback stamps are the controller's clock at the time of reading.

    Args:
        robot: the robot read and written.
        clock: the controller's monotonic clock [s].
    """

    def __init__(self, robot: Robot, clock: Callable[[], float] = time.monotonic) -> None:
        self.robot = robot
        self.clock = clock

    def read(self) -> Feedback:
        """The robot's feedback, stamped now on the controller clock."""
        return dataclasses.replace(self.robot.read(), stamp=self.clock())

    def write(self, command: Command) -> None:
        """Passes the command on."""
        self.robot.write(command)


@dataclass
class SimTarget:
    """Everything ``ControllerService`` needs for the simulated robot.

    Attributes:
        scenario: the scenario (world, start, disturbances; its timeline is not played).
        sim: the MuJoCo world (ground truth for tests: ``sim.truth()``, raw, flat); ``close``
            stops it.
        loop: the control loop, reading through ``WallClockRobot``.
        mjcf: the robot description, MJCF text.
        scenario_toml: the scenario's TOML text.
    """

    scenario: Scenario
    sim: WorldProcess
    loop: ControlLoop
    mjcf: str
    scenario_toml: str

    def close(self) -> None:
        """Stops the world's process (idempotent)."""
        self.sim.close()


def build_sim_target(
    scenario_path: str | Path = DEFAULT_SCENARIO,
    params_path: str | Path | None = None,
    clock: Callable[[], float] = time.monotonic,
) -> SimTarget:
    """Builds the scenario's world, the simulated robot and the control loop.

    Args:
        scenario_path: the scenario TOML (world, start pose, disturbances, ``[controller]``).
        params_path: a parameters TOML applied over the scenario's ``[controller]``, or None.
        clock: the controller's monotonic clock [s] (loop pacing and feedback stamps).

    Raises:
        ScenarioError: a bad scenario file.
        ParameterError: a bad parameters file.
    """
    scenario = load_scenario(scenario_path)
    params = scenario.controller
    if params_path is not None:
        params = load_params_file(params_path, params)
    model = RobotModel()
    sim = WorldProcess(dataclasses.replace(scenario, controller=params), model.path, wait="block")
    loop = ControlLoop(SurfaceTracker(params, model), WallClockRobot(sim, clock), clock=clock)
    return SimTarget(
        scenario=scenario,
        sim=sim,
        loop=loop,
        mjcf=Path(model.path or description.MJCF_PATH).read_text(),
        scenario_toml=scenario.source,
    )
