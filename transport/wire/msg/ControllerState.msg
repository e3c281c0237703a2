# What the controller commanded and why, one sample per published control tick.
# Controller -> consoles on omnisurf/<robot>/state, 50-100 Hz (a decimation of the 500 Hz loop);
# keep-newest: a slow subscriber sees the latest sample, not a backlog.
#
# header.stamp: the feedback's stamp, on the controller's monotonic clock [s, ns].
# header.frame_id: "odom" (the frame of contact_pose).
std_msgs/Header header

# Control ticks since the controller started, at this sample.
uint64 tick

# controller.modes.Mode: idle, approach, teleop, auto, hold, retract, stopped.
string mode
# controller.modes.Fault: none, force_limit, estop.
string fault

# Measured (low-passed) pressing force, a positive magnitude [N].
float64 press_force
# Force setpoint [N].
float64 force_setpoint

# External wrench at the contact point, contact frame: force [N], torque [N.m].
geometry_msgs/Wrench wrench_contact

# Commanded contact twist, tool frame: linear [m/s], angular [rad/s].
geometry_msgs/Twist tool_twist

# Base command sent to the base, base_link: linear.x, linear.y [m/s], angular.z [rad/s].
geometry_msgs/Twist base_command
# The operator's base command as received (before shaping), base_link, same units.
geometry_msgs/Twist operator_base_command
# The operator input in force: its OperatorCommand header.stamp as received (the console's
# monotonic clock) [s], and the controller's monotonic clock at the first control tick that used
# it (that tick's feedback reading) [s]. 0 for both until a command has been applied. On one
# machine both are CLOCK_MONOTONIC, so applied - sent is the command -> applied latency.
float64 operator_sent_stamp
float64 operator_applied_stamp

# Whole-body configuration, 9: base x, y [m], yaw [rad] in odom, then the six arm joints [rad]
# (shoulder_pan ... wrist_3).
float64[] joint_positions
# Commanded whole-body velocity, 9: base v_x, v_y [m/s], omega [rad/s] in base_link, then the
# six arm joint speeds [rad/s].
float64[] joint_velocity_command

# Pose of the contact point in odom: position [m], orientation (unit quaternion).
geometry_msgs/Pose contact_pose

# Damped least-squares damping lambda [-].
float64 damping_lambda
# Smallest singular value of the task Jacobian [-]; NaN when stopped.
float64 sigma_min
# Arm manipulability |det J_arm| [-]; NaN when stopped.
float64 manipulability
# Factor of eqs. (13)-(14) applied to the operator's base command [-], in [0, 1].
float64 base_normal_scale
# Tool tilt estimated from the contact torques [rad].
float64 tilt_estimate
# Fraction of the automatic trajectory travelled [-], in [0, 1].
float64 trajectory_progress

# Limits that acted this tick, e.g. stale_input, base_scaled, near_singularity, contact_lost.
string[] flags

# Dexterity assistant (computed every few control ticks, held in between; NaN / 0 when stopped).
# Reach margin: the UR's max shoulder-to-wrist distance minus the current one [m].
float64 reach_margin
# Smallest distance of an arm joint to its position limit [rad].
float64 joint_limit_margin
# Suggested base direction in base_link (x, y; z = 0), a unit vector or zero: toward the tool when
# the arm is stretched, away from it when folded [-].
geometry_msgs/Vector3 dexterity_direction
# How much the suggestion matters, in [0, 1] (0: the arm is comfortable) [-].
float64 dexterity_magnitude
