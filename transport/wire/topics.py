"""Every ROS 2 topic name the project uses, once: the real robot's (UR driver, Robotnik base) as
their drivers publish them by default, and omnisurf's own, under which a session is recorded
(MCAP channels) and which a ROS 2 tool sees when it plays a recording.

The robot's names are defaults: ``transport.wire.keys.RosTopics`` takes others (a namespace, the
base's ``robot_id``) and turns each into the key zenoh-bridge-ros2dds serves it under.
"""

from __future__ import annotations

# The UR ROS 2 driver (Universal_Robots_ROS2_Driver, ur_robot_driver's default controllers).
ARM_COMMAND = "/forward_velocity_controller/commands"  # Float64MultiArray (6) [rad/s]
JOINT_STATES = "/joint_states"  # JointState [rad, rad/s]
WRENCH = "/force_torque_sensor_broadcaster/wrench"  # WrenchStamped, frame tool0_controller
ROBOT_MODE = "/io_and_status_controller/robot_mode"  # ur_dashboard_msgs/RobotMode (latched)
SAFETY_MODE = "/io_and_status_controller/safety_mode"  # ur_dashboard_msgs/SafetyMode (latched)
PROGRAM_RUNNING = "/io_and_status_controller/robot_program_running"  # std_msgs/Bool (latched)
SPEED_SCALING = "/speed_scaling_state_broadcaster/speed_scaling"  # std_msgs/Float64 [%]
ZERO_FTSENSOR = "/io_and_status_controller/zero_ftsensor"  # std_srvs/Trigger service

# The Robotnik base, with its default robot_id "robot".
BASE_ROBOT_ID = "robot"
BASE_NODE = "robotnik_base_control"
BASE_COMMAND = f"/{BASE_ROBOT_ID}/{BASE_NODE}/cmd_vel"  # TwistStamped [m/s, rad/s]
ODOMETRY = f"/{BASE_ROBOT_ID}/{BASE_NODE}/odom"  # Odometry (odom -> base_link)

# omnisurf's own topics in a recording.
STATE = "/omnisurf/state"  # ControllerState, every control tick
STATUS = "/omnisurf/status"  # ControllerStatus, 10 Hz
EVENTS = "/omnisurf/events"  # ControllerEvent
OPERATOR = "/omnisurf/cmd/operator"  # OperatorCommand, as received
MODE = "/omnisurf/cmd/mode"  # ModeRequest, as received
PARAMS = "/omnisurf/cmd/params"  # ParameterChange, as received
TRAJECTORY = "/omnisurf/cmd/trajectory"  # TrajectoryRequest, as received
SIM_TRUTH = "/omnisurf/sim/truth"  # SimTruth: headless runs only, the simulator's ground truth
