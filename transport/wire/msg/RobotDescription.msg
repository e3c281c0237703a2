# What a console needs to draw and explain the robot. The controller's answer to a query on
# omnisurf/<robot>/description (any payload or none).

# header.stamp: the controller's monotonic clock [s, ns].
std_msgs/Header header
# The robot name of the key expressions.
string robot
# The robot description, MJCF XML text (controller/description/rbkairos_ur5e.xml).
string mjcf
# The scenario being run (the world: surfaces, base and sensor models), TOML text; empty on the
# real robot.
string scenario_toml
# The controller parameters in force, TOML text (units as in controller/params.py).
string params_toml
