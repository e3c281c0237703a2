# Something happened: a mode change, a refused request, a fault. Controller -> consoles on
# omnisurf/<robot>/events, as they happen (never dropped).

string INFO=info
string WARN=warn
string FAULT=fault

# header.stamp: the controller's monotonic clock [s, ns].
std_msgs/Header header
# info | warn | fault
string level
# Human-readable, e.g. "contact established at 5.2 N; mode teleop".
string text
