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

# The sending console's id, at most 64 characters.
string console_id
