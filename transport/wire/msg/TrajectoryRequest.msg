# The coverage trajectory for automatic mode. Console -> controller on
# omnisurf/<robot>/cmd/trajectory (put, never dropped). The trajectory lives in the tangent plane
# of the surface, origin where the tool is when automatic mode starts. Ranges are checked by the
# controller (controller/raster.py, controller/spiral.py); a refusal comes back as a
# ControllerEvent of level warn.

string RASTER=raster
string SPIRAL=spiral

# header.stamp: the console's monotonic clock when sent [s, ns].
std_msgs/Header header
uint64 seq

# raster | spiral
string kind

# Raster: length of each pass [m], (0, 5].
float64 width
# Raster: distance between neighbouring passes [m], (0, 1].
float64 step_over
# Raster: number of passes, [1, 1000].
int32 passes
# Both: tangential speed [m/s], (0, 0.5].
float64 speed
# Raster: direction of the first pass, one of +x, -x, +y, -y.
string start_direction

# Spiral: radial distance between neighbouring turns [m], (0, 0.5].
float64 pitch
# Spiral: radius at which the spiral ends [m], (0, 2].
float64 outer_radius
# Spiral: sense of rotation seen from +z of the tangent plane, ccw or cw.
string direction

# The sending console's display name, at most 64 characters (shown, never trusted).
string console_id

# The secret the console got from its accepted LeaseRequest acquire (LeaseReply.lease_token),
# 32 hex characters; a command without the token of the lease in force is refused (compared in
# constant time). console_id names the sender for display only: it grants nothing.
string lease_token
