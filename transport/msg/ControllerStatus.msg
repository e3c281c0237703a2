# Health of the controller. Controller -> consoles on omnisurf/<robot>/status at 10 Hz.

string TARGET_SIM=sim
string TARGET_ROS=ros

# header.stamp: the controller's monotonic clock [s, ns].
std_msgs/Header header

# This controller process's id (unique per run).
string controller_id
# The robot name of the key expressions.
string robot
# sim (MuJoCo world) or ros (real robot through zenoh-bridge-ros2dds).
string target
# The console holding the operator lease; empty when nobody holds it.
string lease_holder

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
