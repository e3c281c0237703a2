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

# The asking console's display name, at most 64 characters (shown as the holder; it grants
# nothing).
string console_id

# renew, release (and an acquire by the console already holding the lease): the token its acquire
# returned (LeaseReply.lease_token). A first acquire leaves it empty.
string lease_token

# acquire: the console's own secret (as ModeRequest.console_secret), so that a stop latching by a
# fault while this console holds the lease may be reset by it; empty otherwise.
string console_secret
