# The controller's answer to a ModeRequest query (omnisurf/<robot>/cmd/mode).
# accepted: the request passed the checks (known request, lease) and is queued for the next
# control tick; the mode machine may still ignore it (see ControllerEvent for what happened).

# The seq of the ModeRequest answered.
uint64 seq
bool accepted
# Why not, when refused; empty otherwise.
string reason
# The controller's mode when the reply was sent (before the request takes effect).
string mode
