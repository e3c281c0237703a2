# The controller's answer to a LeaseRequest query (omnisurf/<robot>/cmd/lease).

bool accepted
# Why not, when refused (e.g. held by another console); empty otherwise. Never holds a token.
string reason
# The display name (the console_id it gave) of the console holding the lease after this request;
# empty when nobody holds it. A name grants nothing: only lease_token does.
string holder

# Only in the reply to the acquire that granted (or kept) the lease, and only to that console: the
# lease's secret, 128 random bits as 32 hex characters. Every command of the holder must carry it
# (OperatorCommand, ModeRequest but estop, ParameterChange, TrajectoryRequest, renew, release).
# Empty in every other reply.
string lease_token
# The public id of the lease in force after this request (random per acquire, as
# ControllerStatus.lease_id); empty when nobody holds it. It grants nothing.
string lease_id
# When the controller answered, on its monotonic clock [s, ns]: a ControllerStatus stamped later
# tells the lease as it was after this reply.
builtin_interfaces/Time stamp
