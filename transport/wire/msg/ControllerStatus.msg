# Health of the controller. Controller -> consoles on omnisurf/<robot>/status at 10 Hz.

string TARGET_SIM=sim
string TARGET_ROS=ros

string ROBOT_FAULT_NONE=none
string ROBOT_FAULT_FEEDBACK_STALE=feedback_stale
string ROBOT_FAULT_SAFETY_MODE=safety_mode
string ROBOT_FAULT_ROBOT_MODE=robot_mode

# header.stamp: the controller's monotonic clock [s, ns].
std_msgs/Header header

# This controller process's id (unique per run).
string controller_id
# The robot name of the key expressions.
string robot
# sim (MuJoCo world) or ros (real robot through zenoh-bridge-ros2dds).
string target
# The display name (its self-declared console_id) of the console holding the operator lease;
# empty when nobody holds it. A name grants nothing: commands need the lease's secret token.
string lease_holder
# The public id of the lease in force (random per acquire, as LeaseReply.lease_id; never the
# token); empty when nobody holds it. A console holds the lease while this is its lease's id.
string lease_id

# Control ticks run so far.
uint64 ticks
# Ticks that ended after their deadline.
uint64 overruns
# Operator commands refused (old, repeated, non-finite or out of range).
uint64 operator_refused

# Compute time of one tick, median and 99th percentile over the recent ticks [us].
float64 tick_p50_us
float64 tick_p99_us
# Measured loop rate over the last status period [Hz].
float64 loop_rate_hz

# The robot's fault, kept until a reset once the robot is fine again: none, feedback_stale
# (joint states, wrench or odometry stopped arriving), safety_mode (not NORMAL, or none
# received), robot_mode (not RUNNING, or none received). Commands are explicit zeros meanwhile.
string robot_fault
# What was wrong: the stream, its key and how long it had been silent, or the mode received.
string robot_fault_reason
# The UR's safety mode and robot mode names as last received (e.g. NORMAL, RUNNING); empty when
# none arrived. The simulated robot reports NORMAL and RUNNING.
string safety_mode
string robot_mode
# The UR's speed scaling as last received, fraction [0-1]; NaN when none arrived.
float64 speed_scaling

# The session recording's file; empty when not recording.
string recording_path
# Messages the recording dropped so far because its writer fell behind (the loop never waits).
uint64 recording_dropped
# The recording's first write error (a full disk, a file-size limit: the session goes on
# unrecorded from there); empty while it writes.
string recording_error
