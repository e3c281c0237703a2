"""omnisurf's MuJoCo world: the robot from its description, the floor and the surfaces to press,
with the imperfections of the real parts (mecanum base, UR ``speedj`` servo, F/T sensor, brush).

Scenarios (``load_scenario``) describe a run; ``sim.headless.run_scenario`` runs one in lockstep
with the world in a second process (``sim.world_process``); ``sim.service_target`` is the
controller service's simulated robot and ``sim.gateway`` the MuJoCo robot behind the ROS 2
bridge's keys. Those three are imported from their modules: the world process starts as
``python -m sim.world_process``, so this package must not import it.
"""

from sim.errors import SimError, SurfaceError, WorldError
from sim.robot import SimRobot
from sim.scenario import Scenario, load_scenario, parse_scenario
from sim.scenario_fields import ScenarioError
from sim.world import World, build_world

__all__ = [
    "ScenarioError",
    "SimError",
    "SurfaceError",
    "World",
    "WorldError",
    "Scenario",
    "SimRobot",
    "build_world",
    "load_scenario",
    "parse_scenario",
]
