"""omnisurf's control law: whole-body force-controlled surface tracking (pure numpy + pinocchio).

``SurfaceTracker.step`` is one control tick of the law (pure: state, reading and operator input
in; next state and what it commanded, with why, out); ``ControlLoop`` runs it at a fixed rate
against any ``Robot`` (``robot_io``). ``docs/control.md`` says where the law departs from the
paper, ``docs/architecture.md`` where each part lives.
"""

from controller.configuration import Configuration, RobotModel
from controller.errors import ControllerError, ParameterError, TareRefused
from controller.flags import Flag
from controller.loop import ControlLoop, LoopStats
from controller.modes import NEAR_SURFACE, Fault, Mode, Request
from controller.params import ControllerParams, from_dict, load_params_file, with_overrides
from controller.raster import Raster, RasterParams
from controller.robot_io import Command, Feedback, OperatorInput, Robot
from controller.spiral import Spiral, SpiralParams
from controller.tare import Tare
from controller.tracker import StepResult, SurfaceTracker
from controller.tracker_state import TrackerState
from controller.trajectory import Trajectory

__all__ = [
    "NEAR_SURFACE",
    "Command",
    "Configuration",
    "ControlLoop",
    "ControllerError",
    "ControllerParams",
    "Fault",
    "Feedback",
    "Flag",
    "LoopStats",
    "Mode",
    "OperatorInput",
    "ParameterError",
    "Raster",
    "RasterParams",
    "Request",
    "Robot",
    "RobotModel",
    "Spiral",
    "SpiralParams",
    "StepResult",
    "SurfaceTracker",
    "Tare",
    "TareRefused",
    "TrackerState",
    "Trajectory",
    "from_dict",
    "load_params_file",
    "with_overrides",
]
