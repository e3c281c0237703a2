# Controller parameter overrides. Console -> controller as a query on
# omnisurf/<robot>/cmd/params; the controller answers with a ParameterReply. All or nothing: the
# whole set is validated together (controller.params.with_overrides) before any takes effect.

# header.stamp: the console's monotonic clock when sent [s, ns].
std_msgs/Header header
uint64 seq

# Dotted parameter keys, e.g. "admittance.damping", "force_setpoint" (at most 256).
string[] keys

# One TOML value per key, in the same order, e.g. "90.0", "true", "\"shared_base\"",
# "[1.0, 2.0]". Units are those of the parameter (SI: N, m, s, rad, N.s/m ...).
string[] values_toml

# The sending console's id, at most 64 characters.
string console_id
