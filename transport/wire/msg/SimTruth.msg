# The simulator's ground truth at one control tick of a headless run; never sent by a real
# robot. Recorded on /omnisurf/sim/truth at the control rate beside the measured topics, so that
# `omnisurf plot` recomputes the run's metrics and plots from the recording alone. World frame
# unless stated.

# header.stamp: the simulated time [s, ns] (the tick's feedback stamp, rounded to the ns).
# header.frame_id: "world".
std_msgs/Header header

# The same simulated time as a float [s], exactly as the run log holds it.
float64 time
# Control ticks since the run started (ControllerState.tick of the same tick).
uint64 tick

# The pad tip (contact_point site) [m].
geometry_msgs/Point contact_point
# Rotation of the tool (contact_point site) frame in the world, R_world_tool row-major.
float64[9] tool_rotation
# Linear velocity of the pad tip [m/s].
geometry_msgs/Vector3 tip_velocity
# Total contact force the working surfaces exert on the pad [N].
geometry_msgs/Vector3 pad_force
# Index of the touched surface in the scenario's world.surfaces; -1: no contact.
int32 surface

# True base pose in the world: x, y [m], yaw [rad].
float64[3] base_pose
# True base twist in base_link: v_x, v_y [m/s], omega [rad/s].
float64[3] base_velocity
