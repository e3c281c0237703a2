# Asks for, renews or gives back the operator lease: only the lease holder's operator, mode,
# trajectory and parameter commands are obeyed (E-stop is obeyed from anyone). Console ->
# controller as a query on omnisurf/<robot>/cmd/lease; the controller answers with a LeaseReply.

string ACQUIRE=acquire
string RENEW=renew
string RELEASE=release

# header.stamp: the console's monotonic clock when sent [s, ns].
std_msgs/Header header
uint64 seq

# acquire | renew | release
string action

# The console asking, at most 64 characters.
string console_id
