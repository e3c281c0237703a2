# The operator's joystick, one sample. Console -> controller on omnisurf/<robot>/cmd/operator,
# 50-100 Hz while the console is active (the controller treats input older than
# controller.operator_timeout, 0.2 s by default, as stale and ramps to zero).
#
# header.stamp: when the console sampled the device, on the console's monotonic clock
#   (time.monotonic() of the console's process, not wall time) [s, ns]; the controller maps it
#   onto its own monotonic clock with a clock offset.
# header.frame_id: unused, empty.
std_msgs/Header header

# Strictly increasing within the lease (the controller starts over at each acquire); older or
# repeated numbers are refused.
uint64 seq

# Tangential tool velocity in the tool (contact-point) frame [m/s]: x, y; z must be 0 (the force
# loop owns the normal). Used in teleoperated mode only. |v| <= 10 m/s or the sample is refused.
geometry_msgs/Vector3 tool_velocity

# Base velocity in base_link: linear.x, linear.y [m/s], angular.z [rad/s]; linear.z,
# angular.x and angular.y must be 0. |linear| <= 10 m/s, |angular.z| <= 10 rad/s.
geometry_msgs/Twist base_velocity

# Deadman (enable) switch held. False: both velocities are taken as zero.
bool enable

# The sending console's display name, at most 64 characters (shown, never trusted).
string console_id

# The secret the console got from its accepted LeaseRequest acquire (LeaseReply.lease_token),
# 32 hex characters; a command without the token of the lease in force is refused (compared in
# constant time). console_id names the sender for display only: it grants nothing.
string lease_token
