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

# The sending console's display name, at most 64 characters (shown, never trusted).
string console_id

# The secret the console got from its accepted LeaseRequest acquire (LeaseReply.lease_token),
# 32 hex characters; a command without the token of the lease in force is refused (compared in
# constant time). console_id names the sender for display only: it grants nothing.
string lease_token
