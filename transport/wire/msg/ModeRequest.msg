# A request to the mode state machine, or a tare. Console -> controller as a query on
# omnisurf/<robot>/cmd/mode; the controller answers with a ModeReply. Never dropped
# (congestion control BLOCK); E-stop travels here at priority REAL_TIME.

string APPROACH=approach
string RETRACT=retract
string STOP=stop
string TELEOP=teleop
string AUTO=auto
string ESTOP=estop
string RESET=reset
string TARE=tare

# header.stamp: the console's monotonic clock when sent [s, ns].
std_msgs/Header header

# Strictly increasing per console; the reply echoes it.
uint64 seq

# One of the constants above.
string request

# The sending console's display name, at most 64 characters (shown, never trusted).
string console_id

# The lease token (LeaseReply.lease_token): required for every request but estop (accepted from
# anyone, token or not). A reset needs it as well as console_secret.
string lease_token

# The console's own random secret (16-64 printable characters, one per console process, never
# shown to others): sent with estop, the controller remembers it as the presser's, and a reset of
# that stop must present it again (with a valid lease_token). Empty: the stop can be reset only on
# the controller's host (omnisurf reset --robot NAME). Other requests leave it empty.
string console_secret
