"""The real robot as a ``controller.robot_io.Robot``: UR driver and Robotnik base topics over
the keys of zenoh-bridge-ros2dds on the robot's computer (docs/deployment.md)."""

from transport.ros_gateway.config import RosRobotConfig
from transport.ros_gateway.loop import RosControlLoop
from transport.ros_gateway.robot import RosRobot

__all__ = ["RosControlLoop", "RosRobot", "RosRobotConfig"]
